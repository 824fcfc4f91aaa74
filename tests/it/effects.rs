//! The gas-path effects of the effect library (issue 16 §1): bore distortion (a leak in parallel with a
//! compression ring, its area growing with load) and reverse blow-by (a one-way path 2nd land → top land).
//! References independent of the code: the isentropic nozzle from the energy equation (thesis 2.20 in
//! another algebra), conservation of mass, the bits of the network without the effects.
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use topo::bench_data::BenchData;
use topo::calibrate::evaluate::bench_cases;
use topo::calibrate::levers;
use topo::physics::cylinder::{CylinderPressure, Wiebe, WiebeParams};
use topo::physics::gas::ring_pack::{LAND_2, LAND_3, TOP_LAND};
use topo::physics::gas::{
    normal_litres_per_minute, FixedOrifice, GasNetwork, GasProperties, LeakPaths, OrificeKind, RingPackGas,
    RingPackGeometry, RingPackInputs,
};
use topo::physics::ring_pack::run_gas_only;
use topo::pipeline::simulate::config::{ModelConfig, MODEL_FILES};
use topo::pipeline::simulate::overlay::Overlay;
use topo::pipeline::simulate::{build_model, cylinder_model};

const R: f64 = 287.0;
const KAPPA: f64 = 1.33;
const MM2: f64 = 1e-6;

/// Isentropic nozzle from the energy equation (not the ψ form of the code): expansion from rest (p_u, T_u)
/// to p_t = max(p_d, p*), T_t = T_u (p_t/p_u)^((κ−1)/κ), v = sqrt(2 c_p (T_u − T_t)), ṁ = C_d A ρ_t v.
fn nozzle(cd_a: f64, pu: f64, tu: f64, pd: f64) -> f64 {
    let r_star = (2.0 / (KAPPA + 1.0)).powf(KAPPA / (KAPPA - 1.0));
    let pt = pd.max(pu * r_star);
    let tt = tu * (pt / pu).powf((KAPPA - 1.0) / KAPPA);
    let cp = KAPPA * R / (KAPPA - 1.0);
    cd_a * pt / (R * tt) * (2.0 * cp * (tu - tt)).sqrt()
}

/// Signed nozzle flow a → b (upstream = the higher pressure).
fn signed_nozzle(cd_a: f64, pa: f64, ta: f64, pb: f64, tb: f64) -> f64 {
    if pa >= pb {
        nozzle(cd_a, pa, ta, pb)
    } else {
        -nozzle(cd_a, pb, tb, pa)
    }
}

fn gas() -> GasProperties {
    GasProperties {
        kappa: KAPPA,
        gas_constant: R,
    }
}

fn twin_dev() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench/twin-dev/model")
}

/// The model files of `from` in a temp dir with `extra` (TOML lines) at the top of simulate.toml's
/// `[effects]`, in place of the file's `bore_distortion` and `reverse_blowby` lines.
fn with_effects(from: &Path, extra: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for f in MODEL_FILES {
        let mut text = std::fs::read_to_string(from.join(f)).unwrap();
        if f == "simulate.toml" {
            // the file's own switches of these effects (`= false`) give way to `extra`'s
            let mut kept: Vec<&str> = text
                .lines()
                .filter(|l| !(l.starts_with("bore_distortion =") || l.starts_with("reverse_blowby =")))
                .collect();
            let at = kept.iter().position(|l| *l == "[effects]").unwrap() + 1;
            kept.insert(at, extra);
            text = kept.join("\n") + "\n";
        }
        std::fs::write(dir.path().join(f), text).unwrap();
    }
    let p = dir.path().to_path_buf();
    (dir, p)
}

/// The default pack's geometry with these effect paths.
fn geometry(leaks: LeakPaths) -> RingPackGeometry {
    RingPackGeometry {
        leaks,
        ..RingPackGeometry::default()
    }
}

/// All three paths: 0.4 mm² at the top ring (ψ 0.7), 0.2 mm² at the 2nd ring (ψ 0.6), reverse 0.5 mm² (ψ 0.8).
fn all_paths() -> LeakPaths {
    LeakPaths {
        bore_distortion: [
            Some(FixedOrifice {
                area: 0.4 * MM2,
                psi: 0.7,
            }),
            Some(FixedOrifice {
                area: 0.2 * MM2,
                psi: 0.6,
            }),
        ],
        reverse_blowby: Some(FixedOrifice {
            area: 0.5 * MM2,
            psi: 0.8,
        }),
    }
}

