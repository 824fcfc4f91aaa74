//! Gas side of the ring pack: orifice flow, gas network, ring-pack network, cylinder pressure.
//! References are independent of the code: the energy equation of an isentropic nozzle, sonic-throat
//! conditions, analytic solutions of a chamber filling/emptying through a choked orifice, an independent RK4,
//! a bisection steady state, conservation of mass, step refinement, published critical ratios.
use crate::common::rel;
use std::f64::consts::PI;
use topo::physics::cylinder::{CylinderError, CylinderPressure, MeasuredTrace, TraceOptions, Wiebe, WiebeParams};
use topo::physics::gas::orifice::{IsentropicOrifice, REG_BAND};
use topo::physics::gas::ring_pack::{groove, LAND_2, LAND_3, TOP_LAND};
use topo::physics::gas::{
    normal_litres_per_minute, orifice_flow, GasNetwork, GasProperties, RingPackGas, RingPackGeometry, RingPackInputs,
};
use topo::physics::kinematics::SliderCrank;

const R: f64 = 287.0;

/// Isentropic nozzle from the energy equation (not the ψ form the code uses): the gas expands from rest
/// (p_u, T_u) to p_t = max(p_d, p*) at the throat, T_t = T_u (p_t/p_u)^((κ−1)/κ),
/// v = sqrt(2 c_p (T_u − T_t)), ṁ = C_d A ρ_t v.
fn nozzle(cd_a: f64, pu: f64, tu: f64, pd: f64, kappa: f64) -> f64 {
    let r_star = (2.0 / (kappa + 1.0)).powf(kappa / (kappa - 1.0));
    let pt = pd.max(pu * r_star);
    let tt = tu * (pt / pu).powf((kappa - 1.0) / kappa);
    let cp = kappa * R / (kappa - 1.0);
    let v = (2.0 * cp * (tu - tt)).sqrt();
    cd_a * pt / (R * tt) * v
}

fn gas(kappa: f64) -> GasProperties {
    GasProperties { kappa, gas_constant: R }
}

#[test]
fn orifice_unchoked_matches_energy_equation() {
    for kappa in [1.33, 1.4] {
        let g = gas(kappa);
        for r in [0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 0.999] {
            let (pu, tu) = (50e5, 600.0);
            let m = orifice_flow(2e-7, 0.7, pu, tu, r * pu, 400.0, &g);
            let exact = nozzle(0.7 * 2e-7, pu, tu, r * pu, kappa);
            // Same physics, different algebra: agreement to round-off of the powers (r = 0.999 loses
            // three digits in 1 − r).
            assert!(rel(m, exact) < 1e-9, "κ {kappa} r {r}: {m} vs {exact}");
        }
    }
}

#[test]
fn orifice_choked_matches_sonic_throat_and_critical_ratio() {
    // Published critical pressure ratios: κ = 1.4 → 0.5283 (every gas-dynamics table), κ = 1.3 → 0.5457.
    for (kappa, table) in [(1.4, 0.5283), (1.3, 0.5457)] {
        let o = IsentropicOrifice::new(&gas(kappa));
        assert!(
            (o.critical_ratio() - table).abs() < 6e-5,
            "κ {kappa}: {}",
            o.critical_ratio()
        );
    }
    let kappa = 1.33;
    let g = gas(kappa);
    let (pu, tu) = (150e5, 1800.0);
    // Sonic throat: ṁ = C_d A p* /(R T*) sqrt(κ R T*), T* = 2 T_u/(κ+1), p* = r* p_u.
    let r_star = IsentropicOrifice::new(&g).critical_ratio();
    let t_star = 2.0 * tu / (kappa + 1.0);
    let sonic = 0.65 * 1e-7 * r_star * pu / (R * t_star) * (kappa * R * t_star).sqrt();
    for r in [0.01, 0.1, 0.3, 0.5, r_star] {
        let m = orifice_flow(1e-7, 0.65, pu, tu, r * pu, 500.0, &g);
        assert!(rel(m, sonic) < 1e-12, "r {r}: {m} vs {sonic}");
    }
    // Continuous at r* and maximal there.
    let just_above = orifice_flow(1e-7, 0.65, pu, tu, r_star * (1.0 + 1e-6) * pu, 500.0, &g);
    assert!(just_above < sonic && rel(just_above, sonic) < 1e-9);
}

