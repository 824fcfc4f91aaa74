//! X3P, SDF, text matrix / XYZ and `.npy` readers (formats-a), checked against the peer programs'
//! values in `tests/fixtures/scans/peer_values.json`, files written by independent programs
//! (`tests/fixtures/formats_a/`, see its README), and values typed into the tests.
use crate::common::{self, rel};
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};
use topo::formats::{self, FormatError, ReadOptions};
use topo::surface::{HeightMap, Scan};

/// Peer values agree with each other to ~1e-15 relative on the same array; 1e-9 leaves room for
/// summation order and nothing else.
const PEER_TOL: f64 = 1e-9;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join("formats_a")
        .join(name)
}

fn read(path: &Path) -> Scan {
    formats::read(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn parse(
    f: fn(&Path, &[u8], &ReadOptions) -> Result<Scan, FormatError>,
    path: &Path,
    bytes: &[u8],
) -> Result<Scan, FormatError> {
    f(path, bytes, &ReadOptions::default())
}

/// Raw-array statistics of the valid points, µm: (mean, Sq = RMS about the mean, max, min, #invalid).
fn stats(map: &HeightMap) -> (f64, f64, f64, f64, usize) {
    let v: Vec<f64> = map.valid_heights().iter().map(|z| z * 1e6).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sq = (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n).sqrt();
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    (mean, sq, max, min, map.nx() * map.ny() - v.len())
}

fn peer(name: &str) -> serde_json::Value {
    common::peer_values()[name].clone()
}

fn pnum(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("peer value {key} missing"))
}

/// Shape, spacing and mask count against the peer entry.
fn check_grid(scan: &Scan, p: &serde_json::Value) {
    let shape = &p["shape_rows_cols"];
    assert_eq!(scan.map.ny() as u64, shape[0].as_u64().unwrap(), "rows");
    assert_eq!(scan.map.nx() as u64, shape[1].as_u64().unwrap(), "cols");
    assert!(
        rel(scan.map.dx() * 1e6, pnum(p, "dx_um")) < PEER_TOL,
        "dx {} um",
        scan.map.dx() * 1e6
    );
    assert!(
        rel(scan.map.dy() * 1e6, pnum(p, "dy_um")) < PEER_TOL,
        "dy {} um",
        scan.map.dy() * 1e6
    );
    assert_eq!(
        stats(&scan.map).4 as u64,
        p["nan_filled"].as_u64().unwrap(),
        "non-measured points"
    );
}

/// Sq, Sp, Sv of the raw (unlevelled) array against SurfaceTopography's default_no_levelling values.
fn check_heights(scan: &Scan, p: &serde_json::Value) {
    let r = &p["results"]["default_no_levelling"]["SurfaceTopography"];
    let (mean, sq, max, min, _) = stats(&scan.map);
    assert!(rel(sq, pnum(r, "Sq")) < PEER_TOL, "Sq {sq} vs {}", pnum(r, "Sq"));
    assert!(
        rel(max - mean, pnum(r, "Sp")) < PEER_TOL,
        "Sp {} vs {}",
        max - mean,
        pnum(r, "Sp")
    );
    assert!(
        rel(mean - min, pnum(r, "Sv")) < PEER_TOL,
        "Sv {} vs {}",
        mean - min,
        pnum(r, "Sv")
    );
}

/// The entries of a zip archive, in order.
fn unzip(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut z = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).unwrap();
            let mut b = Vec::new();
            f.read_to_end(&mut b).unwrap();
            (f.name().unwrap().to_string(), b)
        })
        .collect()
}

