//! The calibration levers as values of the model files (issue 15 §2): the twin-dev engine's data sheet
//! reaches the gas network, ψ acts as thesis 2.20 says, the end-gap thermal laws against their closed form,
//! the per-point temperatures, the friction levers, and bad values name their file and key.
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use topo::characterise::contact::GreenwoodTripp;
use topo::physics::contact::ScaledContact;
use topo::physics::gas::{GasNetwork, GasProperties, RingPackGas};
use topo::physics::ring_pack::{AxialModel, EndGapModel, RingPackModel};
use topo::physics::ContactCurve;
use topo::pipeline::simulate::config::{ModelConfig, MODEL_FILES};
use topo::pipeline::simulate::{build_model, cylinder_model};

fn pipelines() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines")
}

fn twin_dev() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench/twin-dev/model")
}

/// Copy the model files of `from` into a temp dir, applying each (file, needle, replacement) once.
fn edited(from: &Path, edits: &[(&str, &str, &str)]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for f in MODEL_FILES {
        let mut text = std::fs::read_to_string(from.join(f)).unwrap();
        for (file, needle, replacement) in edits {
            if *file == f {
                assert!(text.contains(needle), "{needle:?} not in {f}");
                text = text.replacen(needle, replacement, 1);
            }
        }
        std::fs::write(dir.path().join(f), text).unwrap();
    }
    let p = dir.path().to_path_buf();
    (dir, p)
}

fn error_of(dir: &Path) -> String {
    ModelConfig::load(dir).unwrap_err().to_string()
}

/// The gas network of load point `lp` (1-based) as a run starts it (at −180 deg, rings seated).
fn network(cfg: &ModelConfig, lp: usize) -> (RingPackModel, RingPackGas) {
    let m = build_model(cfg, &cfg.load_map[lp - 1], 0.3e-6).unwrap();
    let cyl = cylinder_model(cfg, &cfg.load_map[lp - 1]).unwrap();
    let gas = m.gas_network(cyl.as_ref(), -PI).unwrap();
    (m, gas)
}

fn orifice(g: &RingPackGas, name: &str) -> (f64, f64) {
    let net = g.network();
    let id = net.orifice_by_name(name).unwrap_or_else(|| panic!("no orifice {name}"));
    (net.area(id), net.discharge_coefficient(id))
}

fn chamber(g: &RingPackGas, name: &str) -> (f64, f64) {
    let net = g.network();
    let id = net.chamber_by_name(name).unwrap_or_else(|| panic!("no chamber {name}"));
    (net.volume(id), net.temperature(id))
}

fn close(a: f64, b: f64, rel: f64, what: &str) {
    assert!((a - b).abs() <= rel * b.abs(), "{what}: {a:e} vs {b:e}");
}

