//! Bench data in (issue 15 §1): the twin-dev folders parse and their noise matches the data sheet, Parquet
//! equals CSV, the crank conventions agree, the conversions, and every bad input through the binary.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::{Path, PathBuf};
use std::process::Command;
use topo::bench_data::{noise, BenchChannel, BenchData, FrictionRings, NoiseSource, Ring};

fn topo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_topo"))
}

/// The twin-dev bench folder NAME as vendored in `tests/fixtures/bench/twin-dev/` (byte-identical copies of
/// `../shared/bench/twin-dev/`'s bench files, without the truth keys; see tests/fixtures/README.md), so the
/// tests run on a plain clone.
fn twin_dev(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bench/twin-dev")
        .join(name)
}

/// A bench CSV parsed by the test itself (not topo's reader): header and numeric rows.
fn read_csv_independently(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().unwrap().split(',').map(|s| s.trim().to_string()).collect();
    let rows = lines
        .map(|l| l.split(',').map(|f| f.trim().parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

// ---------------------------------------------------------------------------------------------------------
// The twin-dev bench (an independent engine model; data sheet in its README).

/// The README's white noise: 2nd-land 0.07 bar, cylinder 0.10 bar, friction 3 N (blow-by 1.5 %, given in
/// each bench.toml). Tolerance 10 % on the estimate pooled over a folder's 8 load points × 1440 samples:
/// the estimator's own scatter at that size is ~1.5 % (1 sd, `noise_estimator_recovers_known_sigma…`) and
/// an independent check (orders 2, 3, 4, 6 of differences, Python) gave all 27 channel estimates within
/// 3.5 %; 10 % is ~6 sd of scatter and leaves room for the traces' sharp features, while a wrong
/// normalisation (√6 instead of √70: ×3.4) or an estimate dominated by the signal fails by far.
const README_NOISE: [(BenchChannel, f64); 3] = [
    (BenchChannel::SecondLand, 0.07e5),
    (BenchChannel::Cylinder, 0.10e5),
    (BenchChannel::Friction, 3.0),
];

#[test]
fn all_nine_twin_dev_folders_parse_and_their_estimated_noise_matches_the_data_sheet() {
    // The data sheet's operating map: 1200 rpm at 25/50/75/100 %, 1600 at 50/100, 1800 at 75/110.
    let map = [
        (1200.0, 25.0),
        (1200.0, 50.0),
        (1200.0, 75.0),
        (1200.0, 100.0),
        (1600.0, 50.0),
        (1600.0, 100.0),
        (1800.0, 75.0),
        (1800.0, 110.0),
    ];
    let mut worst: f64 = 0.0;
    for k in 1..=9 {
        let name = format!("D0{k}");
        let data = BenchData::read(&twin_dev(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(data.load_points(), (1..=8).collect::<Vec<u32>>(), "{name}");
        assert!(
            BenchChannel::ALL.iter().all(|&c| data.has(c)),
            "{name}: all four channels"
        );
        assert_eq!(
            data.config.friction_rings,
            FrictionRings::Rings(vec![Ring::Top]),
            "{name}"
        );
        let b = data.blowby.as_ref().unwrap();
        for (p, &(rpm, pct)) in b.points.iter().zip(&map) {
            assert!((p.speed * 30.0 / std::f64::consts::PI - rpm).abs() < 1e-9, "{name}");
            assert!((p.load * 100.0 - pct).abs() < 1e-9, "{name}");
        }
        for c in BenchChannel::TRACES {
            for t in &data.traces(c).unwrap().traces {
                // 0.5° sampling over [-360, 360): 1440 samples from -360°.
                assert_eq!(t.trace.len(), 1440, "{name} {c:?}");
                assert!((t.trace.step.to_degrees() - 0.5).abs() < 1e-12);
                assert!((t.trace.angle_deg(0) + 360.0).abs() < 1e-9);
            }
        }
        for n in data.noise() {
            if n.channel == BenchChannel::Blowby {
                assert_eq!((n.sigma, n.source), (0.015, NoiseSource::BenchToml), "{name}");
                continue;
            }
            let stated = README_NOISE.iter().find(|x| x.0 == n.channel).unwrap().1;
            let e = n.estimated.unwrap();
            let rel = (e / stated - 1.0).abs();
            worst = worst.max(rel);
            assert!(
                rel < 0.10,
                "{name} {:?}: estimated {e}, data sheet {stated} ({:.1} %)",
                n.channel,
                rel * 100.0
            );
            // Per load point (1440 samples, scatter ~4 %): within 20 %.
            for &(lp, s) in &n.per_load_point {
                assert!(
                    (s / stated - 1.0).abs() < 0.20,
                    "{name} {:?} lp {lp}: {s} vs {stated}",
                    n.channel
                );
            }
        }
    }
    eprintln!(
        "twin-dev: worst pooled noise estimate off the data sheet by {:.2} %",
        worst * 100.0
    );
}

#[test]
fn twin_dev_values_are_the_files_values_in_si() {
    let dir = twin_dev("D01");
    let data = BenchData::read(&dir).unwrap();
    for (c, scale) in [
        (BenchChannel::SecondLand, 1e5),
        (BenchChannel::Cylinder, 1e5),
        (BenchChannel::Friction, 1.0),
    ] {
        let (_, rows) = read_csv_independently(&dir.join(format!("{}.csv", c.file_stem())));
        let set = data.traces(c).unwrap();
        let mut i = 0;
        for t in &set.traces {
            for (j, v) in t.trace.values.iter().enumerate() {
                let r = &rows[i];
                assert_eq!(r[0] as u32, t.load_point);
                assert!((r[1] - t.trace.angle_deg(j)).abs() < 1e-9);
                assert!((v - r[2] * scale).abs() <= 1e-12 * v.abs().max(1.0), "{c:?} row {i}");
                i += 1;
            }
        }
        assert_eq!(i, rows.len());
    }
    let (_, rows) = read_csv_independently(&dir.join("blowby.csv"));
    for (p, r) in data.blowby.as_ref().unwrap().points.iter().zip(&rows) {
        // l/min -> m³/s.
        assert!((p.blowby - r[3] / 60_000.0).abs() < 1e-15);
    }
}

#[test]
fn load_map_and_measured_cylinder_trace_from_the_bench() {
    let dir = twin_dev("D01");
    let data = BenchData::read(&dir).unwrap();
    let map = data.load_map().unwrap();
    assert_eq!(map.len(), 8);
    assert_eq!(map[3].index, 4);
    assert!((map[3].rpm() - 1200.0).abs() < 1e-9 && (map[3].load - 1.0).abs() < 1e-12);
    assert!((map[7].rpm() - 1800.0).abs() < 1e-9 && (map[7].load - 1.1).abs() < 1e-12);
    assert!(map.iter().all(|lp| lp.trace.is_none()));

    use topo::physics::cylinder::{CylinderPressure, TraceOptions};
    let (_, rows) = read_csv_independently(&dir.join("pcyl.csv"));
    let lp4: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == 4.0).collect();
    let trace = data.cylinder_trace(4, &TraceOptions::default()).unwrap();
    // The model's 0.1° grid holds every 0.5° sample, so the measured values come back at their angles.
    let mut worst: f64 = 0.0;
    for r in &lp4 {
        let p = trace.pressure(r[1].to_radians());
        worst = worst.max((p - r[2] * 1e5).abs() / (r[2] * 1e5));
    }
    assert!(worst < 1e-9, "{worst}");
    let max = lp4.iter().map(|r| r[2]).fold(0.0, f64::max);
    assert!((trace.peak().0 / 1e5 - max).abs() < 1e-9 * max);
    // Without the channel or the load point: an error, not a panic.
    assert!(data
        .cylinder_trace(9, &TraceOptions::default())
        .unwrap_err()
        .to_string()
        .contains("load point 9"));
}

// ---------------------------------------------------------------------------------------------------------
// The noise estimator on synthetic traces of known σ.

/// Signals with the features of the real channels at 0.5°: a combustion peak (120 bar, 20° wide), friction
/// that reverses sharply (over ±1.5°) at every dead centre, a smooth 2nd-land pressure.
fn synthetic_signal(kind: usize, lp: usize, deg: f64) -> f64 {
    let x = deg.to_radians();
    match kind {
        0 => 1.5 + 0.2 * lp as f64 + 0.8 * (-(deg - 20.0).powi(2) / (2.0 * 40.0f64.powi(2))).exp() + 0.1 * x.cos(),
        1 => 1.0 + 15.0 * lp as f64 * (-(deg / 20.0).powi(2)).exp() + 3.0 * (x).cos().abs(),
        _ => -80.0 * (x.sin() / (1.5f64.to_radians())).tanh() + 30.0 * (2.0 * x).sin() * lp as f64,
    }
}

fn estimate(kind: usize, sigma: f64, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    let traces: Vec<Vec<f64>> = (1..=8)
        .map(|lp| {
            (0..1440)
                .map(|i| synthetic_signal(kind, lp, -360.0 + 0.5 * i as f64) + noise.sample(&mut rng))
                .collect()
        })
        .collect();
    noise::white_noise_sigma(traces.iter().map(|t| t.as_slice())).unwrap()
}

#[test]
fn noise_estimator_recovers_known_sigma_on_synthetic_traces() {
    // 20 seeds per channel-like signal, σ as the twin-dev bench's; 8 load points x 1440 samples as there.
    for (kind, sigma) in [(0, 0.07), (1, 0.10), (2, 3.0)] {
        let est: Vec<f64> = (0..20)
            .map(|seed| estimate(kind, sigma, 1000 * kind as u64 + seed) / sigma)
            .collect();
        let mean = est.iter().sum::<f64>() / est.len() as f64;
        let sd = (est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (est.len() - 1) as f64).sqrt();
        eprintln!("signal {kind}: estimate/σ mean {mean:.4}, sd {sd:.4}");
        // Unbiased to 2 % (the sharp features are < 2 % of the samples; the MAD ignores them) ...
        assert!((mean - 1.0).abs() < 0.02, "signal {kind}: mean {mean}");
        // ... and each draw within 6 %: ~4 sd of the MAD's scatter for 11500 correlated 4th differences.
        assert!(est.iter().all(|e| (e - 1.0).abs() < 0.06), "signal {kind}: {est:?}");
        assert!(sd < 0.02, "signal {kind}: sd {sd}");
    }
}

#[test]
fn noise_estimator_ignores_the_smooth_signal_and_scales_with_the_noise() {
    // Noise-free, the signals' own 4th differences give an estimate far below the σ used above ...
    for (kind, sigma) in [(0, 0.07), (1, 0.10), (2, 3.0)] {
        let t: Vec<f64> = (0..1440)
            .map(|i| synthetic_signal(kind, 4, -360.0 + 0.5 * i as f64))
            .collect();
        let s = noise::white_noise_sigma([t.as_slice()]).unwrap();
        assert!(s < 0.05 * sigma, "signal {kind}: {s}");
    }
    // ... and doubling the noise doubles the estimate (it measures the noise, not a constant).
    let r = estimate(0, 0.14, 7) / estimate(0, 0.07, 7);
    assert!((r - 2.0).abs() < 0.1, "{r}");
}

// ---------------------------------------------------------------------------------------------------------
// Synthetic bench folders: a valid one, then one defect at a time.

const STEP_DEG: f64 = 2.0;
const SAMPLES: usize = 360;

/// The files of a valid bench folder: 2 load points, 2° step on [-360, 360).
fn valid_files() -> Vec<(&'static str, Vec<String>)> {
    let trace = |col: &str, f: &dyn Fn(usize, f64) -> f64| {
        let mut lines = vec![format!("load_point,crank_deg,{col}")];
        for lp in 1..=2 {
            for i in 0..SAMPLES {
                let a = -360.0 + STEP_DEG * i as f64;
                lines.push(format!("{lp},{a:.1},{:.4}", f(lp, a)));
            }
        }
        lines
    };
    vec![
        (
            "blowby.csv",
            vec![
                "load_point,rpm,load_pct,blowby_l_min".into(),
                "1,1200,50,15.2".into(),
                "2,1800,100,26.0".into(),
            ],
        ),
        ("p2ndland.csv", trace("p_bar", &|lp, a| synthetic_signal(0, lp, a))),
        ("pcyl.csv", trace("p_bar", &|lp, a| synthetic_signal(1, lp, a))),
        ("friction.csv", trace("friction_N", &|lp, a| synthetic_signal(2, lp, a))),
        (
            "bench.toml",
            vec!["friction = \"pack\"".into(), "[noise]".into(), "p2_bar = 0.07".into()],
        ),
    ]
}

fn write_folder(dir: &Path, files: &[(&str, Vec<String>)]) {
    std::fs::create_dir_all(dir).unwrap();
    for (name, lines) in files {
        std::fs::write(dir.join(name), lines.join("\n") + "\n").unwrap();
    }
}

fn lines_of<'a>(files: &'a mut [(&'static str, Vec<String>)], name: &str) -> &'a mut Vec<String> {
    &mut files.iter_mut().find(|f| f.0 == name).unwrap().1
}

/// Names and contents of every file under `dir`.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = std::fs::read(&p).unwrap_or_default();
            (p, bytes)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn the_valid_synthetic_folder_reads_and_the_binary_summarises_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bench");
    write_folder(&dir, &valid_files());
    let data = BenchData::read(&dir).unwrap();
    assert_eq!(data.load_points(), vec![1, 2]);
    assert_eq!(data.friction.as_ref().unwrap().traces[1].trace.len(), SAMPLES);
    let out = topo().args(["bench-data", "--bench"]).arg(&dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "2 load points",
        "1800",
        "step 2.0000 deg",
        "the whole pack",
        "0.0700 bar (bench.toml)",
        "(estimated)",
    ] {
        assert!(text.contains(needle), "{needle:?} in\n{text}");
    }
    // Blow-by without a bench.toml value: the documented default, said so.
    assert!(text.contains("1.5000 % (default"), "{text}");
}

#[test]
fn twin_dev_summary_through_the_binary() {
    let out = topo()
        .args(["bench-data", "--bench"])
        .arg(twin_dev("D01"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "8 load points",
        "1440 samples, step 0.5000 deg",
        "rings: top",
        "blow-by",
        "friction force",
    ] {
        assert!(text.contains(needle), "{needle:?} in\n{text}");
    }
}

#[test]
fn crank_angles_on_0_720_read_as_the_same_trace() {
    let tmp = tempfile::tempdir().unwrap();
    let canonical = tmp.path().join("canonical");
    let files = valid_files();
    write_folder(&canonical, &files);
    let reference = BenchData::read(&canonical).unwrap();
    // (firing TDC in the file, file angle of canonical angle θ): firing TDC at 0 wraps θ < 0 to θ + 720;
    // firing TDC at 360 (gas-exchange TDC = 0) shifts every angle by 360.
    for tdc in [0.0, 360.0] {
        let mut files = files.clone();
        for name in ["p2ndland.csv", "pcyl.csv", "friction.csv"] {
            let lines = lines_of(&mut files, name);
            let header = lines[0].clone();
            let mut rows: Vec<(u32, f64, String)> = lines[1..]
                .iter()
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    let theta: f64 = f[1].parse().unwrap();
                    let a = if tdc == 0.0 {
                        theta.rem_euclid(720.0)
                    } else {
                        theta + 360.0
                    };
                    (f[0].parse().unwrap(), a, f[2].to_string())
                })
                .collect();
            rows.sort_by(|x, y| (x.0, x.1).partial_cmp(&(y.0, y.1)).unwrap());
            *lines = std::iter::once(header)
                .chain(rows.iter().map(|(lp, a, v)| format!("{lp},{a:.1},{v}")))
                .collect();
        }
        lines_of(&mut files, "bench.toml").extend([
            "crank_range = \"0..720\"".to_string(),
            format!("firing_tdc_deg = {tdc}"),
        ]);
        // Top-level keys must precede the [noise] table.
        let toml = lines_of(&mut files, "bench.toml");
        let (keys, rest): (Vec<String>, Vec<String>) = toml
            .iter()
            .cloned()
            .partition(|l| l.starts_with("crank") || l.starts_with("firing"));
        *toml = keys.into_iter().chain(rest).collect();
        let dir = tmp.path().join(format!("tdc{tdc}"));
        write_folder(&dir, &files);
        let data = BenchData::read(&dir).unwrap_or_else(|e| panic!("tdc {tdc}: {e}"));
        for c in BenchChannel::TRACES {
            let (a, b) = (data.traces(c).unwrap(), reference.traces(c).unwrap());
            for (x, y) in a.traces.iter().zip(&b.traces) {
                assert!((x.trace.start - y.trace.start).abs() < 1e-12 && x.trace.step == y.trace.step);
                assert_eq!(x.trace.values, y.trace.values, "tdc {tdc} {c:?} lp {}", x.load_point);
            }
        }
    }
}

#[test]
fn parquet_input_equals_csv_input() {
    use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
    use std::sync::Arc;
    let src = twin_dev("D01");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("D01-parquet");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(src.join("bench.toml"), dir.join("bench.toml")).unwrap();
    for stem in ["blowby", "p2ndland", "pcyl", "friction"] {
        let (header, rows) = read_csv_independently(&src.join(format!("{stem}.csv")));
        // load_point as Int64, the rest Float64, columns in the CSV's order.
        let cols: Vec<(String, ArrayRef)> = header
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let a: ArrayRef = if c == 0 {
                    Arc::new(Int64Array::from(rows.iter().map(|r| r[0] as i64).collect::<Vec<_>>()))
                } else {
                    Arc::new(Float64Array::from(rows.iter().map(|r| r[c]).collect::<Vec<_>>()))
                };
                (name.clone(), a)
            })
            .collect();
        let batch = RecordBatch::try_from_iter(cols).unwrap();
        topo::tables::write_parquet_atomic(&dir.join(format!("{stem}.parquet")), &batch).unwrap();
    }
    let a = BenchData::read(&src).unwrap();
    let b = BenchData::read(&dir).unwrap();
    assert!(b.source(BenchChannel::Cylinder).unwrap().ends_with("pcyl.parquet"));
    assert_eq!(a.config, b.config);
    assert_eq!(a.blowby.as_ref().unwrap().points, b.blowby.as_ref().unwrap().points);
    for c in BenchChannel::TRACES {
        assert_eq!(a.traces(c).unwrap().traces, b.traces(c).unwrap().traces, "{c:?}");
    }
    assert_eq!(a.noise(), b.noise());
}

/// One defect: what to change in the valid folder and what the message must say.
struct BadCase {
    name: &'static str,
    mutate: fn(&mut Vec<(&'static str, Vec<String>)>, &Path),
    needles: &'static [&'static str],
}

fn set_field(files: &mut [(&'static str, Vec<String>)], file: &str, row: usize, col: usize, value: &str) {
    let line = &mut lines_of(files, file)[row];
    let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
    f[col] = value.to_string();
    *line = f.join(",");
}

const BAD_CASES: &[BadCase] = &[
    BadCase {
        name: "missing column",
        mutate: |f, _| {
            for l in lines_of(f, "pcyl.csv").iter_mut() {
                *l = l.rsplit_once(',').unwrap().0.to_string();
            }
        },
        needles: &[
            "pcyl.csv",
            "missing column(s) `p_bar`",
            "expected exactly: load_point, crank_deg, p_bar",
        ],
    },
    BadCase {
        name: "extra column",
        mutate: |f, _| {
            let lines = lines_of(f, "friction.csv");
            lines[0].push_str(",temp_C");
            for l in lines[1..].iter_mut() {
                l.push_str(",90");
            }
        },
        needles: &["friction.csv", "extra column(s) `temp_C`"],
    },
    BadCase {
        name: "pressure out of range (gauge)",
        mutate: |f, _| set_field(f, "p2ndland.csv", 5, 2, "-0.5"),
        needles: &[
            "p2ndland.csv: row 5 (line 6), column `p_bar`",
            "out of range",
            "absolute",
        ],
    },
    BadCase {
        name: "pressure in Pa",
        mutate: |f, _| set_field(f, "pcyl.csv", 7, 2, "150000"),
        needles: &["pcyl.csv: row 7 (line 8), column `p_bar`", "out of range"],
    },
    BadCase {
        name: "speed out of range",
        mutate: |f, _| set_field(f, "blowby.csv", 2, 1, "120000"),
        needles: &["blowby.csv: row 2 (line 3), column `rpm`", "[100, 10000]"],
    },
    BadCase {
        name: "negative blow-by",
        mutate: |f, _| set_field(f, "blowby.csv", 1, 3, "-3"),
        needles: &["blowby.csv: row 1 (line 2), column `blowby_l_min`", "out of range"],
    },
    BadCase {
        name: "NaN",
        mutate: |f, _| set_field(f, "pcyl.csv", 10, 2, "NaN"),
        needles: &["pcyl.csv: row 10 (line 11), column `p_bar`", "NaN"],
    },
    BadCase {
        name: "empty field",
        mutate: |f, _| set_field(f, "friction.csv", 12, 2, ""),
        needles: &["friction.csv: row 12 (line 13), column `friction_N`", "empty field"],
    },
    BadCase {
        name: "not a number",
        mutate: |f, _| set_field(f, "p2ndland.csv", 3, 1, "abc"),
        needles: &["p2ndland.csv: row 3 (line 4), column `crank_deg`", "not a number"],
    },
    BadCase {
        name: "row with too few fields",
        mutate: |f, _| lines_of(f, "p2ndland.csv")[8] = "1,-346.0".into(),
        needles: &["p2ndland.csv: row 8 (line 9)", "2 fields, the header has 3"],
    },
    BadCase {
        name: "load point not an integer",
        mutate: |f, _| set_field(f, "friction.csv", 1, 0, "1.5"),
        needles: &["friction.csv: row 1 (line 2), column `load_point`", "integer"],
    },
    BadCase {
        name: "non-uniform crank angle",
        mutate: |f, _| set_field(f, "friction.csv", 20, 1, "-320.6"),
        needles: &["friction.csv: row 20 (line 21), column `crank_deg`", "uniform"],
    },
    BadCase {
        name: "missing sample",
        mutate: |f, _| {
            lines_of(f, "pcyl.csv").remove(100);
        },
        needles: &["pcyl.csv: row 100 (line 101), column `crank_deg`", "uniform"],
    },
    BadCase {
        name: "non-monotonic crank angle",
        mutate: |f, _| lines_of(f, "p2ndland.csv").swap(30, 31),
        needles: &["p2ndland.csv: row 31 (line 32), column `crank_deg`", "must increase"],
    },
    BadCase {
        name: "load point split in two blocks",
        mutate: |f, _| {
            let lines = lines_of(f, "pcyl.csv");
            let moved = lines.remove(1);
            lines.push(moved);
        },
        needles: &["pcyl.csv", "column `load_point`", "load point 1 appears again"],
    },
    BadCase {
        name: "load point absent from one file",
        mutate: |f, _| lines_of(f, "friction.csv").truncate(1 + SAMPLES),
        needles: &[
            "friction.csv",
            "load point 2 is in blowby.csv, p2ndland.csv, pcyl.csv but absent from this file",
        ],
    },
    BadCase {
        name: "trace does not cover the cycle",
        mutate: |f, _| {
            lines_of(f, "pcyl.csv").drain(SAMPLES - 19..=SAMPLES);
        },
        needles: &["pcyl.csv: load point 1 (rows 1..340)", "not the 720° cycle"],
    },
    BadCase {
        name: "angles beyond the range",
        mutate: |f, _| {
            for (i, l) in lines_of(f, "p2ndland.csv")[1..].iter_mut().enumerate() {
                let lp = 1 + i / SAMPLES;
                *l = format!("{lp},{:.1},2.0", STEP_DEG * (i % SAMPLES) as f64);
            }
        },
        needles: &[
            "p2ndland.csv: row 181 (line 182), column `crank_deg`",
            "outside the crank range [-360, 360)",
            "0..720",
        ],
    },
    BadCase {
        name: "duplicate blow-by load point",
        mutate: |f, _| lines_of(f, "blowby.csv")[2] = "1,1800,100,26.0".into(),
        needles: &["blowby.csv: row 2 (line 3), column `load_point`", "appears again"],
    },
    BadCase {
        name: "unknown bench.toml key",
        mutate: |f, _| lines_of(f, "bench.toml").insert(0, "frictoin = \"pack\"".into()),
        needles: &["bench.toml", "unknown field `frictoin`", "known keys"],
    },
    BadCase {
        name: "unknown bench.toml noise key",
        mutate: |f, _| lines_of(f, "bench.toml").push("p2ndland_bar = 0.07".into()),
        needles: &["bench.toml", "unknown field `p2ndland_bar`"],
    },
    BadCase {
        name: "bench.toml friction ring",
        mutate: |f, _| lines_of(f, "bench.toml")[0] = "friction = [\"first\"]".into(),
        needles: &["bench.toml", "friction", "\"top\", \"second\", \"oil\""],
    },
    BadCase {
        name: "bench.toml temperatures of an absent load point",
        mutate: |f, _| {
            lines_of(f, "bench.toml").extend([
                "[[temperatures]]".into(),
                "load_point = 7".into(),
                "liner_top = \"180 degC\"".into(),
            ])
        },
        needles: &["bench.toml", "load point 7, which no bench file has"],
    },
    BadCase {
        name: "channel as CSV and Parquet",
        mutate: |_, dir| std::fs::write(dir.join("pcyl.parquet"), b"PAR1").unwrap(),
        needles: &["both pcyl.csv and pcyl.parquet"],
    },
    BadCase {
        name: "corrupt Parquet",
        mutate: |f, dir| {
            f.retain(|x| x.0 != "friction.csv");
            std::fs::write(dir.join("friction.parquet"), b"PAR1 not really").unwrap();
        },
        needles: &["friction.parquet"],
    },
];

#[test]
fn every_bad_input_exits_2_naming_file_row_and_column_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for (k, case) in BAD_CASES.iter().enumerate() {
        let dir = tmp.path().join(format!("case{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        let mut files = valid_files();
        (case.mutate)(&mut files, &dir);
        write_folder(&dir, &files);
        let before = snapshot(&dir);
        let cwd = tmp.path().join(format!("cwd{k}"));
        std::fs::create_dir_all(&cwd).unwrap();
        let out = topo()
            .current_dir(&cwd)
            .args(["bench-data", "--bench"])
            .arg(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{}: stdout {}\nstderr {err}",
            case.name,
            String::from_utf8_lossy(&out.stdout)
        );
        for needle in case.needles {
            assert!(err.contains(needle), "{}: {needle:?} not in\n{err}", case.name);
        }
        assert!(!err.contains("panicked"), "{}: {err}", case.name);
        assert_eq!(snapshot(&dir), before, "{}: the bench folder changed", case.name);
        assert!(
            snapshot(&cwd).is_empty(),
            "{}: files written in the working directory",
            case.name
        );
        // The library gives the same message (the binary adds only "Error: ").
        let lib = BenchData::read(&dir).unwrap_err().to_string();
        assert!(err.contains(&lib), "{}: {lib} vs {err}", case.name);
    }
    // A folder that does not exist, and one without any bench file.
    let out = topo()
        .args(["bench-data", "--bench", "/no/such/bench"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such/bench: not a directory"));
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = topo().args(["bench-data", "--bench"]).arg(&empty).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no bench file"));
}

#[test]
fn any_channel_may_be_missing() {
    let tmp = tempfile::tempdir().unwrap();
    for drop in ["blowby.csv", "p2ndland.csv", "pcyl.csv", "friction.csv", "bench.toml"] {
        let dir = tmp.path().join(drop);
        let mut files = valid_files();
        files.retain(|f| f.0 != drop);
        write_folder(&dir, &files);
        let data = BenchData::read(&dir).unwrap_or_else(|e| panic!("without {drop}: {e}"));
        assert_eq!(data.load_points(), vec![1, 2], "without {drop}");
        let noise = data.noise();
        assert_eq!(noise.len(), if drop == "bench.toml" { 4 } else { 3 });
        if drop == "blowby.csv" {
            assert!(data.load_map().unwrap_err().to_string().contains("no blowby.csv"));
        }
        if drop == "pcyl.csv" {
            let e = data.cylinder_trace(1, &Default::default()).unwrap_err().to_string();
            assert!(e.contains("no pcyl.csv"), "{e}");
        }
        let out = topo().args(["bench-data", "--bench"]).arg(&dir).output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "without {drop}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
