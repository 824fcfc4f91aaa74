//! Tests of the synth stage: the seeded plateau-honed liner generator and `pipelines/synth.toml`.
//!
//! Every check recomputes its quantity with a test-local formula (Sa, moments, the ISO 13565-2 / ISO
//! 25178-2 Sk construction on sorted heights, a windowed 2-D power spectrum, valley run counting) from
//! the generated heights and compares it with the value the generator was *asked* for.
use ndarray::Array2;
use rustfft::{num_complex::Complex64, FftPlanner};
use std::path::PathBuf;
use topo::synth::{self, Grid, LinerParams, SynthConfig};

fn config_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("pipelines")
        .join("synth.toml")
}

fn bundled() -> SynthConfig {
    SynthConfig::from_toml_file(&config_path()).expect("pipelines/synth.toml parses")
}

/// A plateau-honed setting used by the single-surface tests (typical values, not the bundled ones).
fn honed() -> LinerParams {
    LinerParams {
        hatch_angle: 50f64.to_radians(),
        groove_density: 10e3,
        groove_width: 15e-6,
        groove_width_sd: 4e-6,
        groove_depth: 2.5e-6,
        groove_depth_sd: 0.8e-6,
        groove_depth_variation: 0.3,
        groove_jitter: 0.8,
        plateau_sq: 0.15e-6,
        plateau_cl: 6e-6,
        plateau_aspect: 3.0,
        plateau_truncation: 1.0,
        peak_density: 100e6,
        peak_height: 0.2e-6,
        peak_radius: 2e-6,
        fine_sq: 0.01e-6,
        fine_cl: 1.5e-6,
    }
}

fn grid(nx: usize, ny: usize) -> Grid {
    Grid {
        nx,
        ny,
        dx: 1e-6,
        dy: 1e-6,
    }
}

// ---- test-local surface statistics -------------------------------------------------------------

/// (mean, Sa, Sq, Ssk, Sku) of a height array (ISO 25178-2 §4.1 definitions, about the mean).
fn moments(z: &Array2<f64>) -> (f64, f64, f64, f64, f64) {
    let n = z.len() as f64;
    let mean = z.sum() / n;
    let (mut a, mut m2, mut m3, mut m4) = (0.0, 0.0, 0.0, 0.0);
    for &v in z {
        let d = v - mean;
        a += d.abs();
        m2 += d * d;
        m3 += d * d * d;
        m4 += d * d * d * d;
    }
    let sq = (m2 / n).sqrt();
    (mean, a / n, sq, m3 / n / sq.powi(3), m4 / n / sq.powi(4))
}

/// Sk family (Sk, Spk, Svk, Smr1, Smr2 as fractions) by the ISO 13565-2 construction on the areal
/// material-ratio curve taken directly from the sorted heights: 40 % window of least secant slope,
/// least-squares line in it, intercepts at mr = 0 and 1, Spk/Svk = 2·A/base of the equivalent triangles.
fn sk_family(z: &Array2<f64>) -> (f64, f64, f64, f64, f64) {
    let mut h: Vec<f64> = z.iter().copied().collect();
    h.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let n = h.len();
    let w = (0.4 * n as f64).round() as usize;
    let step = (n / 4000).max(1);
    let mut best = (f64::INFINITY, 0usize);
    let mut i = 0;
    while i + w < n {
        let d = h[i] - h[i + w];
        if d < best.0 {
            best = (d, i);
        }
        i += step;
    }
    let i0 = best.1;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for (k, &zk) in h.iter().enumerate().skip(i0).take(w + 1) {
        let mr = (k as f64 + 0.5) / n as f64;
        sx += mr;
        sy += zk;
        sxx += mr * mr;
        sxy += mr * zk;
    }
    let m = (w + 1) as f64;
    let b = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    let a = (sy - b * sx) / m;
    let (c_up, c_lo) = (a, a + b);
    let above: Vec<f64> = h.iter().filter(|&&v| v > c_up).map(|v| v - c_up).collect();
    let below: Vec<f64> = h.iter().filter(|&&v| v < c_lo).map(|v| c_lo - v).collect();
    let smr1 = above.len() as f64 / n as f64;
    let smr2 = 1.0 - below.len() as f64 / n as f64;
    let spk = if above.is_empty() {
        0.0
    } else {
        2.0 * above.iter().sum::<f64>() / above.len() as f64
    };
    let svk = if below.is_empty() {
        0.0
    } else {
        2.0 * below.iter().sum::<f64>() / below.len() as f64
    };
    (c_up - c_lo, spk, svk, smr1, smr2)
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    sxy / (sxx * syy).sqrt()
}

