//! ISO 25178-72 (ISO 5436-2) X3P reader and writer.
//!
//! An X3P file is a zip archive holding `main.xml` (the description: axes, sizes, instrument, data link),
//! the binary point data (usually `bin/data.bin` or `bindata/data.bin`), optionally a validity mask
//! (`valid.bin`), and `md5checksum.hex` (the MD5 of `main.xml`). Facts used here:
//! * `main.xml` may sit in a sub-folder of the zip (some tools write one); the data links are resolved
//!   relative to it;
//! * the data may also be inline in `Record3/DataList` as `<Datum>` elements; an empty `<Datum/>` is a
//!   non-measured point;
//! * point types `D` f64, `F` f32, `I` i16, `L` i32, little-endian; points in x-fastest order, rows = y
//!   (`MatrixDimension` SizeX, SizeY, SizeZ; topo reads layer 0 when SizeZ > 1);
//! * CX/CY must be incremental axes (`AxisType I`): spacing = `Increment` (m), `Offset` kept as metadata;
//!   CZ is absolute; integer point types are scaled by the CZ `Increment` and `Offset` (z = inc * raw + off),
//!   float points are metres already;
//! * `valid.bin`: one bit per point, bit `i % 8` (least significant first) of byte `i / 8`, 1 = valid;
//!   NaN points are non-measured too;
//! * a wrong MD5 of `main.xml` (or of the data) is a warning (`metadata["warning"]` and stderr), not an error;
//! * the root element is `<ISO5436_2>` (ISO 25178-72, openGPS) or, in files written by older tools such as
//!   x3ptools (revision "ISO5436 - 2000"), `<ISO5436>`; the records below it are the same;
//! * zips packed on macOS carry `__MACOSX/` entries (AppleDouble resource forks, `._name`): ignored;
//! * an annotation mask (`bindata/mask.png` with a `Record3/Mask` record, see [`mask`]) is read with its
//!   regions; by default every measured point is evaluated, and [`AnnotatedRegions::Exclude`] makes the
//!   annotated points non-measured. A mask that cannot be read is a warning unless exclusion was asked for.
use super::bytes::{decode_into, text_of, Num};
use super::{AnnotatedRegions, FormatError, ReadOptions};
use crate::surface::{HeightMap, Scan};
use md5::{Digest, Md5};
use ndarray::Array2;
use quick_xml::events::Event;
use std::collections::{BTreeMap, HashMap};
use std::io::{Cursor, Read, Write};
use std::path::Path;

pub mod mask;
pub use mask::{AnnotationMask, MaskRegion};

const FORMAT: &str = "x3p";

/// Largest mask image entry read (compressed PNG).
const MAX_MASK_PNG: u64 = 1 << 30;

/// Largest `main.xml` read (inline DataLists of big scans are large, but not this large).
const MAX_XML: u64 = 1 << 30;

/// Parse an X3P file from its bytes; `path` names it in errors. See the module doc for the layout.
///
/// # Errors
/// [`FormatError::BadMagic`] when the bytes are not a zip archive, [`FormatError::Invalid`] for a missing
/// `main.xml`/data entry or malformed XML, [`FormatError::BadHeader`] for missing or impossible axes and
/// sizes, [`FormatError::Truncated`] when the data are shorter than the sizes declare,
/// [`FormatError::NoValidData`] when no point is valid.
pub fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Scan, FormatError> {
    parse_with_mask(path, bytes, options).map(|(scan, _)| scan)
}

