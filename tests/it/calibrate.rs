//! `topo calibrate`: the levers come back from bench data written at known values (identifiability), a
//! mis-set lever costs the misfit the thesis reports, bad input fails cleanly.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use topo::calibrate::{calibrate, CalibrateOptions};
use topo::physics::ring_pack::run_gas_only;
use topo::pipeline::simulate::config::{LoadPoint, ModelConfig};
use topo::pipeline::simulate::overlay::Overlay;
use topo::pipeline::simulate::{build_model, cylinder_model};

fn pipelines() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines")
}

/// The bundled model with seated rings (the gas channels then come from the gas network alone) and the
/// ring temperature multiplier z at `z`.
fn seated_model(dir: &Path, z: f64) {
    std::fs::create_dir_all(dir).unwrap();
    for f in ["engine.toml", "ringpack.toml", "lubricant.toml", "loadmap.toml", "simulate.toml"] {
        let text = std::fs::read_to_string(pipelines().join(f)).unwrap();
        let text = if f == "simulate.toml" {
            text.replace("ring_lift = true", "ring_lift = false")
                .replace("ring_temperature_z = 0.5", &format!("ring_temperature_z = {z}"))
        } else {
            text
        };
        std::fs::write(dir.join(f), text).unwrap();
    }
}

/// Bench files written by topo's own gas model at the overlay's lever values, at three load points, with
/// seeded white noise of the twin-dev bench's levels (blow-by 1.5 %, 2nd land 0.07 bar, pcyl 0.10 bar).
fn write_bench(model_dir: &Path, truth: &Overlay, bench: &Path, seed: u64) {
    std::fs::create_dir_all(bench).unwrap();
    let cfg = ModelConfig::load_with(model_dir, Some(truth)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let white = Normal::new(0.0, 1.0).unwrap();
    let (mut bb, mut p2, mut pc) = (
        String::from("load_point,rpm,load_pct,blowby_l_min\n"),
        String::from("load_point,crank_deg,p_bar\n"),
        String::from("load_point,crank_deg,p_bar\n"),
    );
    // load points 1, 3 and 7 of the bundled map: 1200 rpm at 25 % and 100 %, 1800 rpm at 100 %
    for (k, i) in [0usize, 2, 6].iter().enumerate() {
        let lp = LoadPoint {
            index: k + 1,
            ..cfg.load_map[*i].clone()
        };
        let cyl = cylinder_model(&cfg, &lp).unwrap();
        let mut model = build_model(&cfg, &lp, 0.3e-6).unwrap();
        model.step = 0.25f64.to_radians();
        let gas = run_gas_only(&model, cyl.as_ref(), None, 30, 1e-9).unwrap();
        let normal_l_min = gas.blow_by * model.gas.gas_constant * 273.15 / 101_325.0 * 60e3;
        let rpm = lp.speed * 30.0 / std::f64::consts::PI;
        writeln!(
            bb,
            "{},{rpm:.0},{:.0},{:.4}",
            k + 1,
            lp.load * 100.0,
            normal_l_min * (1.0 + 0.015 * white.sample(&mut rng))
        )
        .unwrap();
        for j in 0..1440 {
            let deg = -360.0 + 0.5 * j as f64;
            let phi = deg.to_radians();
            let p = gas.second_land_at(phi) / 1e5 + 0.07 * white.sample(&mut rng);
            writeln!(p2, "{},{deg:.1},{p:.4}", k + 1).unwrap();
            let c = cyl.pressure(phi) / 1e5 + 0.10 * white.sample(&mut rng);
            writeln!(pc, "{},{deg:.1},{c:.4}", k + 1).unwrap();
        }
    }
    std::fs::write(bench.join("blowby.csv"), bb).unwrap();
    std::fs::write(bench.join("p2ndland.csv"), p2).unwrap();
    std::fs::write(bench.join("pcyl.csv"), pc).unwrap();
    std::fs::write(
        bench.join("bench.toml"),
        "[noise]\nblowby_rel = 0.015\np2_bar = 0.07\npcyl_bar = 0.10\n",
    )
    .unwrap();
}

/// z comes back from bench data written at z = 0.3 (first guess: the model files' mis-set 1.0) within its interval,
/// and the mis-set z of the first guess misses the blow-by by ≥ 10× the calibrated misfit (the thesis' E1
/// went 111 → 7.5).
#[test]
fn z_is_recovered_from_data_written_at_a_known_value() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model");
    seated_model(&model, 1.0);
    let mut truth = Overlay::default();
    truth.set(&["simulate", "effects", "ring_temperature_z"], toml::Value::Float(0.3));
    let bench = tmp.path().join("bench");
    write_bench(&model, &truth, &bench, 7);
    let options = CalibrateOptions {
        params: vec!["z".into()],
        ..CalibrateOptions::default()
    };
    let cal = calibrate(&bench, &model, None, &options, None).unwrap();
    let z = &cal.levers[0];
    assert_eq!(z.initial, 1.0);
    assert!(
        z.std_err.is_finite() && z.std_err < 0.05,
        "z = {} ± {}: the blow-by and 2nd-land pressure constrain z",
        z.value,
        z.std_err
    );
    assert!(
        (z.value - 0.3).abs() < 2.5 * z.std_err.max(1e-3),
        "z = {} ± {} (true 0.3)",
        z.value,
        z.std_err
    );
    let e1 = cal
        .misfits
        .iter()
        .find(|m| m.objective.name() == "e1_blowby" && m.load_point.is_none())
        .unwrap();
    assert!(
        e1.before >= 10.0 * e1.after,
        "E1 before {} after {}: a mis-set z must cost >= 10x the calibrated misfit",
        e1.before,
        e1.after
    );
    // the calibrated blow-by is within the noise (1.5 %) at every load point
    for m in cal.misfits.iter().filter(|m| m.objective.name() == "e1_blowby" && m.load_point.is_some()) {
        assert!(m.after.abs() < 0.05, "load point {:?}: blow-by off by {}", m.load_point, m.after);
    }
    assert!(cal.evaluations > 5 && cal.fit.history.len() == cal.evaluations);
    // the overlay written carries the value, and the model files accept it
    let cfg = ModelConfig::load_with(&model, Some(&cal.overlay)).unwrap();
    assert!((cfg.settings.effects.ring_temperature_z - z.value).abs() < 1e-12);
}

