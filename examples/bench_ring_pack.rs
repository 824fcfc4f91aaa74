//! Ring-pack benchmark: `cargo run --release --example bench_ring_pack [-- LOAD_POINT]`.
//!
//! The default engine of `pipelines/` (three rings, gas network, axial dynamics, twist, wear, LOC) at one
//! load point of the map (default 5: 1600 rpm, 110 %) on a smooth-flow-factor, Greenwood–Tripp surface
//! (σ 0.4 µm, ηβσ 0.05, σ/β 0.01, E* 82.6 GPa), after the settling cycles of `simulate.toml` as `topo
//! simulate` runs a case. Prints CPU seconds per cycle of both stages, cycles to periodicity,
//! Newton iterations per ring step and the summary figures.
use std::path::Path;
use std::time::Instant;
use topo::characterise::contact::GreenwoodTripp;
use topo::physics::contact::CachedContact;
use topo::physics::flow_factors::Smooth;
use topo::physics::ring_pack::run_ring_pack;
use topo::pipeline::simulate::config::ModelConfig;
use topo::pipeline::simulate::{build_model, cylinder_model, settling_model};

fn cpu_time() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn main() {
    let lp_index: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let cfg = ModelConfig::load(Path::new(
        &std::env::var("TOPO_PIPELINES").unwrap_or("pipelines".into()),
    ))
    .expect("pipelines/ loads");
    let lp = cfg.load_map[lp_index - 1].clone();
    let sigma = 0.4e-6;
    let model = build_model(&cfg, &lp, sigma).expect("model");
    let cyl = cylinder_model(&cfg, &lp).expect("cylinder");
    let contact = GreenwoodTripp::new(
        std::env::var("GT_EBS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0.05),
        std::env::var("GT_SOB")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0.01),
        sigma,
        82.6e9,
    )
    .expect("gt");
    let contact = CachedContact::new(&contact, sigma);
    // the settling cycles of simulate.toml first (coarse numerics), as `topo simulate` runs a case
    let mut model = model;
    if let Some(coarse) = settling_model(&cfg, &lp, sigma).expect("settling model") {
        let (t0, c0) = (Instant::now(), cpu_time());
        let r = run_ring_pack(&coarse, cyl.as_ref(), &Smooth, &contact).expect("settling run");
        let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_time() - c0);
        println!(
            "settling: {} cycles at {:.2} deg, {} face cells: {:.3} s CPU/cycle ({:.3} s wall/cycle), {cpu:.2} s CPU in all",
            r.cycles,
            coarse.step.to_degrees(),
            cfg.settings.settle_cells_per_ring,
            cpu / r.cycles as f64,
            wall / r.cycles as f64
        );
        model.start = Some(r.end_state);
    }
    let (t0, c0) = (Instant::now(), cpu_time());
    let r = run_ring_pack(&model, cyl.as_ref(), &Smooth, &contact).expect("run");
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_time() - c0);
    println!(
        "load point {lp_index} ({:.0} rpm, {:.0} %): {} cycles ({}), change {:.2e}; {:.3} s CPU/cycle ({:.3} s wall/cycle); {:.2} Newton its per land step, {:.2} film solves per ring step, {} unbalanced twist steps",
        lp.rpm(),
        lp.load * 100.0,
        r.cycles,
        if r.periodic { "periodic" } else { "not periodic" },
        r.periodic_change,
        cpu / r.cycles as f64,
        wall / r.cycles as f64,
        r.mean_iterations,
        r.mean_twist_evaluations,
        r.twist_unbalanced_steps
    );
    for (i, ring) in r.rings.iter().enumerate() {
        let its = r.trace.iter().map(|t| t.rings[i].iterations as f64).sum::<f64>() / r.trace.len() as f64;
        let twist = r.trace.iter().map(|t| t.rings[i].twist.abs()).fold(0.0, f64::max);
        println!(
            "  {:>6}: h_min {:.3} um, FMEP {:.4} bar, power {:.1} W, asperity share {:.2}, wear {:.2e} um/h, max lift {:.2}, |twist| <= {:.3} mrad, {its:.2} Newton its per step",
            ring.name,
            ring.h_min * 1e6,
            ring.fmep * 1e-5,
            ring.mean_power,
            ring.asperity_share,
            ring.wear_rate * 3.6e9,
            ring.max_lift,
            twist * 1e3
        );
    }
    println!(
        "  pack FMEP {:.4} bar; blow-by {:.1} l/min; p_cyl peak {:.1} bar; 2nd land peak {:.1} bar ({:.1} % of peak); LOC evap {:.3} / throw-off {:.3} / blow-up {:.3} g/h; liner wear {:.2e} um/h; oil balance {:.1e}",
        r.fmep * 1e-5,
        r.blow_by_l_min,
        r.p_cyl_peak * 1e-5,
        r.p2_peak * 1e-5,
        100.0 * r.p2_peak / r.p_cyl_peak,
        r.oil_evaporation * 3.6e6,
        r.oil_throw_off * 3.6e6,
        r.oil_blow_up * 3.6e6,
        r.liner_wear_rate * 3.6e9,
        r.oil_balance
    );
}