#[test]
fn one_way_orifice_passes_the_isentropic_flow_forward_and_nothing_back() {
    // two fixed-pressure chambers: forward the closed form, backward nothing
    for (pa, pb) in [(8e5, 5e5), (30e5, 5e5), (5e5, 8e5), (5e5, 30e5), (5e5, 5e5)] {
        let mut net = GasNetwork::new(gas()).unwrap();
        let a = net.add_boundary("a", pa, 450.0).unwrap();
        let b = net.add_boundary("b", pb, 400.0).unwrap();
        let o = net.add_one_way_orifice("valve", a, b, 0.8, 0.5 * MM2).unwrap();
        let back = net.add_orifice("two-way", b, a, 0.8, 0.5 * MM2).unwrap();
        assert_eq!(net.orifice_kind(o), Some(OrificeKind::OneWay));
        assert_eq!(net.orifice_kind(back), Some(OrificeKind::TwoWay));
        net.step(1e-5).unwrap();
        let expect = if pa > pb {
            nozzle(0.8 * 0.5 * MM2, pa, 450.0, pb)
        } else {
            0.0
        };
        // same physics, other algebra: round-off of the powers
        assert!(
            (net.flow(o) - expect).abs() <= 1e-9 * expect.abs(),
            "({pa}, {pb}): {} vs {expect}",
            net.flow(o)
        );
        // the two-way orifice carries the signed flow either way
        let two_way = signed_nozzle(0.8 * 0.5 * MM2, pb, 400.0, pa, 450.0);
        assert!(
            (net.flow(back) - two_way).abs() <= 1e-9 * two_way.abs(),
            "{} vs {two_way}",
            net.flow(back)
        );
    }
    // a chamber filled through a check valve keeps its gas when the supply falls below it (Newton through the
    // valve's kink: the chamber is an unknown)
    let mut net = GasNetwork::new(gas()).unwrap();
    let hi = net.add_boundary("supply", 20e5, 450.0).unwrap();
    let c = net.add_chamber("c", 2e-6, 1e5, 450.0).unwrap();
    let lo = net.add_boundary("sink", 1e5, 450.0).unwrap();
    let v = net.add_one_way_orifice("valve", hi, c, 0.8, 0.5 * MM2).unwrap();
    let leak = net.add_orifice("leak", c, lo, 0.65, 0.01 * MM2).unwrap();
    // filling takes ~20 ms (choked, ~1.4 g/s into 31 mg)
    for _ in 0..400 {
        net.step(1e-4).unwrap();
    }
    let p_filled = net.pressure(c);
    assert!(p_filled > 15e5, "{p_filled}");
    net.set_boundary(hi, 2e5, 450.0).unwrap();
    let m0 = net.total_mass();
    let mut out = 0.0;
    for _ in 0..50 {
        net.step(1e-5).unwrap();
        assert_eq!(net.flow(v), 0.0, "the valve passed {} kg/s back", net.flow(v));
        assert!(
            net.last_iterations() <= 8,
            "{} Newton iterations",
            net.last_iterations()
        );
        out += 1e-5 * net.flow(leak);
    }
    // only the small leak empties it: mass change = what left through the leak
    assert!(((m0 - net.total_mass()) - out).abs() < 1e-12 * m0);
    assert!(net.pressure(c) > 0.9 * p_filled);
}

#[test]
fn network_without_the_effects_is_the_figure_2_4_network_bit_for_bit() {
    // LeakPaths::default() is no path at all: the same eleven orifices, the same bits over a cycle
    let cyl = Wiebe::new(WiebeParams::default()).unwrap();
    let base = RingPackGeometry::default();
    let off = geometry(LeakPaths::default());
    assert_eq!(base, off);
    let mut inp = RingPackInputs::nominal(&base, cyl.pressure(-PI), 340.0, 1.013e5, 360.0);
    let mut a = RingPackGas::new(base, gas(), &inp).unwrap();
    let mut b = RingPackGas::new(geometry(all_paths()), gas(), &inp).unwrap();
    assert_eq!(a.network().n_orifices(), 11);
    assert_eq!(b.network().n_orifices(), 14);
    let dphi = 1f64.to_radians();
    let dt = dphi / (1600.0 * PI / 30.0);
    let mut differ = 0;
    for i in 0..720 {
        let phi = -PI + (i + 1) as f64 * dphi;
        inp.p_cylinder = cyl.pressure(phi);
        inp.t_cylinder = cyl.temperature(phi);
        let sa = a.step(dt, &inp).unwrap();
        let sb = b.step(dt, &inp).unwrap();
        assert_eq!((sa.bore_distortion_flow, sa.reverse_blowby_flow), ([0.0; 2], 0.0));
        differ += usize::from(sa.pressures[LAND_2] != sb.pressures[LAND_2]);
    }
    // and the paths do act when present
    assert!(differ > 600, "{differ} of 720 steps differ");
}