/// [`parse`], and the file's annotation mask when it has one (`None` when it has none or when an
/// unreadable mask was ignored with a warning). With [`AnnotatedRegions::Exclude`] the scan's annotated
/// points are non-measured (NaN); the mask's counts are of the file's measured points either way.
/// Metadata: `mask` (regions and counts), `annotated_points` (measured points in annotated regions),
/// `excluded_annotated_points` (when excluded).
///
/// # Errors
/// As [`parse`]; with [`AnnotatedRegions::Exclude`] also a mask that cannot be read.
pub fn parse_with_mask(
    path: &Path,
    bytes: &[u8],
    options: &ReadOptions,
) -> Result<(Scan, Option<AnnotationMask>), FormatError> {
    let mut zip = open_zip(path, bytes)?;
    // macOS archivers add __MACOSX/ (resource forks, `._main.xml`): not part of the X3P
    let names: Vec<String> = zip
        .file_names()
        .filter_map(Result::ok)
        .filter(|n| !n.starts_with("__MACOSX/"))
        .map(|n| n.into_owned())
        .collect();
    let main_name = names
        .iter()
        .filter(|n| {
            let l = n.to_ascii_lowercase();
            l == "main.xml" || l.ends_with("/main.xml")
        })
        .min_by_key(|n| n.len())
        .cloned()
        .ok_or_else(|| {
            invalid(
                path,
                format!("the zip archive has no main.xml (entries: {})", list(&names)),
            )
        })?;
    let dir = main_name[..main_name.len() - "main.xml".len()].to_string();
    let xml_bytes = read_entry(path, &mut zip, &main_name, MAX_XML)?;
    let mut warnings: Vec<String> = Vec::new();
    let mut metadata = BTreeMap::new();

    // ISO 25178-72: md5checksum.hex holds the MD5 of main.xml, as "<hex> *main.xml"
    let md5_main = md5_hex(&xml_bytes);
    match find_entry(&names, &dir, "md5checksum.hex") {
        Some(n) => {
            let text = read_entry(path, &mut zip, &n, 1 << 16)?;
            let stated: String = text_of(&text).chars().take_while(|c| c.is_ascii_hexdigit()).collect();
            if stated.eq_ignore_ascii_case(&md5_main) {
                metadata.insert("md5_main_xml".into(), "verified".into());
            } else {
                metadata.insert("md5_main_xml".into(), "mismatch".into());
                warnings.push(format!(
                    "MD5 of main.xml is {md5_main}, md5checksum.hex says {stated:?}: main.xml was changed after writing"
                ));
            }
        }
        None => {
            metadata.insert("md5_main_xml".into(), "absent".into());
        }
    }

    let doc = parse_main(path, &text_of(&xml_bytes))?;
    let f = |k: &str| doc.fields.get(k).map(String::as_str);
    let feature = f("Record1/FeatureType").unwrap_or("SUR");
    if !(feature.eq_ignore_ascii_case("SUR") || feature.eq_ignore_ascii_case("PRF")) {
        return Err(bad(
            path,
            "Record1/FeatureType",
            format!("{feature:?}: topo reads surfaces (SUR) and profiles (PRF), not point clouds"),
        ));
    }
    for ax in ["CX", "CY"] {
        let k = format!("Record1/Axes/{ax}/AxisType");
        match f(&k) {
            Some(t) if t.eq_ignore_ascii_case("I") => {}
            Some(t) => {
                return Err(bad(
                    path,
                    &k,
                    format!("{t:?}: topo reads gridded data (incremental X and Y axes, type I) only"),
                ))
            }
            None => return Err(bad(path, &k, "missing".into())),
        }
    }
    let spacing = |ax: &str| -> Result<f64, FormatError> {
        let k = format!("Record1/Axes/{ax}/Increment");
        let v = num(path, &k, f(&k))?;
        if !(v.is_finite() && v != 0.0) {
            return Err(bad(
                path,
                &k,
                format!("{v}: the spacing must be a non-zero number of metres"),
            ));
        }
        // a negative increment only says the axis runs backwards; the spacing is its size
        Ok(v.abs())
    };
    let dx = spacing("CX")?;
    let dy = spacing("CY")?;
    for ax in ["CX", "CY"] {
        if let Some(o) = f(&format!("Record1/Axes/{ax}/Offset")) {
            metadata.insert(format!("{}_offset_m", &ax[1..].to_ascii_lowercase()), o.to_string());
        }
    }
    let size = |k: &str| -> Result<usize, FormatError> {
        let key = format!("Record3/MatrixDimension/{k}");
        let v = f(&key).ok_or_else(|| bad(path, &key, "missing".into()))?;
        v.trim()
            .parse::<usize>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| bad(path, &key, format!("{v:?}: must be a whole number >= 1")))
    };
    let nx = size("SizeX")?;
    let ny = size("SizeY")?;
    let nz = size("SizeZ")?;
    let n = nx
        .checked_mul(ny)
        .ok_or_else(|| bad(path, "Record3/MatrixDimension", format!("{nx} x {ny} overflows")))?;
    let n_all = n
        .checked_mul(nz)
        .ok_or_else(|| bad(path, "Record3/MatrixDimension", format!("{nx} x {ny} x {nz} overflows")))?;
    if nz > 1 {
        metadata.insert("layers".into(), format!("{nz} (layer 0 read)"));
    }

    let ztype_key = "Record1/Axes/CZ/DataType";
    let ztype = match f(ztype_key).map(|s| s.trim().to_ascii_uppercase()) {
        Some(t) if t == "D" => Num::F64,
        Some(t) if t == "F" => Num::F32,
        Some(t) if t == "I" => Num::I16,
        Some(t) if t == "L" => Num::I32,
        Some(t) => return Err(bad(path, ztype_key, format!("{t:?}: X3P point types are D, F, I, L"))),
        None if doc.datum.is_some() => Num::F64,
        None => return Err(bad(path, ztype_key, "missing (needed to read the binary data)".into())),
    };
    metadata.insert("z_type".into(), f(ztype_key).unwrap_or("D").to_string());
    // ISO 5436-2: integer z values are scaled by the CZ increment and offset; float values are metres
    let (zinc, zoff) = if ztype.is_float() {
        (1.0, 0.0)
    } else {
        let inc = match f("Record1/Axes/CZ/Increment") {
            Some(_) => num(path, "Record1/Axes/CZ/Increment", f("Record1/Axes/CZ/Increment"))?,
            None => 1.0,
        };
        let off = match f("Record1/Axes/CZ/Offset") {
            Some(_) => num(path, "Record1/Axes/CZ/Offset", f("Record1/Axes/CZ/Offset"))?,
            None => 0.0,
        };
        if !(inc.is_finite() && inc != 0.0 && off.is_finite()) {
            return Err(bad(
                path,
                "Record1/Axes/CZ/Increment",
                format!("{inc} (offset {off}): must be finite and non-zero"),
            ));
        }
        (inc, off)
    };

    let mut values: Vec<f64>;
    if let Some(datum) = doc.datum {
        if let Some((k, text)) = doc.bad_datum {
            return Err(invalid(
                path,
                format!("main.xml Record3/DataList: Datum #{k} {text:?} is not a number"),
            ));
        }
        if datum.len() < n_all {
            return Err(FormatError::Truncated {
                path: path.to_path_buf(),
                format: FORMAT,
                detail: format!(
                    "Record3/DataList has {} Datum values, MatrixDimension {nx} x {ny} x {nz} needs {n_all}",
                    datum.len()
                ),
            });
        }
        if datum.len() > n_all {
            return Err(bad(
                path,
                "Record3/MatrixDimension",
                format!(
                    "{nx} x {ny} x {nz} = {n_all} points, but DataList has {} Datum values",
                    datum.len()
                ),
            ));
        }
        values = datum;
        values.truncate(n);
        if zinc != 1.0 || zoff != 0.0 {
            values.iter_mut().for_each(|z| *z = *z * zinc + zoff);
        }
    } else {
        let link_key = "Record3/DataLink/PointDataLink";
        let link = f(link_key).ok_or_else(|| {
            bad(
                path,
                link_key,
                "missing: main.xml has neither a DataLink nor a DataList".into(),
            )
        })?;
        let entry = find_entry(&names, &dir, link).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "main.xml links the data to {link:?}, which is not in the zip (entries: {})",
                    list(&names)
                ),
            )
        })?;
        let need = n_all
            .checked_mul(ztype.size())
            .ok_or_else(|| bad(path, "Record3/MatrixDimension", "too large".into()))?;
        let data = read_entry(path, &mut zip, &entry, need as u64 + 1)?;
        if data.len() < need {
            return Err(FormatError::Truncated {
                path: path.to_path_buf(),
                format: FORMAT,
                detail: format!(
                    "{entry} has {} bytes, MatrixDimension {nx} x {ny} x {nz} of type {:?} needs {need}",
                    data.len(),
                    ztype
                ),
            });
        }
        if data.len() > need {
            return Err(bad(
                path,
                "Record3/MatrixDimension",
                format!(
                    "{nx} x {ny} x {nz} points of {} bytes = {need} bytes, but {entry} is longer",
                    ztype.size()
                ),
            ));
        }
        if let Some(stated) = f("Record3/DataLink/MD5ChecksumPointData") {
            let got = md5_hex(&data);
            if !stated.trim().eq_ignore_ascii_case(&got) {
                warnings.push(format!("MD5 of {entry} is {got}, main.xml says {}", stated.trim()));
            }
        }
        values = Vec::with_capacity(n);
        decode_into(&data[..n * ztype.size()], ztype, false, zinc, zoff, None, &mut values);
        if let Some(vlink) = f("Record3/DataLink/ValidPointsLink") {
            let ventry = find_entry(&names, &dir, vlink).ok_or_else(|| {
                invalid(
                    path,
                    format!("main.xml links the validity mask to {vlink:?}, which is not in the zip"),
                )
            })?;
            let vneed = n_all.div_ceil(8);
            let mask = read_entry(path, &mut zip, &ventry, vneed as u64 + 64)?;
            if mask.len() < n.div_ceil(8) {
                return Err(FormatError::Truncated {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    detail: format!("{ventry} has {} bytes, {n} points need {}", mask.len(), n.div_ceil(8)),
                });
            }
            for (i, z) in values.iter_mut().enumerate() {
                // bit i % 8 of byte i / 8, least significant bit first, 1 = valid
                if mask[i / 8] & (1 << (i % 8)) == 0 {
                    *z = f64::NAN;
                }
            }
        }
    }

    let mask_entry = match doc.mask.link.as_deref() {
        Some(link) => find_entry(&names, &dir, link),
        None => find_entry(&names, &dir, "bindata/mask.png"),
    };
    let annotation_mask = match mask_entry {
        Some(entry) => {
            let built = read_entry(path, &mut zip, &entry, MAX_MASK_PNG)
                .and_then(|png| mask::build(path, &doc.mask, &entry, &png, (nx, ny), &values));
            match (built, options.annotated) {
                (Ok(m), _) => Some(m),
                (Err(e), AnnotatedRegions::Include) => {
                    warnings.push(format!("annotation mask ignored: {}", detail_of(&e)));
                    None
                }
                (Err(e), AnnotatedRegions::Exclude) => return Err(e),
            }
        }
        None if doc.mask.present => {
            let what = doc.mask.link.as_deref().unwrap_or("bindata/mask.png");
            let msg = format!("main.xml has a Record3/Mask, but its image {what} is not in the zip");
            match options.annotated {
                AnnotatedRegions::Include => {
                    warnings.push(format!("{msg}; mask ignored"));
                    None
                }
                AnnotatedRegions::Exclude => {
                    return Err(invalid(
                        path,
                        format!("{msg}: cannot exclude annotated regions (read with annotated regions included)"),
                    ))
                }
            }
        }
        None => None,
    };
    if let Some(m) = &annotation_mask {
        metadata.insert("mask".into(), m.describe());
        metadata.insert("annotated_points".into(), m.annotated_measured().to_string());
        if options.annotated == AnnotatedRegions::Exclude {
            for (z, &label) in values.iter_mut().zip(m.labels().iter()) {
                if label != 0 {
                    *z = f64::NAN;
                }
            }
            metadata.insert("excluded_annotated_points".into(), m.annotated_measured().to_string());
        }
    }

    let heights =
        Array2::from_shape_vec((ny, nx), values).map_err(|e| invalid(path, format!("cannot shape the data: {e}")))?;
    if !heights.iter().any(|z| z.is_finite()) {
        return Err(FormatError::NoValidData {
            path: path.to_path_buf(),
            n,
        });
    }
    // a profile (PRF, SizeY 1) has no meaningful y spacing
    let dy = if ny == 1 { dy.max(dx) } else { dy };
    let map = HeightMap::new(heights, dx, dy).map_err(|source| FormatError::Surface {
        path: path.to_path_buf(),
        source,
    })?;

    let keep = [
        ("Record1/Revision", "revision"),
        ("Record1/FeatureType", "feature_type"),
        ("Record2/Date", "date"),
        ("Record2/Creator", "creator"),
        ("Record2/Instrument/Manufacturer", "manufacturer"),
        ("Record2/Instrument/Model", "model"),
        ("Record2/Instrument/Serial", "serial"),
        ("Record2/Instrument/Version", "instrument_version"),
        ("Record2/CalibrationDate", "calibration_date"),
        ("Record2/ProbingSystem/Type", "probing_type"),
        ("Record2/ProbingSystem/Identification", "probing_identification"),
        ("Record2/Comment", "comment"),
    ];
    for (k, name) in keep {
        if let Some(v) = f(k) {
            metadata.insert(name.into(), v.to_string());
        }
    }
    let inst: Vec<&str> = ["Record2/Instrument/Manufacturer", "Record2/Instrument/Model"]
        .iter()
        .filter_map(|k| f(k))
        .collect();
    let mut instrument = if inst.is_empty() { None } else { Some(inst.join(" ")) };
    if let Some(s) = f("Record2/Instrument/Serial") {
        instrument = Some(match instrument {
            Some(i) => format!("{i}, serial {s}"),
            None => format!("serial {s}"),
        });
    }
    if !warnings.is_empty() {
        for w in &warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        metadata.insert("warning".into(), warnings.join("; "));
    }
    let scan = Scan {
        id: super::scan_id(path),
        source: path.to_path_buf(),
        format: FORMAT,
        instrument,
        metadata,
        map,
    };
    Ok((scan, annotation_mask))
}

