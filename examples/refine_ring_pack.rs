//! Refinement study of the ring pack (issue 5): `cargo run --release --example refine_ring_pack -- MODE [LP]
//! [CYCLES]`, default numerics of `pipelines/` on the bench surface of `bench_ring_pack` (Greenwood–Tripp,
//! σ 0.4 µm, smooth flow factors), no liner-film extrapolation, periodicity tolerance of the TOML.
//!
//! * `step`: crank step 1, 0.5, 0.25, 0.125, 0.0625 deg with the liner record refined with it;
//! * `cells`: face cells 40, 60, 80, 120, 160, 240 per ring;
//! * `all`: the defaults against step and liner halved with the face cells doubled (the criterion);
//! * `settle`: the defaults alone (with CYCLES ~100: how the pack approaches its periodic state);
//! * `presettle`: settling cycles (env SETTLE, SETTLE_STEP deg, SETTLE_CELLS) then FINE cycles at the
//!   defaults from their end state, against the defaults alone and a CYCLES-capped reference;
//! * `ring`: the default top ring alone (`RingCycleConfig::default_top_ring`, fired, 0.4 µm supplied from
//!   below) until periodic, face cells 60 … 480: friction work and the net oil it moves up per cycle.
//!
//! CYCLES (default 3) caps the cycles; give ~40 to compare periodic states.
use std::path::Path;
use topo::characterise::contact::GreenwoodTripp;
use topo::physics::contact::CachedContact;
use topo::physics::flow_factors::Smooth;
use topo::physics::reynolds::Supply;
use topo::physics::ring_cycle::{run_ring_cycle, RingCycleConfig, SimpleFiredCylinder};
use topo::physics::ring_pack::{run_ring_pack, RingPackResult};
use topo::pipeline::simulate::config::ModelConfig;
use topo::pipeline::simulate::{build_model, cylinder_model, settling_model};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("all", String::as_str);
    let lp: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let cycles: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let cfg = ModelConfig::load(Path::new("pipelines")).expect("pipelines/ loads (run from the crate root)");
    let gt = GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).expect("contact");
    let contact = CachedContact::new(&gt, 0.4e-6);
    if mode == "ring" {
        return single_ring(&contact);
    }
    let cylinder = cylinder_model(&cfg, &cfg.load_map[lp - 1]).expect("cylinder");
    let (step0, cells0, liner0) = (
        cfg.settings.crank_step.to_degrees(),
        cfg.settings.cells_per_ring,
        cfg.settings.liner_cells,
    );
    let run = |step_deg: f64, cells: usize, liner: usize| -> RingPackResult {
        let mut c = cfg.clone();
        c.settings.crank_step = step_deg.to_radians();
        c.settings.cells_per_ring = cells;
        let mut m = build_model(&c, &c.load_map[lp - 1], 0.4e-6).expect("model");
        m.liner_cells = liner;
        m.max_cycles = cycles;
        m.film_extrapolation = false;
        if let Some(t) = std::env::var("TOL").ok().and_then(|s| s.parse().ok()) {
            m.periodic_tolerance = t;
        }
        run_ring_pack(&m, cylinder.as_ref(), &Smooth, &contact).expect("ring pack")
    };
    let row = |label: String, r: &RingPackResult, base: Option<&RingPackResult>| {
        let d = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        let rel = base.map_or(String::new(), |b| {
            format!(
                " ({:+.3} % power, {:+.3} % blow-by)",
                d(r.mean_power, b.mean_power),
                d(r.blow_by, b.blow_by)
            )
        });
        println!(
            "{label}: {:.2} W{rel}; rings {:.2} / {:.2} / {:.2} W; blow-by {:.4e} kg/s; {} cycles, change {:.1e}",
            r.mean_power,
            r.rings[0].mean_power,
            r.rings[1].mean_power,
            r.rings[2].mean_power,
            r.blow_by,
            r.cycles,
            r.periodic_change
        );
    };
    println!("load point {lp}, at most {cycles} cycles");
    match mode {
        "step" => {
            let mut last: Option<RingPackResult> = None;
            for k in 0..5 {
                let s = 4.0 * step0 / f64::from(1 << k);
                let r = run(s, cells0, liner0 * (1 << k) / 4);
                row(format!("step {s} deg"), &r, last.as_ref());
                last = Some(r);
            }
        }
        "settle" => row("defaults".into(), &run(step0, cells0, liner0), None),
        "presettle" => {
            // coarse settling cycles (SETTLE, at SETTLE_STEP deg and SETTLE_CELLS), then FINE default cycles
            let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
            let (nc, sc, cc, nf) = (
                env("SETTLE", 24.0) as usize,
                env("SETTLE_STEP", 1.0),
                env("SETTLE_CELLS", 40.0) as usize,
                env("FINE", 4.0) as usize,
            );
            let mut c = cfg.clone();
            (
                c.settings.settle_cycles,
                c.settings.settle_crank_step,
                c.settings.settle_cells_per_ring,
            ) = (nc, sc.to_radians(), cc);
            let m = settling_model(&c, &c.load_map[lp - 1], 0.4e-6)
                .expect("model")
                .expect("SETTLE > 0");
            let t = std::time::Instant::now();
            let coarse = run_ring_pack(&m, cylinder.as_ref(), &Smooth, &contact).expect("ring pack");
            let tc = t.elapsed().as_secs_f64();
            row(
                format!("{nc} settling cycles at {sc} deg, {cc} cells ({tc:.1} s)"),
                &coarse,
                None,
            );
            let mut m = build_model(&cfg, &cfg.load_map[lp - 1], 0.4e-6).expect("model");
            m.max_cycles = nf;
            m.start = Some(coarse.end_state.clone());
            let t = std::time::Instant::now();
            let fine = run_ring_pack(&m, cylinder.as_ref(), &Smooth, &contact).expect("ring pack");
            let tf = t.elapsed().as_secs_f64();
            row(format!("then {nf} cycles at the defaults ({tf:.1} s)"), &fine, None);
            let mut m = build_model(&cfg, &cfg.load_map[lp - 1], 0.4e-6).expect("model");
            let t = std::time::Instant::now();
            let plain = run_ring_pack(&m, cylinder.as_ref(), &Smooth, &contact).expect("ring pack");
            row(
                format!(
                    "defaults alone ({} cycles, {:.1} s)",
                    m.max_cycles,
                    t.elapsed().as_secs_f64()
                ),
                &plain,
                None,
            );
            m.max_cycles = cycles;
            m.film_extrapolation = false;
            m.periodic_tolerance = 2e-4;
            let reference = run_ring_pack(&m, cylinder.as_ref(), &Smooth, &contact).expect("ring pack");
            row("reference".into(), &reference, None);
        }
        "cells" => {
            let mut last: Option<RingPackResult> = None;
            for n in [40, 60, 80, 120, 160, 240] {
                let r = run(step0, n, liner0);
                row(format!("{n} face cells"), &r, last.as_ref());
                last = Some(r);
            }
        }
        _ => {
            let a = run(step0, cells0, liner0);
            row("defaults".into(), &a, None);
            let e = run(0.5 * step0, 2 * cells0, 2 * liner0);
            row("step and liner halved, face cells doubled".into(), &e, Some(&a));
        }
    }
}

fn single_ring(contact: &CachedContact) {
    for n in [60usize, 120, 240, 480] {
        let mut cfg = RingCycleConfig::default_top_ring(n, 0.25);
        cfg.supply_below = Supply::Film(0.4e-6);
        cfg.initial_liner_film = 0.4e-6;
        cfg.max_cycles = 30;
        cfg.periodic_tol = 1e-5;
        let cylinder = SimpleFiredCylinder::default_engine(cfg.crank);
        let r = run_ring_cycle(&cfg, &cylinder, &Smooth, contact).expect("ring cycle");
        println!(
            "top ring, {n} face cells: friction work {:.4} J, smallest film {:.4} um, net oil up {:.4e} mm3/cycle, {} cycles{}",
            r.friction_work,
            r.h_min * 1e6,
            r.oil_up_top * 1e9,
            r.cycles,
            if r.periodic { "" } else { " (not periodic)" }
        );
    }
}