#[test]
fn gas_network_conserves_mass_with_the_effect_paths_open() {
    let cyl = Wiebe::new(WiebeParams::default()).unwrap();
    let geom = geometry(all_paths());
    let mut inp = RingPackInputs::nominal(&geom, cyl.pressure(-PI), 340.0, 1.013e5, 360.0);
    let mut pack = RingPackGas::new(geom, gas(), &inp).unwrap();
    let mut plain = RingPackGas::new(RingPackGeometry::default(), gas(), &inp).unwrap();
    let dphi = 0.25f64.to_radians();
    let dt = dphi / (1600.0 * PI / 30.0);
    let n = (4.0 * PI / dphi).round() as usize;
    let (mut crown, mut blow_by, mut reverse, mut reverse_steps) = (0.0, 0.0, 0.0, 0);
    let (mut newton, mut newton_plain) = (0, 0);
    let m0 = pack.network().total_mass();
    for cycle in 0..3 {
        for i in 0..n {
            let phi = -PI + (i + 1) as f64 * dphi;
            inp.p_cylinder = cyl.pressure(phi);
            inp.t_cylinder = cyl.temperature(phi);
            let s = pack.step(dt, &inp).unwrap();
            newton += s.newton_iterations;
            newton_plain += plain.step(dt, &inp).unwrap().newton_iterations;
            crown += s.crown_flow * dt;
            blow_by += s.blow_by * dt;
            assert!(s.reverse_blowby_flow >= 0.0);
            if cycle == 2 && s.reverse_blowby_flow > 0.0 {
                reverse += s.reverse_blowby_flow * dt;
                reverse_steps += 1;
            }
        }
    }
    // boundary flows × dt are the whole change of the stored mass
    let stored = pack.network().total_mass() - m0;
    let imbalance = (crown - blow_by - stored).abs() / crown.abs();
    assert!(
        imbalance < 1e-10,
        "crown {crown:e} blow-by {blow_by:e} stored {stored:e}: {imbalance:e}"
    );
    // the one-way path opened for part of the cycle (expansion, when the top land empties into the cylinder)
    assert!(
        reverse > 0.0 && reverse_steps > 50 && reverse_steps < n - 50,
        "{reverse_steps} steps, {reverse:e} kg"
    );
    // a consistent Jacobian through the valve's kink: Newton works about as hard as on the plain network (the
    // paths cost ~2 % more iterations; the shut valve's Jacobian left at the open branch's cost 19 %)
    let ratio = newton as f64 / newton_plain as f64;
    eprintln!(
        "effects on: imbalance {imbalance:.1e}; reverse blow-by {reverse:.3e} kg/cycle over {reverse_steps} of {n} \
         steps; Newton iterations {newton} vs {newton_plain} without the paths"
    );
    assert!(ratio < 1.1, "Newton iterations {newton} vs {newton_plain}");
}

