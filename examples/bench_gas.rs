//! Cost per ring-pack gas-network step and the default engine's blow-by at 1600 rpm, full load.
//!
//! `cargo run --release --example bench_gas [-- rpm load step_deg cycles]`
use std::time::Instant;
use topo::physics::cylinder::{CylinderPressure, Wiebe, WiebeParams};
use topo::physics::gas::ring_pack::{LAND_2, TOP_LAND};
use topo::physics::gas::{normal_litres_per_minute, GasProperties, RingPackGas, RingPackGeometry, RingPackInputs};

/// CPU time of this thread, s (Linux /proc/self/schedstat, ns on CPU): the machine is shared, so wall
/// time overstates the cost.
fn cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse::<f64>().ok().map(|ns| ns * 1e-9)
}

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let rpm = args.first().copied().unwrap_or(1600.0);
    let load = args.get(1).copied().unwrap_or(1.0);
    let step_deg = args.get(2).copied().unwrap_or(0.25);
    let cycles = args.get(3).copied().unwrap_or(6.0) as usize;
    let cyl = Wiebe::new(WiebeParams {
        load,
        ..Default::default()
    })
    .expect("default Wiebe");
    let geom = RingPackGeometry::default();
    let gas = GasProperties::default();
    let omega = rpm * std::f64::consts::PI / 30.0;
    let dphi = step_deg.to_radians();
    let dt = dphi / omega;
    let n = (4.0 * std::f64::consts::PI / dphi).round() as usize;
    let mut inp = RingPackInputs::nominal(&geom, cyl.pressure(-std::f64::consts::PI), 340.0, 1.013e5, 360.0);
    let mut pack = RingPackGas::new(geom, gas, &inp).expect("ring pack");
    let t0 = Instant::now();
    let c0 = cpu_time();
    let mut steps = 0usize;
    let mut iters = 0usize;
    for c in 0..cycles {
        let (mut bb, mut bback, mut p2max, mut p1max, mut pcmax) = (0.0, 0.0, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let phi = -std::f64::consts::PI + (i + 1) as f64 * dphi;
            inp.p_cylinder = cyl.pressure(phi);
            inp.t_cylinder = cyl.temperature(phi);
            let s = pack.step(dt, &inp).expect("step");
            steps += 1;
            iters += s.newton_iterations;
            bb += s.blow_by * dt;
            bback += s.blow_back.max(0.0) * dt;
            p2max = p2max.max(s.pressures[LAND_2]);
            p1max = p1max.max(s.pressures[TOP_LAND]);
            pcmax = pcmax.max(inp.p_cylinder);
        }
        let period = n as f64 * dt;
        println!(
            "cycle {c}: blow-by {:.2} l/min (normal, {:.3e} kg/cycle), blow-back {:.3e} kg/cycle, peak p_cyl {:.1} bar, top land {:.1} bar, 2nd land {:.1} bar ({:.1} % of peak firing)",
            normal_litres_per_minute(bb / period, &gas),
            bb,
            bback,
            pcmax / 1e5,
            p1max / 1e5,
            p2max / 1e5,
            100.0 * p2max / pcmax
        );
    }
    let el = t0.elapsed().as_secs_f64();
    if let (Some(a), Some(b)) = (c0, cpu_time()) {
        println!(
            "CPU time {:.3} s: {:.3} us/step, {:.2} ms per cycle",
            b - a,
            (b - a) / steps as f64 * 1e6,
            (b - a) / cycles as f64 * 1e3
        );
    }
    println!(
        "{steps} steps in {el:.3} s wall: {:.3} us/step, {:.2} Newton iterations/step, {:.1} ms per cycle at {step_deg} deg",
        el / steps as f64 * 1e6,
        iters as f64 / steps as f64,
        el / cycles as f64 * 1e3
    );
}
