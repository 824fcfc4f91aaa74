//! X3P files as instruments and tools write them: root `<ISO5436>` (revision "ISO5436 - 2000") as well as
//! `<ISO5436_2>`, `main.xml` in a sub-folder of the zip next to `__MACOSX/` entries, and annotation masks
//! (`bindata/mask.png` with a `Record3/Mask` record, the x3ptools convention). Checked on a real file
//! written by x3ptools (`tests/fixtures/scans/x3ptools-sample-land.x3p`, values from an independent
//! standard-library Python reading, `sample_land_expected.py`) and on files built here with the `zip` and
//! `png` crates from heights and regions typed into the test.
use crate::common::{self, rel};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use topo::formats::x3p::{self, AnnotationMask};
use topo::formats::{AnnotatedRegions, FormatError, ReadOptions};
use topo::surface::Scan;

const EXCLUDE: ReadOptions = ReadOptions {
    spacing: None,
    z_scale: None,
    annotated: AnnotatedRegions::Exclude,
};

fn with_mask(path: &Path, bytes: &[u8], o: &ReadOptions) -> Result<(Scan, Option<AnnotationMask>), FormatError> {
    x3p::parse_with_mask(path, bytes, o)
}

fn names_file(e: &FormatError, path: &Path) {
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(e.to_string().contains(name), "message does not name the file: {e}");
}

/// Mean, RMS about the mean, max, min (µm) and count of the finite heights.
fn stats(z: impl Iterator<Item = f64>) -> (f64, f64, f64, f64, usize) {
    let v: Vec<f64> = z.filter(|z| z.is_finite()).map(|z| z * 1e6).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sq = (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n).sqrt();
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    (mean, sq, max, min, v.len())
}

// ---------------------------------------------------------------- a real x3ptools file

#[test]
fn x3ptools_sample_land_heights_mask_and_annotations() {
    let path = common::sample("x3ptools-sample-land.x3p");
    let want: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::sample("sample_land_expected.json")).unwrap()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // the file as x3ptools wrote it: root <ISO5436>, everything under sample-land/, __MACOSX/ beside it
    let mut z = zip::ZipArchive::new(Cursor::new(&bytes[..])).unwrap();
    let names: Vec<String> = z.file_names().map(|n| n.unwrap().to_string()).collect();
    assert!(names.contains(&"sample-land/main.xml".to_string()) && names.iter().any(|n| n.starts_with("__MACOSX/")));
    let mut xml = String::new();
    std::io::Read::read_to_string(&mut z.by_name("sample-land/main.xml").unwrap(), &mut xml).unwrap();
    assert!(xml.contains("<ISO5436>") && xml.contains("ISO5436 - 2000"));

    let (scan, mask) = with_mask(&path, &bytes, &ReadOptions::default()).unwrap();
    let m = &scan.map;
    let shape = &want["shape_rows_cols"];
    assert_eq!(
        (m.ny() as u64, m.nx() as u64),
        (shape[0].as_u64().unwrap(), shape[1].as_u64().unwrap())
    );
    assert!(rel(m.dx() * 1e6, want["dx_um"].as_f64().unwrap()) < 1e-12);
    assert!(rel(m.dy() * 1e6, want["dy_um"].as_f64().unwrap()) < 1e-12);
    let non_measured = want["non_measured"].as_u64().unwrap() as usize;
    assert_eq!(m.nx() * m.ny() - m.n_valid(), non_measured, "NaN points");
    assert_eq!(scan.metadata["md5_main_xml"], "verified");
    assert!(
        !scan.metadata.contains_key("warning"),
        "{:?}",
        scan.metadata.get("warning")
    );
    // all measured points evaluated by default: the same statistics as the independent reading
    let check = |s: (f64, f64, f64, f64, usize), w: &serde_json::Value| {
        assert_eq!(s.4 as u64, w["n"].as_u64().unwrap());
        for (got, key) in [(s.0, "mean_um"), (s.1, "sq_um"), (s.2, "max_um"), (s.3, "min_um")] {
            assert!(rel(got, w[key].as_f64().unwrap()) < 1e-12, "{key}: {got} vs {}", w[key]);
        }
    };
    check(stats(m.heights().iter().copied()), &want["all_measured"]);

    // the mask: background, the six named annotations (record order; two colours absent from the image)
    let mask = mask.expect("sample-land has a mask");
    let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
    assert_eq!(hex(mask.background), want["background"].as_str().unwrap());
    let pixels = want["pixels_by_colour"].as_object().unwrap();
    let measured = want["measured_by_colour"].as_object().unwrap();
    let named = want["annotations"].as_object().unwrap();
    assert_eq!(mask.regions.len(), named.len(), "{:?}", mask.regions);
    for r in &mask.regions {
        let c = hex(r.color);
        assert!(r.named);
        assert_eq!(r.name, named[&c].as_str().unwrap());
        assert_eq!(
            r.pixels as u64,
            pixels.get(&c).and_then(|v| v.as_u64()).unwrap_or(0),
            "{}",
            r.name
        );
        assert_eq!(
            r.measured as u64,
            measured.get(&c).and_then(|v| v.as_u64()).unwrap_or(0),
            "{}",
            r.name
        );
    }
    let bg = want["background"].as_str().unwrap();
    let annotated: u64 = measured
        .iter()
        .filter(|(c, _)| c.as_str() != bg)
        .map(|(_, v)| v.as_u64().unwrap())
        .sum();
    assert_eq!(scan.metadata["annotated_points"], annotated.to_string());
    // left groove on the left edge, right groove on the right (orientation: pixel (i, j) is point (i, j))
    let mean_col = |name: &str| {
        let k = 1 + mask.regions.iter().position(|r| r.name == name).unwrap() as u16;
        let cols: Vec<usize> = mask
            .labels()
            .indexed_iter()
            .filter(|(_, &l)| l == k)
            .map(|((_, j), _)| j)
            .collect();
        cols.iter().sum::<usize>() as f64 / cols.len() as f64
    };
    assert!(mean_col("left groove") < 100.0 && mean_col("right groove") > 800.0);

    // excluding the annotated regions leaves the background's measured points
    let (ex, ex_mask) = with_mask(&path, &bytes, &EXCLUDE).unwrap();
    assert_eq!(ex_mask.as_ref(), Some(&mask), "the mask does not depend on the option");
    check(stats(ex.map.heights().iter().copied()), &want["background_only"]);
    assert_eq!(ex.metadata["excluded_annotated_points"], annotated.to_string());
    assert_eq!(m.n_valid() - ex.map.n_valid(), annotated as usize);
}

