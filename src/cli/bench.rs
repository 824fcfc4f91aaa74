//! `topo bench`: time the ingest kernels on seeded surfaces, with the Python peers in the same run.
use std::path::PathBuf;
use std::process::{Command, ExitCode};
use std::time::Instant;
use topo::characterise::iso25178::{height_parameters, hybrid_parameters, spatial_parameters};
use topo::characterise::material_ratio::MaterialRatioCurve;
use topo::characterise::Roughness;
use topo::pipeline::ingest::{collect_inputs, ingest_batch, IngestSettings};
use topo::surface::{filter, HeightMap};
use topo::synth::field::{gaussian_field, FieldSpec};

/// Time the ingest kernels (parameter groups, Gaussian and robust filters, ingest of a folder of real
/// files) on seeded isotropic Gaussian surfaces at 1 µm spacing; medians of `--repeats` runs, seconds.
/// With `--python`, surfalize and SurfaceTopography are timed on the same surfaces in the same run
/// (bench/peers.py) and the speed-up is printed. Other stages: `cargo run --release --example bench_*`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Grid sizes (points per side), comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1024usize, 2048])]
    sizes: Vec<usize>,
    /// Python interpreter with surfalize and SurfaceTopography installed (e.g. a venv's bin/python).
    #[arg(long)]
    python: Option<PathBuf>,
    /// Runs per item; the median is reported.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Folder of instrument files for the `ingest` timing (default: the vendored instrument files).
    #[arg(long, default_value = "tests/fixtures/scans")]
    samples: PathBuf,
    /// Time only the items whose name contains one of these words (comma separated, e.g. `height,Sk`); the
    /// ingest timing runs when `ingest` is among them. Default: everything.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

/// Medians of the wall time and of the CPU time of all the process's threads (s) over `repeats` runs. CPU
/// time tells a slow kernel from a busy machine: on a shared box the wall time also holds waiting for a core.
fn median_times(repeats: usize, f: impl Fn()) -> (f64, f64) {
    let mut t: Vec<(f64, f64)> = (0..repeats.max(1))
        .map(|_| {
            let c0 = process_cpu_seconds();
            let t0 = Instant::now();
            f();
            (t0.elapsed().as_secs_f64(), process_cpu_seconds() - c0)
        })
        .collect();
    let mid = t.len() / 2;
    t.sort_by(|a, b| a.0.total_cmp(&b.0));
    let wall = t[mid].0;
    t.sort_by(|a, b| a.1.total_cmp(&b.1));
    (wall, t[mid].1)
}