#[test]
fn orifice_sign_regularisation_and_derivatives() {
    let g = gas(1.33);
    let o = IsentropicOrifice::new(&g);
    let (ta, tb) = (500.0, 420.0);
    // Antisymmetric: swapping the chambers reverses the flow exactly.
    for (pa, pb) in [(30e5, 10e5), (10e5, 30e5), (5e5, 4.9e5)] {
        let f = o.flow(1e-7, pa, ta, pb, tb);
        let b = o.flow(1e-7, pb, tb, pa, ta);
        assert_eq!(f, -b);
        assert_eq!(f > 0.0, pa > pb, "flows from the higher to the lower pressure");
    }
    // Outside the band the regularised flow is the exact one; inside it is bounded by the band-edge flow and
    // has a finite slope at Δp = 0 (about (5/4) of the band-edge secant).
    let p = 2e5;
    let edge = o.flow(1e-7, p, ta, p * (1.0 - REG_BAND), tb);
    assert!(rel(edge, nozzle(1e-7, p, ta, p * (1.0 - REG_BAND), 1.33)) < 1e-6);
    assert!(
        rel(
            o.flow(1e-7, p, ta, p * (1.0 - 2.0 * REG_BAND), tb),
            nozzle(1e-7, p, ta, p * (1.0 - 2.0 * REG_BAND), 1.33)
        ) < 1e-6
    );
    let inside = o.flow(1e-7, p, ta, p * (1.0 - 0.5 * REG_BAND), tb);
    let exact_inside = nozzle(1e-7, p, ta, p * (1.0 - 0.5 * REG_BAND), 1.33);
    assert!(inside > 0.0 && inside < edge);
    // (5s − s³)/4 at s = 1/2 is 0.594 of the edge value vs sqrt(1/2) = 0.707 exact: 16 % low, by design.
    assert!(rel(inside, exact_inside) < 0.2);
    let (_, da, db) = o.flow_derivs(1e-7, p, ta, p, tb);
    let secant = edge / (p * REG_BAND);
    assert!(
        da.is_finite() && da > 1.0 * secant && da < 1.5 * secant && db < 0.0,
        "{da} {db} {secant}"
    );
    // Analytic derivatives vs central differences (unchoked, choked, in band, reversed).
    for (pa, pb) in [
        (30e5, 20e5),
        (30e5, 5e5),
        (2e5, 2e5 * (1.0 - 0.3 * REG_BAND)),
        (8e5, 9e5),
    ] {
        let (_, da, db) = o.flow_derivs(1e-7, pa, ta, pb, tb);
        let h = 1e-3 * (pa - pb).abs().max(1.0) * 1e-3;
        let fa = (o.flow(1e-7, pa + h, ta, pb, tb) - o.flow(1e-7, pa - h, ta, pb, tb)) / (2.0 * h);
        let fb = (o.flow(1e-7, pa, ta, pb + h, tb) - o.flow(1e-7, pa, ta, pb - h, tb)) / (2.0 * h);
        let scale = da.abs().max(db.abs());
        // Central differences of a smooth function at h ~ 1e-6 Δp: error ≪ 1e-5 of the slope.
        assert!((da - fa).abs() < 1e-5 * scale, "({pa},{pb}) d/dpa {da} vs {fa}");
        assert!((db - fb).abs() < 1e-5 * scale, "({pa},{pb}) d/dpb {db} vs {fb}");
    }
}