// ---------------------------------------------------------------- files built here

pub(crate) const NX: usize = 64;
pub(crate) const NY: usize = 48;
const BACKGROUND: [u8; 3] = [0xcd, 0x7f, 0x32];
const RED: [u8; 3] = [255, 0, 0];
const BLUE: [u8; 3] = [0, 0, 255];
const GREEN: [u8; 3] = [0, 255, 0];
/// Not measured: one in the background, one inside the scratch, one in a corner.
pub(crate) const HOLES: [(usize, usize); 3] = [(0, 0), (8, 10), (25, 60)];

/// Heights in metres, typed as a closed form (f32-exact values, so D and F files hold the same numbers).
pub(crate) fn height(i: usize, j: usize) -> f64 {
    let z = 1e-6 * ((0.21 * j as f64).sin() + 0.3 * (0.13 * i as f64).cos() + 0.002 * (i * j) as f64);
    z as f32 as f64
}

/// Region of point (i, j): 0 background, 1 "scratch" (red rectangle), 2 "pit" (blue disk), 3 an unnamed
/// green point.
pub(crate) fn region(i: usize, j: usize) -> u16 {
    if (5..15).contains(&i) && (8..30).contains(&j) {
        1
    } else if (i as i64 - 30).pow(2) + (j as i64 - 45).pow(2) <= 36 {
        2
    } else if (i, j) == (40, 5) {
        3
    } else {
        0
    }
}

fn colour(r: u16) -> [u8; 3] {
    [BACKGROUND, RED, BLUE, GREEN][r as usize]
}

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Png {
    Rgb,
    /// RGBA with one fully transparent red pixel at (2, 2) (no annotation).
    Rgba,
    /// Palette (indexed) colour.
    Indexed,
}

#[derive(Clone, Copy)]
pub(crate) struct Layout {
    /// Root element as written: "ISO5436" (x3ptools, revision "ISO5436 - 2000") or "p:ISO5436_2".
    root: &'static str,
    /// Sub-folder of the zip holding the X3P ("" = top level).
    dir: &'static str,
    macosx: bool,
    /// 'D' (f64, holes as NaN) or 'F' (f32, holes in a valid.bin).
    z_type: char,
    png: Png,
    /// The record names the image with `<Link>` (else the image is bindata/mask.png).
    link: bool,
}