/// Power spectrum of the Hann-windowed, mean-removed heights; returns |Z(fx, fy)|² on the FFT grid.
fn power_spectrum(z: &Array2<f64>) -> Array2<f64> {
    let (ny, nx) = z.dim();
    let mean = z.sum() / z.len() as f64;
    let hann = |k: usize, n: usize| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos();
    let mut buf = Array2::from_shape_fn((ny, nx), |(i, j)| {
        Complex64::new((z[(i, j)] - mean) * hann(i, ny) * hann(j, nx), 0.0)
    });
    let mut planner = FftPlanner::new();
    let (fr, fc) = (planner.plan_fft_forward(nx), planner.plan_fft_forward(ny));
    fr.process(buf.as_slice_mut().unwrap());
    let mut col = vec![Complex64::new(0.0, 0.0); ny];
    for j in 0..nx {
        for i in 0..ny {
            col[i] = buf[(i, j)];
        }
        fc.process(&mut col);
        for i in 0..ny {
            buf[(i, j)] = col[i];
        }
    }
    buf.mapv(|c| c.norm_sqr())
}

/// Cross-hatch angle (deg) from the 2-D power spectrum: the power of a groove family lies along the
/// normal of its grooves, so the angular power distribution has one ridge per family; the hatch angle is
/// the difference of the two ridge directions (power-weighted centroids within ±6° of each maximum).
fn hatch_from_spectrum(z: &Array2<f64>, dx: f64) -> f64 {
    let (ny, nx) = z.dim();
    let p = power_spectrum(z);
    let bins = 720; // 0.25° bins over [0, 180)
    let mut hist = vec![0.0; bins];
    for ((i, j), &pw) in p.indexed_iter() {
        let fy = if i < ny / 2 { i as f64 } else { i as f64 - ny as f64 } / (ny as f64 * dx);
        let fx = if j < nx / 2 { j as f64 } else { j as f64 - nx as f64 } / (nx as f64 * dx);
        let f = (fx * fx + fy * fy).sqrt();
        // Annulus 1/200 um .. 1/8 um: groove cross-sections, above the window's leakage at the origin.
        if !(1.0 / 200e-6..1.0 / 8e-6).contains(&f) {
            continue;
        }
        let th = fy.atan2(fx).to_degrees().rem_euclid(180.0);
        hist[((th / 0.25) as usize).min(bins - 1)] += pw;
    }
    let centroid = |lo: usize, hi: usize| {
        let k_max = (lo..hi)
            .max_by(|&a, &b| hist[a].partial_cmp(&hist[b]).unwrap())
            .unwrap();
        let (mut s, mut sw) = (0.0, 0.0);
        for k in k_max.saturating_sub(24)..(k_max + 25).min(bins) {
            let th = (k as f64 + 0.5) * 0.25;
            s += th * hist[k];
            sw += hist[k];
        }
        s / sw
    };
    // Family at +a/2 has its normal at 90 + a/2 (upper half), the one at -a/2 at 90 - a/2.
    centroid(bins / 2, bins) - centroid(0, bins / 2)
}

// ---- tests --------------------------------------------------------------------------------------