/// An error's message without the leading file name (for a warning that is printed after it).
fn detail_of(e: &FormatError) -> String {
    match e {
        FormatError::BadHeader { field, detail, .. } => format!("{field}: {detail}"),
        FormatError::Invalid { detail, .. } | FormatError::Truncated { detail, .. } => detail.clone(),
        other => other.to_string(),
    }
}

fn invalid(path: &Path, detail: String) -> FormatError {
    FormatError::Invalid {
        path: path.to_path_buf(),
        format: FORMAT,
        detail,
    }
}

fn bad(path: &Path, field: &str, detail: String) -> FormatError {
    FormatError::BadHeader {
        path: path.to_path_buf(),
        format: FORMAT,
        field: field.into(),
        detail,
    }
}

fn num(path: &Path, key: &str, v: Option<&str>) -> Result<f64, FormatError> {
    let v = v.ok_or_else(|| bad(path, key, "missing".into()))?;
    v.trim()
        .parse::<f64>()
        .map_err(|_| bad(path, key, format!("{v:?} is not a number")))
}

fn list(names: &[String]) -> String {
    let mut s = names.iter().take(10).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 10 {
        s.push_str(", ...");
    }
    s
}

fn md5_hex(bytes: &[u8]) -> String {
    Md5::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

fn open_zip<'a>(path: &Path, bytes: &'a [u8]) -> Result<zip::ZipArchive<Cursor<&'a [u8]>>, FormatError> {
    if !bytes.starts_with(b"PK") {
        let shown = super::bytes::printable_head(bytes, 8);
        return Err(FormatError::BadMagic {
            path: path.to_path_buf(),
            format: FORMAT,
            detail: format!("file starts with {shown:?}; an X3P file is a zip archive (starts with PK)"),
        });
    }
    zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| FormatError::Truncated {
        path: path.to_path_buf(),
        format: FORMAT,
        detail: format!("the zip archive is damaged or cut short: {e}"),
    })
}