pub(crate) const X3PTOOLS: Layout = Layout {
    root: "ISO5436",
    dir: "land-1/",
    macosx: true,
    z_type: 'D',
    png: Png::Rgb,
    link: false,
};

fn png_bytes(kind: Png, (w, h): (usize, usize), pixel: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
    let palette = [BACKGROUND, RED, BLUE, GREEN];
    let mut data = Vec::new();
    for i in 0..h {
        for j in 0..w {
            let c = pixel(i, j);
            match kind {
                Png::Rgb => data.extend_from_slice(&c),
                // a red pixel made fully transparent: no annotation
                Png::Rgba if (i, j) == (2, 2) => data.extend_from_slice(&[255, 0, 0, 0]),
                Png::Rgba => data.extend_from_slice(&[c[0], c[1], c[2], 255]),
                Png::Indexed => data.push(palette.iter().position(|p| *p == c).unwrap() as u8),
            }
        }
    }
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, w as u32, h as u32);
        e.set_depth(png::BitDepth::Eight);
        match kind {
            Png::Rgb => e.set_color(png::ColorType::Rgb),
            Png::Rgba => e.set_color(png::ColorType::Rgba),
            Png::Indexed => {
                e.set_color(png::ColorType::Indexed);
                e.set_palette(palette.concat());
            }
        }
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(&data).unwrap();
    }
    out
}

const MASK_RECORD: &str = r##"    <Mask>
      <Background>#CD7F32</Background>
      <Annotations>
        <Annotation color="#ff0000">scratch</Annotation>
        <Annotation color="#0000FF">pit</Annotation>
        <Annotation color="#ffff00">stain</Annotation>
        <Annotation color="#ff0000"/>
      </Annotations>
      <Version>2</Version>
LINK    </Mask>
"##;

/// main.xml for the layout; `mask_record` is inserted at the end of Record3.
fn main_xml(l: &Layout, mask_record: &str) -> String {
    let ns = if l.root.starts_with("p:") {
        r#" xmlns:p="http://www.opengps.eu/2008/ISO5436_2""#
    } else {
        ""
    };
    let valid = if l.z_type == 'F' {
        "<ValidPointsLink>bindata/valid.bin</ValidPointsLink>"
    } else {
        ""
    };
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?><{root}{ns}>
  <Record1>
    <Revision>ISO5436 - 2000</Revision>
    <FeatureType>SUR</FeatureType>
    <Axes>
      <CX><AxisType>I</AxisType><DataType>F</DataType><Increment>2.5e-06</Increment><Offset>0.0000e+000</Offset></CX>
      <CY><AxisType>I</AxisType><DataType>F</DataType><Increment>1.25e-06</Increment><Offset>0.0000e+000</Offset></CY>
      <CZ><AxisType>A</AxisType><DataType>{zt}</DataType><Increment>1</Increment><Offset/></CZ>
    </Axes>
  </Record1>
  <Record2><Date>2024-01-02T03:04:05</Date><Creator>topo test</Creator>
    <Instrument><Manufacturer>Sensofar</Manufacturer><Model>S neox</Model><Serial>1</Serial><Version>1</Version></Instrument>
  </Record2>
  <Record3>
    <MatrixDimension><SizeX>{NX}</SizeX><SizeY>{NY}</SizeY><SizeZ>1</SizeZ></MatrixDimension>
    <DataLink><PointDataLink>bindata/data.bin</PointDataLink>{valid}</DataLink>
{mask_record}  </Record3>
  <Record4><ChecksumFile>md5checksum.hex</ChecksumFile></Record4>
</{root}>
"#,
        root = l.root,
        zt = l.z_type,
    )
}

fn zip_of(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (n, b) in entries {
        if n.ends_with('/') {
            w.add_directory(n.trim_end_matches('/'), o).unwrap();
        } else {
            w.start_file(n.as_str(), o).unwrap();
            w.write_all(b).unwrap();
        }
    }
    w.finish().unwrap().into_inner()
}