#[test]
fn closed_network_conserves_mass_over_a_cycle() {
    // Five chambers of very different sizes, no boundaries, areas and temperatures varying every step
    // (some orifices closing completely): implicit Euler with flux-form mass updates must conserve the total.
    let mut net = GasNetwork::new(gas(1.33)).unwrap();
    let vols = [1e-7, 4e-7, 2e-6, 1e-5, 3e-7];
    let ps = [150e5, 40e5, 10e5, 1e5, 70e5];
    let ids: Vec<_> = (0..5)
        .map(|i| {
            net.add_chamber(&format!("c{i}"), vols[i], ps[i], 400.0 + 30.0 * i as f64)
                .unwrap()
        })
        .collect();
    let pairs = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0), (0, 2), (1, 3)];
    let ors: Vec<_> = pairs
        .iter()
        .map(|&(a, b)| net.add_orifice(&format!("{a}-{b}"), ids[a], ids[b], 0.7, 1e-7).unwrap())
        .collect();
    let m0 = net.total_mass();
    let n = 2880;
    let dt = 1e-5;
    for s in 0..n {
        let t = s as f64 / n as f64;
        for (k, o) in ors.iter().enumerate() {
            // max(0): several orifices are shut for part of the cycle.
            net.set_area(*o, (3e-7 * (2.0 * PI * t + k as f64).sin()).max(0.0));
        }
        for (i, c) in ids.iter().enumerate() {
            net.set_temperature(*c, 450.0 + 100.0 * (2.0 * PI * t + i as f64).cos())
                .unwrap();
        }
        net.step(dt).unwrap();
    }
    let drift = ((net.total_mass() - m0) / m0).abs();
    // The brief's bound; the flux-form update should sit at round-off (~1e-15 per step).
    assert!(drift < 1e-9, "mass drift {drift:e}");
    // Something did flow: the chambers approached each other.
    let p_hi = ids.iter().map(|&c| net.pressure(c)).fold(0.0, f64::max);
    let p_lo = ids.iter().map(|&c| net.pressure(c)).fold(f64::INFINITY, f64::min);
    assert!(p_hi / p_lo < 150.0 / 1.0 * 0.2, "{p_hi} {p_lo}");
    eprintln!("closed network: relative mass drift over 2880 steps {drift:.2e}");
}

/// One chamber (V, T) with an orifice to a boundary (p_b, T_b); returns the chamber pressure after each of
/// `n` steps of `dt`.
fn single_chamber(v: f64, t: f64, p0: f64, p_b: f64, t_b: f64, cd_a: f64, dt: f64, n: usize) -> Vec<f64> {
    let mut net = GasNetwork::new(gas(1.33)).unwrap();
    let c = net.add_chamber("c", v, p0, t).unwrap();
    let b = net.add_boundary("b", p_b, t_b).unwrap();
    net.add_orifice("o", c, b, 1.0, cd_a).unwrap();
    (0..n)
        .map(|_| {
            net.step(dt).unwrap();
            net.pressure(c)
        })
        .collect()
}

#[test]
fn chamber_emptying_choked_is_exponential() {
    // Isothermal chamber emptying through a choked orifice: dp/dt = −k p with
    // k = (R T / V) C_d A sqrt(κ/(R T)) (2/(κ+1))^((κ+1)/(2(κ−1))), so p = p0 e^(−k t) while p_b/p < r*.
    let (v, t, cd_a, kappa) = (1e-6, 450.0, 2e-7, 1.33);
    let k =
        R * t / v * cd_a * (kappa / (R * t)).sqrt() * (2.0 / (kappa + 1.0)).powf((kappa + 1.0) / (2.0 * (kappa - 1.0)));
    let t_end = 1.0 / k; // p falls to 20/e = 7.4 bar, still choked against 1 bar
    let mut errs = Vec::new();
    for n in [1000usize, 2000, 4000] {
        let p = single_chamber(v, t, 20e5, 1e5, 300.0, cd_a, t_end / n as f64, n);
        let exact = 20e5 * (-1.0f64).exp();
        errs.push(rel(p[n - 1], exact));
    }
    // Implicit Euler: (1 + k dt)^−n vs e^−kt, relative error ≈ k t · k dt / 2 = 5e-4 at n = 1000, first order.
    assert!(errs[0] < 6e-4 && errs[0] > 4e-4, "{errs:?}");
    assert!(
        (errs[0] / errs[1] - 2.0).abs() < 0.05 && (errs[1] / errs[2] - 2.0).abs() < 0.05,
        "{errs:?}"
    );
}