/// Steady state at a constant cylinder pressure (the chambers then hold fixed pressures): each path's flow is
/// the closed form at its chambers' pressures with its area and ψ, upstream temperature; the one-way path
/// carries the closed form when the 2nd land is higher and nothing when the top land is.
#[test]
fn effect_paths_carry_the_closed_form_flow_at_steady_state() {
    let leaks = all_paths();
    let geom = geometry(leaks);
    let t_land = [480.0, 430.0, 400.0];
    let run = |p_cyl: f64, p_crankcase: f64| {
        let mut inp = RingPackInputs::nominal(&geom, p_cyl, 480.0, p_crankcase, 360.0);
        inp.t_land = t_land;
        inp.t_groove = t_land;
        let mut pack = RingPackGas::new(geom, gas(), &inp).unwrap();
        let mut s = pack.step(1e-4, &inp).unwrap();
        for _ in 0..4000 {
            s = pack.step(1e-3, &inp).unwrap();
        }
        s
    };
    // cylinder above the pack: the gas flows down, the top land above the 2nd land
    let s = run(40e5, 1.0e5);
    let p = s.pressures;
    assert!(p[TOP_LAND] > p[LAND_2] && p[LAND_2] > p[LAND_3]);
    let bd = leaks.bore_distortion;
    for (i, (up, down)) in [(TOP_LAND, LAND_2), (LAND_2, LAND_3)].into_iter().enumerate() {
        let o = bd[i].unwrap();
        let expect = nozzle(o.psi * o.area, p[up], t_land[i], p[down]);
        let got = s.bore_distortion_flow[i];
        // Newton's tolerance (1e-10 of the largest pressure) over the Δp across the path, plus the powers' round-off
        assert!(
            (got - expect).abs() < 1e-7 * expect,
            "ring {}: {got:e} vs {expect:e}",
            i + 1
        );
    }
    assert_eq!(s.reverse_blowby_flow, 0.0, "top land higher: the one-way path is shut");
    // steady: what the crown lets in passes the top ring (gap, lower flank, the leak) and leaves as blow-by
    let through_top = s.end_gap_flow[0] + s.lower_flank_flow[0] + s.bore_distortion_flow[0];
    assert!((through_top - s.crown_flow).abs() < 1e-6 * s.crown_flow);
    assert!((s.blow_by - s.crown_flow).abs() < 1e-6 * s.crown_flow);
    // crankcase above the cylinder (a reverse gradient through the whole pack): the 2nd land above the top
    // land, the one-way path conducts its closed form
    let s = run(1.0e5, 6e5);
    let p = s.pressures;
    assert!(p[LAND_2] > p[TOP_LAND], "{p:?}");
    let o = leaks.reverse_blowby.unwrap();
    let expect = nozzle(o.psi * o.area, p[LAND_2], t_land[1], p[TOP_LAND]);
    assert!(
        (s.reverse_blowby_flow - expect).abs() < 1e-7 * expect,
        "{:e} vs {expect:e}",
        s.reverse_blowby_flow
    );
    // the two-way leak now runs upward (negative, land below → land above)
    let o = bd[0].unwrap();
    let expect = signed_nozzle(o.psi * o.area, p[TOP_LAND], t_land[0], p[LAND_2], t_land[1]);
    assert!(expect < 0.0 && (s.bore_distortion_flow[0] - expect).abs() < 1e-7 * expect.abs());
}

