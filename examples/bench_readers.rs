//! Times the scan readers on the vendored instrument files (`tests/fixtures/scans/`) and on a 256² text
//! matrix: `cargo run --release --example bench_readers`. Median of 5 reads per file, milliseconds.
//! The targets the tests used to assert (moved here: wall time is not a correctness check): the seven
//! files below (9 MB) in < 2 s together, the 65 536-value CSV in < 500 ms, both on a loaded 2-core machine;
//! a reader that allocates per value or goes quadratic costs seconds.
use std::path::{Path, PathBuf};
use std::time::Instant;
use topo::formats::{self, ReadOptions};

fn median_ms(path: &Path, reps: usize) -> (f64, (usize, usize)) {
    let mut t = Vec::with_capacity(reps);
    let mut shape = (0, 0);
    for _ in 0..reps {
        let t0 = Instant::now();
        let s = formats::read(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        t.push(t0.elapsed().as_secs_f64() * 1e3);
        shape = (s.map.ny(), s.map.nx());
    }
    t.sort_by(f64::total_cmp);
    (t[reps / 2], shape)
}

fn main() {
    let scans = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/scans");
    let files = [
        "KautschukInfiniteFocus.x3p",
        "x3p-2.x3p",
        "ISO5436-sample1.x3p",
        "x3ptools-sample-land.x3p",
        "sdf-1.sdf",
        "metropro-1_derived_iso1.sdf",
        "sur-2.sur",
        "plu-1.plu",
        "metropro-1.dat",
        "al3d-1.al3d",
        "synthetic/gauss_iso_256.npy",
        "synthetic/sinusoid_256.npy",
    ];
    let mut total = 0.0;
    for f in files {
        let (ms, (ny, nx)) = median_ms(&scans.join(f), 5);
        total += ms;
        println!("{f:32} {ny:>5} x {nx:<5} {ms:9.2} ms");
    }
    println!("{:32} {:>13} {total:9.2} ms (sum of medians)", "all files", "");

    // the gauss surface as a CSV matrix in µm, with its sidecar (spacing, unit)
    let src = formats::read(&scans.join("synthetic/gauss_iso_256.npy"), &ReadOptions::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("topo-bench-readers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("gauss_iso_256.csv");
    let mut text = String::new();
    for row in src.map.heights().rows() {
        let cells: Vec<String> = row.iter().map(|z| format!("{}", z * 1e6)).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::write(&csv, text).unwrap();
    std::fs::copy(
        scans.join("synthetic/gauss_iso_256.json"),
        dir.join("gauss_iso_256.json"),
    )
    .unwrap();
    let (ms, (ny, nx)) = median_ms(&csv, 5);
    println!("{:32} {ny:>5} x {nx:<5} {ms:9.2} ms", "gauss_iso_256.csv (text matrix)");
    std::fs::remove_dir_all(&dir).ok();
}