/// A lever without effect on the chosen channels (z with the thermal end gap switched off) gets no interval
/// and a warning, and is not reported as calibrated to a number that means something.
#[test]
fn a_lever_without_effect_is_flagged() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model");
    seated_model(&model, 0.5);
    let bench = tmp.path().join("bench");
    write_bench(&model, &Overlay::default(), &bench, 3);
    let text = std::fs::read_to_string(model.join("simulate.toml")).unwrap();
    std::fs::write(
        model.join("simulate.toml"),
        text.replace("end_gap_thermal = true", "end_gap_thermal = false"),
    )
    .unwrap();
    let options = CalibrateOptions {
        params: vec!["z".into()],
        ..CalibrateOptions::default()
    };
    let cal = calibrate(&bench, &model, None, &options, None).unwrap();
    assert!(!cal.levers[0].std_err.is_finite(), "{:?}", cal.levers[0]);
    assert!(
        cal.warnings.iter().any(|w| w.contains("do not depend on it")),
        "{:?}",
        cal.warnings
    );
}

/// Bad requests and bad bench folders: exit code 2, a message naming the problem, nothing written.
#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model");
    seated_model(&model, 0.5);
    let bench = tmp.path().join("bench");
    write_bench(&model, &Overlay::default(), &bench, 5);
    let run = |args: &[&str]| {
        let out = tmp.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_topo"))
            .arg("calibrate")
            .args(["--config", model.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(!out.join("calibration").exists(), "{args:?} wrote output");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let b = bench.to_str().unwrap();
    let e = run(&["--bench", b, "--params", "nonsense"]);
    assert!(e.contains("no lever \"nonsense\"") && e.contains("psi_gap_top"), "{e}");
    let e = run(&["--bench", b, "--params", "z", "--objectives", "friction"]);
    assert!(e.contains("friction") && e.contains("friction.csv"), "{e}");
    let e = run(&["--bench", b, "--objectives", "e3"]);
    assert!(e.contains("e3"), "{e}");
    // a NaN in the 2nd-land pressure: the bench reader names file and row
    let p2 = std::fs::read_to_string(bench.join("p2ndland.csv")).unwrap();
    let mut lines: Vec<String> = p2.lines().map(String::from).collect();
    lines[10] = "1,-355.5,NaN".into();
    std::fs::write(bench.join("p2ndland.csv"), lines.join("\n")).unwrap();
    let e = run(&["--bench", b, "--params", "z"]);
    assert!(e.contains("p2ndland.csv"), "{e}");
}
