//! Film-solver benchmark: `cargo run --release --example bench_reynolds`.
//!
//! Reports (one core): microseconds per time step at 200 cells (B1 pad oscillating with sliding, fixed
//! gap per step; and the ring face with the load balance as an extra unknown), Newton iterations per step,
//! and the wall time of a full single-ring cycle at 0.25 deg (default engine, Greenwood–Tripp contact with
//! F_5/2 by quadrature, tabulated), at 200 and 100 cells; then the cycle with the library Greenwood–Tripp
//! at the bundled liners' stiff values (eta beta sigma 0.1, sigma/beta 0.04, E* 82.6 GPa), exact and
//! wrapped in `CachedContact`. `bench_reynolds ring` skips the pad, `bench_reynolds ring fast` also the
//! library curve.
use std::time::Instant;

/// CPU time of this thread on the CPU, s (/proc/self/schedstat, ns; wall time if unavailable). The machine
/// is shared, so wall time overstates the cost; both are printed.
fn cpu_time() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(f64::NAN, |ns| ns * 1e-9)
}
use topo::physics::contact::ContactCurve;
use topo::physics::flow_factors::Smooth;
use topo::physics::reynolds::{FilmInput, FilmSolver, GapProfile, ReynoldsParams, Supply};
use topo::physics::ring_cycle::{run_ring_cycle, RingCycleConfig, SimpleFiredCylinder};

/// Greenwood–Tripp with F_5/2 tabulated from Simpson quadrature (eta beta sigma 0.04, sigma/beta 0.004,
/// E' 130 GPa).
struct Gt {
    sigma: f64,
    k_e: f64,
    f: Vec<f64>,
}
const H0: f64 = -3.0;
const DH: f64 = 0.005;
impl Gt {
    fn new(sigma: f64) -> Self {
        let k = 16.0 * 2f64.sqrt() * std::f64::consts::PI / 15.0 * 0.04f64.powi(2) * 0.004f64.sqrt();
        let f = (0..=1500)
            .map(|i| {
                let h = H0 + i as f64 * DH;
                let (m, tmax) = (1200, 12.0);
                let dt = tmax / m as f64;
                let g = |t: f64| t.powf(2.5) * (-0.5 * (h + t) * (h + t)).exp();
                let mut s = g(0.0) + g(tmax);
                for j in 1..m {
                    s += if j % 2 == 1 { 4.0 } else { 2.0 } * g(j as f64 * dt);
                }
                s * dt / 3.0 / (2.0 * std::f64::consts::PI).sqrt()
            })
            .collect();
        Gt {
            sigma,
            k_e: k * 1.3e11,
            f,
        }
    }
    fn seg(&self, h: f64) -> (usize, f64) {
        let s = ((h / self.sigma - H0) / DH).max(0.0);
        let k = (s.floor() as usize).min(self.f.len() - 2);
        (k, (s - k as f64).min(1.0))
    }
}
impl ContactCurve for Gt {
    fn pressure(&self, h: f64) -> f64 {
        let (k, w) = self.seg(h);
        self.k_e * ((1.0 - w) * self.f[k] + w * self.f[k + 1])
    }
    fn area_ratio(&self, _: f64) -> f64 {
        0.0
    }
    fn pressure_slope(&self, h: f64) -> f64 {
        let (k, _) = self.seg(h);
        self.k_e * (self.f[k + 1] - self.f[k]) / (DH * self.sigma)
    }
}

fn main() {
    // `bench_reynolds ring` skips the pad benchmark (for profiling the cycle alone)
    let ring_only = std::env::args().nth(1).is_some_and(|a| a == "ring");
    if !ring_only {
        pad();
    }
    ring();
}

