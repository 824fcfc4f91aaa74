//! Bench folders written by topo's own gas model at known lever values, with seeded white noise: the
//! identifiability check of a calibration (the levers must come back within their intervals).
use crate::bench_data::convert::bench_blowby;
use crate::physics::ring_pack::run_gas_only;
use crate::pipeline::simulate::config::{LoadPoint, ModelConfig};
use crate::pipeline::simulate::overlay::Overlay;
use crate::pipeline::simulate::{build_model, cylinder_model};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write as _;
use std::path::Path;

/// Noise of a synthetic bench (the twin-dev bench's levels by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticNoise {
    /// Blow-by, relative.
    pub blowby_rel: f64,
    /// 2nd-land pressure, bar.
    pub p2_bar: f64,
    /// Cylinder pressure, bar.
    pub pcyl_bar: f64,
}

impl Default for SyntheticNoise {
    fn default() -> Self {
        SyntheticNoise {
            blowby_rel: 0.015,
            p2_bar: 0.07,
            pcyl_bar: 0.10,
        }
    }
}

/// Write `blowby.csv`, `p2ndland.csv`, `pcyl.csv` and `bench.toml` into `bench` for the model of `model_dir`
/// with `truth` applied, at the model's load points `points` (0-based in its load map; numbered 1.. in the
/// bench), sampled at 0.5° on [−360°, 360°), with seeded white noise. The pack runs the gas network alone at
/// 0.25° with seated rings to periodic (1e-9) from its cylinder model (Wiebe).
///
/// # Errors
/// A message when the model does not load or its gas network fails.
pub fn write_bench(
    model_dir: &Path,
    truth: &Overlay,
    points: &[usize],
    noise: &SyntheticNoise,
    seed: u64,
    bench: &Path,
) -> Result<(), String> {
    std::fs::create_dir_all(bench).map_err(|e| format!("{}: {e}", bench.display()))?;
    let cfg = ModelConfig::load_with(model_dir, Some(truth)).map_err(|e| e.to_string())?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let white = Normal::new(0.0, 1.0).map_err(|e| e.to_string())?;
    let mut bb = String::from("load_point,rpm,load_pct,blowby_l_min\n");
    let mut p2 = String::from("load_point,crank_deg,p_bar\n");
    let mut pc = String::from("load_point,crank_deg,p_bar\n");
    for (k, &i) in points.iter().enumerate() {
        let base = cfg
            .load_map
            .get(i)
            .ok_or_else(|| format!("load point {} not in the model's load map", i + 1))?;
        let lp = LoadPoint {
            index: k + 1,
            ..base.clone()
        };
        let cyl = cylinder_model(&cfg, &lp).map_err(|e| e.to_string())?;
        let mut model = build_model(&cfg, &lp, 0.3e-6).map_err(|e| e.to_string())?;
        model.step = 0.25f64.to_radians();
        let gas = run_gas_only(&model, cyl.as_ref(), None, 40, 1e-9).map_err(|e| e.to_string())?;
        let l_min = bench_blowby(gas.blow_by, &model.gas) * 60e3;
        let _ = writeln!(
            bb,
            "{},{:.0},{:.0},{:.5}",
            k + 1,
            lp.rpm(),
            lp.load * 100.0,
            l_min * (1.0 + noise.blowby_rel * white.sample(&mut rng))
        );
        for j in 0..1440 {
            let deg = -360.0 + 0.5 * j as f64;
            let phi = deg.to_radians();
            let p = gas.second_land_at(phi) / 1e5 + noise.p2_bar * white.sample(&mut rng);
            let _ = writeln!(p2, "{},{deg:.1},{p:.5}", k + 1);
            let c = cyl.pressure(phi) / 1e5 + noise.pcyl_bar * white.sample(&mut rng);
            let _ = writeln!(pc, "{},{deg:.1},{c:.5}", k + 1);
        }
    }
    let w = |name: &str, text: &str| {
        std::fs::write(bench.join(name), text).map_err(|e| format!("{}: {e}", bench.join(name).display()))
    };
    w("blowby.csv", &bb)?;
    w("p2ndland.csv", &p2)?;
    w("pcyl.csv", &pc)?;
    w(
        "bench.toml",
        &format!(
            "# synthetic: topo's gas model at known lever values, seed {seed}\n[noise]\nblowby_rel = {}\np2_bar = {}\npcyl_bar = {}\n",
            noise.blowby_rel, noise.p2_bar, noise.pcyl_bar
        ),
    )?;
    Ok(())
}