/// The twin-dev model directory reads, and its network has the data sheet's (tests/fixtures/bench/twin-dev/
/// README.md) volumes, areas, ψ and gas temperatures, the per-point liner temperature and the baseline.
#[test]
fn twin_dev_model_carries_the_data_sheet_into_the_gas_network() {
    let cfg = ModelConfig::load(&twin_dev()).unwrap();
    assert_eq!(cfg.load_map.len(), 8);
    let points = [
        (1200, 25),
        (1200, 50),
        (1200, 75),
        (1200, 100),
        (1600, 50),
        (1600, 100),
        (1800, 75),
        (1800, 110),
    ];
    let cm3 = 1e-6;
    let mm2 = 1e-6;
    for (k, &(rpm, load)) in points.iter().enumerate() {
        let lp = &cfg.load_map[k];
        assert_eq!((lp.rpm().round() as i64, (lp.load * 100.0).round() as i64), (rpm, load));
        let (m, g) = network(&cfg, k + 1);
        // sheet: liner 130 + 30 load degC, uniform
        let t_liner = 273.15 + 130.0 + 30.0 * load as f64 / 100.0;
        close(m.liner_temperature.top, t_liner, 1e-12, "liner top");
        close(m.liner_temperature.bottom, t_liner, 1e-12, "liner bottom");
        // sheet volumes and fixed gas temperatures; the oil-ring groove (not on the sheet) at the 3rd land's
        for (name, v, t) in [
            ("top land", 3.0, 480.0),
            ("groove 1", 0.8, 470.0),
            ("2nd land", 3.5, 430.0),
            ("groove 2", 0.6, 420.0),
            ("3rd land", 5.0, 400.0),
        ] {
            let (vol, temp) = chamber(&g, name);
            close(vol, v * cm3, 1e-12, name);
            close(temp, t, 1e-12, name);
        }
        assert_eq!(chamber(&g, "groove 3").1, 400.0);
        // gas enters from the cylinder at 480 K; crankcase 360 K
        assert_eq!(chamber(&g, "combustion").1, 480.0);
        assert_eq!(chamber(&g, "crankcase").1, 360.0);
        // end gaps at cold size: 0.50 x 1.30 and 0.65 x 0.40 mm, Cd 0.65; oil ring to the crankcase 2.2 mm2
        for (name, area, psi) in [("gap 1", 0.65, 0.65), ("gap 2", 0.26, 0.65), ("gap 3", 2.2, 0.65)] {
            let (a, c) = orifice(&g, name);
            close(a, area * mm2, 1e-12, name);
            assert_eq!(c, psi, "{name} psi");
        }
        // the oil ring's whole path is the fixed one: the groove drain holes are closed
        assert_eq!(orifice(&g, "oil drain").0, 0.0);
        // crevice inlet pi D 0.5 mm, Cd 0.80
        let (a, c) = orifice(&g, "crown");
        close(a, PI * 0.130 * 0.5e-3, 1e-6, "crown area");
        assert_eq!(c, 0.80);
        // flanks Cd 0.70; seated (lift 0): the upper flank open over the side clearance, the lower one
        // leaking through 0.05 um; flank circumference pi (D - radial width), radial width 4.0 mm
        for (ring, clearance) in [(1, 70e-6), (2, 60e-6)] {
            let len = PI * (0.130 - 4.0e-3);
            let (au, cu) = orifice(&g, &format!("upper flank {ring}"));
            let (al, cl) = orifice(&g, &format!("lower flank {ring}"));
            close(au, len * (0.05e-6 + clearance), 1e-12, "upper flank area");
            close(al, len * 0.05e-6, 1e-12, "lower flank area");
            assert_eq!((cu, cl), (0.70, 0.70));
        }
        // baseline: rings seated, cold end gaps
        assert!(m.rings.iter().all(|r| matches!(r.axial, AxialModel::Rigid(_))));
        assert!(matches!(m.rings[0].end_gap, EndGapModel::Fixed(g) if (g - 0.5e-3).abs() < 1e-15));
        assert_eq!(m.boundary_friction, 0.10);
    }
    let m = build_model(&cfg, &cfg.load_map[0], 0.3e-6).unwrap();
    // 250 N total radial load: 2 F_t / D per unit circumference over pi D
    close(m.rings[0].elastic * PI * 0.130, 250.0, 1e-4, "top-ring radial load");
    // sheet's Vogel fit at 100 degC, by hand: 0.1645e-3 exp(836.5 / 195) = 12.0 mPa s
    close(
        m.lubricant.mu_vogel(373.15),
        0.1645e-3 * (836.5f64 / 195.0).exp(),
        1e-12,
        "Vogel",
    );
    close(m.lubricant.mu_vogel(373.15), 12.0e-3, 5e-3, "12 mPa s at 100 degC");
}

/// Choked isentropic mass flow in the closed form ṁ = ψ A p_u sqrt(κ/(R T_u)) (2/(κ+1))^((κ+1)/(2(κ−1)))
/// (thesis 2.20 at the critical ratio, written out by hand).
fn choked(psi_a: f64, pu: f64, tu: f64, gas: &GasProperties) -> f64 {
    let k = gas.kappa;
    psi_a * pu * (k / (gas.gas_constant * tu)).sqrt() * (2.0 / (k + 1.0)).powf((k + 1.0) / (2.0 * (k - 1.0)))
}

