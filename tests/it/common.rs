//! Shared test helpers.
#![allow(dead_code)]
use std::path::PathBuf;

/// The vendored instrument files and peer values (`tests/fixtures/scans/`, provenance and licences in its
/// `SOURCES.md`): the tests need nothing outside the repository.
pub fn scans() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join("scans")
}

/// A sample file from `tests/fixtures/scans/` (`"synthetic/gauss_iso_256.npy"` for the synthetic ones).
pub fn sample(name: &str) -> PathBuf {
    scans().join(name)
}

/// `peer_values.json` parsed.
pub fn peer_values() -> serde_json::Value {
    let text = std::fs::read_to_string(sample("peer_values.json")).expect("peer_values.json");
    serde_json::from_str(&text).expect("valid json")
}

/// Relative difference |a-b|/|b|.
pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Minimal reader for a little-endian f64 C-order 2-D `.npy` (the shared synthetic fixtures and peer dumps):
/// returns (rows, cols, values row-major). Independent of topo's own readers on purpose.
pub fn read_npy_f64(path: &std::path::Path) -> (usize, usize, Vec<f64>) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..6], b"\x93NUMPY", "{}: not an npy file", path.display());
    let (hlen, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    let header = std::str::from_utf8(&b[start..start + hlen]).expect("ascii header");
    assert!(
        header.contains("'<f8'") && header.contains("'fortran_order': False"),
        "{}: need <f8 C order: {header}",
        path.display()
    );
    let shape = &header[header.find("'shape': (").expect("shape") + 10..];
    let dims: Vec<usize> = shape[..shape.find(')').expect(")")]
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let vals = b[start + hlen..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect::<Vec<_>>();
    assert_eq!(vals.len(), dims[0] * dims[1], "{}: data length", path.display());
    (dims[0], dims[1], vals)
}