/// CPU time (s) of every thread of this process so far, from /proc/self/task/*/schedstat (Linux; NaN elsewhere).
fn process_cpu_seconds() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    let mut ns = 0u64;
    for e in dir.flatten() {
        if let Ok(s) = std::fs::read_to_string(e.path().join("schedstat")) {
            ns += s.split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or(0);
        }
    }
    ns as f64 * 1e-9
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let lc = 800e-6;
    println!("| item | size | topo (s) | topo CPU (s) | peer | peer (s) | speed-up |");
    println!("|---|---|---|---|---|---|---|");
    for &n in &a.sizes {
        anyhow::ensure!(n >= 16, "--sizes: {n} is too small (at least 16 points per side)");
        let spec = FieldSpec {
            sq: 1e-6,
            cl: 8e-6,
            aspect: 1.0,
            lay: [0.0, 0.0],
        };
        let map = HeightMap::new(gaussian_field(n, n, 1e-6, 1e-6, &spec, 20240601), 1e-6, 1e-6)?;
        let r = a.repeats;
        let want = |item: &str| a.only.is_empty() || a.only.iter().any(|w| item.contains(w.as_str()));
        let time = |item: &str, f: &dyn Fn()| {
            if want(item) {
                median_times(r, f)
            } else {
                (f64::NAN, f64::NAN)
            }
        };
        let ours = [
            (
                "height (Sa Sq Ssk Sku Sp Sv Sz)",
                time("height (Sa Sq Ssk Sku Sp Sv Sz)", &|| drop(height_parameters(&map))),
            ),
            (
                "hybrid (Sdq Sdr)",
                time("hybrid (Sdq Sdr)", &|| drop(hybrid_parameters(&map))),
            ),
            (
                "spatial (Sal Str Std)",
                time("spatial (Sal Str Std)", &|| drop(spatial_parameters(&map, 0.2))),
            ),
            (
                "Sk family",
                time("Sk family", &|| {
                    drop(MaterialRatioCurve::new(&map).map(|c| c.sk_family()))
                }),
            ),
            (
                "all 35 parameters",
                time("all 35 parameters", &|| drop(Roughness::compute(&map))),
            ),
            (
                "Gaussian high-pass 800 um",
                time("Gaussian high-pass 800 um", &|| {
                    drop(filter::gaussian_highpass(&map, lc))
                }),
            ),
            (
                "robust Gaussian 800 um",
                time("robust Gaussian 800 um", &|| {
                    drop(filter::robust_gaussian_lowpass(&map, lc))
                }),
            ),
        ];
        let peers: serde_json_lite::Map = match &a.python {
            Some(py) => {
                let tmp = std::env::temp_dir().join(format!("topo-bench-{n}-{}.npy", std::process::id()));
                std::fs::write(&tmp, topo::formats::npy::to_bytes(map.heights()))?;
                let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bench/peers.py");
                let out = Command::new(py).arg(&script).arg(&tmp).arg("1.0").arg("800").output();
                let _ = std::fs::remove_file(&tmp);
                match out {
                    Ok(o) if o.status.success() => serde_json_lite::parse(&String::from_utf8_lossy(&o.stdout)),
                    Ok(o) => {
                        eprintln!("peers failed: {}", String::from_utf8_lossy(&o.stderr));
                        Vec::new()
                    }
                    Err(e) => {
                        eprintln!("cannot run {}: {e}", py.display());
                        Vec::new()
                    }
                }
            }
            None => Vec::new(),
        };
        let peer_for = |item: &str| -> Option<(&str, f64)> {
            let key = match item {
                i if i.starts_with("height") => "surfalize height",
                i if i.starts_with("hybrid") => "surfalize Sdq/Sdr",
                i if i.starts_with("spatial") => "surfalize Sal/Str",
                "Sk family" => "surfalize Sk family",
                "all 35 parameters" => "surfalize 16 parameters",
                i if i.starts_with("Gaussian") => "SurfaceTopography FFT filter",
                _ => return None,
            };
            peers.iter().find(|(k, _)| k == key).map(|(k, v)| (k.as_str(), *v))
        };
        for (item, (t, cpu)) in ours {
            if t.is_nan() {
                continue;
            }
            match peer_for(item) {
                Some((k, p)) => println!("| {item} | {n}² | {t:.3} | {cpu:.3} | {k} | {p:.3} | {:.1}x |", p / t),
                None => println!("| {item} | {n}² | {t:.3} | {cpu:.3} | | | |"),
            }
        }
        if let Some((_, p)) = peers.iter().find(|(k, _)| k == "surfalize Gaussian high-pass") {
            println!("| (surfalize Gaussian high-pass, for reference) | {n}² | | | surfalize | {p:.3} | |");
        }
    }
    if a.samples.is_dir() && (a.only.is_empty() || a.only.iter().any(|w| w == "ingest")) {
        let files = collect_inputs(std::slice::from_ref(&a.samples))?;
        let out = std::env::temp_dir().join(format!("topo-bench-ingest-{}", std::process::id()));
        let settings = IngestSettings::default();
        let (t, cpu) = median_times(a.repeats, || drop(ingest_batch(&files, &settings, &out, &|_| {})));
        let _ = std::fs::remove_dir_all(&out);
        println!(
            "| topo ingest of {} files in {} (default settings) | | {t:.3} | {cpu:.3} | | | |",
            files.len(),
            a.samples.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The peers print one flat JSON object of `"name": seconds`; this reads just that (no JSON dependency).
mod serde_json_lite {
    pub type Map = Vec<(String, f64)>;

    pub fn parse(s: &str) -> Map {
        s.trim()
            .trim_start_matches('{')
            .trim_end_matches('}')
            .split(", \"")
            .filter_map(|kv| {
                let (k, v) = kv.rsplit_once("\": ")?;
                Some((k.trim_matches('"').to_string(), v.trim().parse().ok()?))
            })
            .collect()
    }
}