/// ψ_end_gap of the top ring from ringpack.toml is the ψ of the network's `gap 1` orifice: on a steady
/// two-chamber case with that orifice (60 bar → 1 bar, choked) the flow is the closed form, and doubling ψ
/// doubles it.
#[test]
fn end_gap_psi_from_the_file_scales_the_choked_flow_linearly() {
    let needle = "psi_end_gap = 0.65             # sheet (Cd)";
    let flow = |psi: f64| {
        let (_d, dir) = edited(
            &twin_dev(),
            &[("ringpack.toml", needle, &format!("psi_end_gap = {psi}"))],
        );
        let cfg = ModelConfig::load(&dir).unwrap();
        let (m, g) = network(&cfg, 6);
        let (area, cd) = orifice(&g, "gap 1");
        assert_eq!(cd, psi);
        let mut net = GasNetwork::new(m.gas).unwrap();
        let up = net.add_boundary("above", 60e5, 480.0).unwrap();
        let down = net.add_boundary("below", 1e5, 430.0).unwrap();
        let o = net.add_orifice("gap", up, down, cd, area).unwrap();
        net.step(1e-5).unwrap();
        let exact = choked(psi * 0.65e-6, 60e5, 480.0, &m.gas);
        close(net.flow(o), exact, 1e-12, &format!("choked flow at psi {psi}"));
        net.flow(o)
    };
    let (f1, f2) = (flow(0.4), flow(0.8));
    close(f2, 2.0 * f1, 1e-14, "doubling psi doubles the choked flow");
}

/// Thermal end gap by hand (thesis 3.3 module doc of physics::gas::end_gap): linear expansion of the liner
/// and ring circumferences, g = π D (1 + α_l (T_l − T0)) − (π D − g0)(1 + α_r (T_r − T0)), T0 = 20 °C.
fn gap_by_hand(d: f64, g0: f64, a_l: f64, a_r: f64, t_l: f64, t_r: f64) -> f64 {
    let t0 = 293.15;
    PI * d * (1.0 + a_l * (t_l - t0)) - (PI * d - g0) * (1.0 + a_r * (t_r - t0))
}

/// Both ring-temperature laws against the closed form along the stroke, with the ring's and the liner's α
/// from the files; `cycle_constant` gives one gap over the cycle (the liner temperature averaged over the
/// ring's stroke, here by a 20 000-point midpoint rule), `local` breathes with the liner temperature.
#[test]
fn end_gap_laws_match_the_closed_form_and_cycle_constant_holds_one_gap() {
    let materials = [
        (
            "ringpack.toml",
            "name = \"top\"",
            "name = \"top\"\nthermal_expansion = 11.5e-6",
        ),
        (
            "engine.toml",
            "crankcase_pressure = \"1.0 bar\"",
            "crankcase_pressure = \"1.0 bar\"\nliner_thermal_expansion = 10.5e-6",
        ),
    ];
    for (law, z) in [("blend", 0.5), ("thesis", 0.8)] {
        for site in ["local", "cycle_constant"] {
            let effects =
                format!("ring_temperature_z = {z}\nring_temperature_law = \"{law}\"\nring_temperature = \"{site}\"");
            let mut edits = materials.to_vec();
            edits.push(("simulate.toml", "ring_temperature_z = 0.5", &effects));
            let (_d, dir) = edited(&pipelines(), &edits);
            let cfg = ModelConfig::load(&dir).unwrap();
            let e = &cfg.engine;
            for lp in [1usize, 5] {
                let point = &cfg.load_map[lp - 1];
                let m = build_model(&cfg, point, 0.4e-6).unwrap();
                // the engine's liner and groove temperatures less the part-load drop (engine.toml comment:
                // the full drop at 25 % load, linear in the load fraction)
                let drop = e.part_load_drop * ((1.0 - point.load) / 0.75).clamp(-0.2, 1.0);
                let (top, bottom) = (e.liner_top - drop, e.liner_bottom - drop);
                let profile = |s: f64| top + (bottom - top) * (s / e.stroke).clamp(0.0, 1.0);
                let mut gaps = Vec::new();
                for i in 0..3 {
                    let r = &cfg.rings[i];
                    let t_g = e.groove[i] - drop;
                    let alpha_r = if i == 0 { 11.5e-6 } else { 11e-6 };
                    let d = r.position + 0.5 * r.height - cfg.rings[0].position;
                    let n = 20_000;
                    let mean = (0..n)
                        .map(|k| profile(d + (k as f64 + 0.5) / n as f64 * e.stroke))
                        .sum::<f64>()
                        / n as f64;
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for k in 0..=40 {
                        let zp = e.stroke * k as f64 / 40.0;
                        let t_l = if site == "local" { profile(zp + d) } else { mean };
                        let t_r = if law == "blend" {
                            t_l + z * (t_g - t_l)
                        } else {
                            // thesis 3.3 in degC
                            z * (t_g - 273.15) + 273.15
                        };
                        let expect = gap_by_hand(e.bore, r.end_gap, 10.5e-6, alpha_r, t_l, t_r);
                        let got = m.end_gaps(zp)[i];
                        // the midpoint rule is exact for the linear parts, off by < 1e-8 K at the clamp's kink
                        assert!(
                            (got - expect).abs() < 1e-12,
                            "{law}/{site} LP{lp} ring {i} z {zp}: {got:e} vs {expect:e}"
                        );
                        lo = lo.min(got);
                        hi = hi.max(got);
                    }
                    gaps.push(hi - lo);
                }
                if site == "cycle_constant" {
                    assert!(
                        gaps.iter().all(|&g| g == 0.0),
                        "{law} LP{lp}: one gap per cycle, {gaps:?}"
                    );
                } else {
                    // the liner runs 70 K warmer at the top: the gap breathes by tens of um
                    assert!(
                        gaps.iter().all(|&g| g > 10e-6),
                        "{law} LP{lp}: local gap varies, {gaps:?}"
                    );
                }
            }
        }
    }
}