#[test]
fn same_seed_is_bit_identical_on_any_thread_count_and_seed_matters() {
    let cfg = bundled();
    let specs = &cfg.surfaces[..4];
    let run = |threads: usize| -> Vec<Array2<f64>> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            use rayon::prelude::*;
            specs
                .par_iter()
                .map(|s| synth::generate(&cfg.grid, &s.params, s.seed).unwrap().heights().clone())
                .collect()
        })
    };
    let (a, b) = (run(1), run(2));
    for (x, y) in a.iter().zip(&b) {
        // Bitwise: compare the bit patterns, not within a tolerance.
        assert!(
            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
            "heights differ between 1 and 2 threads"
        );
    }
    let s = &specs[0];
    let other = synth::generate(&cfg.grid, &s.params, s.seed + 1).unwrap();
    let differ = a[0].iter().zip(other.heights()).filter(|(p, q)| p != q).count();
    // A different seed redraws every random component: essentially every point changes.
    assert!(
        differ > a[0].len() * 9 / 10,
        "only {differ} points differ for another seed"
    );
}

#[test]
fn hatch_angle_recovered_from_power_spectrum() {
    for deg in [40.0, 55.0, 70.0] {
        let p = LinerParams {
            hatch_angle: f64::to_radians(deg),
            ..honed()
        };
        let map = synth::generate(&grid(512, 512), &p, 42).unwrap();
        let got = hatch_from_spectrum(map.heights(), 1e-6);
        eprintln!("hatch set {deg} deg, recovered {got:.2} deg");
        // 2°: the brief's acceptance; the spectral bin width is 0.25° and each ridge is ~1° wide.
        assert!((got - deg).abs() < 2.0, "hatch {deg} deg recovered as {got:.2} deg");
    }
}

#[test]
fn groove_density_recovered_from_axial_profiles() {
    // Narrow, uniform, deep grooves on a nearly flat plateau so that each crossing is a distinct valley.
    let p = LinerParams {
        groove_density: 6e3,
        groove_width: 4e-6,
        groove_width_sd: 0.0,
        groove_depth: 3e-6,
        groove_depth_sd: 0.0,
        groove_depth_variation: 0.0,
        groove_jitter: 0.5,
        plateau_sq: 0.05e-6,
        peak_density: 0.0,
        ..honed()
    };
    let (nx, ny) = (512, 4096);
    let map = synth::generate(&grid(nx, ny), &p, 7).unwrap();
    let z = map.heights();
    let mut runs = 0usize;
    for j in 0..nx {
        let mut inside = false;
        for i in 0..ny {
            let v = z[(i, j)] < -1e-6;
            if v && !inside {
                runs += 1;
            }
            inside = v;
        }
    }
    let per_mm = runs as f64 / nx as f64 / (ny as f64 * 1e-3);
    // A profile along y crosses each family every spacing / cos(hatch/2): 2·rho·cos(hatch/2) per mm.
    let expected = 2.0 * 6.0 * (p.hatch_angle / 2.0).cos();
    // 5 %: crossings of the two families closer than the ~3.6 um valley width merge (about 2 % of them),
    // plus the end effects of 4 mm profiles (about ±1 crossing per family, mostly averaged over columns).
    assert!(
        (per_mm - expected).abs() / expected < 0.05,
        "valleys per mm {per_mm:.2}, expected {expected:.2}"
    );
    let rho = per_mm / (2.0 * (p.hatch_angle / 2.0).cos());
    eprintln!("groove density recovered {rho:.2} /mm (set 6)");
}