/// The zip entry for `link` relative to `dir` (then as given), matched case-insensitively with `\`
/// read as `/`.
fn find_entry(names: &[String], dir: &str, link: &str) -> Option<String> {
    let l = link.trim().replace('\\', "/");
    let l = l.trim_start_matches("./").trim_start_matches('/');
    let want = [format!("{dir}{l}").to_ascii_lowercase(), l.to_ascii_lowercase()];
    want.iter()
        .find_map(|w| names.iter().find(|n| n.to_ascii_lowercase() == *w).cloned())
}

fn read_entry(
    path: &Path,
    zip: &mut zip::ZipArchive<Cursor<&[u8]>>,
    name: &str,
    limit: u64,
) -> Result<Vec<u8>, FormatError> {
    let damaged = |e: String| FormatError::Truncated {
        path: path.to_path_buf(),
        format: FORMAT,
        detail: format!("zip entry {name}: {e}"),
    };
    let f = zip.by_name(name).map_err(|e| match e {
        zip::result::ZipError::UnsupportedArchive(what) => invalid(
            path,
            format!("zip entry {name} uses a zip feature topo cannot read: {what}"),
        ),
        e => damaged(e.to_string()),
    })?;
    // the declared size only sizes the buffer; `take` bounds what a damaged or hostile entry can inflate to
    let mut buf = Vec::with_capacity(f.size().min(limit) as usize);
    f.take(limit)
        .read_to_end(&mut buf)
        .map_err(|e| damaged(e.to_string()))?;
    Ok(buf)
}