/// Per-point temperatures of loadmap.toml replace the engine's (and take no part-load drop); the ring
/// and gas temperatures follow them.
#[test]
fn load_point_temperatures_override_the_engine() {
    let needle = "[[point]]\nspeed = \"1200 rpm\"\nload = \"25 %\"";
    let point = format!("{needle}\ngroove = [\"200 degC\", \"170 degC\", \"140 degC\"]\nliner_top = \"150 degC\"");
    let (_d, dir) = edited(&pipelines(), &[("loadmap.toml", needle, &point)]);
    let cfg = ModelConfig::load(&dir).unwrap();
    let m = build_model(&cfg, &cfg.load_map[0], 0.4e-6).unwrap();
    for (i, t) in [200.0, 170.0, 140.0].iter().enumerate() {
        close(m.rings[i].groove_temperature, t + 273.15, 1e-12, "groove");
        close(m.gas_temperatures.groove[i], t + 273.15, 1e-12, "groove gas");
        close(m.gas_temperatures.land[i], t + 273.15, 1e-12, "land gas");
    }
    close(m.liner_temperature.top, 423.15, 1e-12, "liner top");
    // not overridden: engine.toml's 110 degC less the full 30 K drop at 25 % load
    close(m.liner_temperature.bottom, 273.15 + 110.0 - 30.0, 1e-12, "liner bottom");
    // the second point keeps the engine's
    let m2 = build_model(&cfg, &cfg.load_map[1], 0.4e-6).unwrap();
    close(
        m2.rings[0].groove_temperature,
        273.15 + 230.0 - 20.0,
        1e-12,
        "LP2 groove",
    );
}

/// `[friction]`: σ scaled for the film and the contact, the film viscosity factor; a scaled contact is
/// Greenwood–Tripp with the scaled σ (its summit statistics ηβσ and σ/β held).
#[test]
fn friction_levers_scale_sigma_and_viscosity() {
    let (_d, dir) = edited(
        &pipelines(),
        &[(
            "simulate.toml",
            "[wear]",
            "[friction]\nviscosity_factor = 0.8\nsigma_scale = 1.7\n\n[wear]",
        )],
    );
    let cfg = ModelConfig::load(&dir).unwrap();
    let m = build_model(&cfg, &cfg.load_map[4], 0.4e-6).unwrap();
    close(m.sigma, 0.68e-6, 1e-15, "sigma");
    assert_eq!(m.film_viscosity_factor, 0.8);
    let base = build_model(&ModelConfig::load(&pipelines()).unwrap(), &cfg.load_map[4], 0.4e-6).unwrap();
    assert_eq!((base.sigma, base.film_viscosity_factor), (0.4e-6, 1.0));
    let gt = GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).unwrap();
    let rough = GreenwoodTripp::new(0.05, 0.01, 0.68e-6, 82.6e9).unwrap();
    let scaled = ScaledContact::new(&gt, 1.7);
    for h in [0.5e-6, 1.0e-6, 2.0e-6] {
        close(scaled.pressure(h), rough.pressure(h), 1e-9, "scaled contact pressure");
        close(scaled.area_ratio(h), rough.area_ratio(h), 1e-9, "scaled contact area");
    }
}