fn zip_of(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (n, b) in entries {
        w.start_file(n.as_str(), o).unwrap();
        w.write_all(b).unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// Re-zip an X3P with `edit(name, bytes)` applied to each entry.
fn rezip(path: &Path, edit: impl Fn(&str, Vec<u8>) -> Vec<u8>) -> Vec<u8> {
    let entries: Vec<(String, Vec<u8>)> = unzip(&std::fs::read(path).unwrap())
        .into_iter()
        .map(|(n, b)| {
            let b = edit(&n, b);
            (n, b)
        })
        .collect();
    zip_of(&entries)
}

/// Same grid, spacing and mask, and bit-identical heights (NaN == NaN).
fn same_map(a: &HeightMap, b: &HeightMap) -> bool {
    a.dx() == b.dx()
        && a.dy() == b.dy()
        && a.valid() == b.valid()
        && a.heights().dim() == b.heights().dim()
        && a.heights()
            .iter()
            .zip(b.heights().iter())
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

fn names_file(e: &FormatError, path: &Path) {
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(e.to_string().contains(name), "message does not name the file: {e}");
}

// ---------------------------------------------------------------- X3P

#[test]
fn x3p_kautschuk_grid_mask_and_range() {
    let path = common::sample("KautschukInfiniteFocus.x3p");
    let scan = read(&path);
    let p = peer("KautschukInfiniteFocus.x3p");
    check_grid(&scan, &p);
    // The peers filled the 5296 holes by nearest neighbour before computing, which moves the mean (so Sq,
    // Sp, Sv) but copies existing values: the range Sz = max - min is that of the raw valid points.
    let (_, _, max, min, _) = stats(&scan.map);
    let sz = pnum(&p["results"]["default_no_levelling"]["SurfaceTopography"], "Sz");
    assert!(rel(max - min, sz) < PEER_TOL, "Sz {} vs {sz}", max - min);
    assert_eq!(scan.format, "x3p");
    assert_eq!(scan.id, "KautschukInfiniteFocus");
    let inst = scan.instrument.as_deref().unwrap();
    assert!(inst.contains("Alicona") && inst.contains("H271106000"), "{inst}");
    assert_eq!(scan.metadata["md5_main_xml"], "verified");
    assert!(!scan.metadata.contains_key("warning"));
}

#[test]
fn x3p_2_anisotropic_int_axes_double_z() {
    let scan = read(&common::sample("x3p-2.x3p"));
    let p = peer("x3p-2.x3p");
    check_grid(&scan, &p);
    check_heights(&scan, &p);
    assert!(scan.map.dy() > 2.0 * scan.map.dx(), "anisotropic spacing kept apart");
    assert_eq!(scan.metadata["x_offset_m"], "7.65614218798151e-005");
}

#[test]
fn x3p_inline_datalist_with_empty_datum() {
    let scan = read(&common::sample("ISO5436-sample1.x3p"));
    let m = &scan.map;
    assert_eq!((m.ny(), m.nx()), (4, 4));
    assert_eq!((m.dx(), m.dy()), (1.6016e-2, 1.6016e-2));
    // the values typed in the file's <DataList>, x fastest; <Datum/> at x = 4, y = 2 is not measured
    let want = [
        [
            4.86219120804151E-0001,
            3.46341436648013E-0003,
            -8.08368571682830E-0001,
            -5.79793099037002E-0001,
        ],
        [
            8.57622027393310E-0001,
            1.04759602566142E+0000,
            1.01879225277798E+0000,
            f64::NAN,
        ],
        [
            8.23683772970184E-0001,
            7.97872489327661E-0001,
            -5.57459388341694E-0001,
            -2.33247858849220E-0001,
        ],
        [
            6.75397146760858E-0001,
            4.20737549074718E-0001,
            6.42069248110950E-0001,
            -2.15696638464903E-0001,
        ],
    ];
    for (i, row) in want.iter().enumerate() {
        for (j, &w) in row.iter().enumerate() {
            let z = m.heights()[(i, j)];
            assert!(z == w || (z.is_nan() && w.is_nan()), "({i},{j}) {z} vs {w}");
        }
    }
    assert_eq!(m.n_valid(), 15);
    assert!(!m.valid()[(1, 3)]);
    assert_eq!(
        scan.instrument.as_deref(),
        Some("NanoFocus AG µSurf X, serial 12345abc")
    );
}

#[test]
fn x3p_in_zip_subfolder() {
    let path = common::sample("x3p-2.x3p");
    let entries: Vec<(String, Vec<u8>)> = unzip(&std::fs::read(&path).unwrap())
        .into_iter()
        .map(|(n, b)| (format!("sub/{n}"), b))
        .collect();
    assert!(
        entries.iter().any(|(n, _)| n == "sub/main.xml") && entries.iter().any(|(n, _)| n == "sub/bindata/data.bin")
    );
    let sub = parse(formats::x3p::parse, &path, &zip_of(&entries)).unwrap();
    check_heights(&sub, &peer("x3p-2.x3p"));
    let direct = read(&path);
    assert!(same_map(&sub.map, &direct.map));
}

#[test]
fn x3p_md5_mismatch_is_a_warning() {
    let path = common::sample("KautschukInfiniteFocus.x3p");
    let bytes = rezip(&path, |n, b| {
        if n == "main.xml" {
            String::from_utf8(b)
                .unwrap()
                .replace("Alicona OpenGPS Export</Comment>", "edited</Comment>")
                .into_bytes()
        } else {
            b
        }
    });
    let scan = parse(formats::x3p::parse, &path, &bytes).unwrap();
    assert_eq!(scan.metadata["md5_main_xml"], "mismatch");
    assert!(
        scan.metadata["warning"].contains("MD5 of main.xml"),
        "{:?}",
        scan.metadata.get("warning")
    );
    assert_eq!(scan.metadata["comment"], "edited");
    assert_eq!(scan.map.n_valid(), 634 * 860 - 5296);
}

#[test]
fn x3p_integer_z_uses_cz_increment_and_valid_bin() {
    // A hand-made L (i32) file: z = 1e-9 * raw + 2e-6, valid.bin clears point 2 (bit 2 of byte 0)
    // and point 9 (bit 1 of byte 1).
    let raw: [i32; 12] = [0, 1, 2, 3, -4, 5, 6, 7, 8, 9, 10, -1000];
    let xml = r#"<?xml version="1.0"?><p:ISO5436_2 xmlns:p="http://www.opengps.eu/2008/ISO5436_2"><Record1><FeatureType>SUR</FeatureType><Axes>
<CX><AxisType>I</AxisType><DataType>D</DataType><Increment>2e-6</Increment><Offset>0</Offset></CX>
<CY><AxisType>I</AxisType><DataType>D</DataType><Increment>3e-6</Increment><Offset>0</Offset></CY>
<CZ><AxisType>A</AxisType><DataType>L</DataType><Increment>1e-9</Increment><Offset>2e-6</Offset></CZ></Axes></Record1>
<Record3><MatrixDimension><SizeX>4</SizeX><SizeY>3</SizeY><SizeZ>1</SizeZ></MatrixDimension>
<DataLink><PointDataLink>bin\data.bin</PointDataLink><ValidPointsLink>bin/valid.bin</ValidPointsLink></DataLink></Record3></p:ISO5436_2>"#;
    let data: Vec<u8> = raw.iter().flat_map(|v| v.to_le_bytes()).collect();
    let valid = vec![0b1111_1011u8, 0b0000_1101];
    let bytes = zip_of(&[
        ("main.xml".into(), xml.into()),
        ("bin/data.bin".into(), data),
        ("bin/valid.bin".into(), valid),
    ]);
    let scan = parse(formats::x3p::parse, Path::new("hand.x3p"), &bytes).unwrap();
    let h = scan.map.heights();
    assert_eq!(
        (scan.map.ny(), scan.map.nx(), scan.map.dx(), scan.map.dy()),
        (3, 4, 2e-6, 3e-6)
    );
    for (k, &r) in raw.iter().enumerate() {
        let z = h[(k / 4, k % 4)];
        if k == 2 || k == 9 {
            assert!(z.is_nan(), "point {k} is masked out");
        } else {
            assert_eq!(z, 1e-9 * r as f64 + 2e-6, "point {k}");
        }
    }
    assert_eq!(scan.metadata["md5_main_xml"], "absent");
}

#[test]
fn x3p_writer_round_trip_is_bit_identical() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let (ny, nx) = (37, 53);
    let heights = Array2::from_shape_fn((ny, nx), |_| {
        if rng.random_bool(0.1) {
            f64::NAN
        } else {
            (rng.random::<f64>() - 0.5) * 1e-5
        }
    });
    let map = HeightMap::new(heights, 0.731e-6, 1.37e-6 / 3.0).unwrap();
    assert!(!map.is_complete());
    let scan = Scan {
        id: "rt".into(),
        source: PathBuf::from("rt.x3p"),
        format: "x3p",
        instrument: Some("Sensofar S neox".into()),
        metadata: Default::default(),
        map: map.clone(),
    };
    let bytes = formats::x3p::to_bytes(&scan).unwrap();
    let names: Vec<String> = unzip(&bytes).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["main.xml", "bin/data.bin", "bin/valid.bin", "md5checksum.hex"]);
    let back = parse(formats::x3p::parse, Path::new("rt.x3p"), &bytes).unwrap();
    assert_eq!(back.map.dx().to_bits(), map.dx().to_bits());
    assert_eq!(back.map.dy().to_bits(), map.dy().to_bits());
    assert_eq!(back.map.valid(), map.valid());
    for (a, b) in back.map.heights().iter().zip(map.heights().iter()) {
        assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
    }
    assert_eq!(back.metadata["md5_main_xml"], "verified");
    assert_eq!(back.metadata["creator"], "topo");
    assert!(back.instrument.unwrap().contains("Sensofar S neox"));

    // a complete map has no valid.bin
    let full = Scan {
        map: HeightMap::new(Array2::from_elem((2, 3), 1e-6), 1e-6, 1e-6).unwrap(),
        ..scan
    };
    let names: Vec<String> = unzip(&formats::x3p::to_bytes(&full).unwrap())
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(names, ["main.xml", "bin/data.bin", "md5checksum.hex"]);
}

#[test]
fn x3p_real_file_survives_write_and_read() {
    let scan = read(&common::sample("KautschukInfiniteFocus.x3p"));
    let back = parse(
        formats::x3p::parse,
        Path::new("k.x3p"),
        &formats::x3p::to_bytes(&scan).unwrap(),
    )
    .unwrap();
    assert!(same_map(&back.map, &scan.map));
    assert_eq!(back.metadata["manufacturer"], "Alicona Imaging GmbH");
    assert_eq!(back.metadata["date"], "2009-06-09T13:40:58");
}

// ---------------------------------------------------------------- SDF

#[test]
fn sdf_ascii_iso1_matches_peer() {
    let scan = read(&common::sample("sdf-1.sdf"));
    let p = peer("sdf-1.sdf");
    check_grid(&scan, &p);
    check_heights(&scan, &p);
    assert_eq!(scan.instrument.as_deref(), Some("ISOTC213"));
    // value typed in the file times Zscale 1e-6 (one rounding)
    assert!(rel(scan.map.heights()[(3, 6)], 0.97986e-6) < 1e-15);
}

#[test]
fn sdf_binary_int32_matches_peer() {
    let scan = read(&common::sample("metropro-1_derived_iso1.sdf"));
    let p = peer("metropro-1_derived_iso1.sdf");
    check_grid(&scan, &p);
    check_heights(&scan, &p);
    assert_eq!(scan.metadata["data_type"], "6");
}

#[test]
fn sdf_all_revisions_and_types_match_sdfio() {
    let text = std::fs::read_to_string(fixture("sdf_expected.json")).unwrap();
    let exp: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut n = 0;
    for (name, e) in exp.as_object().unwrap().iter().filter(|(k, _)| !k.starts_with('_')) {
        let scan = read(&fixture(name));
        let mut rows: Vec<&serde_json::Value> = e["heights_m"].as_array().unwrap().iter().collect();
        if name.contains("bcr1") {
            rows.reverse(); // sdfio returns BCR profiles last-first; topo keeps file order
        }
        assert_eq!(
            (scan.map.ny(), scan.map.nx()),
            (rows.len(), rows[0].as_array().unwrap().len()),
            "{name}"
        );
        assert_eq!((scan.map.dx(), scan.map.dy()), (1e-6, 2e-6), "{name}");
        for (i, row) in rows.iter().enumerate() {
            for (j, w) in row.as_array().unwrap().iter().enumerate() {
                let z = scan.map.heights()[(i, j)];
                match w.as_f64() {
                    // sdfio decodes raw * z_scale in f64 like topo: identical to the last bit or
                    // one rounding step apart
                    Some(w) => assert!((z - w).abs() <= 1e-15 * w.abs(), "{name} ({i},{j}): {z} vs {w}"),
                    None => assert!(z.is_nan(), "{name} ({i},{j}) should be non-measured, is {z}"),
                }
            }
        }
        assert_eq!(
            scan.map.n_valid(),
            27,
            "{name}: exactly the one NaN point is non-measured"
        );
        n += 1;
    }
    assert_eq!(n, 8);
}

// ---------------------------------------------------------------- npy

#[test]
fn npy_synthetic_surfaces_match_peer_and_known_values() {
    for name in ["gauss_iso_256", "sinusoid_256"] {
        let scan = read(&common::sample(&format!("synthetic/{name}.npy")));
        let p = peer(name);
        check_grid(&scan, &p);
        check_heights(&scan, &p);
        assert_eq!(scan.metadata["spacing_source"], "sidecar");
    }
    // sinusoid of amplitude 1 µm sampled over whole periods: Sq = 1/sqrt(2) exactly, max = 1 µm
    let s = read(&common::sample("synthetic/sinusoid_256.npy"));
    let (_, sq, max, _, _) = stats(&s.map);
    assert!((sq - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12, "{sq}");
    assert!((max - 1.0).abs() < 1e-12);
}

#[test]
fn npy_dtypes_orders_and_versions() {
    let opts = ReadOptions {
        spacing: Some((1e-6, 2e-6)),
        z_scale: Some(1e-9),
        ..Default::default()
    };
    let mut n = 0;
    for entry in std::fs::read_dir(fixture("")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("npy") {
            continue;
        }
        let bytes = std::fs::read(&path).unwrap();
        let scan = formats::npy::parse(&path, &bytes, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (scan.map.ny(), scan.map.nx(), scan.map.dx(), scan.map.dy()),
            (3, 4, 1e-6, 2e-6)
        );
        for ((i, j), &z) in scan.map.heights().indexed_iter() {
            // numpy wrote z[i, j] = 4 i + j - 5 (README); stored in nm
            assert_eq!(z, ((4 * i + j) as f64 - 5.0) * 1e-9, "{} ({i},{j})", path.display());
        }
        n += 1;
    }
    assert_eq!(n, 7);
}

#[test]
fn npy_options_override_sidecar_and_missing_spacing_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let a = Array2::from_shape_fn((4, 5), |(i, j)| (i * 5 + j) as f64);
    let path = dir.path().join("plain.npy");
    std::fs::write(&path, formats::npy::to_bytes(&a)).unwrap();
    let e = read_err(&path);
    assert!(
        matches!(e, FormatError::BadHeader { ref field, .. } if field == "spacing"),
        "{e}"
    );
    names_file(&e, &path);
    let msg = e.to_string();
    assert!(msg.contains("--spacing") && msg.contains("plain.json"), "{msg}");

    std::fs::write(
        dir.path().join("plain.toml"),
        "dx_um = 0.5\ndy_um = 2\nz_unit = \"nm\"\n",
    )
    .unwrap();
    let s = read(&path);
    assert_eq!(
        (s.map.dx(), s.map.dy(), s.map.heights()[(1, 2)]),
        (0.5e-6, 2e-6, 7.0 * 1e-9)
    );
    let o = formats::read(
        &path,
        &ReadOptions {
            spacing: Some((3e-6, 3e-6)),
            z_scale: Some(1.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((o.map.dx(), o.map.heights()[(1, 2)]), (3e-6, 7.0));
}

fn read_err(path: &Path) -> FormatError {
    match formats::read(path, &ReadOptions::default()) {
        Ok(_) => panic!("{} should not read", path.display()),
        Err(e) => e,
    }
}

// ---------------------------------------------------------------- text

#[test]
fn text_matrix_separators_comments_and_holes() {
    let text = "# exported heights, um\n# rows = y\n1, 2, 3,\n4,,nan\n\n7,8,9\n";
    let opts = ReadOptions {
        spacing: Some((1e-6, 2e-6)),
        z_scale: None,
        ..Default::default()
    };
    let s = formats::text::parse_matrix(Path::new("m.csv"), text.as_bytes(), &opts).unwrap();
    assert_eq!((s.map.ny(), s.map.nx(), s.map.dx(), s.map.dy()), (3, 3, 1e-6, 2e-6));
    assert_eq!(s.map.heights()[(0, 2)], 3e-6);
    assert_eq!(s.map.heights()[(2, 0)], 7e-6);
    assert!(!s.map.valid()[(1, 1)] && !s.map.valid()[(1, 2)]);
    assert_eq!(s.map.n_valid(), 7);
    let ws = formats::text::parse_matrix(Path::new("m.txt"), b"1 2\t3\n  4 NaN 6 \n", &opts).unwrap();
    assert_eq!((ws.map.ny(), ws.map.nx(), ws.map.n_valid()), (2, 3, 5));
    let e = formats::text::parse_matrix(Path::new("ragged.txt"), b"1 2 3\n4 5\n", &opts).unwrap_err();
    assert!(
        matches!(e, FormatError::Invalid { .. })
            && e.to_string().contains("ragged.txt")
            && e.to_string().contains("line 2"),
        "{e}"
    );
    let e = formats::text::parse_matrix(Path::new("word.txt"), b"x y\n1 2\n", &opts).unwrap_err();
    assert!(
        e.to_string().contains("word.txt") && e.to_string().contains("\"x\""),
        "{e}"
    );
}

#[test]
fn text_matrix_of_gauss_surface_matches_peer() {
    // the sidecar names gauss_iso_256.csv, which is not shipped: write the .npy heights as CSV in µm
    // (shortest round-trip decimal), with the JSON sidecar copied next to it
    let src = read(&common::sample("synthetic/gauss_iso_256.npy"));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gauss_iso_256.csv");
    let mut csv = String::from("# gauss_iso_256 heights in um\n");
    for row in src.map.heights().rows() {
        let cells: Vec<String> = row.iter().map(|z| format!("{}", z * 1e6)).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    std::fs::write(&path, csv).unwrap();
    std::fs::copy(
        common::sample("synthetic/gauss_iso_256.json"),
        dir.path().join("gauss_iso_256.json"),
    )
    .unwrap();
    let scan = read(&path);
    let p = peer("gauss_iso_256");
    check_grid(&scan, &p);
    check_heights(&scan, &p);
    assert_eq!(scan.format, "text");
    // (its read time is measured by `cargo run --release --example bench_readers`)
}

#[test]
fn xyz_grid_any_order_with_missing_nodes() {
    // 3 x 4 grid, x step 0.5 um, y step 2 um, origin (10 um, -1 um); node (x=1, y=1) missing, one NaN z
    let mut lines = Vec::new();
    for iy in (0..3).rev() {
        for ix in [2, 0, 3, 1] {
            if (ix, iy) == (1, 1) {
                continue;
            }
            let (x, y) = (10e-6 + ix as f64 * 0.5e-6, -1e-6 + iy as f64 * 2e-6);
            let z = if (ix, iy) == (3, 2) {
                "nan".to_string()
            } else {
                format!("{:e}", (ix + 10 * iy) as f64 * 1e-9)
            };
            lines.push(format!("{x:e}, {y:e}, {z}"));
        }
    }
    let text = format!("# x y z in metres\n{}\n", lines.join("\n"));
    let s = formats::text::parse_xyz(Path::new("p.xyz"), text.as_bytes(), &ReadOptions::default()).unwrap();
    assert_eq!((s.map.ny(), s.map.nx()), (3, 4));
    assert!((s.map.dx() - 0.5e-6).abs() < 1e-18 && (s.map.dy() - 2e-6).abs() < 1e-18);
    assert_eq!(s.map.n_valid(), 10);
    assert!(!s.map.valid()[(1, 1)] && !s.map.valid()[(2, 3)]);
    // metres in, metres out: the z written for node (x 1, y 2) comes back unchanged
    assert_eq!(s.map.heights()[(2, 1)], 21.0 * 1e-9);
    let scattered = "0 0 1\n1 0 1\n0 1 1\n0.37 1 1\n";
    let e = formats::text::parse_xyz(Path::new("s.xyz"), scattered.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("s.xyz") && e.to_string().contains("grid"),
        "{e}"
    );
}

// ---------------------------------------------------------------- bad input

#[test]
fn bad_truncated_data_bin() {
    let path = common::sample("x3p-2.x3p");
    let bytes = rezip(&path, |n, b| {
        if n.ends_with("data.bin") {
            b[..b.len() - 8].to_vec()
        } else {
            b
        }
    });
    let e = parse(formats::x3p::parse, &path, &bytes).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    names_file(&e, &path);
}

#[test]
fn bad_sdf_magic() {
    let path = common::sample("sdf-1.sdf");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[1..4].copy_from_slice(b"XYZ");
    let e = parse(formats::sdf::parse, &path, &bytes).unwrap_err();
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    names_file(&e, &path);
}

#[test]
fn bad_zero_spacing_in_header() {
    // binary SDF: Xscale is the f64 at offset 8 + 10 + 24 + 4 = 46
    let path = common::sample("metropro-1_derived_iso1.sdf");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[46..54].copy_from_slice(&0f64.to_le_bytes());
    let e = parse(formats::sdf::parse, &path, &bytes).unwrap_err();
    assert!(
        matches!(e, FormatError::BadHeader { ref field, .. } if field == "Xscale"),
        "{e}"
    );
    names_file(&e, &path);
    // X3P: CY increment 0
    let path = common::sample("x3p-2.x3p");
    let bytes = rezip(&path, |n, b| {
        if n == "main.xml" {
            String::from_utf8(b)
                .unwrap()
                .replace("3.14582113527746e-007", "0")
                .into_bytes()
        } else {
            b
        }
    });
    let e = parse(formats::x3p::parse, &path, &bytes).unwrap_err();
    assert!(
        matches!(e, FormatError::BadHeader { ref field, .. } if field.ends_with("CY/Increment")),
        "{e}"
    );
    names_file(&e, &path);
}

#[test]
fn bad_size_does_not_match_data() {
    // binary SDF declaring one more point per profile than the data hold
    let path = common::sample("metropro-1_derived_iso1.sdf");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[42..44].copy_from_slice(&641u16.to_le_bytes());
    let e = parse(formats::sdf::parse, &path, &bytes).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    names_file(&e, &path);
    // X3P declaring fewer points than data.bin holds
    let path = common::sample("KautschukInfiniteFocus.x3p");
    let bytes = rezip(&path, |n, b| {
        if n == "main.xml" {
            String::from_utf8(b)
                .unwrap()
                .replace("<SizeX>860</SizeX>", "<SizeX>859</SizeX>")
                .into_bytes()
        } else {
            b
        }
    });
    let e = parse(formats::x3p::parse, &path, &bytes).unwrap_err();
    assert!(
        matches!(e, FormatError::BadHeader { ref field, .. } if field.contains("MatrixDimension")),
        "{e}"
    );
    names_file(&e, &path);
    // ASCII SDF with a value missing
    let path = common::sample("sdf-1.sdf");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("0.96012 0.94907 0.97986", "0.96012 0.94907");
    let e = parse(formats::sdf::parse, &path, text.as_bytes()).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    names_file(&e, &path);
}

#[test]
fn bad_all_nan_data() {
    let path = PathBuf::from("all_nan.npy");
    let bytes = formats::npy::to_bytes(&Array2::from_elem((3, 3), f64::NAN));
    let opts = ReadOptions {
        spacing: Some((1e-6, 1e-6)),
        z_scale: None,
        ..Default::default()
    };
    let e = formats::npy::parse(&path, &bytes, &opts).unwrap_err();
    assert!(matches!(e, FormatError::NoValidData { n: 9, .. }), "{e}");
    names_file(&e, &path);
    // an X3P whose every point is masked out by valid.bin
    let path = common::sample("ISO5436-sample1.x3p");
    let bytes = rezip(&path, |n, b| {
        if n == "main.xml" {
            let s = String::from_utf8(b).unwrap();
            let (head, rest) = s.split_once("<DataList>").unwrap();
            let tail = rest.split_once("</DataList>").unwrap().1;
            format!("{head}<DataList>{}</DataList>{tail}", "<Datum/>".repeat(16)).into_bytes()
        } else {
            b
        }
    });
    let e = parse(formats::x3p::parse, &path, &bytes).unwrap_err();
    assert!(matches!(e, FormatError::NoValidData { n: 16, .. }), "{e}");
    names_file(&e, &path);
}

#[test]
fn bad_not_a_zip_x3p() {
    let path = common::sample("ISO5436-sample1.x3p");
    let e = parse(formats::x3p::parse, &path, b"<?xml version=\"1.0\"?><ISO5436_2/>").unwrap_err();
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    names_file(&e, &path);
}

#[test]
fn bad_unknown_extension() {
    let path = PathBuf::from("scan.vk4x");
    let e = formats::read(&path, &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(e, FormatError::UnknownFormat { ref ext, .. } if ext == "vk4x"),
        "{e}"
    );
    names_file(&e, &path);
}

#[test]
fn no_panic_on_any_prefix() {
    let opts = ReadOptions {
        spacing: Some((1e-6, 1e-6)),
        z_scale: None,
        ..Default::default()
    };
    type P = fn(&Path, &[u8], &ReadOptions) -> Result<Scan, FormatError>;
    let csv = b"# c\n1,2,3\n4,,6\n7,8,9\n".to_vec();
    let xyz = b"0 0 1\n1 0 2\n0 1 3\n1 1 4\n".to_vec();
    let mut cases: Vec<(PathBuf, Vec<u8>, P)> = vec![
        (common::sample("sdf-1.sdf"), vec![], formats::sdf::parse as P),
        (
            common::sample("metropro-1_derived_iso1.sdf"),
            vec![],
            formats::sdf::parse as P,
        ),
        (common::sample("ISO5436-sample1.x3p"), vec![], formats::x3p::parse as P),
        (
            common::sample("KautschukInfiniteFocus.x3p"),
            vec![],
            formats::x3p::parse as P,
        ),
        (
            common::sample("synthetic/sinusoid_256.npy"),
            vec![],
            formats::npy::parse as P,
        ),
        (fixture("sdf_iso2_ascii_double.sdf"), vec![], formats::sdf::parse as P),
        (fixture("sdf_iso2_binary_int16.sdf"), vec![], formats::sdf::parse as P),
        (fixture("npy_f4_le_f_v2.npy"), vec![], formats::npy::parse as P),
        (PathBuf::from("m.csv"), csv, formats::text::parse_matrix as P),
        (PathBuf::from("p.xyz"), xyz, formats::text::parse_xyz as P),
    ];
    // main.xml cut short inside an otherwise valid zip exercises the XML parser, not just the zip reader
    let iso = common::sample("ISO5436-sample1.x3p");
    for (path, bytes, _) in cases.iter_mut() {
        if bytes.is_empty() {
            *bytes = std::fs::read(&*path).unwrap();
        }
    }
    let xml = unzip(&std::fs::read(&iso).unwrap())
        .into_iter()
        .find(|(n, _)| n == "main.xml")
        .unwrap()
        .1;
    let mut checked = 0;
    for (path, bytes, f) in &cases {
        let whole = f(path, bytes, &opts).unwrap_or_else(|e| panic!("whole file: {e}"));
        let text = path.extension().is_some_and(|e| e == "csv" || e == "xyz");
        let step = (bytes.len() / 200).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            let r = std::panic::catch_unwind(|| f(path, &bytes[..cut], &opts));
            match r {
                Err(_) => panic!("{}: panic on a prefix of {cut} bytes", path.display()),
                Ok(Err(e)) => names_file(&e, path),
                // fewer lines of a text matrix are a smaller valid matrix
                Ok(Ok(_)) if text => {}
                // a prefix may only be accepted when nothing but the free-text trailer is missing
                Ok(Ok(s)) => assert!(
                    same_map(&s.map, &whole.map),
                    "{}: a prefix of {cut} bytes read as another surface",
                    path.display()
                ),
            }
            checked += 1;
        }
    }
    // stop short of the closing root tag: a cut in the final whitespace is a complete document
    for cut in (0..xml.len() - 20).step_by((xml.len() / 100).max(1)) {
        let z = zip_of(&[("main.xml".into(), xml[..cut].to_vec())]);
        let r = std::panic::catch_unwind(|| formats::x3p::parse(&iso, &z, &opts));
        assert!(
            matches!(r, Ok(Err(_))),
            "main.xml cut at {cut}: {:?}",
            r.map(|x| x.map(|s| s.id))
        );
        checked += 1;
    }
    assert!(checked > 1500);
}

#[test]
fn xyz_units_from_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("um.xyz");
    std::fs::write(&path, "0 0 5\n2 0 6\n0 3 7\n2 3 8\n").unwrap();
    std::fs::write(dir.path().join("um.toml"), "xy_unit = \"um\"\nz_unit = \"nm\"\n").unwrap();
    let s = read(&path);
    // spacing 2 um x 3 um, heights in nm
    assert_eq!(
        (s.map.nx(), s.map.ny(), s.map.dx(), s.map.dy()),
        (2, 2, 2.0 * 1e-6, 3.0 * 1e-6)
    );
    assert_eq!(s.map.heights()[(1, 0)], 7.0 * 1e-9);
    std::fs::write(dir.path().join("um.toml"), "xy_unit = \"furlong\"\n").unwrap();
    let e = read_err(&path);
    assert!(
        matches!(e, FormatError::BadHeader { ref field, .. } if field == "xy_unit") && e.to_string().contains("um.xyz"),
        "{e}"
    );
}
