//! Ring axial dynamics and Archard wear composed with the slider-crank over an engine cycle, against
//! criteria and closed forms the code does not produce (the unit tests in src/physics/ring_dynamics.rs and
//! src/physics/wear.rs hold the single-effect checks).
use std::f64::consts::PI;
use topo::physics::kinematics::SliderCrank;
use topo::physics::ring_cycle::SimpleFiredCylinder;
use topo::physics::ring_dynamics::{AxialForces, AxialState, RingGeometry};
use topo::physics::wear::{ArchardLaw, LinerWear, RingWear};

/// Four-stroke cylinder pressure: the polytropic fired trace from 540 to 180 deg (compression, firing,
/// expansion), 1.05 bar over the gas exchange (180–540 deg).
fn cylinder(cyl: &SimpleFiredCylinder, phi: f64) -> f64 {
    let deg = phi.to_degrees().rem_euclid(720.0);
    if (180.0..540.0).contains(&deg) {
        1.05e5
    } else {
        cyl.cylinder(phi)
    }
}

/// Top ring over one 720 deg cycle at 1800 rpm; returns the crank angles (deg) with the ring off the
/// lower flank, after checking the lift criterion at every step where the ring starts at rest on it.
fn top_ring_cycle(mu_oil: f64, oil_film: f64) -> Vec<f64> {
    top_ring_cycle_traced(mu_oil, oil_film, 0.25, &mut Vec::new())
}

/// [`top_ring_cycle`] at `step_deg`, pushing the lift fraction of every step to `trace`.
fn top_ring_cycle_traced(mu_oil: f64, oil_film: f64, step_deg: f64, trace: &mut Vec<f64>) -> Vec<f64> {
    let crank = SliderCrank::new(0.08, 0.255, 0.0, 1800.0 * PI / 30.0).unwrap();
    let cyl = SimpleFiredCylinder::default_engine(crank);
    let g = RingGeometry::top_ring();
    let mut s = AxialState::on_lower_flank(g).unwrap();
    let dt = f64::to_radians(step_deg) / crank.omega;
    let mut lifted_deg = Vec::new();
    for i in 1..=(720.0 / step_deg) as usize {
        let phi = (i as f64 * step_deg).to_radians();
        let p_above = cylinder(&cyl, phi);
        let f = AxialForces {
            p_above,
            p_below: 1e5 + 0.25 * (p_above - 1e5).max(0.0),
            p_behind: p_above,
            piston_acceleration: crank.acceleration(phi),
            friction: 20.0 * crank.velocity(phi).signum(),
            gravity: 9.81,
            mu_oil,
            oil_film,
            extra: 0.0,
        };
        let was_down = s.y == 0.0 && s.v == 0.0;
        let st = s.step_detailed(&f, dt);
        assert!(s.y >= 0.0 && s.y <= g.groove_clearance);
        if was_down {
            // the analytic criterion: a ring at rest on the lower flank leaves it iff the net force is upward
            // (with groove oil too: the opening gap cavitates, no suction)
            assert_eq!(
                s.y > 0.0,
                st.external > 0.0,
                "at {} deg: F = {} N",
                i as f64 * step_deg,
                st.external
            );
        }
        if s.y > 0.0 {
            lifted_deg.push(i as f64 * step_deg);
        }
        trace.push(s.lift());
    }
    lifted_deg
}

#[test]
fn top_ring_lifts_exactly_where_inertia_beats_the_gas_load() {
    let lifted_deg = top_ring_cycle(0.0, 0.0);
    eprintln!(
        "dry groove: top ring off the lower flank from {:?} to {:?} deg ({} steps)",
        lifted_deg.first(),
        lifted_deg.last(),
        lifted_deg.len()
    );
    // lift happens around gas-exchange TDC (360 deg), where the piston decelerates upward at up to
    // r ω² (1 + λ) ≈ 3700 m/s² against ~0.05 bar of gas, never near firing TDC (0/720 deg)
    assert!(lifted_deg.iter().any(|d| (d - 360.0).abs() < 30.0), "{lifted_deg:?}");
    assert!(lifted_deg.iter().all(|d| (d - 360.0).abs() < 120.0), "{lifted_deg:?}");
    // groove oil (5 um per flank, 0.01 Pa s) leaves the start of lift unchanged and keeps the ring off
    // the lower flank at least as long (the squeeze film slows its return)
    let t0 = std::time::Instant::now();
    let oiled = top_ring_cycle(0.01, 5e-6);
    let el = t0.elapsed();
    eprintln!(
        "oiled groove: from {:?} to {:?} deg ({} steps); 2880 axial steps in {:.2} ms",
        oiled.first(),
        oiled.last(),
        oiled.len(),
        el.as_secs_f64() * 1e3
    );
    assert_eq!(oiled.first(), lifted_deg.first());
    assert!(oiled.len() >= lifted_deg.len());
}