#[test]
fn chamber_filling_choked_is_linear() {
    // Filling from a 20 bar, 900 K boundary into an isothermal 400 K chamber: choked while p < r* p_b,
    // constant mass flow C_d A p_b sqrt(κ/(R T_b)) (2/(κ+1))^((κ+1)/(2(κ−1))), so p rises linearly.
    let (v, t, cd_a, kappa, pb, tb) = (2e-6, 400.0, 1e-7, 1.33, 20e5, 900.0);
    let mdot =
        cd_a * pb * (kappa / (R * tb)).sqrt() * (2.0 / (kappa + 1.0)).powf((kappa + 1.0) / (2.0 * (kappa - 1.0)));
    let slope = mdot * R * t / v;
    let dt = 1e-5;
    let p = single_chamber(v, t, 1e5, pb, tb, cd_a, dt, 400);
    for (i, &pi) in p.iter().enumerate().step_by(50) {
        let exact = 1e5 + slope * dt * (i + 1) as f64;
        assert!(exact < 0.5 * pb, "test stays choked");
        // Constant right-hand side: implicit Euler is exact up to the Newton tolerance (1e-10 of p).
        assert!(rel(pi, exact) < 1e-9, "step {i}: {pi} vs {exact}");
    }
}

#[test]
fn chamber_filling_unchoked_vs_rk4() {
    // Unchoked filling 14 → 20 bar. Reference: RK4 on dm/dt = nozzle(p_b, T_b, p(m)) with 20x smaller steps.
    let (v, t, cd_a, pb, tb) = (1e-6, 450.0, 1e-7, 20e5, 600.0);
    let rhs = |m: f64| nozzle(cd_a, pb, tb, m * R * t / v, 1.33);
    let t_end = 2e-3;
    let n = 2000;
    let dt = t_end / n as f64;
    let mut m = 14e5 * v / (R * t);
    let sub = 20;
    let h = dt / sub as f64;
    let mut reference = Vec::new();
    for _ in 0..n {
        for _ in 0..sub {
            let k1 = rhs(m);
            let k2 = rhs(m + h / 2.0 * k1);
            let k3 = rhs(m + h / 2.0 * k2);
            let k4 = rhs(m + h * k3);
            m += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        reference.push(m * R * t / v);
    }
    let p1 = single_chamber(v, t, 14e5, pb, tb, cd_a, dt, n);
    let p2 = single_chamber(v, t, 14e5, pb, tb, cd_a, dt / 2.0, 2 * n);
    let mut worst = (0.0f64, 0.0f64);
    for i in (99..n).step_by(100) {
        let gap = pb - reference[i];
        if gap < 0.01 * pb {
            break; // the regularised band (Δp < 1e-4 p) is not part of this comparison
        }
        worst.0 = worst.0.max((p1[i] - reference[i]).abs() / gap);
        worst.1 = worst.1.max((p2[2 * i + 1] - reference[i]).abs() / gap);
    }
    // First-order implicit Euler: error in the remaining Δp of order 1e-3 at dt = 1 µs, halving with dt.
    assert!(worst.0 < 3e-3, "{worst:?}");
    assert!(worst.0 / worst.1 > 1.8 && worst.0 / worst.1 < 2.2, "{worst:?}");
}

#[test]
fn series_orifices_steady_state_vs_bisection() {
    // 10 bar → orifice A → chamber → orifice B → 1 bar. At steady state the two flows are equal; the root of
    // nozzle_A(p) = nozzle_B(p) by bisection is the reference. Huge steps (implicit Euler is unconditionally
    // stable) reach it; the tiny chamber makes the problem stiff (time constant ~1e-7 s, dt = 1e-3 s).
    let mut net = GasNetwork::new(gas(1.33)).unwrap();
    let hi = net.add_boundary("hi", 10e5, 500.0).unwrap();
    let c = net.add_chamber("c", 1e-9, 1e5, 450.0).unwrap();
    let lo = net.add_boundary("lo", 1e5, 350.0).unwrap();
    let a = net.add_orifice("a", hi, c, 1.0, 2e-7).unwrap();
    let b = net.add_orifice("b", c, lo, 1.0, 3e-7).unwrap();
    for _ in 0..50 {
        net.step(1e-3).unwrap();
    }
    let f = |p: f64| nozzle(2e-7, 10e5, 500.0, p, 1.33) - nozzle(3e-7, p, 450.0, 1e5, 1.33);
    let (mut l, mut h) = (1e5, 10e5);
    for _ in 0..200 {
        let m = 0.5 * (l + h);
        if f(m) > 0.0 {
            l = m;
        } else {
            h = m;
        }
    }
    let p_ref = 0.5 * (l + h);
    assert!(rel(net.pressure(c), p_ref) < 1e-8, "{} vs {p_ref}", net.pressure(c));
    assert!(rel(net.flow(a), net.flow(b)) < 1e-8);
}

/// Run the default ring pack with a Wiebe cylinder for `cycles` cycles at `step_deg`; all rings on their lower
/// flanks. Returns per-cycle (blow-by kg, crown inflow kg, stored-mass change kg, peak 2nd-land Pa,
/// peak cylinder Pa) of the last cycle.
fn run_pack(rpm: f64, step_deg: f64, cycles: usize) -> (f64, f64, f64, f64, f64) {
    let cyl = Wiebe::new(WiebeParams::default()).unwrap();
    let geom = RingPackGeometry::default();
    let omega = rpm * PI / 30.0;
    let dphi = step_deg.to_radians();
    let dt = dphi / omega;
    let n = (4.0 * PI / dphi).round() as usize;
    let mut inp = RingPackInputs::nominal(&geom, cyl.pressure(-PI), 340.0, 1.013e5, 360.0);
    let mut pack = RingPackGas::new(geom, GasProperties::default(), &inp).unwrap();
    let mut out: (f64, f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..cycles {
        let m0 = pack.network().total_mass();
        out = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let phi = -PI + (i + 1) as f64 * dphi;
            inp.p_cylinder = cyl.pressure(phi);
            inp.t_cylinder = cyl.temperature(phi);
            let s = pack.step(dt, &inp).unwrap();
            out.0 += s.blow_by * dt;
            out.1 += s.crown_flow * dt;
            out.3 = out.3.max(s.pressures[LAND_2]);
            out.4 = out.4.max(inp.p_cylinder);
        }
        out.2 = pack.network().total_mass() - m0;
    }
    out
}

#[test]
fn ring_pack_mass_balance_and_step_refinement() {
    let steps = [1.0, 0.5, 0.25, 0.125];
    let runs: Vec<_> = steps.iter().map(|&s| run_pack(1600.0, s, 4)).collect();
    for (s, r) in steps.iter().zip(&runs) {
        // What enters at the crown leaves to the crankcase or stays in the pack: exact bookkeeping.
        let imbalance = (r.1 - r.0 - r.2).abs() / r.1.abs().max(r.0.abs());
        assert!(
            imbalance < 1e-9,
            "{s} deg: crown {} blow-by {} stored {}",
            r.1,
            r.0,
            r.2
        );
        eprintln!(
            "step {s} deg: blow-by {:.6e} kg/cycle, 2nd land peak {:.4} bar",
            r.0,
            r.3 / 1e5
        );
    }
    // Implicit Euler is first order: successive differences halve once asymptotic (1° is not quite: the
    // ratio 1°/0.5° vs 0.5°/0.25° was 2.55, then 2.02).
    let d: Vec<f64> = runs.windows(2).map(|w| w[0].0 - w[1].0).collect();
    assert!(d[0] > d[1] && d[1] > d[2] && d[2] > 0.0, "blow-by differences {d:?}");
    let ratio = d[1] / d[2];
    assert!(ratio > 1.7 && ratio < 2.3, "blow-by differences {d:?}");
    // Richardson estimate of the error at 0.25° (the simulator's step): |B(0.25) − B(0.125)| ≈ error/2.
    let err_025 = (runs[2].0 - runs[3].0).abs() * 2.0 / runs[3].0;
    assert!(err_025 < 0.01, "blow-by error at 0.25 deg {err_025}");
    let p2_change = rel(runs[2].3, runs[3].3);
    assert!(
        p2_change < 0.01,
        "2nd-land peak changes by {p2_change} from 0.25 to 0.125 deg"
    );
    eprintln!("blow-by error at 0.25 deg (Richardson): {:.3} %", 100.0 * err_025);
}

#[test]
fn ring_pack_default_engine_plausibility() {
    let (bb, _, _, p2, pc) = run_pack(1600.0, 0.25, 4);
    let period = 2.0 * 60.0 / 1600.0;
    let lpm = normal_litres_per_minute(bb / period, &GasProperties::default());
    let share = p2 / pc;
    eprintln!(
        "default engine, Wiebe full load, 1600 rpm: blow-by {lpm:.1} l/min (literature ~20–60), 2nd-land peak {:.1} bar = {:.1} % of {:.1} bar (physics.md band 15–35 %)",
        p2 / 1e5,
        100.0 * share,
        pc / 1e5
    );
    // Order of magnitude only (the default C_d, gap heights and temperatures are uncalibrated; thesis 3.3
    // calibrates exactly these): within a factor ~3 of the literature range.
    assert!(lpm > 7.0 && lpm < 180.0, "{lpm} l/min");
    assert!(share > 0.05 && share < 0.5, "{share}");
}

#[test]
fn ring_lift_switches_the_groove_between_lands() {
    // Constant 60 bar cylinder, run to steady state. Lift 0: the groove behind ring 1 sees the top land;
    // lift 1: it sees the 2nd land. Pressures fall monotonically down the pack.
    let geom = RingPackGeometry::default();
    for lift in [0.0, 1.0] {
        let mut inp = RingPackInputs::nominal(&geom, 60e5, 900.0, 1.013e5, 360.0);
        inp.lift = [lift; 3];
        let mut pack = RingPackGas::new(geom, GasProperties::default(), &inp).unwrap();
        let mut s = pack.step(1e-3, &inp).unwrap();
        // The slowest mode (lands filling through the end gaps) settles in ~1 s of gas time.
        for _ in 0..1500 {
            s = pack.step(1e-3, &inp).unwrap();
        }
        let p = s.pressures;
        assert!(
            p[0] >= p[TOP_LAND] && p[TOP_LAND] > p[LAND_2] && p[LAND_2] > p[LAND_3] && p[LAND_3] > p[7],
            "{p:?}"
        );
        let (near, far) = if lift == 0.0 {
            (p[TOP_LAND], p[LAND_2])
        } else {
            (p[LAND_2], p[TOP_LAND])
        };
        // An open flank (80 µm × 400 mm = 32 mm²) against a leak floor of 0.008 mm²: the groove sits within
        // 1 % of the open side's pressure.
        assert!(
            rel(p[groove(0)], near) < 0.01 && rel(p[groove(0)], far) > 0.05,
            "lift {lift}: {p:?}"
        );
        assert_eq!(s.ring_pressures(0), (p[TOP_LAND], p[groove(0)], p[LAND_2]));
        assert_eq!(s.ring_pressures(2), (p[LAND_3], p[groove(2)], p[7]));
        // Steady state: blow-by equals the crown inflow.
        assert!(rel(s.blow_by, s.crown_flow) < 1e-6, "{} {}", s.blow_by, s.crown_flow);
    }
}

// ---------- cylinder pressure ----------

fn volume(phi: f64) -> f64 {
    // Independent of the code's volume: V = V_c + A z, z from the slider crank, V_c = V_d/(CR − 1).
    let k = SliderCrank::new(0.08, 0.255, 0.0, 1.0).unwrap();
    let a = PI / 4.0 * 0.13 * 0.13;
    a * 0.16 / 16.5 + a * k.position(phi)
}

#[test]
fn measured_trace_round_trip_and_periodic_resampling() {
    let w = Wiebe::new(WiebeParams::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // The same cycle written over −360..359.5 and over 0..719.5 (rotated), with a header.
    let mut a = String::from("crank_deg,pressure_bar\n");
    let mut b = String::from("# rotated copy\nangle;p\n");
    for i in 0..1440 {
        let deg = -360.0 + 0.5 * i as f64;
        a.push_str(&format!("{deg},{}\n", w.pressure(deg.to_radians()) / 1e5));
        let deg_b = 0.5 * i as f64;
        b.push_str(&format!("{deg_b};{}\n", w.pressure(deg_b.to_radians()) / 1e5));
    }
    let (pa, pb) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    std::fs::write(&pa, a).unwrap();
    std::fs::write(&pb, b).unwrap();
    let o = TraceOptions {
        resolution: 0.5f64.to_radians(),
        ..Default::default()
    };
    let ta = MeasuredTrace::from_csv(&pa, &o).unwrap();
    let tb = MeasuredTrace::from_csv(&pb, &o).unwrap();
    for deg in [-180.0f64, -30.0, 0.0, 9.5, 100.0, 300.0, 539.5] {
        let phi = deg.to_radians();
        // Grid nodes coincide with the samples: the values written (printed at 17 digits) come back.
        assert!(rel(ta.pressure(phi), w.pressure(phi)) < 1e-12, "{deg}");
        assert!(rel(tb.pressure(phi), w.pressure(phi)) < 1e-12, "{deg}");
    }
    // Between nodes: linear interpolation; periodic in 720°.
    let mid = (ta.pressure(10f64.to_radians()) + ta.pressure(10.5f64.to_radians())) / 2.0;
    assert!(rel(ta.pressure(10.25f64.to_radians()), mid) < 1e-12);
    assert!(rel(ta.pressure(10.25f64.to_radians() + 4.0 * PI), mid) < 1e-12);
    // Ideal gas with the trapped mass from the BDC sample: T V_bdc p_bdc = T_bdc V p... i.e. pV/(T) constant.
    let m_r = w.pressure(-PI) * volume(-PI) / 340.0;
    for deg in [-90.0f64, 0.0, 30.0] {
        let phi = deg.to_radians();
        let t = ta.temperature(phi);
        assert!(rel(ta.pressure(phi) * volume(phi) / t, m_r) < 1e-9, "{deg}");
    }
}

#[test]
fn measured_trace_bad_input_is_reported_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let o = TraceOptions {
        resolution: 1f64.to_radians(),
        ..Default::default()
    };
    let write = |name: &str, body: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let full = |extra: &str, at: usize| {
        let mut s = String::from("deg,bar\n");
        for i in 0..720 {
            if i == at {
                s.push_str(extra);
                s.push('\n');
            } else {
                s.push_str(&format!("{i},{}\n", 1.0 + (i as f64 / 100.0).sin().abs()));
            }
        }
        s
    };
    // Not a number on file line 6 (header is line 1, sample i is line i + 2).
    let p = write("nan.csv", &full("4,abc", 4));
    match MeasuredTrace::from_csv(&p, &o) {
        Err(e @ CylinderError::BadRow { line: 6, .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("nan.csv") && msg.contains(":6:"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    // Three columns, a decreasing angle, a non-positive pressure: each a BadRow at its line.
    for (name, row, line) in [
        ("three.csv", "10,1,2", 12),
        ("back.csv", "3,1.5", 12),
        ("neg.csv", "10,-1", 12),
    ] {
        let p = write(name, &full(row, 10));
        match MeasuredTrace::from_csv(&p, &o) {
            Err(CylinderError::BadRow { line: l, .. }) => assert_eq!(l, line, "{name}"),
            other => panic!("{name}: {other:?}"),
        }
    }
    // Half a cycle only.
    let mut half = String::new();
    for i in 0..360 {
        half.push_str(&format!("{i} 2.0\n"));
    }
    let p = write("half.csv", &half);
    match MeasuredTrace::from_csv(&p, &o) {
        Err(e @ CylinderError::Trace { .. }) => assert!(e.to_string().contains("720"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Missing file.
    let missing = dir.path().join("none.csv");
    assert!(matches!(
        MeasuredTrace::from_csv(&missing, &o),
        Err(CylinderError::Io { .. })
    ));
}

#[test]
fn ring_pack_survives_violent_inputs_within_pressure_bounds() {
    // Cylinder pressure jumping 1 ↔ 250 bar every step, steps from 1e-7 to 1e-1 s, rings flipping flanks,
    // gaps closing. Constant temperatures, so implicit Euler keeps every chamber pressure within
    // [min, max] of the previous pressures and the boundaries (discrete maximum principle).
    let geom = RingPackGeometry::default();
    let mut inp = RingPackInputs::nominal(&geom, 1e5, 900.0, 1.013e5, 360.0);
    let mut pack = RingPackGas::new(geom, GasProperties::default(), &inp).unwrap();
    let mut prev = pack.pressures();
    for k in 0..400 {
        inp.p_cylinder = if k % 2 == 0 { 250e5 } else { 1e5 };
        inp.lift = [(k % 3) as f64 / 2.0, ((k + 1) % 2) as f64, 0.3];
        inp.end_gap[1] = if k % 5 == 0 { 0.0 } else { 0.65e-3 };
        let dt = 10f64.powi(-7 + (k % 7) as i32);
        let s = pack.step(dt, &inp).unwrap();
        let lo = prev
            .iter()
            .chain([inp.p_cylinder, inp.p_crankcase].iter())
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let hi = prev
            .iter()
            .chain([inp.p_cylinder, inp.p_crankcase].iter())
            .cloned()
            .fold(0.0, f64::max);
        for &p in &s.pressures[1..7] {
            // 1e-9 relative slack: the Newton tolerance.
            assert!(
                p >= lo * (1.0 - 1e-9) && p <= hi * (1.0 + 1e-9),
                "step {k}: {p} outside [{lo}, {hi}]"
            );
        }
        prev = s.pressures;
    }
}

#[test]
fn ring_pack_substep_fallback_conserves_mass() {
    // Starve Newton (5 iterations) so that big steps fail and the sub-step fallback runs; the reported
    // flows must still account for the mass moved (crown in − blow-by out = stored change).
    let geom = RingPackGeometry::default();
    let mut inp = RingPackInputs::nominal(&geom, 150e5, 900.0, 1.013e5, 360.0);
    let mut pack = RingPackGas::new(geom, GasProperties::default(), &inp).unwrap();
    for _ in 0..5 {
        pack.step(2e-4, &inp).unwrap();
    }
    // These 150 ↔ 2 bar jumps need 7–10 iterations at dt = 0.2 ms: 5 forces the fallback.
    pack.network_mut().set_max_iterations(5);
    let mut fell_back = 0;
    for k in 0..40 {
        inp.p_cylinder = if k % 2 == 0 { 150e5 } else { 2e5 };
        let m0 = pack.network().total_mass();
        let dt = 2e-4;
        match pack.step(dt, &inp) {
            Ok(s) => {
                if s.newton_iterations > 5 {
                    fell_back += 1;
                }
                let stored = pack.network().total_mass() - m0;
                let moved = dt * (s.crown_flow - s.blow_by);
                assert!((moved - stored).abs() < 1e-9 * m0, "step {k}: {moved} vs {stored}");
            }
            Err(e) => panic!("step {k}: {e}"),
        }
    }
    assert!(fell_back > 0, "the fallback path was not exercised");
}