/// Bad lever values: errors naming the file and the key (and the range or unit).
#[test]
fn bad_lever_values_name_file_and_key() {
    let top = "name = \"top\"";
    let lands = "third_land_clearance = \"0.35 mm\"";
    let cases: Vec<(&str, &str, String, Vec<&str>)> = vec![
        (
            "ringpack.toml",
            top,
            format!("{top}\npsi_end_gap = 1.5"),
            vec!["ring[0].psi_end_gap", "(0, 1]"],
        ),
        (
            "ringpack.toml",
            top,
            format!("{top}\npsi_upper_flank = \"high\""),
            vec!["ring[0].psi_upper_flank"],
        ),
        (
            "ringpack.toml",
            top,
            format!("{top}\npsi_lower_flank = 0"),
            vec!["ring[0].psi_lower_flank"],
        ),
        (
            "ringpack.toml",
            top,
            format!("{top}\nthermal_expansion = \"11e-6 1/K\""),
            vec!["ring[0].thermal_expansion"],
        ),
        (
            "ringpack.toml",
            top,
            format!("{top}\ngroove_volume = \"0.8 mm\""),
            vec!["ring[0].groove_volume", "Volume"],
        ),
        (
            "ringpack.toml",
            top,
            format!("{top}\nend_gap_channel_depth = \"-1 mm\""),
            vec!["ring[0].end_gap_channel_depth"],
        ),
        (
            "ringpack.toml",
            lands,
            format!("{lands}\ntop_land_volume = \"-1 cm3\""),
            vec!["lands.top_land_volume"],
        ),
        (
            "ringpack.toml",
            lands,
            format!("{lands}\n\n[gas]\ncrevice_area = \"2 mm\""),
            vec!["gas.crevice_area", "Area"],
        ),
        (
            "ringpack.toml",
            lands,
            format!("{lands}\n\n[gas]\ncrevice_psi = 1.2"),
            vec!["gas.crevice_psi"],
        ),
        (
            "ringpack.toml",
            lands,
            format!("{lands}\n\n[gas]\noil_ring_drain_psi = 0.6"),
            vec!["gas.oil_ring_drain_psi"],
        ),
        (
            "ringpack.toml",
            lands,
            format!("{lands}\n\n[gas]\nflank_leak_hieght = \"0.05 um\""),
            vec!["gas.flank_leak_hieght", "unknown key"],
        ),
        (
            "engine.toml",
            "crankcase_pressure = \"1.0 bar\"",
            "crankcase_pressure = \"1.0 bar\"\n\n[gas_temperatures]\ntop_land = \"480\"".into(),
            vec!["gas_temperatures.top_land", "Temperature"],
        ),
        (
            "engine.toml",
            "crankcase_pressure = \"1.0 bar\"",
            "crankcase_pressure = \"1.0 bar\"\nliner_thermal_expansion = 0.01".into(),
            vec!["temperatures.liner_thermal_expansion"],
        ),
        (
            "loadmap.toml",
            "load = \"25 %\"",
            "load = \"25 %\"\ngroove = [\"200 degC\"]".into(),
            vec!["loadmap.toml", "point[0].groove", "3 rings"],
        ),
        (
            "simulate.toml",
            "ring_temperature_z = 0.5",
            "ring_temperature_z = 0.5\nring_temperature_law = \"kelvin\"".into(),
            vec!["effects.ring_temperature_law"],
        ),
        (
            "simulate.toml",
            "ring_temperature_z = 0.5",
            "ring_temperature_z = 1.2".into(),
            vec!["effects.ring_temperature_z"],
        ),
        (
            "simulate.toml",
            "ring_temperature_z = 0.5",
            "ring_temperature_z = 0.5\nring_temperature = \"mean\"".into(),
            vec!["effects.ring_temperature"],
        ),
        (
            "simulate.toml",
            "[wear]",
            "[friction]\nviscosity_factor = 5.0\n\n[wear]".into(),
            vec!["friction.viscosity_factor"],
        ),
        (
            "simulate.toml",
            "[wear]",
            "[friction]\nsigma_scale = \"1.2 um\"\n\n[wear]".into(),
            vec!["friction.sigma_scale"],
        ),
        // thesis law: z = 1.5 puts the top ring at 300 degC at 25 % load, over 200 K above the liner's
        // bottom: pi D alpha dT ~ 1 mm closes its 0.55 mm gap
        (
            "simulate.toml",
            "ring_temperature_z = 0.5",
            "ring_temperature_z = 1.5\nring_temperature_law = \"thesis\"".into(),
            vec!["effects.ring_temperature_z", "closes the end gap", "\"top\""],
        ),
    ];
    for (file, needle, replacement, expect) in cases {
        let (_d, dir) = edited(&pipelines(), &[(file, needle, &replacement)]);
        let e = error_of(&dir);
        assert!(e.contains(file), "{replacement:?}: {e}");
        for x in expect {
            assert!(e.contains(x), "{replacement:?}: expected {x:?} in {e}");
        }
    }
}