#[test]
fn effect_keys_reach_the_network_at_the_load_point_and_bad_values_name_file_and_key() {
    let (_d, dir) = with_effects(
        &twin_dev(),
        "bore_distortion = { leak_area = \"0.2 mm2\", leak_area_per_load = \"0.3 mm2\", psi = 0.7, second_leak_area = \"0.1 mm2\" }\n\
         reverse_blowby = { area = \"0.5 mm2\", psi = 0.8 }",
    );
    let cfg = ModelConfig::load(&dir).unwrap();
    for (k, load) in [(0, 0.25), (3, 1.0), (7, 1.1)] {
        let lp = &cfg.load_map[k];
        assert!((lp.load - load).abs() < 1e-12);
        let m = build_model(&cfg, lp, 0.3e-6).unwrap();
        let cyl = cylinder_model(&cfg, lp).unwrap();
        let g = m.gas_network(cyl.as_ref(), -PI).unwrap();
        let net = g.network();
        let o = |name: &str| {
            let id = net.orifice_by_name(name).unwrap_or_else(|| panic!("no {name}"));
            (
                net.area(id),
                net.discharge_coefficient(id),
                net.orifice_kind(id).unwrap(),
            )
        };
        let (a, psi, kind) = o("bore distortion 1");
        assert!((a - (0.2 + 0.3 * load) * MM2).abs() < 1e-18, "LP {}: {a:e}", k + 1);
        assert_eq!((psi, kind), (0.7, OrificeKind::TwoWay));
        let (a, psi, _) = o("bore distortion 2");
        assert!((a - 0.1 * MM2).abs() < 1e-18);
        assert_eq!(psi, 0.65, "second_psi absent: the default ψ");
        let (a, psi, kind) = o("reverse blowby");
        assert!((a - 0.5 * MM2).abs() < 1e-18);
        assert_eq!((psi, kind), (0.8, OrificeKind::OneWay));
    }
    // absent or false: off, no orifice
    for extra in ["", "bore_distortion = false\nreverse_blowby = false"] {
        let (_d, dir) = with_effects(&twin_dev(), extra);
        let cfg = ModelConfig::load(&dir).unwrap();
        assert_eq!(cfg.settings.effects.bore_distortion, None);
        assert_eq!(cfg.settings.effects.reverse_blowby, None);
        let m = build_model(&cfg, &cfg.load_map[0], 0.3e-6).unwrap();
        assert_eq!(m.gas_geometry.leaks, LeakPaths::default());
    }
    // bad values: a ConfigError naming the file and the key
    for (extra, key, what) in [
        (
            "bore_distortion = { leak_area = \"-0.1 mm2\" }",
            "effects.bore_distortion.leak_area",
            "outside",
        ),
        (
            "bore_distortion = { leak_area_per_load = \"-1 mm2\" }",
            "effects.bore_distortion.leak_area_per_load",
            "outside",
        ),
        (
            "bore_distortion = { psi = 1.2 }",
            "effects.bore_distortion.psi",
            "(0, 1]",
        ),
        (
            "bore_distortion = { second_psi = 0 }",
            "effects.bore_distortion.second_psi",
            "(0, 1]",
        ),
        (
            "bore_distortion = { leak_area = \"0.2 bar\" }",
            "effects.bore_distortion.leak_area",
            "Area",
        ),
        (
            "bore_distortion = { leak = \"0.2 mm2\" }",
            "effects.bore_distortion.leak",
            "unknown key",
        ),
        ("bore_distortion = true", "effects.bore_distortion", "table"),
        (
            "reverse_blowby = { area = \"-0.5 mm2\" }",
            "effects.reverse_blowby.area",
            "outside",
        ),
        (
            "reverse_blowby = { area = \"0.5 mm2\", psi = 1.5 }",
            "effects.reverse_blowby.psi",
            "(0, 1]",
        ),
        (
            "reverse_blowby = 3",
            "effects.reverse_blowby",
            "neither false nor a table",
        ),
    ] {
        let (_d, dir) = with_effects(&twin_dev(), extra);
        let e = ModelConfig::load(&dir).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("simulate.toml") && msg.contains(key) && msg.contains(what),
            "{extra}: {msg}"
        );
    }
}

#[test]
fn effect_levers_switch_their_effect_on_through_an_overlay() {
    let cfg = ModelConfig::load(&twin_dev()).unwrap();
    let rings: Vec<String> = cfg.rings.iter().map(|r| r.name.clone()).collect();
    let lib = levers::library(&rings);
    let names = [
        "bore_leak_area",
        "bore_leak_area_per_load",
        "bore_psi",
        "bore_leak_area_second",
        "bore_leak_area_per_load_second",
        "bore_psi_second",
        "reverse_blowby_area",
        "reverse_blowby_psi",
    ];
    let chosen = levers::select(&lib, &names.map(String::from)).unwrap();
    for l in &chosen {
        let (lo, hi) = if l.name.contains("psi") {
            (0.2, 1.0)
        } else {
            (0.0, 5e-6)
        };
        assert_eq!((l.lower, l.upper), (lo, hi), "{}", l.name);
        // absent from the files: off, the lever reads as its default
        assert_eq!(l.current(&twin_dev(), None).unwrap(), l.default, "{}", l.name);
    }
    assert_eq!(cfg.settings.effects.bore_distortion, None);
    // one lever through an overlay: its table appears and the effect is on, the other keys at their defaults
    let values = [0.3 * MM2, 0.6 * MM2, 0.7, 0.1 * MM2, 0.0, 0.5, 0.4 * MM2, 0.9];
    for (l, &v) in chosen.iter().zip(&values) {
        let mut o = Overlay::default();
        l.set(&mut o, v);
        let c = ModelConfig::load_with(&twin_dev(), Some(&o)).unwrap();
        let fx = c.settings.effects;
        let back = l.current(&twin_dev(), Some(&o)).unwrap();
        assert!(
            (back - v).abs() <= 1e-12 * v.abs().max(1e-12),
            "{}: {back} vs {v}",
            l.name
        );
        if l.name.starts_with("bore") {
            let b = fx
                .bore_distortion
                .unwrap_or_else(|| panic!("{} did not switch bore_distortion on", l.name));
            assert_eq!(fx.reverse_blowby, None);
            assert_eq!(b.second.is_some(), l.name.ends_with("second"), "{}", l.name);
        } else {
            assert!(
                fx.reverse_blowby.is_some() && fx.bore_distortion.is_none(),
                "{}",
                l.name
            );
        }
    }
    // all at once, and over a file that says `false`
    let (_d, dir) = with_effects(&twin_dev(), "bore_distortion = false\nreverse_blowby = false");
    let mut o = Overlay::default();
    for (l, &v) in chosen.iter().zip(&values) {
        l.set(&mut o, v);
    }
    let c = ModelConfig::load_with(&dir, Some(&o)).unwrap();
    let b = c.settings.effects.bore_distortion.unwrap();
    let close = |a: f64, b: f64| assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-9), "{a} vs {b}");
    close(b.top.area, 0.3 * MM2);
    close(b.top.area_per_load, 0.6 * MM2);
    close(b.top.psi, 0.7);
    let s = b.second.unwrap();
    close(s.area, 0.1 * MM2);
    close(s.psi, 0.5);
    let r = c.settings.effects.reverse_blowby.unwrap();
    close(r.area, 0.4 * MM2);
    close(r.psi, 0.9);
}