/// The entries of an X3P in layout `l` with its mask image `png` (None: no image) and `mask_record`.
fn entries(l: &Layout, mask_record: &str, png: Option<Vec<u8>>) -> Vec<(String, Vec<u8>)> {
    let d = l.dir;
    let mut e: Vec<(String, Vec<u8>)> = Vec::new();
    if !d.is_empty() {
        e.push((d.to_string(), vec![]));
    }
    if l.macosx {
        // AppleDouble forks as macOS archivers add them, one of them named like the X3P's own entries
        e.push((
            format!("__MACOSX/._{}", d.trim_end_matches('/')),
            vec![0, 5, 22, 7, 0, 2],
        ));
        e.push((format!("__MACOSX/{d}._main.xml"), vec![0, 5, 22, 7, 0, 2, 0, 0]));
        e.push((format!("__MACOSX/{d}bindata/._mask.png"), vec![0, 5, 22, 7]));
    }
    let mut data = Vec::new();
    let mut valid = vec![0u8; (NX * NY).div_ceil(8)];
    for i in 0..NY {
        for j in 0..NX {
            let hole = HOLES.contains(&(i, j));
            let z = if hole { f64::NAN } else { height(i, j) };
            if l.z_type == 'D' {
                data.extend_from_slice(&z.to_le_bytes());
            } else {
                // F files mark holes in valid.bin; the value under a hole is arbitrary
                data.extend_from_slice(&(if hole { 7.0f32 } else { z as f32 }).to_le_bytes());
            }
            if !hole {
                valid[(i * NX + j) / 8] |= 1 << ((i * NX + j) % 8);
            }
        }
    }
    let record = mask_record.replace(
        "LINK",
        if l.link {
            "      <Link>bindata/annotations.png</Link>\n"
        } else {
            ""
        },
    );
    e.push((format!("{d}main.xml"), main_xml(l, &record).into_bytes()));
    e.push((format!("{d}bindata/data.bin"), data));
    if l.z_type == 'F' {
        e.push((format!("{d}bindata/valid.bin"), valid));
    }
    if let Some(p) = png {
        let name = if l.link { "annotations.png" } else { "mask.png" };
        e.push((format!("{d}bindata/{name}"), p));
    }
    e
}

pub(crate) fn build(l: &Layout) -> Vec<u8> {
    let png = png_bytes(l.png, (NX, NY), |i, j| colour(region(i, j)));
    zip_of(&entries(l, MASK_RECORD, Some(png)))
}

fn expected_label(l: &Layout, i: usize, j: usize) -> u16 {
    if l.png == Png::Rgba && (i, j) == (2, 2) {
        0
    } else {
        // regions: scratch, pit, stain (named, absent), then the unnamed green one
        [0, 1, 2, 4][region(i, j) as usize]
    }
}

