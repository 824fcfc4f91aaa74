//! Tests of the film solver (physics.md §2 benchmarks B1–B3, transient squeeze mass balance, half-Sommerfeld
//! and Swift–Stieber differences, bad input) and of the single-ring cycle.
use topo::physics::contact::NoContact;
use topo::physics::flow_factors::Smooth;
use topo::physics::reynolds::{
    Cavitation, FilmInput, FilmSolver, GapProfile, ReynoldsError, ReynoldsParams, Supply, TimeScheme, Transport,
};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn steady_input(mu: f64, u: f64) -> FilmInput<'static> {
    FilmInput {
        mu,
        u_mean: 0.5 * u,
        u_slide: u,
        sigma: 0.0,
        p_left: 0.0,
        p_right: 0.0,
        p_cav: 0.0,
        cav_split: 0,
        p_cav_left: 0.0,
        supply_left: Supply::Flooded,
        supply_right: Supply::Flooded,
        dt: None,
        flow: &Smooth,
        contact: &NoContact,
        boundary_friction: 0.0,
        load: None,
        pressure_viscosity: Default::default(),
    }
}

/// Steady solve on a sequence of grids, each warm-started from the previous (coarse-to-fine).
fn ladder(
    ns: &[usize],
    length: f64,
    gap: impl Fn(f64) -> f64 + Copy,
    inp: &FilmInput,
    params: &ReynoldsParams,
) -> Vec<FilmSolver> {
    let mut out: Vec<FilmSolver> = Vec::new();
    for &n in ns {
        let mut s = FilmSolver::new(GapProfile::from_fn(n, length, gap).unwrap(), 0.0);
        if let Some(prev) = out.last() {
            s.warm_start_from(prev);
        }
        let info = s.solve(inp, params).unwrap_or_else(|e| panic!("n = {n}: {e}"));
        assert!(info.residual <= params.tol);
        out.push(s);
    }
    out
}

/// First face where the film ruptures (theta drops below 1 after a full cell), m.
fn rupture(s: &FilmSolver, from: usize) -> f64 {
    let th = s.theta();
    for i in from.max(1)..th.len() {
        if th[i] < 1.0 - 1e-12 && th[i - 1] >= 1.0 - 1e-12 {
            return i as f64 * s.dx();
        }
    }
    f64::NAN
}

/// First face after `from` where the film reforms (a cavitated cell followed by a full one), m. The
/// reforming cell is partly filled: its fill fraction locates the front inside it.
fn reformation(s: &FilmSolver, from: usize) -> f64 {
    let th = s.theta();
    for i in from.max(1)..th.len() {
        if th[i] >= 1.0 - 1e-12 && th[i - 1] < 1.0 - 1e-12 {
            return i as f64 * s.dx();
        }
    }
    f64::NAN
}

const B1_L: f64 = 0.0762;
fn b1_gap(x: f64) -> f64 {
    25.4e-6 + 25.4e-6 * (2.0 * x / B1_L - 1.0).powi(2)
}

#[test]
fn b1_parabolic_slider_jfo() {
    let inp = steady_input(0.039, 4.57);
    let params = ReynoldsParams {
        tol: 1e-12,
        max_iter: 200,
        ..Default::default()
    };
    let ns = [250, 500, 1000, 2000, 4000, 8000, 16000, 32000, 64000];
    let sols = ladder(&ns, B1_L, b1_gap, &inp, &params);
    println!("B1 JFO grid refinement (reference: load 101.3495 kN/m, p_max 3.591787 MPa, rupture 0.678934, theta_out 0.564035)");
    println!(
        "{:>7} {:>12} {:>12} {:>10} {:>10} {:>10}",
        "N", "load kN/m", "p_max MPa", "x_c/L", "theta_out", "rel load"
    );
    for s in &sols {
        let o = s.outputs(&inp);
        let th_out = o.flux_right / (inp.u_mean * b1_gap(B1_L));
        println!(
            "{:>7} {:>12.6} {:>12.7} {:>10.6} {:>10.6} {:>10.2e}",
            s.cells(),
            o.load_hydro / 1e3,
            o.p_max / 1e6,
            rupture(s, 0) / B1_L,
            th_out,
            rel(o.load_hydro, 101.3495e3)
        );
    }
    let s = sols.last().unwrap();
    let o = s.outputs(&inp);
    // physics.md B1 values, 7 significant digits: 1e-4 relative is the acceptance level.
    assert!(rel(o.load_hydro, 101.3495e3) < 1e-4, "load {}", o.load_hydro);
    assert!(rel(o.p_max, 3.591787e6) < 1e-4, "p_max {}", o.p_max);
    let th_out = o.flux_right / (inp.u_mean * b1_gap(B1_L));
    assert!(rel(th_out, 0.564035) < 1e-4, "theta_out {th_out}");
    // rupture located to the cell: two cells at N = 64000 is 3e-5 L
    assert!((rupture(s, 0) / B1_L - 0.678934).abs() < 2.0 / 64000.0 + 1e-5);
    // theta at the outlet from the last cell agrees with the flux-based value (theta h conserved)
    assert!(rel(*s.theta().last().unwrap(), 0.564035) < 1e-4);
}

/// Half-Sommerfeld load of B1 by direct quadrature of the full-Sommerfeld solution (independent of the
/// solver): p'(x) = 6 mu U (h - h*)/h³, h* = int h^-2 / int h^-3, p(0) = 0; load = int max(p, 0).
fn b1_half_sommerfeld_load() -> f64 {
    let m = 200_000;
    let dx = B1_L / m as f64;
    let (mut i2, mut i3) = (0.0, 0.0);
    for k in 0..m {
        let h = b1_gap((k as f64 + 0.5) * dx);
        i2 += dx / (h * h);
        i3 += dx / (h * h * h);
    }
    let hs = i2 / i3;
    let (mut p, mut load) = (0.0f64, 0.0);
    for k in 0..m {
        let h = b1_gap((k as f64 + 0.5) * dx);
        let dp = 6.0 * 0.039 * 4.57 * (h - hs) / (h * h * h) * dx;
        load += (p + 0.5 * dp).max(0.0) * dx;
        p += dp;
    }
    load
}

#[test]
fn b1_half_sommerfeld_differs_from_jfo() {
    let inp = steady_input(0.039, 4.57);
    let hs = ReynoldsParams {
        cavitation: Cavitation::HalfSommerfeld,
        tol: 1e-12,
        ..Default::default()
    };
    let sols = ladder(&[1000, 4000, 16000], B1_L, b1_gap, &inp, &hs);
    let w_hs = sols.last().unwrap().outputs(&inp).load_hydro;
    let w_ref = b1_half_sommerfeld_load();
    println!(
        "B1 half-Sommerfeld load {:.4} kN/m (quadrature {:.4}), JFO reference 101.3495",
        w_hs / 1e3,
        w_ref / 1e3
    );
    // second-order scheme at N = 16000: 1e-5 covers discretisation and quadrature error
    assert!(rel(w_hs, w_ref) < 1e-5, "{w_hs} vs {w_ref}");
    // the JFO load must differ by far more than the discretisation error
    assert!(rel(w_hs, 101.3495e3) > 0.01, "HS {w_hs} too close to JFO");
}

const B2_L: f64 = 0.0762;

/// Simpson integral of f over [a, b] with m (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, m: usize) -> f64 {
    let d = (b - a) / m as f64;
    let mut s = f(a) + f(b);
    for i in 1..m {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * d);
    }
    s * d / 3.0
}