/// What `main.xml` says: element texts by path below the root (`Record1/Axes/CX/Increment`), and the
/// inline `DataList` if there is one.
struct MainXml {
    fields: HashMap<String, String>,
    datum: Option<Vec<f64>>,
    bad_datum: Option<(usize, String)>,
    mask: mask::MaskRecord,
}

fn parse_main(path: &Path, xml: &str) -> Result<MainXml, FormatError> {
    const DATUM: &str = "Record3/DataList/Datum";
    const ANNOTATION: &str = "Record3/Mask/Annotations/Annotation";
    let color_of = |e: &quick_xml::events::BytesStart| -> Option<String> {
        e.try_get_attribute("color").ok().flatten().map(|a| a.value.to_string())
    };
    let mut annotation_color: Option<String> = None;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut stack: Vec<usize> = Vec::new(); // lengths of `cur` before each open element
    let mut cur = String::new(); // path below the root
    let mut depth = 0usize;
    let mut text = String::new();
    let mut out = MainXml {
        fields: HashMap::new(),
        datum: None,
        bad_datum: None,
        mask: mask::MaskRecord::default(),
    };
    let bad_xml =
        |e: String, pos: u64| invalid(path, format!("main.xml is not well-formed XML: {e} (near byte {pos})"));
    loop {
        let ev = reader
            .read_event()
            .map_err(|e| bad_xml(e.to_string(), reader.buffer_position()))?;
        match ev {
            Event::Start(e) => {
                let name = e.local_name();
                let name = name.as_ref();
                depth += 1;
                stack.push(cur.len());
                if depth > 1 {
                    if !cur.is_empty() {
                        cur.push('/');
                    }
                    cur.push_str(name);
                } else if name != "ISO5436_2" && name != "ISO5436" {
                    return Err(invalid(
                        path,
                        format!(
                            "main.xml root element is <{}>, an X3P main.xml has <ISO5436_2> (or <ISO5436> in older files)",
                            name
                        ),
                    ));
                }
                if cur == "Record3/DataList" {
                    out.datum = Some(Vec::new());
                } else if cur == "Record3/Mask" {
                    out.mask.present = true;
                } else if cur == ANNOTATION {
                    annotation_color = color_of(&e);
                }
                text.clear();
            }
            Event::Empty(e) => {
                let name = e.local_name();
                let name = name.as_ref();
                if depth == 0 {
                    return Err(invalid(path, format!("main.xml root element is an empty <{name}/>")));
                }
                if cur == "Record3/DataList" && name == "Datum" {
                    if let Some(d) = out.datum.as_mut() {
                        d.push(f64::NAN);
                    }
                } else if cur == "Record3" && name == "DataList" {
                    out.datum = Some(Vec::new());
                } else if cur == "Record3" && name == "Mask" {
                    out.mask.present = true;
                } else if cur == "Record3/Mask/Annotations" && name == "Annotation" {
                    out.mask.annotations.push((color_of(&e), String::new()));
                }
            }
            Event::Text(t) => text.push_str(&t.xml10_content()),
            Event::CData(t) => text.push_str(&t.xml10_content()),
            Event::GeneralRef(r) => match r.resolve_char_ref() {
                Ok(Some(c)) => text.push(c),
                _ => {
                    let s = match &*r.into_inner() {
                        "amp" => "&",
                        "lt" => "<",
                        "gt" => ">",
                        "quot" => "\"",
                        "apos" => "'",
                        _ => "",
                    };
                    text.push_str(s);
                }
            },
            Event::End(_) => {
                if depth == 0 {
                    return Err(bad_xml("unbalanced end tag".into(), reader.buffer_position()));
                }
                let t = text.trim();
                if cur == DATUM {
                    if let Some(d) = out.datum.as_mut() {
                        if t.is_empty() {
                            d.push(f64::NAN);
                        } else {
                            match t.parse::<f64>() {
                                Ok(v) => d.push(v),
                                Err(_) => {
                                    if out.bad_datum.is_none() {
                                        out.bad_datum = Some((d.len() + 1, t.chars().take(40).collect()));
                                    }
                                    d.push(f64::NAN);
                                }
                            }
                        }
                    }
                } else if cur == ANNOTATION {
                    out.mask.annotations.push((annotation_color.take(), t.to_string()));
                } else if !t.is_empty() && depth > 1 {
                    out.fields.entry(cur.clone()).or_insert_with(|| t.to_string());
                }
                text.clear();
                depth -= 1;
                let len = stack.pop().unwrap_or(0);
                cur.truncate(len);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if depth != 0 {
        return Err(FormatError::Truncated {
            path: path.to_path_buf(),
            format: FORMAT,
            detail: "main.xml ends inside an element".into(),
        });
    }
    out.mask.background = out.fields.get("Record3/Mask/Background").cloned();
    out.mask.link = out.fields.get("Record3/Mask/Link").cloned();
    Ok(out)
}

/// Escape text for an XML element.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Current UTC time as ISO 8601 (`YYYY-MM-DDTHH:MM:SS+00:00`), for Record2/Date.
fn now_iso8601() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = ((secs / 86400) as i64, secs % 86400);
    // civil-from-days (H. Hinnant, "chrono-Compatible Low-Level Date Algorithms")
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}+00:00",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Encode a scan as an X3P file (zip: main.xml, bin/data.bin as D (f64), bin/valid.bin when points are
/// missing, md5checksum.hex), heights in metres. Spacing is written with Rust's shortest round-trip
/// float format, so [`parse`] gives back bit-identical heights, spacing and mask. Record2 takes
/// `metadata` `date`, `manufacturer`, `model`, `serial`, `comment` when present (else the scan's
/// `instrument` as the model and the current UTC time); the creator is `topo`.
///
/// # Errors
/// [`FormatError::Invalid`] if encoding fails.
pub fn to_bytes(scan: &Scan) -> Result<Vec<u8>, FormatError> {
    let map = &scan.map;
    let (nx, ny) = (map.nx(), map.ny());
    let complete = map.is_complete();
    let mut data = Vec::with_capacity(nx * ny * 8);
    for z in map.heights().iter() {
        data.extend_from_slice(&z.to_le_bytes());
    }
    let valid = if complete {
        None
    } else {
        let mut bits = vec![0u8; (nx * ny).div_ceil(8)];
        for (i, &v) in map.valid().iter().enumerate() {
            if v {
                bits[i / 8] |= 1 << (i % 8);
            }
        }
        Some(bits)
    };
    let meta = |k: &str| scan.metadata.get(k).map(|s| esc(s));
    let manufacturer = meta("manufacturer").unwrap_or_else(|| "unknown".into());
    let model = meta("model")
        .or_else(|| scan.instrument.as_deref().map(esc))
        .unwrap_or_else(|| "unknown".into());
    let serial = meta("serial").unwrap_or_else(|| "not available".into());
    let date = meta("date").unwrap_or_else(now_iso8601);
    let comment =
        meta("comment").unwrap_or_else(|| format!("written by topo from {}", esc(&scan.source.display().to_string())));
    let mut link = format!(
        "      <PointDataLink>bin/data.bin</PointDataLink>\n      <MD5ChecksumPointData>{}</MD5ChecksumPointData>\n",
        md5_hex(&data).to_ascii_uppercase()
    );
    if let Some(v) = &valid {
        link.push_str(&format!(
            "      <ValidPointsLink>bin/valid.bin</ValidPointsLink>\n      <MD5ChecksumValidPoints>{}</MD5ChecksumValidPoints>\n",
            md5_hex(v).to_ascii_uppercase()
        ));
    }
    let xml = format!(
        r#"<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<p:ISO5436_2 xmlns:p="http://www.opengps.eu/2008/ISO5436_2" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="http://www.opengps.eu/2008/ISO5436_2 http://www.opengps.eu/2008/ISO5436_2/ISO5436_2.xsd">
  <Record1>
    <Revision>ISO5436 - 2000</Revision>
    <FeatureType>SUR</FeatureType>
    <Axes>
      <CX>
        <AxisType>I</AxisType>
        <DataType>D</DataType>
        <Increment>{dx:e}</Increment>
        <Offset>0</Offset>
      </CX>
      <CY>
        <AxisType>I</AxisType>
        <DataType>D</DataType>
        <Increment>{dy:e}</Increment>
        <Offset>0</Offset>
      </CY>
      <CZ>
        <AxisType>A</AxisType>
        <DataType>D</DataType>
      </CZ>
    </Axes>
  </Record1>
  <Record2>
    <Date>{date}</Date>
    <Creator>topo</Creator>
    <Instrument>
      <Manufacturer>{manufacturer}</Manufacturer>
      <Model>{model}</Model>
      <Serial>{serial}</Serial>
      <Version>topo {version}</Version>
    </Instrument>
    <CalibrationDate>{date}</CalibrationDate>
    <ProbingSystem>
      <Type>Software</Type>
      <Identification>topo</Identification>
    </ProbingSystem>
    <Comment>{comment}</Comment>
  </Record2>
  <Record3>
    <MatrixDimension>
      <SizeX>{nx}</SizeX>
      <SizeY>{ny}</SizeY>
      <SizeZ>1</SizeZ>
    </MatrixDimension>
    <DataLink>
{link}    </DataLink>
  </Record3>
  <Record4>
    <ChecksumFile>md5checksum.hex</ChecksumFile>
  </Record4>
</p:ISO5436_2>
"#,
        dx = map.dx(),
        dy = map.dy(),
        version = env!("CARGO_PKG_VERSION"),
    );
    let checksum = format!("{} *main.xml\n", md5_hex(xml.as_bytes()));
    let fail = |e: String| FormatError::Invalid {
        path: scan.source.clone(),
        format: FORMAT,
        detail: format!("cannot encode X3P: {e}"),
    };
    let mut zw = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(data.len() as u64 >= u32::MAX as u64);
    let mut put = |name: &str, body: &[u8]| -> Result<(), FormatError> {
        zw.start_file(name, opts).map_err(|e| fail(e.to_string()))?;
        zw.write_all(body).map_err(|e| fail(e.to_string()))
    };
    put("main.xml", xml.as_bytes())?;
    put("bin/data.bin", &data)?;
    if let Some(v) = &valid {
        put("bin/valid.bin", v)?;
    }
    put("md5checksum.hex", checksum.as_bytes())?;
    Ok(zw.finish().map_err(|e| fail(e.to_string()))?.into_inner())
}