#[test]
fn x3p_layouts_tools_write_read_heights_holes_and_mask() {
    let layouts = [
        X3PTOOLS,
        Layout {
            root: "p:ISO5436_2",
            dir: "",
            macosx: false,
            z_type: 'F',
            png: Png::Rgba,
            link: true,
        },
        Layout {
            root: "ISO5436_2",
            dir: "export/scan 7/",
            macosx: true,
            z_type: 'F',
            png: Png::Indexed,
            link: false,
        },
    ];
    for l in &layouts {
        let what = format!("{} in {:?}, {}, {:?}", l.root, l.dir, l.z_type, l.png as u8);
        let path = PathBuf::from("built.x3p");
        let bytes = build(l);
        let (scan, mask) = with_mask(&path, &bytes, &ReadOptions::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
        let m = &scan.map;
        assert_eq!((m.ny(), m.nx(), m.dx(), m.dy()), (NY, NX, 2.5e-6, 1.25e-6), "{what}");
        for i in 0..NY {
            for j in 0..NX {
                let z = m.heights()[(i, j)];
                if HOLES.contains(&(i, j)) {
                    assert!(z.is_nan(), "{what}: ({i},{j}) is not measured");
                } else {
                    assert_eq!(z.to_bits(), height(i, j).to_bits(), "{what}: ({i},{j})");
                }
            }
        }
        assert!(
            !scan.metadata.contains_key("warning"),
            "{what}: {:?}",
            scan.metadata.get("warning")
        );
        assert_eq!(scan.instrument.as_deref(), Some("Sensofar S neox, serial 1"));

        let mask = mask.unwrap_or_else(|| panic!("{what}: no mask"));
        assert_eq!(mask.background, BACKGROUND);
        let names: Vec<(&str, bool)> = mask.regions.iter().map(|r| (r.name.as_str(), r.named)).collect();
        assert_eq!(
            names,
            [
                ("scratch", true),
                ("pit", true),
                ("stain", true),
                ("unnamed #00ff00", false)
            ],
            "{what}"
        );
        let mut pixels = [0usize; 5];
        let mut measured = [0usize; 5];
        for i in 0..NY {
            for j in 0..NX {
                let k = expected_label(l, i, j);
                assert_eq!(mask.labels()[(i, j)], k, "{what}: label at ({i},{j})");
                assert_eq!(mask.is_annotated(i, j), k != 0);
                pixels[k as usize] += 1;
                measured[k as usize] += usize::from(!HOLES.contains(&(i, j)));
            }
        }
        // 10 x 22 scratch, the 113-point disk of radius 6, one green point; one scratch point is a hole
        assert_eq!((pixels[1], pixels[2], pixels[3], pixels[4]), (220, 113, 0, 1));
        for (k, r) in mask.regions.iter().enumerate() {
            assert_eq!(
                (r.pixels, r.measured),
                (pixels[k + 1], measured[k + 1]),
                "{what}: {}",
                r.name
            );
        }
        assert_eq!(mask.annotated_measured(), 219 + 113 + 1);
        assert_eq!(scan.metadata["annotated_points"], "333");

        // Excluding: exactly the annotated measured points become non-measured, nothing else moves.
        let (ex, _) = with_mask(&path, &bytes, &EXCLUDE).unwrap();
        for ((i, j), &z) in ex.map.heights().indexed_iter() {
            if mask.is_annotated(i, j) || HOLES.contains(&(i, j)) {
                assert!(z.is_nan(), "{what}: ({i},{j}) excluded");
            } else {
                assert_eq!(z.to_bits(), height(i, j).to_bits());
            }
        }
        assert_eq!(m.n_valid() - ex.map.n_valid(), 333);
        assert_eq!(ex.metadata["excluded_annotated_points"], "333");
        // formats::read takes the option too
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("built.x3p");
        std::fs::write(&f, &bytes).unwrap();
        assert_eq!(
            topo::formats::read(&f, &EXCLUDE).unwrap().map.n_valid(),
            ex.map.n_valid()
        );
    }
}

#[test]
fn x3p_without_mask_or_with_only_an_image() {
    let path = PathBuf::from("plain.x3p");
    // no mask at all
    let (scan, mask) = with_mask(&path, &zip_of(&entries(&X3PTOOLS, "", None)), &EXCLUDE).unwrap();
    assert!(mask.is_none() && !scan.metadata.contains_key("mask"));
    assert_eq!(scan.map.n_valid(), NX * NY - HOLES.len());
    // an image without a record: x3ptools' default background, every other colour unnamed
    let png = png_bytes(Png::Rgb, (NX, NY), |i, j| colour(region(i, j)));
    let (_, mask) = with_mask(
        &path,
        &zip_of(&entries(&X3PTOOLS, "", Some(png))),
        &ReadOptions::default(),
    )
    .unwrap();
    let mask = mask.unwrap();
    let names: Vec<&str> = mask.regions.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["unnamed #ff0000", "unnamed #0000ff", "unnamed #00ff00"]);
    assert_eq!(mask.annotated_measured(), 333);
}

// ---------------------------------------------------------------- broken files