fn pad() {
    // 1. Transient B1 pad at 200 cells.
    let l = 0.0762;
    let gap = |x: f64| 25.4e-6 + 25.4e-6 * (2.0 * x / l - 1.0).powi(2);
    let mut s = FilmSolver::new(GapProfile::from_fn(200, l, gap).unwrap(), 0.0);
    let contact = topo::physics::contact::NoContact;
    let mut inp = FilmInput {
        mu: 0.039,
        u_mean: 2.285,
        u_slide: 4.57,
        sigma: 0.0,
        p_left: 0.0,
        p_right: 0.0,
        p_cav: 0.0,
        cav_split: 0,
        p_cav_left: 0.0,
        supply_left: Supply::Film(20e-6),
        supply_right: Supply::Flooded,
        dt: None,
        flow: &Smooth,
        contact: &contact,
        boundary_friction: 0.0,
        load: None,
        pressure_viscosity: Default::default(),
    };
    let params = ReynoldsParams::default();
    s.solve(&inp, &params).unwrap();
    let steps = 20_000;
    let dt = 0.02 / 200.0;
    inp.dt = Some(dt);
    let mut iters = 0;
    let t = Instant::now();
    let c0 = cpu_time();
    for k in 1..=steps {
        s.set_offset(15e-6 * (2.0 * std::f64::consts::PI * k as f64 / 200.0).sin());
        iters += s.solve(&inp, &params).unwrap().iterations;
    }
    let el = t.elapsed().as_secs_f64();
    let cpu = cpu_time() - c0;
    println!(
        "reynolds::transient_pad/200: {:.1} us per step CPU ({:.1} wall), {:.2} Newton iterations per step, {:.0} ns per cell per iteration (CPU)",
        cpu / steps as f64 * 1e6,
        el / steps as f64 * 1e6,
        iters as f64 / steps as f64,
        cpu / (iters as f64 * 200.0) * 1e9
    );
}

fn ring() {
    // 2. Ring cycle, default engine, 0.25 deg, 200 and 100 cells: one cycle from the start, then the run to
    //    periodicity; then the library Greenwood-Tripp (exact F_5/2 by quadrature at every call) at the
    //    bundled liners' stiff values.
    let gt = Gt::new(0.4e-6);
    for (cells, cycles) in [(200usize, 1usize), (200, 8), (100, 1), (100, 8)] {
        let mut cfg = RingCycleConfig::default_top_ring(cells, 0.25);
        cfg.max_cycles = cycles;
        let gas = SimpleFiredCylinder::default_engine(cfg.crank);
        let t = Instant::now();
        let c0 = cpu_time();
        let r = run_ring_cycle(&cfg, &gas, &Smooth, &gt).unwrap();
        let el = t.elapsed().as_secs_f64();
        let cpu = cpu_time() - c0;
        let nsteps = r.steps.len() * r.cycles;
        println!(
            "ring_cycle::top_ring/{cells} cells, 0.25 deg: {} cycle(s) in {:.3} s CPU ({:.3} s wall; {:.3} s CPU per cycle, {:.1} us per step incl. load balance), {:.2} Newton iterations per step; h_min {:.3} um, FMEP {:.4} bar, mean friction power {:.1} W, periodic {}",
            r.cycles,
            cpu,
            el,
            cpu / r.cycles as f64,
            cpu / nsteps as f64 * 1e6,
            r.mean_iterations,
            r.h_min * 1e6,
            r.fmep / 1e5,
            r.mean_power,
            r.periodic
        );
    }
    if std::env::args().nth(2).is_some_and(|a| a == "fast") {
        return;
    }
    let lib = topo::characterise::contact::GreenwoodTripp::new(0.1, 0.04, 0.4e-6, 82.6e9).unwrap();
    for cells in [200usize, 100] {
        let cfg = RingCycleConfig::default_top_ring(cells, 0.25);
        let gas = SimpleFiredCylinder::default_engine(cfg.crank);
        let c0 = cpu_time();
        let r = run_ring_cycle(&cfg, &gas, &Smooth, &lib).unwrap();
        let cpu = cpu_time() - c0;
        let cached = topo::physics::contact::CachedContact::new(&lib, cfg.sigma);
        let c1 = cpu_time();
        let rc = run_ring_cycle(&cfg, &gas, &Smooth, &cached).unwrap();
        let cpu_c = cpu_time() - c1;
        println!(
            "ring_cycle::top_ring_cached_gt(0.1, 0.04)/{cells} cells, 0.25 deg: {} cycles, {:.3} s CPU per cycle, {:.2} Newton iterations per step; h_min {:.4} um (exact curve {:.4}), FMEP {:.5} bar (exact {:.5})",
            rc.cycles,
            cpu_c / rc.cycles as f64,
            rc.mean_iterations,
            rc.h_min * 1e6,
            r.h_min * 1e6,
            rc.fmep / 1e5,
            r.fmep / 1e5
        );
        println!(
            "ring_cycle::top_ring_library_gt(0.1, 0.04)/{cells} cells, 0.25 deg: {} cycles, {:.3} s CPU per cycle, {:.2} Newton iterations per step, {} sub-stepped steps; h_min {:.3} um, FMEP {:.4} bar",
            r.cycles,
            cpu / r.cycles as f64,
            r.mean_iterations,
            r.substepped,
            r.h_min * 1e6,
            r.fmep / 1e5
        );
    }
}