#[test]
fn wear_over_a_cycle_matches_sliding_distance() {
    // Uniform asperity pressure p on the whole face over a 720 deg cycle: the ring slides 4 strokes,
    // I_ring = 4 p μ S; a liner point in mid-stroke is passed 4 times by the full face, I = 4 p μ b.
    let crank = SliderCrank::new(0.08, 0.255, 0.0, 1600.0 * PI / 30.0).unwrap();
    let g = RingGeometry::top_ring();
    let (p, mu) = (0.8e6, 0.1);
    let cells = 78;
    let dx = g.height / cells as f64;
    let law = ArchardLaw::new(1e-6, 5e9).unwrap();
    let mut ring = RingWear::new(law, cells, dx).unwrap();
    let ds = 1e-3;
    let mut liner = LinerWear::new(law, -1e-3, ds, 170).unwrap();
    let step = 0.25f64.to_radians();
    let dt = step / crank.omega;
    let pres = vec![p; cells];
    let n = (4.0 * PI / step).round() as usize;
    for i in 0..n {
        let (a, b) = (crank.position(i as f64 * step), crank.position((i + 1) as f64 * step));
        ring.deposit(b - a, &pres, mu, dt);
        liner.deposit(a, b, dx, &pres, mu);
        liner.advance(dt);
    }
    let stroke = crank.stroke();
    for v in ring.integral() {
        // piecewise-linear travel between steps hits the reversal points exactly at 0/180/360/540 deg
        assert!((v - 4.0 * p * mu * stroke).abs() < 1e-9 * v, "{v}");
    }
    for (s, v) in liner.centres().iter().zip(liner.integral()) {
        if *s > 20e-3 && *s < stroke - 20e-3 {
            assert!((v - 4.0 * p * mu * g.height).abs() < 1e-9 * v, "s = {s}: {v}");
        }
    }
    // t_acc = 1000 h: depth k/H W_L t_acc with W_L = I / t_cycle
    let t_acc = 3.6e6;
    let t_cycle = 4.0 * PI / crank.omega;
    let depth = ring.depth(t_acc)[0];
    assert!((depth - 1e-6 / 5e9 * 4.0 * p * mu * stroke / t_cycle * t_acc).abs() < 1e-9 * depth);
}

#[test]
fn lift_trace_converges_with_the_crank_step() {
    // implicit Euler is first order: the lift trace's mean difference to the next finer step should
    // about halve with each halving (it is compared at the coarse grid's crank angles)
    for (mu, film) in [(0.0, 0.0), (0.01, 5e-6)] {
        let traces: Vec<Vec<f64>> = [0.5, 0.25, 0.125, 0.0625]
            .iter()
            .map(|&d| {
                let mut t = Vec::new();
                top_ring_cycle_traced(mu, film, d, &mut t);
                t
            })
            .collect();
        let diff = |a: &[f64], b: &[f64]| {
            let r = b.len() / a.len();
            a.iter()
                .enumerate()
                .map(|(i, x)| (x - b[(i + 1) * r - 1]).abs())
                .sum::<f64>()
                / a.len() as f64
        };
        let d: Vec<f64> = (0..3).map(|k| diff(&traces[k], &traces[k + 1])).collect();
        eprintln!("groove oil {film:e} m: mean |Δ lift| between successive halvings of 0.5 deg: {d:?}");
        assert!(d[2] < 0.7 * d[1] && d[1] < 0.7 * d[0], "{d:?}");
        assert!(d[2] < 0.01, "{d:?}");
    }
}
