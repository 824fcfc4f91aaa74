//! The three-ring pack over engine cycles (issue 5): conservation, energy, the rigid-ring limit,
//! refinement and plausibility of the default engine against physics.md's bands.
use std::path::PathBuf;
use topo::characterise::contact::GreenwoodTripp;
use topo::physics::contact::CachedContact;
use topo::physics::flow_factors::Smooth;
use topo::physics::ring_pack::{run_ring_pack, AxialModel, RingPackModel, RingPackResult};
use topo::pipeline::simulate::config::ModelConfig;
use topo::pipeline::simulate::{build_model, cylinder_model};

fn config() -> ModelConfig {
    ModelConfig::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines")).unwrap()
}

/// The default pack at load point `lp` (1-based) with test numerics: `step_deg`, `cells` per ring.
fn model(cfg: &ModelConfig, lp: usize, step_deg: f64, cells: usize) -> RingPackModel {
    let mut c = cfg.clone();
    c.settings.crank_step = step_deg.to_radians();
    c.settings.cells_per_ring = cells;
    build_model(&c, &c.load_map[lp - 1], 0.4e-6).unwrap()
}

/// Greenwood–Tripp with liner-like summit statistics (σ 0.4 µm, ηβσ 0.05, σ/β 0.01, E* 82.6 GPa).
fn contact() -> GreenwoodTripp {
    GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).unwrap()
}

fn run(cfg: &ModelConfig, m: &RingPackModel, lp: usize) -> RingPackResult {
    let cyl = cylinder_model(cfg, &cfg.load_map[lp - 1]).unwrap();
    let gt = contact();
    run_ring_pack(m, cyl.as_ref(), &Smooth, &CachedContact::new(&gt, 0.4e-6)).unwrap()
}

#[test]
fn oil_mass_balance_closes_and_friction_power_is_force_times_speed() {
    let cfg = config();
    let m = model(&cfg, 5, 0.5, 60);
    let r = run(&cfg, &m, 5);
    // Every film step conserves oil to the solver tolerance (1e-8 of the largest flux) and the liner
    // record, land inventories and LOC sinks are exact bookkeeping, so the cycle closes far below 1e-5.
    println!("oil balance {:.2e}, oil in {:.3e} kg/cycle", r.oil_balance, r.oil_in);
    assert!(r.oil_balance < 1e-5, "oil balance {:.2e}", r.oil_balance);
    assert!(r.oil_in > 0.0);
    // Friction power >= 0 at every step and its integral equals the integral of force times sliding speed.
    let dt = m.step / m.crank.omega;
    for (i, ring) in r.rings.iter().enumerate() {
        let mut fv = 0.0;
        for t in &r.trace {
            assert!(
                t.rings[i].power >= -1e-9,
                "{} ring power {} at {}",
                ring.name,
                t.rings[i].power,
                t.crank_angle_deg
            );
            fv += t.rings[i].friction * (-t.piston_speed) * dt;
        }
        assert!(
            (fv - ring.friction_work).abs() <= 1e-9 * ring.friction_work.abs().max(1e-12),
            "{}: {fv} vs {}",
            ring.name,
            ring.friction_work
        );
    }
}

#[test]
fn rigid_limit_equals_dynamics_when_lift_cannot_occur() {
    let cfg = config();
    let mut dynamic = model(&cfg, 6, 0.5, 60);
    // A downward body force far above any lifting force (gas, inertia, friction): the ring can never lift.
    dynamic.gravity = 1e5;
    dynamic.max_cycles = 2;
    let mut rigid = dynamic.clone();
    for r in &mut rigid.rings {
        if let AxialModel::Groove(s) = &r.axial {
            r.axial = AxialModel::Rigid(s.clone());
        }
    }
    assert!(dynamic.rings.iter().all(|r| matches!(r.axial, AxialModel::Groove(_))));
    let (a, b) = (run(&cfg, &dynamic, 6), run(&cfg, &rigid, 6));
    for (x, y) in a.rings.iter().zip(&b.rings) {
        assert_eq!(x.max_lift, 0.0, "{} lifted", x.name);
        assert!(
            (x.friction_work - y.friction_work).abs() <= 1e-9 * y.friction_work,
            "{}",
            x.name
        );
        assert!((x.h_min - y.h_min).abs() <= 1e-12, "{}", x.name);
    }
    assert!((a.blow_by - b.blow_by).abs() <= 1e-9 * b.blow_by.abs());
}