#[test]
fn plateau_honed_heights_are_stratified_and_gaussian_control_is_not() {
    let map = synth::generate(&grid(512, 512), &honed(), 3).unwrap();
    let (_, _, _, ssk, sku) = moments(map.heights());
    // Plateau (truncated Gaussian) plus deep valleys: a long lower tail (ISO 13565-3 stratified surface).
    assert!(ssk < -1.0 && sku > 4.0, "Ssk {ssk:.2}, Sku {sku:.2}");
    // Control: no grooves, no truncation, no peaks -> the plateau field alone is Gaussian.
    let g = LinerParams {
        groove_density: 0.0,
        plateau_truncation: 50.0,
        peak_density: 0.0,
        ..honed()
    };
    let map = synth::generate(&grid(512, 512), &g, 3).unwrap();
    let (_, _, _, ssk, sku) = moments(map.heights());
    // Sampling error of Ssk/Sku of a correlated Gaussian field with ~ (512/6)² independent cells: < 0.1, 0.2.
    assert!(
        ssk.abs() < 0.1 && (sku - 3.0).abs() < 0.2,
        "Gaussian control: Ssk {ssk:.3}, Sku {sku:.3}"
    );
    let cfg = bundled();
    for s in &cfg.surfaces {
        let map = synth::generate(&cfg.grid, &s.params, s.seed).unwrap();
        let (_, _, _, ssk, sku) = moments(map.heights());
        assert!(ssk < 0.0 && sku > 3.0, "{}: Ssk {ssk:.2}, Sku {sku:.2}", s.name);
    }
}

#[test]
fn bundled_surfaces_span_the_thesis_sa_range() {
    let cfg = bundled();
    assert_eq!(cfg.surfaces.len(), 15, "the thesis has 15 liner measurements");
    let sa: Vec<f64> = cfg
        .surfaces
        .iter()
        .map(|s| {
            let (_, sa, ..) = moments(synth::generate(&cfg.grid, &s.params, s.seed).unwrap().heights());
            sa * 1e6
        })
        .collect();
    for (s, v) in cfg.surfaces.iter().zip(&sa) {
        // Thesis Fig. 4.11: Sa of the 15 liners lies in 0.1..0.6 um.
        assert!((0.1..=0.6).contains(v), "{}: Sa {v:.3} um", s.name);
    }
    let min = sa.iter().copied().fold(f64::INFINITY, f64::min);
    let max = sa.iter().copied().fold(0.0, f64::max);
    assert!(
        min < 0.2 && max > 0.45,
        "Sa range {min:.3}..{max:.3} um does not span the thesis range"
    );
}