/// Bisection for a sign change of g on [a, b].
fn bisect(g: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let ga = g(a);
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if (g(m) > 0.0) == (ga > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// Steady JFO film zone [x_r, x_c] of a slider under one moving surface (my derivation, independent of the
/// solver): in the full film the flux is q = U h_c / 2 with h_c = h(x_c) (p' = 0 at rupture, 2.10), so
/// p' = 6 mu U (h - h_c)/h³; p(x_r) = p(x_c) = 0 fixes x_r by int_{x_r}^{x_c} (h - h_c)/h³ dx = 0. Returns
/// (x_r, load, p_max) for given x_c.
fn film_zone(h: impl Fn(f64) -> f64 + Copy, x_c: f64, x_lo: f64, mu: f64, u: f64) -> (f64, f64, f64) {
    let hc = h(x_c);
    let g = |x: f64| (h(x) - hc) / h(x).powi(3);
    let xr = bisect(|xr| simpson(g, xr, x_c, 4000), x_lo, x_c - 1e-9);
    let p = |x: f64| 6.0 * mu * u * simpson(g, xr, x, 400);
    let m = 2000;
    let d = (x_c - xr) / m as f64;
    let (mut load, mut pmax) = (0.0, 0.0f64);
    for i in 0..m {
        let pi = p(xr + (i as f64 + 0.5) * d);
        load += pi * d;
        pmax = pmax.max(pi);
    }
    (xr, load, pmax)
}

#[test]
fn b2_ring_to_ring_transport() {
    let inp = steady_input(0.039, 4.57);
    let params = ReynoldsParams {
        tol: 1e-12,
        max_iter: 200,
        ..Default::default()
    };
    for (widen, w2_ref, p2_ref, xr_ref, xc_ref, th_ref) in [
        (2.0e-6, 10.8459e3, 0.71552e6, 0.256600, 0.611052, 0.542670),
        (5.0e-6, 0.0, 0.0, f64::NAN, f64::NAN, f64::NAN),
    ] {
        let gap = move |x: f64| {
            if x < B2_L {
                b1_gap(x)
            } else {
                25.4e-6 + widen + 25.4e-6 * (2.0 * (x - B2_L) / B2_L - 1.0).powi(2)
            }
        };
        let ns = [500, 1000, 2000, 4000, 8000, 16000, 32000, 64000, 128000];
        let sols = ladder(&ns, 2.0 * B2_L, gap, &inp, &params);
        println!(
            "B2 (slider 2 wider by {:.0} um) grid refinement; reference slider-2 load {:.4} kN/m, p_max {:.5} MPa",
            widen * 1e6,
            w2_ref / 1e3,
            p2_ref / 1e6
        );
        println!(
            "{:>7} {:>12} {:>12} {:>12} {:>10} {:>10} {:>10}",
            "N", "W1 kN/m", "W2 kN/m", "p2max MPa", "x_r", "x_c", "theta_out"
        );
        let mut last = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for s in &sols {
            let n = s.cells();
            let half = n / 2;
            let p = s.pressure();
            let w1: f64 = p[..half].iter().sum::<f64>() * s.dx();
            let w2: f64 = p[half..].iter().sum::<f64>() * s.dx();
            let p2 = p[half..].iter().cloned().fold(0.0, f64::max);
            let xr = (reformation(s, half) - B2_L) / B2_L;
            let xc = (rupture(s, half + 1) - B2_L) / B2_L;
            let h_out = gap(2.0 * B2_L);
            let th = s.outputs(&inp).flux_right / (inp.u_mean * h_out);
            println!(
                "{:>7} {:>12.6} {:>12.6} {:>12.7} {:>10.6} {:>10.6} {:>10.6}",
                n,
                w1 / 1e3,
                w2 / 1e3,
                p2 / 1e6,
                xr,
                xc,
                th
            );
            last = (w1, w2, p2, xr, xc, th);
        }
        let (w1, w2, p2, xr, xc, th) = last;
        // slider 1 is B1 unchanged
        assert!(rel(w1, 101.3495e3) < 1e-4, "W1 {w1}");
        if w2_ref > 0.0 {
            // Own derivation: slider 1 ruptures where x_r = 0 (flooded inlet at p = 0); its streamers carry
            // theta h = h_c1 into slider 2, whose full film must pass the same flux: it ruptures where
            // h = h_c1 and reforms where the pressure integral closes (film_zone).
            let xc1 = bisect(
                |xc| {
                    let hc = b1_gap(xc);
                    simpson(|x| (b1_gap(x) - hc) / b1_gap(x).powi(3), 0.0, xc, 4000)
                },
                0.55 * B2_L,
                0.95 * B2_L,
            );
            let hc1 = b1_gap(xc1);
            let s2 = 0.5 + 0.5 * ((hc1 - 25.4e-6 - widen) / 25.4e-6).sqrt();
            let (xr_d, w2_d, p2_d) = film_zone(gap, B2_L + s2 * B2_L, B2_L + 1e-9, 0.039, 4.57);
            println!(
                "B2 derivation: slider-1 rupture {:.6}, theta h {:.5} um; slider 2 x_r {:.6}, x_c {:.6}, load {:.4} kN/m, p_max {:.5} MPa",
                xc1 / B2_L, hc1 * 1e6, (xr_d - B2_L) / B2_L, s2, w2_d / 1e3, p2_d / 1e6
            );
            // derivation vs physics.md (both semi-analytic): 1e-4
            assert!(rel(w2_d, w2_ref) < 1e-4 && rel(p2_d, p2_ref) < 1e-4 && (s2 - xc_ref).abs() < 1e-5);
            // solver vs derivation: 1e-4 on load and peak
            assert!(rel(w2, w2_d) < 1e-4 && rel(p2, p2_d) < 1e-4, "{w2} {p2}");
            // derivation in the note: 1e-4 on loads and pressures, fronts to two cells (1.6e-5 of L) + 1e-5
            assert!(rel(w2, w2_ref) < 1e-4, "W2 {w2}");
            assert!(rel(p2, p2_ref) < 1e-4, "p2 {p2}");
            assert!((xr - xr_ref).abs() < 3e-5, "x_r {xr}");
            assert!((xc - xc_ref).abs() < 3e-5, "x_c {xc}");
            assert!(rel(th, th_ref) < 1e-4, "theta_out {th}");
            // a flooded slider 2 would carry 86.36 kN/m: the conserving scheme must be far from it
            assert!(w2 < 0.2 * 86.3598e3);
        } else {
            // the supplied film 28.65 um never fills a gap >= 30.4 um: no pressure (exactly 0 in the
            // limit; the Newton iterate may leave round-off far below the 1e-12 residual tolerance)
            assert!(w2 <= 1e-12 * w1, "W2 {w2}");
            // all of slider 1's flow leaves at the outlet
            let q1 = 0.5 * 4.57 * 28.65298e-6;
            assert!(rel(s_flux(&sols), q1) < 1e-4);
        }
    }
}

fn s_flux(sols: &[FilmSolver]) -> f64 {
    sols.last().unwrap().outputs(&steady_input(0.039, 4.57)).flux_right
}

const B3_L: f64 = 0.020;
fn b3_gap(x: f64) -> f64 {
    let base = 1.1e-6 - 0.1e-6 * x / B3_L;
    if (0.004..0.010).contains(&x) {
        base + 0.4e-6
    } else {
        base
    }
}

#[test]
fn b3_pocketed_slider() {
    // 1e-11: at N = 128000 the flux differences reach round-off near 1e-12
    let params = ReynoldsParams {
        tol: 1e-11,
        max_iter: 200,
        ..Default::default()
    };
    let ns = [500, 1000, 2000, 4000, 8000, 16000, 32000, 64000, 128000];
    for (pb, xr_ref, pmax_ref, w_ref) in [
        (0.0, 4.88617e-3, 36.54746e6, 305.3534e3),
        (0.1e6, 4.82308e-3, 36.94841e6, 310.2978e3),
    ] {
        let mut inp = steady_input(0.01, 1.0);
        inp.p_left = pb;
        inp.p_right = pb;
        let sols = ladder(&ns, B3_L, b3_gap, &inp, &params);
        println!(
            "B3 pocket, edge pressure {:.1} MPa; reference x_r {:.5} mm, p_max {:.5} MPa, load {:.4} kN/m",
            pb / 1e6,
            xr_ref * 1e3,
            pmax_ref / 1e6,
            w_ref / 1e3
        );
        println!(
            "{:>7} {:>10} {:>10} {:>12} {:>12} {:>10}",
            "N", "x_c mm", "x_r mm", "p_max MPa", "load kN/m", "rel load"
        );
        for s in &sols {
            let o = s.outputs(&inp);
            // load relative to the cavitation pressure (0) includes the edge pressure
            println!(
                "{:>7} {:>10.5} {:>10.5} {:>12.6} {:>12.5} {:>10.2e}",
                s.cells(),
                rupture(s, 0) * 1e3,
                reformation(s, 1) * 1e3,
                o.p_max / 1e6,
                o.load_hydro / 1e3,
                rel(o.load_hydro, w_ref)
            );
        }
        let s = sols.last().unwrap();
        let o = s.outputs(&inp);
        assert!(rel(o.load_hydro, w_ref) < 1e-4, "load {}", o.load_hydro);
        assert!(rel(o.p_max, pmax_ref) < 1e-4, "p_max {}", o.p_max);
        // fronts to two cells (3e-7 m) + rounding of the reference (1e-8 m)
        assert!(
            (reformation(s, 1) - xr_ref).abs() < 2.0 * B3_L / 128000.0 + 1e-8,
            "x_r {}",
            reformation(s, 1)
        );
        assert!(
            (rupture(s, 0) - 0.004).abs() < 2.0 * B3_L / 128000.0,
            "rupture at the pocket edge"
        );
    }
}

#[test]
fn b3_swift_stieber_and_half_sommerfeld_differ() {
    let inp = steady_input(0.01, 1.0);
    let ss = ReynoldsParams {
        tol: 1e-12,
        max_iter: 200,
        cavitation: Cavitation::SwiftStieber,
        ..Default::default()
    };
    let sols = ladder(&[1000, 4000, 16000, 64000], B3_L, b3_gap, &inp, &ss);
    println!("B3 Swift–Stieber refinement (reference 41.84938 MPa, 364.7895 kN/m)");
    for s in &sols {
        let o = s.outputs(&inp);
        println!(
            "{:>7} {:>12.6} MPa {:>12.5} kN/m",
            s.cells(),
            o.p_max / 1e6,
            o.load_hydro / 1e3
        );
    }
    let o = sols.last().unwrap().outputs(&inp);
    // physics.md value; 1e-4 at N = 64000 (the cut-off front has p' = 0, second-order convergence)
    assert!(rel(o.p_max, 41.84938e6) < 1e-4, "SS p_max {}", o.p_max);
    assert!(rel(o.load_hydro, 364.7895e3) < 1e-4, "SS load {}", o.load_hydro);
    let hs = ReynoldsParams {
        cavitation: Cavitation::HalfSommerfeld,
        ..ss
    };
    let o_hs = ladder(&[4000], B3_L, b3_gap, &inp, &hs)[0].outputs(&inp);
    println!(
        "B3 half-Sommerfeld p_max {:.4} MPa, load {:.3} kN/m (JFO 36.54746 MPa)",
        o_hs.p_max / 1e6,
        o_hs.load_hydro / 1e3
    );
    // the non-conserving models overpredict the peak by far more than any discretisation error
    assert!(o.p_max > 1.1 * 36.54746e6 && o_hs.p_max > 1.1 * 36.54746e6);
}

/// Content change of one step vs dt times the net edge inflow, relative to the larger of the two.
fn step_balance(before: f64, s: &FilmSolver, dt: f64, floor: f64) -> f64 {
    let (fl, fr) = s.edge_fluxes();
    let dc = s.content() - before;
    let net = dt * (fl - fr);
    (dc - net).abs() / dc.abs().max(net.abs()).max(floor)
}

/// Parallel plates of 10 mm on 200 cells, no sliding, 10 mPa s, edges at 0.1 MPa, cavitation at 0, the gap
/// 2 ± 0.5 µm at 50 Hz over 400 steps of one period: (solver full at t = 0, gap(t), steps, dt, input with
/// dt set).
fn squeeze_plates() -> (FilmSolver, impl Fn(f64) -> f64, usize, f64, FilmInput<'static>) {
    let (h_m, amp, omega) = (2e-6, 0.5e-6, 2.0 * std::f64::consts::PI * 50.0);
    let hgap = move |t: f64| h_m + amp * (omega * t).sin();
    let mut s = FilmSolver::new(GapProfile::from_fn(200, 0.01, |_| 0.0).unwrap(), hgap(0.0));
    s.set_uniform_state(1.0, 0.0);
    let steps = 400;
    let dt = 1.0 / 50.0 / steps as f64;
    let mut inp = steady_input(0.01, 0.0);
    inp.p_left = 0.1e6;
    inp.p_right = 0.1e6;
    inp.dt = Some(dt);
    (s, hgap, steps, dt, inp)
}

#[test]
fn transient_squeeze_cavity_grows_and_collapses() {
    // Parallel plates, L = 10 mm, no sliding, edges at 0.1 MPa, cavitation at 0: the plates first
    // separate (oil is sucked in from the edges, a cavity opens in the middle and grows), then approach
    // (the cavity fills and collapses, then the film is squeezed out).
    let (mut s, hgap, steps, dt, inp) = squeeze_plates();
    let (length, mu, n) = (0.01f64, inp.mu, s.cells()); // the plates of `squeeze_plates`
                                                        // 1e-14: the per-step balance is the Newton residual, so converge to round-off
    let params = ReynoldsParams {
        tol: 1e-14,
        max_iter: 80,
        ..Default::default()
    };
    let (mut worst, mut max_cav, mut iters) = (0.0f64, 0.0f64, 0usize);
    let mut collapsed_after_growth = false;
    let mut squeeze_checked = 0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let h_old = s.offset();
        s.set_offset(hgap(t));
        let before = s.content();
        let info = s.solve(&inp, &params).unwrap_or_else(|e| panic!("step {k}: {e}"));
        iters += info.iterations;
        let o = s.outputs(&inp);
        // relative to the step's flow; when almost nothing flows (turning points), to 1e-4 of the content
        // (summing 200 cells leaves ~1e-15 of the content as round-off, 1e-11 of that floor)
        let b = step_balance(before, &s, dt, 1e-4 * before);
        worst = worst.max(b);
        max_cav = max_cav.max(o.cavitated_fraction);
        let was_full = collapsed_after_growth;
        if max_cav > 0.3 && o.cavitated_fraction == 0.0 {
            collapsed_after_growth = true;
        }
        // full film while approaching (and full on the previous step, so no refill inside this step):
        // p = p_b + 6 mu (-hdot) x (L - x) / h³, load p_b L + mu (-hdot) L³ / h³
        let hdot = (s.offset() - h_old) / dt;
        if was_full && hdot < 0.0 && o.cavitated_fraction == 0.0 {
            let w = 0.1e6 * length + mu * (-hdot) * length.powi(3) / s.offset().powi(3);
            // the cell-centred FV squeeze load is first order at the edges: 2/N
            assert!(
                rel(o.load_hydro, w) < 2.0 / n as f64,
                "t = {t}: {} vs {w}",
                o.load_hydro
            );
            squeeze_checked += 1;
        }
    }
    println!(
        "transient squeeze: worst step mass balance {worst:.2e}, max cavitated fraction {max_cav:.3}, mean Newton iterations {:.2}, analytic squeeze checks {squeeze_checked}",
        iters as f64 / steps as f64
    );
    // tolerance 1e-10 relative per step (issue 4): the FV fluxes telescope, so this is the Newton residual
    assert!(worst < 1e-10, "mass balance {worst}");
    assert!(max_cav > 0.3, "cavity should grow, max {max_cav}");
    assert!(collapsed_after_growth, "cavity should collapse");
    assert!(squeeze_checked > 10);
}

#[test]
fn transient_slider_with_moving_pad_mass_balance() {
    // B1's pad oscillating normal to the runner with sliding: moving rupture and reformation fronts.
    let n = 200;
    let mut s = FilmSolver::new(GapProfile::from_fn(n, B1_L, b1_gap).unwrap(), 0.0);
    let mut inp = steady_input(0.039, 4.57);
    let params = ReynoldsParams {
        tol: 1e-13,
        max_iter: 80,
        ..Default::default()
    };
    s.solve(&inp, &params).unwrap();
    let steps = 200;
    let period = 0.02;
    let dt = period / steps as f64;
    inp.dt = Some(dt);
    inp.supply_left = Supply::Film(20e-6);
    let mut worst = 0.0f64;
    let (mut cmin, mut cmax) = (1.0f64, 0.0f64);
    for k in 1..=steps {
        let t = k as f64 * dt;
        s.set_offset(15e-6 * (2.0 * std::f64::consts::PI * t / period).sin());
        let before = s.content();
        s.solve(&inp, &params).unwrap_or_else(|e| panic!("step {k}: {e}"));
        worst = worst.max(step_balance(before, &s, dt, 0.0));
        let c = s.outputs(&inp).cavitated_fraction;
        cmin = cmin.min(c);
        cmax = cmax.max(c);
    }
    println!("moving pad: worst step mass balance {worst:.2e}, cavitated fraction {cmin:.3}..{cmax:.3}");
    // 1e-10 relative per step (issue 4)
    assert!(worst < 1e-10, "{worst}");
    assert!(cmax - cmin > 0.1, "the cavity should move");
}

#[test]
fn bad_input_is_an_error() {
    let prof = GapProfile::from_fn(50, B1_L, b1_gap).unwrap();
    let mut s = FilmSolver::new(prof, 0.0);
    let params = ReynoldsParams::default();
    let mut inp = steady_input(-0.039, 4.57);
    let e = s.solve(&inp, &params).unwrap_err();
    assert!(
        matches!(e, ReynoldsError::InvalidInput { what: "viscosity", .. }),
        "{e}"
    );
    assert!(e.to_string().contains("viscosity"));
    inp.mu = 0.039;
    inp.dt = Some(0.0);
    assert!(matches!(
        s.solve(&inp, &params),
        Err(ReynoldsError::InvalidInput { what: "dt", .. })
    ));
    // zero face width
    let e = GapProfile::from_fn(50, 0.0, b1_gap).unwrap_err();
    assert!(e.to_string().contains("width"), "{e}");
    // a measured profile with a NaN
    let e = GapProfile::from_samples(50, &[(0.0, 1e-6), (1e-3, f64::NAN), (2e-3, 1e-6)]).unwrap_err();
    assert!(
        matches!(e, ReynoldsError::InvalidProfile { .. }) && e.to_string().contains("NaN"),
        "{e}"
    );
    // a closed smooth gap
    let mut s2 = FilmSolver::new(GapProfile::from_fn(50, B1_L, b1_gap).unwrap(), -30e-6);
    inp.dt = None;
    assert!(matches!(
        s2.solve(&inp, &params),
        Err(ReynoldsError::InvalidProfile { .. })
    ));
    // a step that cannot converge in the allowed iterations names the residual
    let tight = ReynoldsParams {
        max_iter: 1,
        tol: 1e-14,
        ..Default::default()
    };
    let e = s.solve(&inp, &tight).unwrap_err();
    match e {
        ReynoldsError::NotConverged { iterations, residual } => {
            assert_eq!(iterations, 1);
            assert!(residual > 1e-14);
        }
        other => panic!("{other}"),
    }
}

// ---------------------------------------------------------------------------------------------------
// Single ring over a cycle.
use topo::physics::ring_cycle::{
    run_ring_cycle, RingConditions, RingCycleConfig, RingCycleError, RingFilm, SimpleFiredCylinder,
};
use topo::physics::ContactCurve;

/// Greenwood–Tripp for the tests: p_c = K E' F_{5/2}(h/sigma), F_{5/2} by Simpson quadrature of its
/// definition (physics.md §4), tabulated on H in [-3, 4.5] and interpolated linearly (table error < 1e-6).
struct TestGt {
    sigma: f64,
    k_e: f64,
    h0: f64,
    dh: f64,
    f: Vec<f64>,
}

impl TestGt {
    fn new(sigma: f64) -> Self {
        // eta beta sigma = 0.04, sigma/beta = 0.004, E' = 1.3e11 Pa
        let k = 16.0 * 2f64.sqrt() * std::f64::consts::PI / 15.0 * 0.04f64.powi(2) * 0.004f64.sqrt();
        let (h0, dh) = (-3.0, 0.005);
        let f = (0..=1500)
            .map(|k| {
                let h = h0 + k as f64 * dh;
                let m = 1200;
                let tmax = 12.0;
                let dt = tmax / m as f64;
                let g = |t: f64| t.powf(2.5) * (-0.5 * (h + t) * (h + t)).exp();
                let mut s = g(0.0) + g(tmax);
                for i in 1..m {
                    s += if i % 2 == 1 { 4.0 } else { 2.0 } * g(i as f64 * dt);
                }
                s * dt / 3.0 / (2.0 * std::f64::consts::PI).sqrt()
            })
            .collect();
        TestGt {
            sigma,
            k_e: k * 1.3e11,
            h0,
            dh,
            f,
        }
    }
    fn seg(&self, h: f64) -> (usize, f64) {
        let s = ((h / self.sigma - self.h0) / self.dh).max(0.0);
        let k = (s.floor() as usize).min(self.f.len() - 2);
        (k, (s - k as f64).min(1.0))
    }
}

impl ContactCurve for TestGt {
    fn pressure(&self, h: f64) -> f64 {
        let (k, w) = self.seg(h);
        self.k_e * ((1.0 - w) * self.f[k] + w * self.f[k + 1])
    }
    fn area_ratio(&self, _: f64) -> f64 {
        0.0
    }
    fn pressure_slope(&self, h: f64) -> f64 {
        let (k, _) = self.seg(h);
        self.k_e * (self.f[k + 1] - self.f[k]) / (self.dh * self.sigma)
    }
}

#[test]
fn test_gt_quadrature_matches_closed_form() {
    // F_{5/2}(0) = Gamma(7/4) 2^{5/4} / (2 sqrt(pi)) (substitute u = s²/2): 0.6168...
    let gt = TestGt::new(1.0);
    let gamma_7_4 = 0.919_062_526_848_883_f64;
    let f0 = gamma_7_4 * 2f64.powf(1.25) / (2.0 * std::f64::consts::PI.sqrt());
    assert!(
        rel(gt.pressure(0.0) / gt.k_e, f0) < 1e-6,
        "{} vs {f0}",
        gt.pressure(0.0) / gt.k_e
    );
}

#[test]
fn ring_steady_limit_at_constant_speed() {
    // Constant liner speed and gas: the implicit-Euler march must settle on the quasi-static steady solution.
    let cfg = RingCycleConfig::default_top_ring(200, 0.25);
    let gt = TestGt::new(cfg.sigma);
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    for (u, p_above) in [(-8.0, 5e5), (6.0, 2e6)] {
        let c = RingConditions {
            liner_speed: u,
            p_above,
            p_below: 1.5e5,
            p_behind: p_above,
            mu: cfg.lubricant.mu(400.0, 0.0),
            supply_top: topo::physics::reynolds::Supply::Film(2e-6),
            supply_bottom: topo::physics::reynolds::Supply::Film(2e-6),
            tilt: 0.0,
            extra_load: 0.0,
        };
        let mut steady = RingFilm::new(cfg.profile.clone(), elastic, 2e-6);
        let (os, _) = steady
            .step(&c, None, cfg.sigma, cfg.boundary_friction, &Smooth, &gt, &cfg.params)
            .unwrap();
        let mut march = RingFilm::new(cfg.profile.clone(), elastic, 6e-6);
        let mut om = os;
        for _ in 0..400 {
            om = march
                .step(
                    &c,
                    Some(2e-4),
                    cfg.sigma,
                    cfg.boundary_friction,
                    &Smooth,
                    &gt,
                    &cfg.params,
                )
                .unwrap()
                .0;
        }
        println!(
            "steady limit U = {u}: h_min steady {:.5} um, marched {:.5} um; friction {:.4} vs {:.4} N/m",
            os.h_min * 1e6,
            om.h_min * 1e6,
            os.friction,
            om.friction
        );
        // after 80 ms the transient has decayed far below 1e-6 relative
        assert!(rel(om.h_min, os.h_min) < 1e-6, "{} vs {}", om.h_min, os.h_min);
        assert!(rel(om.friction, os.friction) < 1e-6);
        // the film + asperity load balances the ring load
        let w = (p_above - 1.5e5) * 3.9e-3 + elastic;
        assert!(rel(os.load_hydro + os.load_asperity, w) < 1e-8);
    }
}

#[test]
fn ring_cycle_default_engine() {
    let gt = TestGt::new(0.4e-6);
    let run = |step: f64| {
        let cfg = RingCycleConfig::default_top_ring(100, step);
        let gas = SimpleFiredCylinder::default_engine(cfg.crank);
        let t = std::time::Instant::now();
        let r = run_ring_cycle(&cfg, &gas, &Smooth, &gt).unwrap();
        (r, t.elapsed().as_secs_f64())
    };
    let (coarse, t1) = run(0.5);
    let (fine, t2) = run(0.25);
    for (r, t, step) in [(&coarse, t1, 0.5), (&fine, t2, 0.25)] {
        println!(
            "ring cycle {step} deg: {} cycles (periodic {}), h_min {:.4} um, FMEP {:.4} bar, mean power {:.1} W, asperity share {:.3}, oil up {:.3e} m3, oil down {:.3e} m3, scraped {:.3e} m3, mass balance {:.1e}, Newton/step {:.2}, {:.3} s",
            r.cycles, r.periodic, r.h_min * 1e6, r.fmep / 1e5, r.mean_power, r.asperity_share, r.oil_up_top, r.oil_down_bottom, r.oil_scraped, r.mass_balance, r.mean_iterations, t
        );
    }
    assert!(fine.periodic && coarse.periodic);
    // halving the crank step changes the minimum film by < 1 % (issue 4)
    assert!(
        rel(coarse.h_min, fine.h_min) < 0.01,
        "{} vs {}",
        coarse.h_min,
        fine.h_min
    );
    // friction power non-negative at every step (1e-9 W slack for round-off at the reversals)
    assert!(fine.steps.iter().all(|s| s.power >= -1e-9), "negative friction power");
    // cycle mass balance: content change = net edge inflow. Each step's mass residual is below the Newton
    // tolerance 1e-9 of the flux scale (the largest Couette flux over the face, ~10x the edge fluxes);
    // 2880 steps of such residuals bound the cycle error to ~1e-6 of the edge throughput
    assert!(fine.mass_balance < 1e-6, "{}", fine.mass_balance);
    // Plausibility (physics.md §1 bands): near mid-stroke (|U| > 8 m/s) the film lies in the
    // 1–3.5 um band; at firing TDC the ring runs mixed (asperities carry load, h_min > 0.05 sigma, below the
    // band: with 150 bar behind the ring the test contact curve, not the film, sets it); the top ring's
    // FMEP is a part of the 0.1–0.3 bar ring-pack FMEP; boundary friction is a minority of the work.
    let mid = fine
        .steps
        .iter()
        .filter(|s| s.liner_speed.abs() > 8.0)
        .map(|s| s.h_min)
        .fold(f64::INFINITY, f64::min);
    println!("mid-stroke minimum film {:.3} um", mid * 1e6);
    assert!(mid > 1e-6 && mid < 3.5e-6, "mid-stroke h_min {mid}");
    assert!(
        fine.h_min > 0.05 * 0.4e-6 && fine.h_min < 3.5e-6,
        "h_min {}",
        fine.h_min
    );
    assert!(fine.fmep > 0.01e5 && fine.fmep < 0.3e5, "fmep {}", fine.fmep);
    assert!(
        fine.asperity_share > 0.0 && fine.asperity_share < 0.5,
        "asperity share {}",
        fine.asperity_share
    );
}

#[test]
fn ring_cycle_unconverged_step_names_crank_angle() {
    let gt = TestGt::new(0.4e-6);
    let mut cfg = RingCycleConfig::default_top_ring(50, 1.0);
    cfg.params.max_iter = 1;
    cfg.params.tol = 1e-15;
    let gas = SimpleFiredCylinder::default_engine(cfg.crank);
    let e = run_ring_cycle(&cfg, &gas, &Smooth, &gt).unwrap_err();
    assert!(matches!(e, RingCycleError::Step { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("crank angle") && msg.contains("residual"), "{msg}");
}

/// Conditions of a ring step for the RingFilm tests (2nd land 1.5 bar, supply 2 um on both edges).
fn ring_conditions(u: f64, p_gas: f64, mu: f64) -> RingConditions {
    RingConditions {
        liner_speed: u,
        p_above: p_gas,
        p_below: 1.5e5,
        p_behind: p_gas,
        mu,
        supply_top: topo::physics::reynolds::Supply::Film(2e-6),
        supply_bottom: topo::physics::reynolds::Supply::Film(2e-6),
        tilt: 0.0,
        extra_load: 0.0,
    }
}

#[test]
fn ring_step_retries_in_substeps() {
    let cfg = RingCycleConfig::default_top_ring(100, 0.25);
    let gt = TestGt::new(cfg.sigma);
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    let mu = cfg.lubricant.mu(420.0, 0.0);
    let a = ring_conditions(-5.0, 5e5, mu);
    let b = ring_conditions(-5.0, 150e5, mu);
    // 1 ms: long enough that halving the step helps the Newton iteration (at 0.2 ms the full step and the
    // halved ones need the same 12 iterations)
    let dt = 1e-3;
    let mut ring = RingFilm::new(cfg.profile.clone(), elastic, 2e-6);
    ring.start(&a, dt, cfg.sigma, &Smooth, &gt, &cfg.params).unwrap();
    for _ in 0..5 {
        ring.step(&a, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, &cfg.params)
            .unwrap();
    }
    let full = {
        let mut r = ring.clone();
        r.step_counted(&b, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, &cfg.params)
            .unwrap()
    };
    println!(
        "full step after a 150 bar jump: {} iterations, {} substeps",
        full.1, full.2
    );
    assert_eq!(full.2, 1);
    // fewer iterations than the full step needs (17) fail it, and some such limit is enough for halved
    // steps: the step is retried in sub-steps
    assert!(full.1 > 4, "{}", full.1);
    let before = ring.solver().content();
    let (params, mut r, (o, it, subs)) = (4..full.1)
        .rev()
        .find_map(|m| {
            let params = ReynoldsParams {
                max_iter: m,
                ..cfg.params
            };
            let mut r = ring.clone();
            r.step_counted(&b, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, &params)
                .ok()
                .map(|x| (params, r, x))
        })
        .expect("some iteration limit below the full step's is enough for sub-steps");
    let bal = (r.solver().content() - before - dt * (o.flux_left - o.flux_right)).abs()
        / (dt * (o.flux_left.abs() + o.flux_right.abs()));
    println!(
        "max_iter {}: {subs} substeps, {it} iterations, h_min {:.4} um (full step {:.4}), step mass balance {bal:.2e}",
        params.max_iter,
        o.h_min * 1e6,
        full.0.h_min * 1e6
    );
    assert!(subs > 1 && subs <= topo::physics::ring_cycle::MAX_SUBSTEPS);
    // implicit-Euler sub-steps conserve the content exactly with the averaged edge fluxes; the rest is each
    // sub-step's Newton residual (tol 1e-9 of the flux scale)
    assert!(bal < 1e-9, "{bal}");
    // the load balance still holds after the retry (Newton tolerance 1e-9 of the load scale)
    let w = (150e5 - 1.5e5) * 3.9e-3 + elastic;
    assert!(rel(o.load_hydro + o.load_asperity, w) < 1e-6);
    // a march continues normally (BDF2) after the retry
    let (_, _, subs2) = r
        .step_counted(&b, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, &cfg.params)
        .unwrap();
    assert_eq!(subs2, 1);
    // too few iterations even for 16 sub-steps: the error still carries the residual of the full step
    let tight = ReynoldsParams {
        max_iter: 3,
        ..cfg.params
    };
    let mut r = ring.clone();
    let e = r
        .step_counted(&b, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, &tight)
        .unwrap_err();
    assert!(matches!(e, ReynoldsError::NotConverged { iterations: 3, .. }), "{e}");
    assert!(e.to_string().contains("residual"));
}

#[test]
fn ring_tilt_equals_wedge_profile_and_extra_load_adds() {
    // A flat face tilted by t has the gap offset - t (x - b/2): the same problem as an untilted face with
    // that linear wedge as its profile. Both solves take identical Newton steps up to rounding.
    let b = 3.9e-3;
    let t = 2e-3; // rad: 3.9 um over the height
                  // the library curve (exact F_5/2, no table end): its pressure falls with h everywhere
    let gt = topo::characterise::contact::GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).unwrap();
    let params = RingCycleConfig::default_top_ring(50, 0.25).params;
    let flat = GapProfile::from_fn(120, b, |_| 0.0).unwrap();
    let wedge = GapProfile::from_fn(120, b, |x| -t * (x - 0.5 * b)).unwrap();
    let mut c = ring_conditions(6.0, 30e5, 0.01);
    // the same march for each face: start, then 40 BDF2 steps of 0.1 ms at fixed conditions
    let march = |r: &mut RingFilm, c: &RingConditions| {
        r.start(c, 1e-4, 0.4e-6, &Smooth, &gt, &params).unwrap();
        let mut o = None;
        for _ in 0..40 {
            o = Some(r.step(c, Some(1e-4), 0.4e-6, 0.1, &Smooth, &gt, &params).unwrap().0);
        }
        o.unwrap()
    };
    let mut r1 = RingFilm::new(flat.clone(), 460.0, 3e-6);
    let mut r2 = RingFilm::new(wedge, 460.0, 3e-6);
    c.tilt = t;
    let o1 = march(&mut r1, &c);
    c.tilt = 0.0;
    let o2 = march(&mut r2, &c);
    println!(
        "tilt vs wedge: h_min {:.6} / {:.6} um, load centre {:.6} / {:.6} mm, asperity centre {:.6} / {:.6} mm",
        o1.h_min * 1e6,
        o2.h_min * 1e6,
        o1.load_centre * 1e3,
        o2.load_centre * 1e3,
        o1.asperity_centre * 1e3,
        o2.asperity_centre * 1e3
    );
    // same equations to rounding; 1e-7 covers the Newton tolerance 1e-9 amplified by the load balance
    // (the two faces differ only in how the gap is sampled: profile values vs the tilt term)
    for (a, bb) in [
        (o1.h_min, o2.h_min),
        (o1.load_hydro, o2.load_hydro),
        (o1.load_centre, o2.load_centre),
        (o1.load_asperity, o2.load_asperity),
        (o1.asperity_centre, o2.asperity_centre),
        (o1.friction, o2.friction),
        (o1.flux_right, o2.flux_right),
    ] {
        assert!(rel(a, bb) < 1e-7, "{a} vs {bb}");
    }
    // sign convention: positive tilt moves the bottom edge (x = b) toward the liner, so the smallest gap is
    // there: offset - t b/2
    let off = r1.solver().offset();
    assert!(
        (o1.h_min - (off - 0.5 * t * b)).abs() < 1e-15,
        "{} vs {}",
        o1.h_min,
        off - 0.5 * t * b
    );
    // the asperities carry their load near the bottom edge; the film builds its pressure in the converging
    // gap (sliding toward +x from the wide top edge): both centres lie in the lower half
    assert!(o1.asperity_centre > 0.5 * b && o1.load_centre > 0.5 * b);
    // an untilted symmetric face has its asperity load centre at b/2 (p_a depends on h(x) only)
    let mut r3 = RingFilm::new(flat.clone(), 460.0, 3e-6);
    let o3 = march(&mut r3, &c);
    assert!((o3.asperity_centre - 0.5 * b).abs() < 1e-12, "{}", o3.asperity_centre);
    // extra radial load E adds to the balance exactly like E / b more gas pressure behind the ring
    let e = 2000.0;
    let mut ce = c;
    ce.extra_load = e;
    let mut cp = c;
    cp.p_behind += e / b;
    let mut r4 = RingFilm::new(flat.clone(), 460.0, 3e-6);
    let mut r5 = RingFilm::new(flat, 460.0, 3e-6);
    let o4 = march(&mut r4, &ce);
    let o5 = march(&mut r5, &cp);
    let w = (c.p_behind - c.p_below) * b + 460.0 + e;
    assert!(rel(o4.load_hydro + o4.load_asperity, w) < 1e-8);
    assert!(rel(o4.h_min, o5.h_min) < 1e-9, "{} vs {}", o4.h_min, o5.h_min);
    // a non-finite tilt is an input error naming it
    let mut cn = c;
    cn.tilt = f64::NAN;
    let err = r4
        .step(&cn, Some(1e-4), 0.4e-6, 0.1, &Smooth, &gt, &params)
        .unwrap_err();
    assert!(err.to_string().contains("tilt"), "{err}");
}

#[test]
fn ring_cycle_library_greenwood_tripp_stiff_liner() {
    // The bundled liners' contact curve (exact F_5/2, eta beta sigma 0.1, sigma/beta 0.04, sigma 0.4 um,
    // E* 82.6 GPa): the step at firing TDC used to fail (an emptied cell above the crown had to deliver oil).
    use topo::characterise::contact::GreenwoodTripp;
    let cfg = RingCycleConfig::default_top_ring(100, 0.5);
    let gt = GreenwoodTripp::new(0.1, 0.04, cfg.sigma, 82.6e9).unwrap();
    let gas = SimpleFiredCylinder::default_engine(cfg.crank);
    let r = run_ring_cycle(&cfg, &gas, &Smooth, &gt).unwrap();
    let near_tdc = |s: &&topo::physics::ring_cycle::RingStep| s.crank_angle_deg.abs() < 30.0;
    let tdc = r
        .steps
        .iter()
        .filter(near_tdc)
        .map(|s| s.h_min)
        .fold(f64::INFINITY, f64::min);
    let mid = r
        .steps
        .iter()
        .filter(|s| s.liner_speed.abs() > 8.0)
        .map(|s| s.h_min)
        .fold(f64::INFINITY, f64::min);
    println!(
        "library GT 0.1/0.04: {} cycles (periodic {}), h_min {:.4} um (firing TDC +-30 deg {:.4} um), mid-stroke min {:.3} um, FMEP {:.4} bar, asperity share {:.3}, mass balance {:.1e}, Newton/step {:.2}, sub-stepped {}",
        r.cycles, r.periodic, r.h_min * 1e6, tdc * 1e6, mid * 1e6, r.fmep / 1e5, r.asperity_share, r.mass_balance, r.mean_iterations, r.substepped
    );
    assert!(r.periodic);
    // radial equilibrium at every step, against the ring load computed here from the gas model
    // (Newton tolerance 1e-9 of the load scale, which is up to ~100x the smallest ring load)
    let circ = std::f64::consts::PI * cfg.bore;
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    for s in &r.steps {
        let phi = s.crank_angle_deg.to_radians();
        use topo::physics::ring_cycle::GasPressures;
        let w = ((gas.behind(phi) - gas.below(phi)) * 3.9e-3 + elastic) * circ;
        assert!(
            rel(s.load_hydro + s.load_asperity, w) < 1e-6,
            "{} deg",
            s.crank_angle_deg
        );
    }
    // cycle mass balance (per-step Newton tolerance 1e-9)
    assert!(r.mass_balance < 1e-6, "{}", r.mass_balance);
    // Plausibility (physics.md §1): mid-stroke film in the fired 1-3.5 um band; the top ring's FMEP is a
    // part of the 0.1-0.3 bar ring-pack band (below its top); friction power non-negative; at firing TDC the
    // stiff curve keeps the ring off the liner by about one sigma (mixed lubrication, below the band)
    assert!(mid > 1e-6 && mid < 3.5e-6, "mid-stroke {mid}");
    assert!(r.fmep > 0.02e5 && r.fmep < 0.3e5, "fmep {}", r.fmep);
    assert!(r.steps.iter().all(|s| s.power >= -1e-9));
    assert!(tdc > 0.5 * cfg.sigma && tdc < 3.5e-6, "TDC film {tdc}");
    assert!(r.asperity_share > 0.0 && r.asperity_share < 0.6, "{}", r.asperity_share);
}

#[test]
fn cached_contact_matches_the_exact_curve() {
    use topo::characterise::contact::GreenwoodTripp;
    use topo::physics::contact::CachedContact;
    let sigma = 0.4e-6;
    let gt = GreenwoodTripp::new(0.1, 0.04, sigma, 82.6e9).unwrap();
    let cached = CachedContact::new(&gt, sigma);
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..5000 {
        // off-node points from -5 sigma to 30 sigma
        let h = (-5.0 + 35.0 * (k as f64 + 0.37) / 5000.0) * sigma;
        worst.0 = worst.0.max(rel(cached.pressure(h), gt.pressure(h)));
        worst.1 = worst.1.max(rel(cached.pressure_slope(h), gt.pressure_slope(h)));
    }
    println!(
        "cached GT: worst relative error pressure {:.2e}, slope {:.2e}",
        worst.0, worst.1
    );
    // cubic Hermite of ln p with step sigma/64: h^4/384 |(ln p)''''| ~ 1e-10; slope one order less
    assert!(worst.0 < 1e-8 && worst.1 < 1e-6, "{worst:?}");
    // outside the table the exact curve answers
    assert_eq!(cached.pressure(-8.0 * sigma), gt.pressure(-8.0 * sigma));
}

#[test]
fn bdf2_squeeze_with_substepped_steps_conserves_every_step() {
    // The squeeze case of `transient_squeeze_cavity_grows_and_collapses` marched with BDF2, every 7th step
    // replaced by 4 implicit-Euler sub-steps of dt/4 followed by the constant-step history reset that the
    // ring's retry does (RingFilm::substeps). Every step, BDF2 or sub-stepped, must change the conserved
    // content by dt x the (sub-step mean) net edge inflow.
    let (mut s, hgap, steps, dt, inp) = squeeze_plates();
    // converge to round-off: the per-step balance is then the scheme's bookkeeping alone
    let bdf2 = ReynoldsParams {
        tol: 1e-13,
        max_iter: 80,
        scheme: TimeScheme::Bdf2,
        ..Default::default()
    };
    let ie = ReynoldsParams {
        scheme: TimeScheme::ImplicitEuler,
        ..bdf2
    };
    let (mut worst, mut worst_bracket, mut max_cav, mut substepped) = (0.0f64, 0.0f64, 0.0f64, 0);
    // the plain BDF2 bracket sum(3/2 c^n - 1/2 c^{n-1}) with the history c^{n-1} the next step uses
    let bracket = |c: &[f64], c_prev: &[f64]| -> f64 { c.iter().zip(c_prev).map(|(a, b)| 1.5 * a - 0.5 * b).sum() };
    let mut hist = s.cell_contents().to_vec();
    for k in 1..=steps {
        let t = k as f64 * dt;
        let q0 = s.bdf2_content();
        let c_start = s.cell_contents().to_vec();
        let b0 = bracket(&c_start, &hist);
        let mut net = 0.0;
        if k % 7 == 0 && k > 2 {
            let m = 4;
            let h0 = s.offset();
            for j in 1..=m {
                s.set_offset(h0 + (hgap(t) - h0) * j as f64 / m as f64);
                s.solve(
                    &FilmInput {
                        dt: Some(dt / m as f64),
                        ..inp
                    },
                    &ie,
                )
                .unwrap_or_else(|e| panic!("step {k}.{j}: {e}"));
                let (fl, fr) = s.edge_fluxes();
                net += dt / m as f64 * (fl - fr);
            }
            s.set_previous_contents(&c_start);
            s.set_history(true);
            substepped += 1;
            // what the bracket alone would book for this step
            let b = (bracket(s.cell_contents(), &c_start) - b0 - net).abs() / net.abs().max(1e-4 * q0);
            worst_bracket = worst_bracket.max(b);
        } else {
            s.set_offset(hgap(t));
            s.solve(&FilmInput { dt: Some(dt), ..inp }, &bdf2)
                .unwrap_or_else(|e| panic!("step {k}: {e}"));
            let (fl, fr) = s.edge_fluxes();
            net = dt * (fl - fr);
        }
        hist = c_start;
        let dq = s.bdf2_content() - q0;
        // relative to the step's flow, floored at 1e-4 of the content at the turning points (as in the
        // implicit-Euler squeeze test)
        let b = (dq - net).abs() / dq.abs().max(net.abs()).max(1e-4 * q0);
        worst = worst.max(b);
        max_cav = max_cav.max(s.outputs(&FilmInput { dt: Some(dt), ..inp }).cavitated_fraction);
    }
    println!(
        "BDF2 squeeze with {substepped} sub-stepped steps: worst step balance {worst:.2e} (the bare BDF2 bracket after a sub-stepped step: {worst_bracket:.2e}), max cavitated fraction {max_cav:.3}"
    );
    // 1e-10 relative per step (issue 4); Newton converged to 1e-13 of the flux scale
    assert!(worst < 1e-10, "{worst}");
    // the test can see the defect the offset removes: 1/2 (c^{n+1} - 2 c^n + c^{n-1}) is not round-off
    assert!(worst_bracket > 1e-6, "{worst_bracket}");
    assert!(max_cav > 0.3);
}

#[test]
fn ring_bdf2_balance_across_a_substepped_step() {
    // A ring march (BDF2) meets a 150 bar jump that only halved steps solve (max_iter 10): the sub-stepped
    // step and the BDF2 steps after it change the conserved content by dt x net inflow.
    let cfg = RingCycleConfig::default_top_ring(100, 0.25);
    let gt = TestGt::new(cfg.sigma);
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    let mu = cfg.lubricant.mu(420.0, 0.0);
    let a = ring_conditions(-5.0, 5e5, mu);
    let b = ring_conditions(-5.0, 150e5, mu);
    let dt = 2e-4;
    // tight Newton tolerance so the balance is the bookkeeping, not the residual; after the jump 12
    // iterations are too few for the full step, so it is retried in sub-steps
    let easy = ReynoldsParams {
        tol: 1e-12,
        max_iter: 60,
        ..cfg.params
    };
    let tight = ReynoldsParams { max_iter: 12, ..easy };
    let mut ring = RingFilm::new(cfg.profile.clone(), elastic, 2e-6);
    ring.start(&a, dt, cfg.sigma, &Smooth, &gt, &easy).unwrap();
    let mut worst = 0.0f64;
    let mut subs_seen = 0;
    for k in 0..12 {
        let (c, params) = if k < 4 { (&a, &easy) } else { (&b, &tight) };
        let q0 = ring.solver().bdf2_content();
        let (o, _, subs) = ring
            .step_counted(c, Some(dt), cfg.sigma, 0.1, &Smooth, &gt, params)
            .unwrap();
        subs_seen = subs_seen.max(subs);
        let dq = ring.solver().bdf2_content() - q0;
        let net = dt * (o.flux_left - o.flux_right);
        let b = (dq - net).abs() / (dt * (o.flux_left.abs() + o.flux_right.abs()));
        println!("step {k}: {subs} sub-steps, balance {b:.2e}");
        worst = worst.max(b);
    }
    assert!(subs_seen > 1, "the jump should need sub-steps");
    // Newton tolerance 1e-12 of the flux scale (largest Couette flux, ~10-100x the edge fluxes)
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn flat_face_steady_from_scratch_with_library_gt_matches_the_march() {
    // A flat face (no wedge) at tilt 0 against the bundled liners' stiff Greenwood–Tripp curve: the steady
    // solve from scratch used to stall (the film only carries the gas drop, p = p_cav with theta = 1 in
    // most cells: a degenerate complementarity point where the FB Newton converges linearly at best).
    // The steady solution must be the state a march at the same constant conditions settles on; and
    // with the film at the cavitation pressure below the first cell, the asperities carry the ring load
    // less the first cell's gas pressure: L p_c(h) = W - (p_above - p_below) dx, solved here by bisection.
    use topo::characterise::contact::GreenwoodTripp;
    let cfg = RingCycleConfig::default_top_ring(100, 0.25);
    let gt = GreenwoodTripp::new(0.1, 0.04, cfg.sigma, 82.6e9).unwrap();
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    let (b, n) = (3.9e-3, 100);
    let flat = GapProfile::from_fn(n, b, |_| 0.0).unwrap();
    let mu = cfg.lubricant.mu(400.0, 0.0);
    for (u, p_above) in [(6.0, 20e5), (0.5, 5e5), (-8.0, 5e5)] {
        let c = ring_conditions(u, p_above, mu);
        let mut steady = RingFilm::new(flat.clone(), elastic, 2e-6);
        let (os, it) = steady
            .step(&c, None, cfg.sigma, cfg.boundary_friction, &Smooth, &gt, &cfg.params)
            .unwrap_or_else(|e| panic!("U = {u}: {e}"));
        let mut march = RingFilm::new(flat.clone(), elastic, 3e-6);
        let dt = 5e-3;
        march.start(&c, dt, cfg.sigma, &Smooth, &gt, &cfg.params).unwrap();
        let mut om = os;
        for _ in 0..600 {
            om = march
                .step(
                    &c,
                    Some(dt),
                    cfg.sigma,
                    cfg.boundary_friction,
                    &Smooth,
                    &gt,
                    &cfg.params,
                )
                .unwrap()
                .0;
        }
        let w = (p_above - 1.5e5) * b + elastic;
        // the contact-only prediction of the gap (film at p_cav except the first cell, which is open to
        // the gas above)
        let target = w - (p_above - 1.5e5) * b / n as f64;
        let h_pred = {
            let (mut lo, mut hi) = (-2.0 * cfg.sigma, 10.0 * cfg.sigma);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if gt.pressure(m) * b > target {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            0.5 * (lo + hi)
        };
        println!(
            "flat face U = {u}, {:.0} bar: steady h {:.6} um ({it} iterations), marched {:.6} um, contact-only {:.6} um; friction {:.5} vs {:.5} N/m; asperity share of the load {:.4}",
            p_above / 1e5,
            os.h_min * 1e6,
            om.h_min * 1e6,
            h_pred * 1e6,
            os.friction,
            om.friction,
            os.load_asperity / w
        );
        // the flat face approaches by squeeze until the asperities hold it (dh/dt ~ W h³/(mu L³) ~ 0.1
        // mm/s at 1.7 um); the last approach decays by ~4x per 50 ms at U = 6 m/s and slower at 0.5 m/s
        // (measured: 4e-5 left after 0.8 s), so after 3 s the transient is below 1e-6 relative
        assert!(rel(om.h_min, os.h_min) < 1e-6, "{} vs {}", om.h_min, os.h_min);
        assert!(rel(om.friction, os.friction) < 1e-6);
        // load balance to the Newton tolerance 1e-9 of the load
        assert!(rel(os.load_hydro + os.load_asperity, w) < 1e-8);
        if u > 0.0 {
            // upstroke: flooded top edge, the film below the first cell sits at p_cav (1e-9 of the load)
            assert!(rel(os.h_min, h_pred) < 1e-6, "{} vs {h_pred}", os.h_min);
        }
    }
    // The film solver alone, from scratch at 200 cells (its Fischer–Burmeister Newton stalls here and
    // the active-set retry finishes): the same contact-only gap.
    let n = 200;
    let (u, p_above) = (6.0, 20e5);
    let mut s = FilmSolver::new(GapProfile::from_fn(n, b, |_| 0.0).unwrap(), 2e-6);
    s.set_uniform_state(1.0, cfg.sigma);
    let w = (p_above - 1.5e5) * b + elastic;
    let inp = FilmInput {
        mu,
        u_mean: 0.5 * u,
        u_slide: u,
        sigma: cfg.sigma,
        p_left: p_above,
        p_right: 1.5e5,
        p_cav: 1.5e5,
        cav_split: 1,
        p_cav_left: p_above,
        supply_left: Supply::Film(2e-6),
        supply_right: Supply::Film(2e-6),
        dt: None,
        flow: &Smooth,
        contact: &gt,
        boundary_friction: 0.1,
        load: Some(w),
        pressure_viscosity: Default::default(),
    };
    let info = s.solve(&inp, &cfg.params).unwrap();
    let target = w - (p_above - 1.5e5) * b / n as f64;
    let (mut lo, mut hi) = (-2.0 * cfg.sigma, 10.0 * cfg.sigma);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if gt.pressure(m) * b > target {
            lo = m;
        } else {
            hi = m;
        }
    }
    let h = s.outputs(&inp).h_min;
    println!(
        "flat face, solver alone at 200 cells: h {:.6} um in {} iterations, contact-only {:.6} um",
        h * 1e6,
        info.iterations,
        0.5 * (lo + hi) * 1e6
    );
    assert!(rel(h, 0.5 * (lo + hi)) < 1e-6);
}

#[test]
fn asperity_load_is_the_sum_of_the_contact_curve_over_the_face() {
    // The solver skips contact evaluations where the (non-increasing) curve is below 1e-20 of the mean
    // load pressure; the asperity load and its centre must still be the curve summed over the face at the
    // solved gap, evaluated here cell by cell.
    use topo::characterise::contact::GreenwoodTripp;
    let cfg = RingCycleConfig::default_top_ring(100, 0.25);
    let gt = GreenwoodTripp::new(0.1, 0.04, cfg.sigma, 82.6e9).unwrap();
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    let mu = cfg.lubricant.mu(400.0, 0.0);
    for (u, p_gas) in [(-8.0, 5e5), (0.3, 150e5), (2.0, 60e5)] {
        let c = ring_conditions(u, p_gas, mu);
        let mut ring = RingFilm::new(cfg.profile.clone(), elastic, 2e-6);
        let (o, _) = ring.step(&c, None, cfg.sigma, 0.1, &Smooth, &gt, &cfg.params).unwrap();
        let s = ring.solver();
        let (dx, w) = (s.dx(), (p_gas - 1.5e5) * 3.9e-3 + elastic);
        let (mut load, mut moment, mut negligible) = (0.0, 0.0, 0);
        for (i, z) in s.profile().at_cells().iter().enumerate() {
            let pc = gt.pressure(s.offset() + z);
            load += pc * dx;
            moment += pc * s.x(i) * dx;
            if pc < 1e-20 * w / 3.9e-3 {
                negligible += 1;
            }
        }
        println!(
            "U = {u}: asperity load {:.6e} vs {load:.6e} N/m, centre {:.6e} vs {:.6e} m, {negligible} cells below 1e-20 of the mean pressure",
            o.load_asperity,
            o.asperity_centre,
            moment / load
        );
        // the dropped cells carry < 1e-20 of the load in total; the rest is summation round-off (1e-15)
        assert!((o.load_asperity - load).abs() <= 1e-15 * w.max(load));
        if load > 1e-6 * w {
            // mixed lubrication: the asperity load and its centre to round-off
            assert!(rel(o.load_asperity, load) < 1e-12);
            assert!(rel(o.asperity_centre, moment / load) < 1e-12);
        }
        assert!(negligible > 0, "the case should have cells with negligible contact");
    }
    // The same solver, next with a rougher curve (sigma 1.2 um: contact far out on the face, where the first
    // curve was negligible): the skipped region must not carry over.
    let rough = GreenwoodTripp::new(0.1, 0.04, 1.2e-6, 82.6e9).unwrap();
    let c = ring_conditions(2.0, 60e5, mu);
    let mut ring = RingFilm::new(cfg.profile.clone(), elastic, 2e-6);
    ring.step(&c, None, cfg.sigma, 0.1, &Smooth, &gt, &cfg.params).unwrap();
    let (o, _) = ring.step(&c, None, 1.2e-6, 0.1, &Smooth, &rough, &cfg.params).unwrap();
    let s = ring.solver();
    let load: f64 = s
        .profile()
        .at_cells()
        .iter()
        .map(|z| rough.pressure(s.offset() + z) * s.dx())
        .sum();
    println!(
        "rough curve after the smooth one: asperity load {:.6e} vs {load:.6e} N/m",
        o.load_asperity
    );
    assert!(rel(o.load_asperity, load) < 1e-12);
}

/// The top ring's barrel face (3.9 mm, 8 um drop, apex 0.3 mm below centre) under a 20 kN/m load at
/// 10 m/s, sigma 0.4 um with Greenwood–Tripp contact, `supply` at both edges: (h_min m, friction N/m,
/// scraped m²/s) on `cells` cells.
fn barrel_ring(cells: usize, supply: Supply, u: f64) -> (f64, f64, f64) {
    let gt = topo::characterise::contact::GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).unwrap();
    let (height, apex) = (3.9e-3, 0.5 * 3.9e-3 + 0.3e-3);
    let k = 8e-6 / (apex * apex);
    let prof = GapProfile::from_fn(cells, height, |x| k * (x - apex).powi(2)).unwrap();
    let mut s = FilmSolver::new(prof, 1e-6);
    let inp = FilmInput {
        sigma: 0.4e-6,
        contact: &gt,
        boundary_friction: 0.1,
        supply_left: supply,
        supply_right: supply,
        load: Some(2e4),
        ..steady_input(0.01, u)
    };
    let params = ReynoldsParams {
        tol: 1e-11,
        max_iter: 300,
        ..Default::default()
    };
    if let Err(e) = s.solve(&inp, &params) {
        panic!("{cells} cells, {supply:?}, u {u}: {e}");
    }
    let o = s.outputs(&inp);
    (o.h_min, o.friction, o.scraped)
}

/// A supply film thicker than the gap takes leaves the ring flooded: the same film as a flooded edge, and
/// the surplus is scraped (exact: it is the supply minus the flooded intake). A supply below the intake
/// starves the ring: thinner film, nothing scraped. Before the supply limited the net inflow (it limited
/// the Couette part alone) a 3 um supply, 1.7x the intake's film, gave a film 0.5 % thinner than flooded
/// and first-order grid convergence (2.1735 / 2.1830 / 2.1879 um at 60 / 120 / 240 cells).
#[test]
fn a_supply_above_the_intake_floods_the_ring_and_a_thin_one_starves_it() {
    for u in [10.0, -10.0] {
        let (h_f, f_f, _) = barrel_ring(60, Supply::Flooded, u);
        let (h_s, f_s, scraped) = barrel_ring(60, Supply::Film(3e-6), u);
        // same problem once the supply is not limiting: solver tolerance
        assert!(rel(h_s, h_f) < 1e-9, "u {u}: h_min {h_s} vs flooded {h_f}");
        assert!(rel(f_s, f_f) < 1e-9, "u {u}: friction {f_s} vs flooded {f_f}");
        // intake of the flooded ring = supply - scraped, below the supply's 2|u_m| h_s = |u| 3 um
        let supplied = u.abs() * 3e-6;
        assert!(
            scraped > 0.05 * supplied && scraped < supplied,
            "u {u}: scraped {scraped}"
        );
        let (h_t, _, scraped_t) = barrel_ring(60, Supply::Film(0.8e-6), u);
        assert!(h_t < 0.8 * h_f, "u {u}: a starved ring runs thinner: {h_t} vs {h_f}");
        assert!(
            scraped_t.abs() < 1e-9 * supplied,
            "u {u}: starved ring scrapes {scraped_t}"
        );
    }
}

/// Grid refinement of the loaded barrel ring, flooded and starved (1 and 0.6 um supply films: an interior
/// reformation front), against 960 cells: 60 cells give h_min to 5e-4 and friction to 3e-3 (measured
/// <= 2.6e-4 and <= 1.9e-3; the interior front still sits at a cell centre, first order in the wetted
/// length). Before the shear took the fill at the cell centre (the mean of its faces' upwind fills) the
/// flooded friction at 60 cells was 0.4 % off: the upwind fill of a cavity cell is its downstream face's.
#[test]
fn loaded_barrel_ring_film_and_friction_converge_on_the_face_grid() {
    for supply in [Supply::Flooded, Supply::Film(1.0e-6), Supply::Film(0.6e-6)] {
        for u in [10.0, -10.0] {
            let (h, f, _) = barrel_ring(60, supply, u);
            let (h_ref, f_ref, _) = barrel_ring(960, supply, u);
            println!("{supply:?} u {u}: h_min {h:.4e} / {h_ref:.4e}, friction {f:.4} / {f_ref:.4}");
            assert!(rel(h, h_ref) < 5e-4, "{supply:?} u {u}: h_min {h} vs {h_ref}");
            assert!(rel(f, f_ref) < 3e-3, "{supply:?} u {u}: friction {f} vs {f_ref}");
        }
    }
}

/// Cell means of the band theta0(x) = base + amp sin²(pi (x - x0) / w) on [x0, x0 + w] (base elsewhere),
/// from its antiderivative (exact, so the initial and exact fields carry no sampling error).
fn band_cell_means(n: usize, length: f64, base: f64, amp: f64, x0: f64, w: f64) -> Vec<f64> {
    let prim = |x: f64| {
        let s = (x - x0).clamp(0.0, w);
        base * x + amp * (0.5 * s - w / (4.0 * std::f64::consts::PI) * (2.0 * std::f64::consts::PI * s / w).sin())
    };
    let dx = length / n as f64;
    (0..n)
        .map(|i| (prim((i + 1) as f64 * dx) - prim(i as f64 * dx)) / dx)
        .collect()
}

/// A partly filled band (theta 0.3 + 0.4 sin², 0.3 mm wide) carried through a wide flat gap (20 um over
/// 1 mm, no pressure anywhere: pure Couette transport) by a 2 m/s surface (u_m = 1 m/s) for 0.4 mm. The
/// exact solution is the band translated by u_m t (d(theta h)/dt + u_m d(theta h)/dx = 0); BDF2 at a fixed
/// Courant number 0.25, so space and time errors fall together. Returns (L1 error of theta over the band
/// width, relative mass-balance error of the march, largest theta, smallest theta, mean Newton
/// iterations).
fn advect_band(n: usize, transport: Transport) -> (f64, f64, f64, f64, f64) {
    let (length, h0, um) = (1e-3, 20e-6, 1.0);
    let (base, amp, x0, w, travel) = (0.3, 0.4, 0.1e-3, 0.3e-3, 0.4e-3);
    let dx = length / n as f64;
    let dt = 0.25 * dx / um;
    let steps = (travel / (um * dt)).round() as usize;
    let mut s = FilmSolver::new(GapProfile::from_fn(n, length, |_| 0.0).unwrap(), h0);
    s.set_fill(&band_cell_means(n, length, base, amp, x0, w), 0.0);
    let inp = FilmInput {
        // the supply film carries theta = base in: 2 u_m h_s = u_m base h0
        supply_left: Supply::Film(0.5 * base * h0),
        dt: Some(dt),
        ..steady_input(0.01, 2.0 * um)
    };
    let params = ReynoldsParams {
        tol: 1e-12,
        scheme: TimeScheme::Bdf2,
        transport,
        ..Default::default()
    };
    let q0 = s.bdf2_content();
    let mut net = 0.0;
    let mut iters = 0;
    for _ in 0..steps {
        let info = s.solve(&inp, &params).unwrap();
        assert!(!info.upwind_fallback, "n = {n}: a smooth band needs no upwind fallback");
        iters += info.iterations;
        let (ql, qr) = s.edge_fluxes();
        net += dt * (ql - qr);
    }
    let exact = band_cell_means(n, length, base, amp, x0 + um * dt * steps as f64, w);
    let th = s.theta();
    assert!(
        s.pressure().iter().all(|&p| p == 0.0),
        "n = {n}: pure Couette, no pressure"
    );
    let l1 = th.iter().zip(&exact).map(|(a, b)| (a - b).abs()).sum::<f64>() * dx / w;
    let mass = (s.bdf2_content() - q0 - net).abs() / q0;
    let tmax = th.iter().cloned().fold(0.0, f64::max);
    let tmin = th.iter().cloned().fold(1.0, f64::min);
    (l1, mass, tmax, tmin, iters as f64 / steps as f64)
}

/// [`Transport::Muscl`] against the exact translation of a partly filled band (see `advect_band`) on 50,
/// 100, 200 cells: its L1 error falls at least 2.8x per doubling (observed order >= 1.5: van Leer clips
/// the band's crest, first order there; measured 3.07x and 3.41x), upwind's at most 2.2x (first order with
/// its pre-asymptotic diffusion: measured 1.53x, 1.69x), and at 200 cells MUSCL's error is below 1/5 of
/// upwind's (measured 1.8e-3 vs 4.5e-2). Both conserve the oil to round-off (the conserved BDF2 content
/// changes by the edge fluxes' dt sums: asserted 1e-12 of the content, measured <= 2.4e-14) and create no
/// new extremum (TVD: theta stays within [0.3, 0.7]). Newton takes few iterations with the exact
/// Jacobian (asserted mean <= 4 per step, measured 2.5-3.1; upwind's problem is linear here: 1).
#[test]
fn muscl_transport_translates_a_partly_filled_band_at_second_order() {
    let mut last: Option<(f64, f64)> = None;
    for n in [50, 100, 200] {
        let (eu, mu_, umax, umin, iu) = advect_band(n, Transport::Upwind);
        let (em, mm, mmax, mmin, im) = advect_band(n, Transport::Muscl);
        println!(
            "{n} cells: L1 error upwind {eu:.4e} / MUSCL {em:.4e}; mass {mu_:.1e} / {mm:.1e}; theta in [{umin:.4}, {umax:.4}] / [{mmin:.4}, {mmax:.4}]; Newton {iu:.2} / {im:.2} per step"
        );
        for (m, tmax, tmin) in [(mu_, umax, umin), (mm, mmax, mmin)] {
            assert!(m < 1e-12, "n = {n}: mass balance {m:e}");
            // slack 1e-10: the Newton tolerance (1e-12 of the flux scale) accumulated over up to 320 steps
            assert!(
                tmax <= 0.7 + 1e-10 && tmin >= 0.3 - 1e-10,
                "n = {n}: new extremum [{tmin}, {tmax}]"
            );
        }
        assert!(im <= 4.0, "n = {n}: MUSCL Newton {im} per step");
        if let Some((pu, pm)) = last {
            assert!(pu / eu < 2.2, "n = {n}: upwind error ratio {}", pu / eu);
            assert!(pm / em > 2.8, "n = {n}: MUSCL error ratio {}", pm / em);
        }
        if n == 200 {
            assert!(em < 0.2 * eu, "MUSCL {em} vs upwind {eu}");
        }
        last = Some((eu, em));
    }
}

/// The loaded barrel ring of `barrel_ring` (Greenwood–Tripp contact, 20 kN/m, 1 um supply films at both
/// edges) over one reciprocation u = 10 cos(2 pi t / 20 ms) m/s in 400 BDF2 steps from the steady film at
/// 10 m/s: (worst per-step oil balance relative to the content, net oil out of the left edge over the
/// period m², mean Newton iterations per step, upwind fallbacks).
fn reciprocating_barrel(cells: usize, transport: Transport) -> (f64, f64, f64, usize, usize) {
    let gt = topo::characterise::contact::GreenwoodTripp::new(0.05, 0.01, 0.4e-6, 82.6e9).unwrap();
    let (height, apex) = (3.9e-3, 0.5 * 3.9e-3 + 0.3e-3);
    let k = 8e-6 / (apex * apex);
    let prof = GapProfile::from_fn(cells, height, |x| k * (x - apex).powi(2)).unwrap();
    let mut s = FilmSolver::new(prof, 1e-6);
    let mut inp = FilmInput {
        sigma: 0.4e-6,
        contact: &gt,
        boundary_friction: 0.1,
        supply_left: Supply::Film(1e-6),
        supply_right: Supply::Film(1e-6),
        load: Some(2e4),
        ..steady_input(0.01, 10.0)
    };
    let params = ReynoldsParams {
        tol: 1e-11,
        max_iter: 300,
        scheme: TimeScheme::Bdf2,
        transport,
        ..Default::default()
    };
    s.solve(&inp, &params).unwrap();
    let (steps, period) = (400, 0.02);
    let dt = period / steps as f64;
    let (mut worst, mut net, mut iters, mut fallbacks, mut frozen) = (0.0f64, 0.0, 0, 0, 0);
    for k in 1..=steps {
        let u = 10.0 * (2.0 * std::f64::consts::PI * k as f64 / steps as f64).cos();
        inp.u_mean = 0.5 * u;
        inp.u_slide = u;
        inp.dt = Some(dt);
        let q0 = s.bdf2_content();
        let info = s
            .solve(&inp, &params)
            .unwrap_or_else(|e| panic!("{cells} cells, step {k}: {e}"));
        iters += info.iterations;
        fallbacks += usize::from(info.upwind_fallback);
        frozen += usize::from(info.limiter_frozen);
        let (ql, qr) = s.edge_fluxes();
        worst = worst.max((s.bdf2_content() - q0 - dt * (ql - qr)).abs() / s.content());
        net -= dt * ql;
    }
    (worst, net, iters as f64 / steps as f64, fallbacks, frozen)
}

/// The net oil the reciprocating loaded barrel ring (see `reciprocating_barrel`: reversals, moving
/// rupture and reformation fronts, load border) moves out of its left edge in one period, on 60, 120, 240
/// cells. Upwind converges at first order (measured -2.4050 / -2.4833 / -2.5160e-9 m²: 4.4 % from 60 to
/// 240 cells, asserted > 3 % so the study can tell the schemes apart); MUSCL's 60-cell value is within
/// 1 % of its 240-cell value (measured 0.05 %) and of upwind's first-order Richardson extrapolation
/// 2 N_240 - N_120 (measured 0.27 %; 1 %: that extrapolation keeps upwind's higher-order remainder, its
/// difference ratio being 0.42, not 0.5). The oil balance of every step closes to the Newton tolerance with
/// both (asserted 2e-8 of the content: tol 1e-11 of the flux scale; measured <= 4.8e-9). MUSCL's Newton:
/// measured 3.9 / 4.7 / 6.4 iterations per step (upwind 3.5 / 3.8 / 4.6), 2 / 1 / 9 of the 400 steps
/// finished with the limiter frozen (asserted <= 20) and no upwind fallback (asserted; at 480 cells: 10.9
/// iterations, 48 frozen, no fallback).
#[test]
fn muscl_net_transport_of_a_reciprocating_ring_converges_on_a_coarse_grid() {
    let up: Vec<_> = [60, 120, 240]
        .iter()
        .map(|&n| reciprocating_barrel(n, Transport::Upwind))
        .collect();
    let mu: Vec<_> = [60, 120, 240]
        .iter()
        .map(|&n| reciprocating_barrel(n, Transport::Muscl))
        .collect();
    for (k, (u, m)) in up.iter().zip(&mu).enumerate() {
        println!(
            "{} cells: net oil out of the left edge upwind {:.6e} / MUSCL {:.6e} m2; balance {:.1e} / {:.1e}; Newton {:.2} / {:.2}; frozen {}, fallbacks {}",
            60 << k, u.1, m.1, u.0, m.0, u.2, m.2, m.4, m.3
        );
        assert!(u.0 < 2e-8 && m.0 < 2e-8, "oil balance {:e} / {:e}", u.0, m.0);
        assert!(u.3 == 0 && u.4 == 0, "upwind has no limiter");
        assert!(m.3 == 0 && m.4 <= 20, "MUSCL: {} frozen, {} fallbacks", m.4, m.3);
    }
    let rel_up = ((up[0].1 - up[2].1) / up[2].1).abs();
    assert!(rel_up > 0.03, "upwind 60 vs 240 cells: {rel_up}");
    let rel_mu = ((mu[0].1 - mu[2].1) / mu[2].1).abs();
    assert!(rel_mu < 0.01, "MUSCL 60 vs 240 cells: {rel_mu}");
    let richardson = 2.0 * up[2].1 - up[1].1;
    let rel_r = ((mu[0].1 - richardson) / richardson).abs();
    assert!(rel_r < 0.01, "MUSCL 60 cells vs upwind extrapolated: {rel_r}");
}

// ---------------------------------------------------------------------------------------------------
// Thin films under a combustion pulse (issue 14 §1): the Newton tolerance must mean the same relative
// accuracy at 10 um and at 20 nm films.

/// What the thin-film cycle of [`pulse_ring_cycle`] gives: the smallest film of the cycle and its crank
/// angle (vertex of the parabola through the smallest step and its neighbours), the largest per-step oil
/// balance error relative to the step's throughput, Newton iterations per step and sub-stepped steps.
#[derive(Debug, Clone, Copy)]
struct PulseCycle {
    h_min: f64,
    angle_deg: f64,
    worst_step_balance: f64,
    newton_per_step: f64,
    substepped: usize,
}

/// A barrel ring (face 2 mm, symmetric crown 8 um deep at the edges) on the default crank (stroke 160 mm,
/// conrod 255 mm, 1600 rpm), flooded at both edges, isoviscous (10 mPa s), edges at 1 bar, over a full
/// 720 deg cycle after one cycle that washes out the start. Its radial load is 0.15 MPa x face (elastic)
/// plus, `rough == false`: a Gaussian combustion pulse 8 MPa exp(-((phi - 5 deg)/15 deg)^2) behind the
/// ring near firing TDC on smooth surfaces without contact; `rough == true`: a constant 4 MPa gas load with
/// Patir–Cheng flow factors (gamma 1) and Greenwood–Tripp contact (eta beta sigma 0.05, sigma/beta 0.01,
/// E* 82.6 GPa) at sigma = 0.3 um. BDF2, upwind transport, `cells` face cells, crank step `step_deg`,
/// Newton tolerance `tol`.
fn pulse_ring_cycle(rough: bool, cells: usize, step_deg: f64, tol: f64) -> PulseCycle {
    use topo::characterise::contact::GreenwoodTripp;
    use topo::characterise::flow_factors::PatirChengFit;
    use topo::physics::contact::CachedContact;
    use topo::physics::kinematics::SliderCrank;
    use topo::physics::FlowFactors;
    let omega = 1600.0 * std::f64::consts::PI / 30.0;
    let crank = SliderCrank::new(0.08, 0.255, 0.0, omega).unwrap();
    let b = 2e-3;
    let profile = GapProfile::from_fn(cells, b, |x| 8e-6 * (2.0 * x / b - 1.0).powi(2)).unwrap();
    let sigma = if rough { 0.3e-6 } else { 0.0 };
    let gt = GreenwoodTripp::new(0.05, 0.01, 0.3e-6, 82.6e9).unwrap();
    let cached = CachedContact::new(&gt, 0.3e-6);
    let pc = PatirChengFit::new(1.0).unwrap();
    let (flow, contact): (&dyn FlowFactors, &dyn ContactCurve) =
        if rough { (&pc, &cached) } else { (&Smooth, &NoContact) };
    let params = ReynoldsParams {
        tol,
        max_iter: 60,
        scheme: TimeScheme::Bdf2,
        ..Default::default()
    };
    let gas = |phi: f64| {
        if rough {
            4e6
        } else {
            // firing TDC at phi = 0 (mod 720 deg)
            let w =
                (phi + 2.0 * std::f64::consts::PI).rem_euclid(4.0 * std::f64::consts::PI) - 2.0 * std::f64::consts::PI;
            8e6 * (-((w - 5f64.to_radians()) / 15f64.to_radians()).powi(2)).exp()
        }
    };
    let conditions = |phi: f64| RingConditions {
        liner_speed: -crank.velocity(phi),
        p_above: 1e5,
        p_below: 1e5,
        p_behind: 1e5 + gas(phi),
        mu: 0.01,
        supply_top: Supply::Flooded,
        supply_bottom: Supply::Flooded,
        tilt: 0.0,
        extra_load: 0.0,
    };
    let step = step_deg.to_radians();
    let dt = step / omega;
    let steps = (720.0 / step_deg).round() as usize;
    let phi0 = -1.5 * std::f64::consts::PI;
    let mut ring = RingFilm::new(profile, 0.15e6 * b, 1e-6);
    ring.start(&conditions(phi0), dt, sigma, flow, contact, &params)
        .unwrap();
    let mut h = Vec::with_capacity(steps);
    let (mut worst, mut iters, mut subs) = (0.0f64, 0usize, 0usize);
    for cycle in 0..2 {
        h.clear();
        for k in 0..steps {
            let phi = phi0 + (k + 1) as f64 * step;
            let q0 = ring.solver().bdf2_content();
            let (o, it, m) = ring
                .step_counted(&conditions(phi), Some(dt), sigma, 0.1, flow, contact, &params)
                .unwrap_or_else(|e| {
                    panic!(
                        "{cells} cells, {step_deg} deg, tol {tol:e}: {:.2} deg: {e}",
                        phi.to_degrees()
                    )
                });
            h.push(o.h_min);
            if cycle == 1 {
                // content change against dt x net inflow, relative to the oil through the edges this step
                let dq = ring.solver().bdf2_content() - q0;
                let through = dt * (o.flux_left.abs() + o.flux_right.abs());
                worst = worst.max((dq - dt * (o.flux_left - o.flux_right)).abs() / through);
                iters += it;
                subs += usize::from(m > 1);
            }
        }
    }
    // the smallest film in the crank revolution from -90 to 270 deg (firing TDC at 0: with a constant load
    // both revolutions of the cycle are the same)
    let deg = |k: usize| ((phi0 + (k + 1) as f64 * step).to_degrees() + 360.0).rem_euclid(720.0) - 360.0;
    let window: Vec<usize> = (1..steps - 1).filter(|&k| (-90.0..270.0).contains(&deg(k))).collect();
    let k = window
        .iter()
        .copied()
        .fold(window[0], |k, i| if h[i] < h[k] { i } else { k });
    let (a, c, e) = (h[k - 1], h[k], h[k + 1]);
    let curv = a - 2.0 * c + e;
    let shift = 0.5 * (a - e) / curv;
    let angle = deg(k) + shift * step_deg;
    PulseCycle {
        h_min: c - 0.125 * (a - e) * (a - e) / curv,
        angle_deg: angle,
        worst_step_balance: worst,
        newton_per_step: iters as f64 / steps as f64,
        substepped: subs,
    }
}

fn report_pulse(label: &str, r: &PulseCycle) {
    println!(
        "{label}: h_min {:.6} nm at {:.5} deg, worst step balance {:.2e} of the throughput, Newton/step {:.2}, sub-stepped {}",
        r.h_min * 1e9,
        r.angle_deg,
        r.worst_step_balance,
        r.newton_per_step,
        r.substepped
    );
}

/// The thin-film cycle at the default tolerance 1e-10 and at 1e-14 (100 cells, 0.25 deg), and at half the
/// step with twice the cells twice over (200 cells, 0.125 deg; 400 cells, 0.0625 deg): the observed order
/// and Richardson limit of the smallest film and its angle, with the assertions the two thin-film tests
/// share: the tolerance moves the film and its angle by < 1e-6 relative, < 1 % of the discretisation error
/// Richardson estimates for the base grid; the levels converge monotonically to the limit; every step's oil
/// balance closes to 1e-10 of the oil through its edges. Returns (base, Richardson limit of h_min).
fn converged_thin_film(rough: bool) -> (PulseCycle, f64) {
    let label = if rough { "rough" } else { "smooth" };
    let base = pulse_ring_cycle(rough, 100, 0.25, 1e-10);
    let tight = pulse_ring_cycle(rough, 100, 0.25, 1e-14);
    let fine = pulse_ring_cycle(rough, 200, 0.125, 1e-10);
    let finer = pulse_ring_cycle(rough, 400, 0.0625, 1e-10);
    for (l, r) in [
        ("100 cells 0.25 deg", &base),
        ("tol 1e-14", &tight),
        ("200 cells 0.125 deg", &fine),
        ("400 cells 0.0625 deg", &finer),
    ] {
        report_pulse(&format!("{label} {l}"), r);
    }
    let richardson = |c: f64, f: f64, ff: f64| {
        let order = ((c - f) / (f - ff)).log2();
        (order, ff + (ff - f) / (2f64.powf(order) - 1.0))
    };
    let (p_h, lim_h) = richardson(base.h_min, fine.h_min, finer.h_min);
    let (p_a, lim_a) = richardson(base.angle_deg, fine.angle_deg, finer.angle_deg);
    println!(
        "{label}: h_min observed order {p_h:.3}, limit {:.6} nm (base {:.2e} from it); angle order {p_a:.3}, limit {lim_a:.5} deg (base {:.2e}); tolerance 1e-10 vs 1e-14: {:.2e} / {:.2e}",
        lim_h * 1e9,
        rel(base.h_min, lim_h),
        rel(base.angle_deg, lim_a),
        rel(base.h_min, tight.h_min),
        rel(base.angle_deg, tight.angle_deg)
    );
    // the Newton tolerance is not what sets the answer
    assert!(
        rel(base.h_min, tight.h_min) < 1e-6,
        "tolerance: {} vs {}",
        base.h_min,
        tight.h_min
    );
    assert!(rel(base.angle_deg, tight.angle_deg) < 1e-6);
    assert!(rel(base.h_min, tight.h_min) < 1e-2 * rel(base.h_min, lim_h));
    // refinement converges monotonically (an order between 1 and 3) toward the Richardson limit
    assert!(
        (0.8..3.0).contains(&p_h) && (0.8..3.0).contains(&p_a),
        "orders {p_h} {p_a}"
    );
    assert!(rel(finer.h_min, lim_h) < rel(fine.h_min, lim_h) && rel(fine.h_min, lim_h) < rel(base.h_min, lim_h));
    for r in [&base, &tight, &fine, &finer] {
        assert!(r.worst_step_balance < 1e-10, "{r:?}");
    }
    (base, lim_h)
}

/// Issue 14 §1 (a): the fired barrel ring's smallest film (~67 nm just after firing TDC, 8 MPa pulse on a
/// smooth face) is converged: see [`converged_thin_film`]. The discretisation error at 100 cells is ~0.6 %
/// (first order in the cell size: the film's rupture front), not 1e-4; the tolerance's share is ~1e-9.
#[test]
fn thin_film_under_a_combustion_pulse_is_converged() {
    let (base, limit) = converged_thin_film(false);
    assert!(
        base.h_min > 20e-9 && base.h_min < 200e-9 && limit > base.h_min,
        "{base:?}"
    );
    assert!(base.angle_deg > 0.0 && base.angle_deg < 10.0, "{base:?}");
}

/// Issue 14 §1 (b): the same on a rough face (Patir–Cheng flow factors, Greenwood–Tripp contact, sigma
/// 0.3 um) under a constant 4 MPa gas load: mixed lubrication, the smallest film at the bottom reversal.
#[test]
fn thin_rough_film_under_a_constant_gas_load_is_converged() {
    let (base, _) = converged_thin_film(true);
    assert!(base.h_min > 0.1e-6 && base.h_min < 0.3e-6, "{base:?}");
    assert!(base.angle_deg > 170.0 && base.angle_deg < 190.0, "{base:?}");
}

// ---------------------------------------------------------------------------------------------------
// Shear stress (thesis 2.26) and the pressure-dependent viscosity (issue 14 §5).

/// A fixed-incline slider, steady, full film: h falls linearly from `h1` at x = 0 to `h0` at x = L in the
/// sliding direction, p = 0 at both edges; `cells` cells, viscosity law `law`. Returns the solver and the
/// outputs.
fn incline_slider(
    cells: usize,
    (l, h0, h1, u, mu): (f64, f64, f64, f64, f64),
    law: topo::physics::lubricant::PressureViscosity,
) -> (FilmSolver, topo::physics::reynolds::FilmOutputs, usize) {
    let mut s = FilmSolver::new(
        GapProfile::from_fn(cells, l, |x| (h1 - h0) * (1.0 - x / l)).unwrap(),
        h0,
    );
    let inp = FilmInput {
        pressure_viscosity: law,
        ..steady_input(mu, u)
    };
    let params = ReynoldsParams {
        tol: 1e-12,
        max_iter: 100,
        ..Default::default()
    };
    let it = s.solve(&inp, &params).unwrap().iterations;
    let o = s.outputs(&inp);
    (s, o, it)
}

/// Isoviscous pressure of the incline slider (Reynolds 1886): with m = (h1 - h0)/L and h* = 2 h0 h1/(h0 + h1),
/// p(h) = (6 mu U/m) [(1/h - 1/h1) - (h*/2)(1/h^2 - 1/h1^2)].
fn incline_pressure(h: f64, (l, h0, h1, u, mu): (f64, f64, f64, f64, f64)) -> f64 {
    let m = (h1 - h0) / l;
    let hs = 2.0 * h0 * h1 / (h0 + h1);
    6.0 * mu * u / m * ((1.0 / h - 1.0 / h1) - 0.5 * hs * (1.0 / (h * h) - 1.0 / (h1 * h1)))
}

/// Smooth limit of thesis 2.26: on the smooth incline slider the friction on the moving surface is
/// int (mu U/h + (h/2) dp/dx) dx = mu U [4 int dx/h - 3 h* int dx/h^2] with int dx/h = L ln(h1/h0)/(h1 - h0),
/// int dx/h^2 = L/(h0 h1) (closed form); the film's second-order discretisation converges to it.
#[test]
fn smooth_slider_friction_matches_the_closed_form() {
    let case: (f64, f64, f64, f64, f64) = (10e-3, 1e-6, 2e-6, 1.0, 0.01);
    let (l, h0, h1, u, mu) = case;
    let hs = 2.0 * h0 * h1 / (h0 + h1);
    let exact = mu * u * (4.0 * l * (h1 / h0).ln() / (h1 - h0) - 3.0 * hs * l / (h0 * h1));
    let errs: Vec<f64> = [100, 200, 400]
        .iter()
        .map(|&n| {
            let (_, o, _) = incline_slider(n, case, Default::default());
            println!(
                "incline slider {n} cells: friction {:.8} N/m (closed form {exact:.8})",
                o.friction
            );
            rel(o.friction, exact)
        })
        .collect();
    println!("relative errors {errs:?}");
    assert!(errs[2] < 1e-4, "{errs:?}");
    // second order: each doubling divides the error by ~4
    assert!(errs[0] / errs[1] > 3.0 && errs[1] / errs[2] > 3.0, "{errs:?}");
}

/// Flow factors fixed at given values, for checking how the film assembles them.
struct FixedFactors {
    phi_f: f64,
    phi_fs: f64,
    phi_fp: f64,
}

impl topo::physics::FlowFactors for FixedFactors {
    fn phi_x(&self, _: f64) -> f64 {
        1.0
    }
    fn phi_y(&self, _: f64) -> f64 {
        1.0
    }
    fn phi_s(&self, _: f64) -> f64 {
        0.0
    }
    fn phi_f(&self, _: f64) -> f64 {
        self.phi_f
    }
    fn phi_fs(&self, _: f64) -> f64 {
        self.phi_fs
    }
    fn phi_fp(&self, _: f64) -> f64 {
        self.phi_fp
    }
}

/// Thesis 2.26 on a rough parallel gap at H = h/sigma = 1 (where the mean gap h_T = sigma (H Phi(H) +
/// phi(H)) is 8 % above h): a pure Couette film carries mu U (phi_f + phi_fs)/h over the face (nominal gap,
/// not h_T), a pure pressure-driven film (p' = -dp/L) (h_T - phi_fp h/2) p' (the roughness term of 2.26:
/// the shear on the two surfaces then differs by h_T p', the film's momentum balance). Expected values from
/// the closed forms here, h_T with the library erfc.
#[test]
fn rough_parallel_gap_shear_follows_thesis_2_26() {
    let (l, sigma, h, mu) = (2e-3, 0.5e-6, 0.5e-6, 0.02);
    let ff = FixedFactors {
        phi_f: 1.3,
        phi_fs: 0.2,
        phi_fp: 0.8,
    };
    let hh = h / sigma;
    let cdf = 0.5 * topo::special::erfc(-hh / 2f64.sqrt());
    let pdf = (-0.5 * hh * hh).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let h_t = sigma * (hh * cdf + pdf);
    // Couette: U = 3 m/s, no pressure drop
    let mut s = FilmSolver::new(GapProfile::from_fn(50, l, |_| 0.0).unwrap(), h);
    let inp = FilmInput {
        sigma,
        flow: &ff,
        ..steady_input(mu, 3.0)
    };
    s.solve(&inp, &ReynoldsParams::default()).unwrap();
    let couette = s.outputs(&inp).friction;
    let expect = l * mu * 3.0 * (ff.phi_f + ff.phi_fs) / h;
    println!(
        "rough Couette friction {couette:.8} N/m, 2.26 {expect:.8} (h_T/h = {:.5})",
        h_t / h
    );
    assert!(rel(couette, expect) < 1e-10, "{couette} vs {expect}");
    // Poiseuille: 1 MPa drop from left to right, no sliding
    let mut s = FilmSolver::new(GapProfile::from_fn(50, l, |_| 0.0).unwrap(), h);
    let inp = FilmInput {
        sigma,
        flow: &ff,
        p_left: 1e6,
        ..steady_input(mu, 0.0)
    };
    s.solve(&inp, &ReynoldsParams::default()).unwrap();
    let poiseuille = s.outputs(&inp).friction;
    let expect = (h_t - 0.5 * ff.phi_fp * h) * (0.0 - 1e6);
    println!("rough Poiseuille friction {poiseuille:.8} N/m, 2.26 {expect:.8}");
    assert!(rel(poiseuille, expect) < 1e-8, "{poiseuille} vs {expect}");
}

/// Barus viscosity mu = mu0 exp(alpha p) in a full film: the reduced pressure q = (1 - exp(-alpha p))/alpha
/// obeys the isoviscous Reynolds equation, so on the incline slider p = -ln(1 - alpha q_iso)/alpha with
/// q_iso the closed form above (alpha q_max = 0.5: the peak is 39 % above the isoviscous one). The load
/// (Simpson quadrature of the closed form, 20000 intervals) and the pressure at every cell converge at
/// second order to it. The Newton iteration converges as fast as the isoviscous one (exact Jacobian: an
/// approximate one converges linearly).
#[test]
fn barus_film_matches_the_reduced_pressure_closed_form() {
    use topo::physics::lubricant::PressureViscosity;
    let case: (f64, f64, f64, f64, f64) = (10e-3, 1e-6, 2e-6, 1.0, 0.01);
    let (l, h0, h1, _, _) = case;
    let hs = 2.0 * h0 * h1 / (h0 + h1);
    let alpha = 0.5 / incline_pressure(hs, case);
    let law = PressureViscosity::Barus { alpha, p_ref: 0.0 };
    let gap = |x: f64| h0 + (h1 - h0) * (1.0 - x / l);
    let p_exact = |x: f64| -(1.0 - alpha * incline_pressure(gap(x), case)).ln() / alpha;
    let load = simpson(p_exact, 0.0, l, 20000);
    let iso_load = simpson(|x| incline_pressure(gap(x), case), 0.0, l, 20000);
    let mut errs = Vec::new();
    for n in [100usize, 200, 400] {
        let (s, o, it) = incline_slider(n, case, law);
        let it_iso = incline_slider(n, case, Default::default()).2;
        let dx = l / n as f64;
        let worst = (0..n)
            .map(|i| (s.pressure()[i] - p_exact((i as f64 + 0.5) * dx)).abs())
            .fold(0.0, f64::max)
            / p_exact(l * (h1 - hs) / (h1 - h0));
        println!(
            "Barus slider {n} cells: load {:.6} kN/m (closed form {:.6}, isoviscous {:.6}), worst cell pressure error {worst:.2e} of the peak; Newton {it} iterations (isoviscous {it_iso})",
            o.load_hydro / 1e3,
            load / 1e3,
            iso_load / 1e3
        );
        errs.push((rel(o.load_hydro, load), worst));
        assert!(it <= it_iso + 3, "{it} vs {it_iso}");
    }
    assert!(errs[2].0 < 1e-4 && errs[2].1 < 1e-4, "{errs:?}");
    assert!(errs[0].0 / errs[1].0 > 3.0 && errs[1].0 / errs[2].0 > 3.0, "{errs:?}");
    assert!(errs[0].1 / errs[1].1 > 3.0 && errs[1].1 / errs[2].1 > 3.0, "{errs:?}");
    // the law acts: 10 % more load than isoviscous at least
    assert!(load > 1.1 * iso_load);
}