/// The fast gas model `run_gas_only` (what calibrate evaluates) sees bore distortion: driven by the twin-dev
/// bench's measured cylinder pressure, blow-by rises and the 2nd-land pressure moves more at full load than
/// at 25 % load.
#[test]
fn gas_only_cycle_with_bore_distortion_raises_blow_by_more_at_full_load() {
    let (_d, on_dir) = with_effects(
        &twin_dev(),
        "bore_distortion = { leak_area = \"0.1 mm2\", leak_area_per_load = \"0.3 mm2\" }",
    );
    let off = ModelConfig::load(&twin_dev()).unwrap();
    let on = ModelConfig::load(&on_dir).unwrap();
    let bench = BenchData::read(&twin_dev().join("../D01")).unwrap();
    let cases = bench_cases(&bench, &off).unwrap();
    let mut rows = Vec::new();
    for k in [1usize, 4, 8] {
        let case = cases.iter().find(|c| c.load_point.index == k).unwrap();
        let cycle = |cfg: &ModelConfig| {
            let mut m = build_model(cfg, &case.load_point, 0.3e-6).unwrap();
            m.step = 1f64.to_radians();
            let c = run_gas_only(&m, &case.cylinder, None, 60, 1e-6).unwrap();
            assert!(c.change < 1e-6, "LP {k}: not periodic ({:e})", c.change);
            c
        };
        let (a, b) = (cycle(&off), cycle(&on));
        let l_min = |kg_s: f64| normal_litres_per_minute(kg_s, &GasProperties::default());
        let bb = (l_min(a.blow_by), l_min(b.blow_by));
        let peak = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        let p2 = (peak(&a.second_land), peak(&b.second_land));
        // the cycle's largest change of the 2nd-land trace
        let dp2 = a
            .second_land
            .iter()
            .zip(&b.second_land)
            .map(|(x, y)| (y - x).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "LP {k} (load {:.0} %): blow-by {:.3} -> {:.3} l/min (+{:.1} %), 2nd-land peak {:.3} -> {:.3} bar, \
             largest 2nd-land change {:.3} bar",
            100.0 * case.load_point.load,
            bb.0,
            bb.1,
            100.0 * (bb.1 / bb.0 - 1.0),
            p2.0 / 1e5,
            p2.1 / 1e5,
            dp2 / 1e5
        );
        assert!(bb.1 > bb.0, "LP {k}: blow-by {bb:?}");
        rows.push((case.load_point.load, bb.1 - bb.0, dp2));
    }
    let (low, full) = (rows[0], rows[1]);
    assert!(low.0 < 0.3 && (full.0 - 1.0).abs() < 1e-9);
    assert!(full.1 > low.1, "blow-by rise at full load {} vs 25 % {}", full.1, low.1);
    assert!(
        full.2 > low.2,
        "2nd-land change at full load {} vs 25 % {}",
        full.2,
        low.2
    );
}