#[test]
fn broken_x3p_files_give_errors_that_name_the_file() {
    let path = PathBuf::from("damaged-land.x3p");
    let good = build(&X3PTOOLS);
    let err = |bytes: &[u8]| {
        with_mask(&path, bytes, &ReadOptions::default())
            .map(|_| ())
            .unwrap_err()
    };
    // cut short (the zip directory is at the end)
    let e = err(&good[..good.len() / 2]);
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    names_file(&e, &path);
    let mut es = entries(
        &X3PTOOLS,
        MASK_RECORD,
        Some(png_bytes(Png::Rgb, (NX, NY), |i, j| colour(region(i, j)))),
    );
    let edit = |es: &mut Vec<(String, Vec<u8>)>, suffix: &str, f: &dyn Fn(Vec<u8>) -> Vec<u8>| {
        let k = es
            .iter()
            .position(|(n, _)| n.ends_with(suffix) && !n.starts_with("__MACOSX"))
            .unwrap();
        es[k].1 = f(std::mem::take(&mut es[k].1));
    };
    // garbled main.xml: a tag broken in the middle of Record1
    let mut garbled = es.clone();
    edit(&mut garbled, "main.xml", &|b| {
        String::from_utf8(b)
            .unwrap()
            .replacen("</Revision>", "</Rev<ision>", 1)
            .into_bytes()
    });
    let e = err(&zip_of(&garbled));
    assert!(
        matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("main.xml"),
        "{e}"
    );
    names_file(&e, &path);
    // another root element
    let mut other = es.clone();
    edit(&mut other, "main.xml", &|b| {
        String::from_utf8(b)
            .unwrap()
            .replace("ISO5436>", "Surface>")
            .into_bytes()
    });
    let e = err(&zip_of(&other));
    assert!(
        e.to_string().contains("<Surface>") && e.to_string().contains("ISO5436"),
        "{e}"
    );
    names_file(&e, &path);
    // data.bin short by one point
    let mut short = es.clone();
    edit(&mut short, "data.bin", &|b| b[..b.len() - 8].to_vec());
    let e = err(&zip_of(&short));
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    names_file(&e, &path);

    // A broken mask leaves the heights readable (a warning) unless exclusion needs it (an error).
    let png_entry = |es: &Vec<(String, Vec<u8>)>| {
        es.iter()
            .find(|(n, _)| n.ends_with("mask.png") && !n.starts_with("__"))
            .unwrap()
            .1
            .clone()
    };
    let good_png = png_entry(&es);
    let mut cases: Vec<(&str, Vec<(String, Vec<u8>)>, &str)> = Vec::new();
    let mut garbled_png = es.clone();
    edit(&mut garbled_png, "mask.png", &|mut b| {
        let n = b.len();
        b[n / 2..n / 2 + 16].copy_from_slice(b"not a png stream");
        b
    });
    cases.push(("garbled image", garbled_png, "mask.png"));
    let mut cut_png = es.clone();
    edit(&mut cut_png, "mask.png", &|b| b[..b.len() / 3].to_vec());
    cases.push(("truncated image", cut_png, "mask.png"));
    let mut small = es.clone();
    edit(&mut small, "mask.png", &|_| {
        png_bytes(Png::Rgb, (NX - 1, NY), |_, _| BACKGROUND)
    });
    cases.push(("image of another size", small, "one pixel per point"));
    let mut bad_colour = es.clone();
    edit(&mut bad_colour, "main.xml", &|b| {
        String::from_utf8(b).unwrap().replace("#CD7F32", "copper").into_bytes()
    });
    cases.push(("background not a colour", bad_colour, "Record3/Mask/Background"));
    es.retain(|(n, _)| !n.ends_with("mask.png"));
    cases.push(("record without its image", es.clone(), "not in the zip"));
    for (what, es, says) in &cases {
        let bytes = zip_of(es);
        let (scan, mask) = with_mask(&path, &bytes, &ReadOptions::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(mask.is_none(), "{what}");
        assert_eq!(scan.map.n_valid(), NX * NY - HOLES.len(), "{what}: heights read");
        let w = &scan.metadata["warning"];
        assert!(w.contains(says), "{what}: {w}");
        let e = with_mask(&path, &bytes, &EXCLUDE).map(|_| ()).unwrap_err();
        assert!(e.to_string().contains(says), "{what}: {e}");
        names_file(&e, &path);
    }
    // every prefix of the mask image: never a panic, never a wrong mask (an error when excluding, else a
    // warning; a prefix that lacks only the PNG trailer may still decode to the full image)
    let (_, full) = with_mask(&path, &good, &ReadOptions::default()).unwrap();
    let full = full.unwrap();
    let mut failed = 0;
    let cuts: Vec<usize> = (0..good_png.len()).step_by(7).collect();
    for &cut in &cuts {
        let mut es_cut = es.clone();
        es_cut.push((format!("{}bindata/mask.png", X3PTOOLS.dir), good_png[..cut].to_vec()));
        let bytes = zip_of(&es_cut);
        match with_mask(&path, &bytes, &EXCLUDE) {
            Err(e) => {
                names_file(&e, &path);
                failed += 1;
            }
            Ok((_, m)) => assert_eq!(m.as_ref(), Some(&full), "cut at {cut}"),
        }
        let (_, m) = with_mask(&path, &bytes, &ReadOptions::default()).unwrap();
        assert!(m.is_none() || m.as_ref() == Some(&full), "cut at {cut}");
    }
    assert!(failed + 2 >= cuts.len(), "{failed} of {} prefixes failed", cuts.len());
}