#[test]
fn bad_config_names_the_key() {
    let good = std::fs::read_to_string(config_path()).unwrap();
    // Wrong unit in the defaults.
    let text = good.replacen("\ngroove_width = \"", "\ngroove_width = \"3 bar\" # \"", 1);
    let e = SynthConfig::from_toml_str(&text).unwrap_err().to_string();
    assert!(e.contains("groove_width") && e.contains("bar"), "{e}");
    // Missing key: drop the default plateau_cl; surfaces that do not set it must name it.
    let text: String = good
        .lines()
        .filter(|l| !l.starts_with("plateau_cl"))
        .collect::<Vec<_>>()
        .join("\n");
    let e = SynthConfig::from_toml_str(&text).unwrap_err().to_string();
    assert!(e.contains("plateau_cl") && e.contains("missing"), "{e}");
    // Unknown key (a typo) and a missing grid field.
    let e = SynthConfig::from_toml_str(&good.replacen("\n[defaults]\n", "\n[defaults]\ngroove_dpeth = \"1 um\"\n", 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("defaults.groove_dpeth"), "{e}");
    let e = SynthConfig::from_toml_str(&good.replacen("\nnx = 512\n", "\n", 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid.nx"), "{e}");
}

/// Calibration table of the bundled surfaces (run with `--ignored --nocapture`): Sa, Sq, Ssk, Sku and the
/// Sk family from the test-local formulas, and the correlations of Spk, Svk, Sk with Sa.
#[test]
#[ignore = "prints the calibration table, asserts nothing: cargo test --release --test it synth::calibration_table -- --ignored --nocapture"]
fn calibration_table() {
    let cfg = bundled();
    let t0 = std::time::Instant::now();
    let rows: Vec<_> = {
        use rayon::prelude::*;
        cfg.surfaces
            .par_iter()
            .map(|s| {
                let m = synth::generate(&cfg.grid, &s.params, s.seed).unwrap();
                let (_, sa, sq, ssk, sku) = moments(m.heights());
                let (sk, spk, svk, smr1, smr2) = sk_family(m.heights());
                (s.name.clone(), sa, sq, ssk, sku, sk, spk, svk, smr1, smr2)
            })
            .collect()
    };
    eprintln!("generated {} in {:.2} s", rows.len(), t0.elapsed().as_secs_f64());
    eprintln!("name      Sa     Sq     Ssk    Sku    Sk     Spk    Svk    Smr1  Smr2");
    for r in &rows {
        eprintln!(
            "{:9} {:.3}  {:.3}  {:+.2}  {:5.2}  {:.3}  {:.3}  {:.3}  {:4.1}  {:4.1}",
            r.0,
            r.1 * 1e6,
            r.2 * 1e6,
            r.3,
            r.4,
            r.5 * 1e6,
            r.6 * 1e6,
            r.7 * 1e6,
            r.8 * 100.0,
            r.9 * 100.0
        );
    }
    let col = |f: fn(&(String, f64, f64, f64, f64, f64, f64, f64, f64, f64)) -> f64| -> Vec<f64> {
        rows.iter().map(f).collect()
    };
    let (sa, sk, spk, svk) = (col(|r| r.1), col(|r| r.5), col(|r| r.6), col(|r| r.7));
    eprintln!(
        "r(Spk,Sa) {:+.2}  r(Svk,Sa) {:+.2}  r(Sk,Sa) {:+.2}  r(Spk,Svk) {:+.2}",
        pearson(&spk, &sa),
        pearson(&svk, &sa),
        pearson(&sk, &sa),
        pearson(&spk, &svk)
    );
}

/// `topo synth --only NAME --npy`: the heights the command writes are bit-identical to the library's for
/// the configured seed, and an unknown `--only` name is an error that names it.
#[test]
fn cli_writes_the_configured_surface() {
    let dir = tempfile::tempdir().unwrap();
    let exe = env!("CARGO_BIN_EXE_topo");
    let out = std::process::Command::new(exe)
        .args(["synth", "--config"])
        .arg(config_path())
        .arg("--out")
        .arg(dir.path())
        .args(["--only", "liner_03", "--npy"])
        .output()
        .unwrap();
    let bytes = std::fs::read(dir.path().join("liner_03.npy")).expect("liner_03.npy written");
    // .npy v1: 8-byte magic+version, u16 header length, header, then little-endian f64 in C order.
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let data: Vec<f64> = bytes[10 + hlen..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let cfg = bundled();
    let spec = cfg.surfaces.iter().find(|s| s.name == "liner_03").unwrap();
    let map = synth::generate(&cfg.grid, &spec.params, spec.seed).unwrap();
    assert_eq!(data.len(), map.heights().len());
    assert!(
        data.iter().zip(map.heights()).all(|(a, b)| a.to_bits() == b.to_bits()),
        "CLI heights differ"
    );
    // Only the selected surface is generated.
    assert!(!dir.path().join("liner_04.npy").exists());
    assert!(
        out.status.success(),
        "topo synth failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The X3P holds the same heights and spacing, bit for bit (read back by the X3P reader), and the
    // summary line names the surface and its Sa.
    let x3p = topo::formats::read(&dir.path().join("liner_03.x3p"), &Default::default()).expect("liner_03.x3p");
    assert_eq!((x3p.map.dx(), x3p.map.dy()), (map.dx(), map.dy()));
    assert_eq!(x3p.map.heights().dim(), map.heights().dim());
    assert!(
        x3p.map
            .heights()
            .iter()
            .zip(map.heights())
            .all(|(a, b)| a.to_bits() == b.to_bits()),
        "X3P heights differ"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("liner_03: Sa = "), "{stdout}");
    let bad = std::process::Command::new(exe)
        .args(["synth", "--config"])
        .arg(config_path())
        .arg("--out")
        .arg(dir.path())
        .args(["--only", "liner_99"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("liner_99"));
}