/// The bundled files have none of the new keys: the levers take today's values (ψ 0.65 everywhere, gap
/// depth = land clearance above the ring, computed volumes, the drain holes, α 11e-6, blend law).
#[test]
fn bundled_model_keeps_todays_lever_values() {
    let cfg = ModelConfig::load(&pipelines()).unwrap();
    let (m, g) = network(&cfg, 5);
    let geo = &m.gas_geometry;
    for i in 0..3 {
        assert_eq!(
            (geo.psi_end_gap[i], geo.psi_upper_flank[i], geo.psi_lower_flank[i]),
            (0.65, 0.65, 0.65)
        );
        let c = [cfg.lands.top, cfg.lands.second, cfg.lands.third][i];
        assert_eq!(geo.end_gap_height[i], c);
        // the land annulus pi (D - c) c h, h from the ring positions of ringpack.toml
        let h = if i == 0 {
            cfg.rings[0].position
        } else {
            cfg.rings[i].position - cfg.rings[i - 1].position - cfg.rings[i - 1].height
        };
        let name = ["top land", "2nd land", "3rd land"][i];
        close(chamber(&g, name).0, PI * (0.13 - c) * c * h, 1e-12, name);
    }
    let (a, c) = orifice(&g, "oil drain");
    close(a, PI * 1e-6 * 4.0, 1e-12, "4 holes of 2 mm");
    assert_eq!(c, 0.65);
    let (a, _) = orifice(&g, "crown");
    close(a, PI * (0.13 - cfg.lands.top) * cfg.lands.top, 1e-12, "crown annulus");
    assert_eq!(geo.flank_leak_height, 0.02e-6);
    match m.rings[0].end_gap {
        EndGapModel::Thermal(t) => assert_eq!((t.alpha_ring, t.alpha_liner), (11e-6, 11e-6)),
        other => panic!("{other:?}"),
    }
    // no fixed inlet temperature: the cylinder's
    assert_eq!(m.gas_temperatures.inlet, None);
}

/// Each ring's three ψ go to their own orifices: the upper flank (land above ↔ groove), the lower flank
/// (groove ↔ land below), the end gap (land above → land below), thesis 3.4's three throttles per ring.
#[test]
fn each_psi_reaches_its_own_orifice() {
    let second = "name = \"second\"";
    let oil = "name = \"oil\"";
    let (_d, dir) = edited(
        &pipelines(),
        &[
            (
                "ringpack.toml",
                second,
                "name = \"second\"\npsi_upper_flank = 0.5\npsi_lower_flank = 0.3\npsi_end_gap = 0.9",
            ),
            (
                "ringpack.toml",
                oil,
                "name = \"oil\"\npsi_end_gap = 0.4\nend_gap_channel_depth = \"0.2 mm\"",
            ),
        ],
    );
    let cfg = ModelConfig::load(&dir).unwrap();
    let (m, g) = network(&cfg, 5);
    let net = g.network();
    let ends = |name: &str| {
        let id = net.orifice_by_name(name).unwrap();
        (orifice(&g, name).1, id)
    };
    assert_eq!(ends("upper flank 2").0, 0.5);
    assert_eq!(ends("lower flank 2").0, 0.3);
    assert_eq!(ends("gap 2").0, 0.9);
    assert_eq!(
        (ends("upper flank 1").0, ends("lower flank 1").0, ends("gap 1").0),
        (0.65, 0.65, 0.65)
    );
    assert_eq!(ends("gap 3").0, 0.4);
    // the oil ring's end gap with its given channel depth: running gap × 0.2 mm
    let z = m.crank.position(-PI);
    close(
        orifice(&g, "gap 3").0,
        m.end_gaps(z)[2] * 0.2e-3,
        1e-12,
        "oil-ring gap area",
    );
    // the upper flank of ring 2 opens between the 2nd land and groove 2 while the ring sits low
    let (area, _) = orifice(&g, "upper flank 2");
    close(
        area,
        PI * (0.13 - cfg.rings[1].radial_width) * (0.02e-6 + cfg.rings[1].groove_axial_clearance),
        1e-12,
        "open upper flank",
    );
}
