//! Benchmark: 15 levels (H = 0.5 … 6) of numerical flow factors on a 512² seeded isotropic Gaussian
//! surface (mirror and periodic cells, the default tolerance 1e-6 or TOPO_BENCH_TOL). Target: < 20 s on 2 cores.
//!
//! `cargo run --release --example bench_flow_factors [-- N [levels]]`
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rustfft::{num_complex::Complex, FftPlanner};
use std::time::Instant;
use topo::characterise::flow_factors::{compute_flow_factors, CellBoundary, FlowFactorConfig};
use topo::surface::HeightMap;

/// Periodic Gaussian random surface, Gaussian ACF of length `beta` (cells), by FFT filtering of white
/// noise; RMS 1 µm, spacing 1 µm.
fn gaussian(n: usize, beta: f64, seed: u64) -> HeightMap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nrm = Normal::new(0.0, 1.0).unwrap();
    let mut a: Vec<Complex<f64>> = (0..n * n).map(|_| Complex::new(nrm.sample(&mut rng), 0.0)).collect();
    let mut planner = FftPlanner::<f64>::new();
    let f = planner.plan_fft_forward(n);
    let b = planner.plan_fft_inverse(n);
    let fft2 = |a: &mut Vec<Complex<f64>>, p: &std::sync::Arc<dyn rustfft::Fft<f64>>| {
        for row in a.chunks_mut(n) {
            p.process(row);
        }
        let mut col = vec![Complex::new(0.0, 0.0); n];
        for j in 0..n {
            for i in 0..n {
                col[i] = a[i * n + j];
            }
            p.process(&mut col);
            for i in 0..n {
                a[i * n + j] = col[i];
            }
        }
    };
    fft2(&mut a, &f);
    for i in 0..n {
        for j in 0..n {
            let ki = if i <= n / 2 { i as f64 } else { i as f64 - n as f64 };
            let kj = if j <= n / 2 { j as f64 } else { j as f64 - n as f64 };
            let k2 = (ki * ki + kj * kj) / (n * n) as f64;
            // amplitude ∝ sqrt(PSD) of exp(−(r/β)²): exp(−π²β²k²/2)
            a[i * n + j] *= (-(std::f64::consts::PI * beta).powi(2) * k2 / 2.0).exp();
        }
    }
    fft2(&mut a, &b);
    let z: Vec<f64> = a.iter().map(|c| c.re).collect();
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let rms = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64).sqrt();
    let z = Array2::from_shape_vec((n, n), z.iter().map(|v| (v - mean) / rms * 1e-6).collect()).unwrap();
    HeightMap::new(z, 1e-6, 1e-6).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(512);
    let levels: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(15);
    let map = gaussian(n, 8.0, 42);
    // TOPO_BENCH_TOL: PCG tolerance (default: the config's); TOPO_BENCH_CELL=mirror|periodic: one cell only;
    // TOPO_BENCH_H: first level (default 0.5)
    let tol: Option<f64> = std::env::var("TOPO_BENCH_TOL").ok().and_then(|v| v.parse().ok());
    let only = std::env::var("TOPO_BENCH_CELL").unwrap_or_default();
    let h0: f64 = std::env::var("TOPO_BENCH_H")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.5);
    for boundary in [CellBoundary::Mirror, CellBoundary::Periodic] {
        if (only == "mirror" && boundary != CellBoundary::Mirror)
            || (only == "periodic" && boundary != CellBoundary::Periodic)
        {
            continue;
        }
        let mut cfg = FlowFactorConfig {
            boundary,
            max_iterations: 5000,
            ..FlowFactorConfig::linspace(h0, 6.0, levels)
        };
        if let Some(t) = tol {
            cfg.tolerance = t;
        }
        let t = Instant::now();
        let r = compute_flow_factors(&map, &cfg).expect("flow factors");
        let dt = t.elapsed().as_secs_f64();
        println!(
            "{n}² surface, {levels} levels, {boundary:?} cell, {} rayon threads: {dt:.2} s (percolation H_c,x = {:.3})",
            rayon::current_num_threads(),
            r.percolation_x
        );
        println!(
            "{:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}  iterations (px sx py sy)",
            "H", "phi_x", "phi_y", "phi_s", "phi_f", "phi_fs", "phi_fp", "contact"
        );
        for l in &r.levels {
            println!(
                "{:>6.3} {:>8.6} {:>8.6} {:>8.6} {:>8.6} {:>8.6} {:>8.6} {:>8.4}  {:?}",
                l.h_over_sigma,
                l.phi_x,
                l.phi_y,
                l.phi_s_x,
                l.phi_f,
                l.phi_fs_x,
                l.phi_fp_x,
                l.contact_ratio,
                l.iterations
            );
        }
    }
}
