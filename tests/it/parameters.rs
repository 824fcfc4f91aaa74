//! Tests of the parameters stage, against analytic values, the synthetic fixtures' sidecar values and the peer
//! programs' values in tests/fixtures/scans/peer_values.json.
use crate::common::{self, rel};
use ndarray::Array2;
use topo::characterise::iso25178::{feature_parameters, height_parameters, hybrid_parameters, spatial_parameters};
use topo::characterise::material_ratio::MaterialRatioCurve;
use topo::characterise::summits::summit_stats;
use topo::characterise::Roughness;
use topo::surface::HeightMap;

const UM: f64 = 1e-6;

/// A synthetic fixture (µm heights, 1 µm spacing) as a HeightMap in metres.
fn synthetic(name: &str) -> (Vec<f64>, HeightMap) {
    let (ny, nx, z) = common::read_npy_f64(&common::sample(&format!("synthetic/{name}.npy")));
    let m = Array2::from_shape_vec((ny, nx), z.iter().map(|v| v * UM).collect()).unwrap();
    (z, HeightMap::new(m, UM, UM).unwrap())
}

/// Test-local least-squares plane z = a + b x + c y over the finite points (x = j·dx, y = i·dy), subtracted in
/// place; independent of the library's levelling on purpose. Centred coordinates keep the normal equations
/// well conditioned.
fn remove_ls_plane(z: &mut [f64], ny: usize, nx: usize, dx: f64, dy: f64) {
    let (mut n, mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..ny {
        for j in 0..nx {
            let v = z[i * nx + j];
            if v.is_finite() {
                n += 1.0;
                sx += j as f64 * dx;
                sy += i as f64 * dy;
                sz += v;
            }
        }
    }
    let (xm, ym, zm) = (sx / n, sy / n, sz / n);
    let (mut xx, mut xy, mut yy, mut xz, mut yz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..ny {
        for j in 0..nx {
            let v = z[i * nx + j];
            if v.is_finite() {
                let (x, y, w) = (j as f64 * dx - xm, i as f64 * dy - ym, v - zm);
                xx += x * x;
                xy += x * y;
                yy += y * y;
                xz += x * w;
                yz += y * w;
            }
        }
    }
    let det = xx * yy - xy * xy;
    let (b, c) = if det.abs() > 0.0 {
        ((xz * yy - yz * xy) / det, (yz * xx - xz * xy) / det)
    } else {
        (0.0, 0.0)
    };
    for i in 0..ny {
        for j in 0..nx {
            z[i * nx + j] -= zm + b * (j as f64 * dx - xm) + c * (i as f64 * dy - ym);
        }
    }
}

/// Which of several nearest valid points (equal pixel distance) fills a hole. surfalize's fill (scipy
/// griddata 'nearest', a KD-tree) picks one by its tree traversal, which cannot be reproduced here; the
/// four rules bracket it.
#[derive(Clone, Copy, Debug)]
enum Tie {
    /// first candidate in row-major order of the search square
    First,
    /// last candidate in row-major order
    Last,
    /// the lowest candidate height
    Lowest,
    /// the highest candidate height
    Highest,
}

/// Nearest-neighbour fill of NaN points (pixel-index distance, as surfalize's griddata 'nearest' on index
/// coordinates); ties are broken by `tie`.
fn fill_nearest(z: &mut [f64], ny: usize, nx: usize, tie: Tie) -> usize {
    let src = z.to_vec();
    let mut filled = 0;
    for i in 0..ny {
        for j in 0..nx {
            if src[i * nx + j].is_finite() {
                continue;
            }
            let mut best: Option<(i64, f64)> = None;
            let mut r: i64 = 1;
            loop {
                for ii in (i as i64 - r).max(0)..=(i as i64 + r).min(ny as i64 - 1) {
                    for jj in (j as i64 - r).max(0)..=(j as i64 + r).min(nx as i64 - 1) {
                        let v = src[ii as usize * nx + jj as usize];
                        if v.is_finite() {
                            let d = (ii - i as i64).pow(2) + (jj - j as i64).pow(2);
                            let better = match best {
                                None => true,
                                Some((bd, bv)) => {
                                    d < bd
                                        || d == bd
                                            && match tie {
                                                Tie::First => false,
                                                Tie::Last => true,
                                                Tie::Lowest => v < bv,
                                                Tie::Highest => v > bv,
                                            }
                                }
                            };
                            if better {
                                best = Some((d, v));
                            }
                        }
                    }
                }
                // A candidate at distance² d is final once the square radius r satisfies r² ≥ d.
                if let Some((d, v)) = best {
                    if r * r >= d {
                        z[i * nx + j] = v;
                        filled += 1;
                        break;
                    }
                }
                r += 1;
                assert!(r < (ny + nx) as i64, "no valid point");
            }
        }
    }
    filled
}

#[test]
fn sinusoid_height_and_slope_match_sampled_exact_values() {
    // Raw (not levelled) data: levelling tilts a sampled sinusoid (surfaces.md), the sidecar values are raw.
    let (_, map) = synthetic("sinusoid_256");
    let h = height_parameters(&map).unwrap();
    // Sampled-exact values are closed forms of the same 256 samples: only rounding (1e-12) separates them.
    assert!(rel(h.sa / UM, 0.6345731492255539) < 1e-12, "Sa {}", h.sa / UM);
    assert!(rel(h.sq / UM, 0.7071067811865476) < 1e-12, "Sq {}", h.sq / UM);
    assert!(rel(h.sp / UM, 1.0) < 1e-12 && rel(h.sv / UM, 1.0) < 1e-12 && rel(h.sz / UM, 2.0) < 1e-12);
    assert!(
        h.ssk.abs() < 1e-12 && rel(h.sku, 1.5) < 1e-12,
        "Ssk {} Sku {}",
        h.ssk,
        h.sku
    );
    // The surface is constant in y, so Sdq² is the mean of the nx-1 = 255 squared x forward differences. The
    // sidecar value is periodic (256 differences, including the wrap-around one sin(0) - sin(-2π/32)), so
    // 255·Sdq² + d_wrap² = 256·sidecar², exactly up to rounding.
    let g = hybrid_parameters(&map).unwrap();
    let d_wrap = (2.0 * std::f64::consts::PI / 32.0).sin();
    let periodic = ((255.0 * g.sdq * g.sdq + d_wrap * d_wrap) / 256.0).sqrt();
    assert!(
        rel(periodic, 0.13861716919909145) < 1e-12,
        "Sdq {} -> periodic {periodic}",
        g.sdq
    );
    // Both differ from the continuous 2πA/(λ√2) = 0.138840 by the forward-difference bias (sinc) and one edge.
    assert!(rel(g.sdq, 0.13884009181744894) < 5e-3);
}

/// Continuous answers for a sinusoid of amplitude 1 (surfaces.md, peer_values analytic_continuous_stratified):
/// first least-gradient window (the exact tie keeps a = 0), Sk 1.7747, Svk 0.4439, Smr2 73.07 %, Spk = Smr1 = 0.
#[test]
fn sinusoid_sk_family_matches_analytic_first_window() {
    let (_, map) = synthetic("sinusoid_256");
    let sk = MaterialRatioCurve::new(&map).unwrap().sk_family();
    eprintln!("sinusoid_256 Sk family: {sk:?}");
    assert_eq!(sk.window_start, 0.0, "tie must keep the first window");
    // 32 samples per period make the curve a 17-level staircase (surfalize 1.7646, ST bearing area 1.7565 on
    // the same data): 2 % on Sk, 5 % on Svk, 1.5 points of Smr2.
    assert!(rel(sk.sk / UM, 1.7747002999851351) < 0.02, "Sk {}", sk.sk / UM);
    assert!(rel(sk.svk / UM, 0.44391808811646044) < 0.05, "Svk {}", sk.svk / UM);
    assert!(
        (sk.smr2 * 100.0 - 73.06893473931727).abs() < 1.5,
        "Smr2 {}",
        sk.smr2 * 100.0
    );
    assert!(sk.smr1 == 0.0 && sk.spk == 0.0);
}

/// Grid refinement: 200 000 sinusoid samples at quasi-uniform phases (golden-ratio sequence, no ties, unlike
/// whole-period sampling whose repeated levels bias quantiles by half a tie group) converge on the continuous
/// Sk answers and on closed-form volumes of the arcsine distribution z(mr) = cos(π mr).
#[test]
fn fine_sinusoid_converges_to_continuous_curve() {
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let z: Vec<f64> = (0..200_000)
        .map(|j| (2.0 * std::f64::consts::PI * (j as f64 * phi).fract()).sin())
        .collect();
    let c = MaterialRatioCurve::from_heights(z).unwrap();
    let sk = c.sk_family();
    eprintln!("fine sinusoid Sk family: {sk:?}");
    // The first and last windows tie in the continuum; either may win on samples. The last one mirrors the
    // first (Spk <-> Svk, Smr1 <-> 1 - Smr2). Discretisation (~log N / N) is far below 1e-3.
    let (pk, vk, m1, m2) = if sk.window_start < 0.3 {
        (sk.spk, sk.svk, sk.smr1, sk.smr2)
    } else {
        (sk.svk, sk.spk, 1.0 - sk.smr2, 1.0 - sk.smr1)
    };
    assert!(sk.window_start < 1e-3 || (sk.window_start - 0.6).abs() < 1e-3, "{sk:?}");
    assert!(rel(sk.sk, 1.7747002999851351) < 1e-3, "Sk {}", sk.sk);
    assert!(rel(vk, 0.44391808811646044) < 1e-3, "Svk {vk}");
    assert!((m2 - 0.7306893473931727).abs() < 1e-3, "Smr2 {m2}");
    assert!(pk.abs() < 1e-3 && m1.abs() < 1e-3, "Spk {pk} Smr1 {m1}");
    let pi = std::f64::consts::PI;
    let vmp = (0.1 * pi).sin() / pi - 0.1 * (0.1 * pi).cos();
    let vvv = 0.2 * (0.8 * pi).cos() + (0.8 * pi).sin() / pi;
    let v = c.volumes();
    assert!(rel(v.vmp, vmp) < 1e-3, "Vmp {} vs {vmp}", v.vmp);
    assert!(rel(v.vvv, vvv) < 1e-3, "Vvv {} vs {vvv}", v.vvv);
    assert!(
        rel(c.sxp(0.025, 0.5), (0.025 * pi).cos()) < 1e-4,
        "Sxp {}",
        c.sxp(0.025, 0.5)
    );
    assert!((c.ratio_at(0.0) - 0.5).abs() < 1e-4);
}

/// ISO 13565-3 on a surface whose probability plot is two straight lines by construction: heights g(u) of
/// standard normal u with slope σp = 0.5 above u0 = -1 and σv = 2 below: Spq = 0.5, Svq = 2,
/// Smq = Φ(1) = 84.13 %.
#[test]
fn probability_family_of_two_gaussian_strata() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (sp, sv, u0) = (0.5, 2.0, -1.0);
    let z: Vec<f64> = (0..400_000)
        .map(|_| {
            let u: f64 = StandardNormal.sample(&mut rng);
            if u >= u0 {
                sp * u
            } else {
                sp * u0 + sv * (u - u0)
            }
        })
        .collect();
    let q = MaterialRatioCurve::from_heights(z).unwrap().probability_family();
    // 4e5 samples: quantile noise ~0.3 % in the slopes; the break sits at the kink to within a few plot points.
    assert!(rel(q.spq, sp) < 0.02 && rel(q.svq, sv) < 0.02, "{q:?}");
    assert!((q.smq - 0.8413447).abs() < 0.01, "Smq {}", q.smq);
}

#[test]
fn gauss_iso_sq_sal_and_probability_slopes() {
    let (_, map) = synthetic("gauss_iso_256");
    let h = height_parameters(&map).unwrap();
    assert!(rel(h.sq / UM, 1.0) < 1e-12, "Sq {}", h.sq / UM); // generator scaled to Sq = 1 exactly
    let s = spatial_parameters(&map, 0.2).unwrap();
    eprintln!(
        "gauss_iso_256 Sal {} um Str {} Std {}",
        s.sal / UM,
        s.str_ratio,
        s.std_deg
    );
    // Continuous ACF exp(-r²/τ²) gives 10.149 um; a 256 um field holds ~30 correlation lengths, so the sample ACF
    // scatters by a few %: 5 %.
    assert!(rel(s.sal / UM, 10.149089929436157) < 0.05);
    // Same estimator as surfalize (9.951): ray interpolation differs (bilinear vs cubic), 1 %.
    assert!(rel(s.sal / UM, 9.950965199169463) < 0.01);
    assert!(rel(s.str_ratio, 0.9512932281311286) < 0.03, "Str {}", s.str_ratio);
    // A Gaussian surface has a straight probability plot of slope Sq: Spq ≈ Svq ≈ 1 um within sample scatter.
    let q = MaterialRatioCurve::new(&map).unwrap().probability_family();
    assert!(rel(q.spq / UM, 1.0) < 0.1 && rel(q.svq / UM, 1.0) < 0.1, "{q:?}");
}

/// Texture direction: grooves along y (heights vary along x) lie at 90°, grooves along x at 0°.
#[test]
fn std_follows_the_lay() {
    let (ny, nx) = (64, 96);
    let wave = |i: usize, j: usize, along_y: bool| {
        (2.0 * std::f64::consts::PI * if along_y { j } else { i } as f64 / 8.0).sin() * UM
    };
    for (along_y, expect) in [(true, 90.0), (false, 0.0)] {
        let z = Array2::from_shape_fn((ny, nx), |(i, j)| wave(i, j, along_y));
        let s = spatial_parameters(&HeightMap::new(z, UM, UM).unwrap(), 0.2).unwrap();
        assert!((s.std_deg - expect).abs() < 0.6, "Std {} expected {expect}", s.std_deg);
    }
}

/// A lattice of identical paraboloid caps z = h - r²/(2R) (r < a) on a flat base: every apex is an 8-neighbour
/// summit, the 5-point Laplacian of a quadratic is exact, so η = caps/area and β = R exactly; σ_s = 0. With a cap
/// prominence h far above 5 % of Sz, Wolf pruning keeps every cap: Spd = η, Spc = 1/R.
#[test]
fn paraboloid_caps_give_exact_summit_density_and_radius() {
    let (n, pitch, a) = (200usize, 20usize, 8.0f64);
    let (dx, r_cap) = (0.5 * UM, 40.0 * UM);
    let h = (a * dx).powi(2) / (2.0 * r_cap);
    let z = Array2::from_shape_fn((n, n), |(i, j)| {
        let (ci, cj) = ((i / pitch) * pitch + pitch / 2, (j / pitch) * pitch + pitch / 2);
        let r2 = ((i as f64 - ci as f64).powi(2) + (j as f64 - cj as f64).powi(2)) * dx * dx;
        (h - r2 / (2.0 * r_cap)).max(0.0)
    });
    let map = HeightMap::new(z, dx, dx).unwrap();
    let caps = (n / pitch).pow(2) as f64;
    let area = (n * n) as f64 * dx * dx;
    let s = summit_stats(&map).unwrap();
    assert_eq!(s.count, 100);
    assert!(rel(s.density, caps / area) < 1e-12, "eta {}", s.density);
    assert!(rel(s.radius, r_cap) < 1e-9, "beta {}", s.radius); // exact up to rounding of h - r²/2R
    assert!(s.sigma_s < 1e-9 * h, "sigma_s {}", s.sigma_s);
    let f = feature_parameters(&map, 0.05).unwrap();
    assert_eq!(f.n_peaks, 100);
    assert!(
        rel(f.spd, caps / area) < 1e-12 && rel(f.spc, 1.0 / r_cap) < 1e-9,
        "{f:?}"
    );
}

/// Nayak (1971) for an isotropic Gaussian surface: summit density η = m4/(6π√3 m2). For the fixture's ACF
/// exp(-r²/τ²), τ = 8 um: m2 = 2σ²/τ², m4 = 12σ²/τ⁴, so η = 1/(π√3 τ²) = 2871.6 /mm².
#[test]
fn gauss_iso_summit_density_matches_nayak() {
    let (_, map) = synthetic("gauss_iso_256");
    let s = summit_stats(&map).unwrap();
    let tau = 8.0 * UM;
    let eta = 1.0 / (std::f64::consts::PI * 3f64.sqrt() * tau * tau);
    // Nayak's high-α mean summit curvature (8/3)√(m4/π), here only reported: α = m0 m4/m2² = 3 is far from ∞.
    let kappa_inf = 8.0 / 3.0 * (12.0 * UM * UM / tau.powi(4) / std::f64::consts::PI).sqrt(); // σ = 1 um
    eprintln!(
        "gauss_iso_256 summits: {} eta {:.1}/mm2 (Nayak {:.1}), beta {:.3} um (Nayak alpha->inf {:.3}), sigma_s {:.3} um, mean {:.3} um",
        s.count,
        s.density * 1e-6,
        eta * 1e-6,
        s.radius / UM,
        1.0 / kappa_inf / UM,
        s.sigma_s / UM,
        s.mean_height / UM
    );
    // ~190 summits in the field: Poisson-like scatter ~7 %, plus the discrete 8-neighbour definition at
    // τ/dx = 8 (Greenwood 1984: slightly more summits than continuous): 15 %.
    assert!(rel(s.density, eta) < 0.15, "eta {} vs Nayak {eta}", s.density);
}

/// One comparison: what, our value, the reference value, the relative tolerance (absolute when the
/// reference is 0); `fixed` = the reference comes from peer_values.json (not from the same data).
struct Check {
    what: String,
    ours: f64,
    peer: f64,
    tol: f64,
    fixed: bool,
}

impl Check {
    fn error(&self) -> f64 {
        if self.peer == 0.0 {
            self.ours.abs()
        } else {
            rel(self.ours, self.peer)
        }
    }
}

/// Peer agreement on one least-squares-levelled map (µm heights row-major), values from peer_values.json.
fn compare_with_peers(name: &str, z_um: &[f64], ny: usize, nx: usize, dx_um: f64, dy_um: f64) -> Vec<String> {
    let mut bad = Vec::new();
    for c in peer_checks(name, z_um, ny, nx, dx_um, dy_um) {
        let e = c.error();
        eprintln!(
            "{name:32} {:6} ours {:<22.15e} peer {:<22.15e} rel {e:.2e}",
            c.what, c.ours, c.peer
        );
        if !(e <= c.tol) {
            bad.push(format!(
                "{name} {}: ours {} peer {} (rel {e:.2e} > {})",
                c.what, c.ours, c.peer, c.tol
            ));
        }
    }
    bad
}

/// The comparisons of [`compare_with_peers`].
fn peer_checks(name: &str, z_um: &[f64], ny: usize, nx: usize, dx_um: f64, dy_um: f64) -> Vec<Check> {
    let pv = common::peer_values();
    let entry = &pv[name]["results"]["lsplane"];
    let sf = &entry["surfalize"];
    let m = Array2::from_shape_vec((ny, nx), z_um.iter().map(|v| v * UM).collect()).unwrap();
    let map = HeightMap::new(m, dx_um * UM, dy_um * UM).unwrap();
    let r = Roughness::compute(&map).unwrap();
    let mut checks = Vec::new();
    let mut check = |what: &str, ours: f64, peer: &serde_json::Value, tol: f64| {
        let Some(p) = peer.as_f64() else { return };
        checks.push(Check {
            what: what.to_string(),
            ours,
            peer: p,
            tol,
            fixed: !what.ends_with('*'),
        });
    };
    // Height parameters: identical definitions on identical data; 1e-9 covers summation order.
    for (k, v) in [
        ("Sa", r.sa / UM),
        ("Sq", r.sq / UM),
        ("Ssk", r.ssk),
        ("Sku", r.sku),
        ("Sp", r.sp / UM),
        ("Sv", r.sv / UM),
        ("Sz", r.sz / UM),
    ] {
        check(k, v, &sf[k], 1e-9);
    }
    // Same Sdq stencil and Sdr triangulation as surfalize: 1e-9.
    check("Sdq", r.sdq, &sf["Sdq"], 1e-9);
    // Sdr: same triangulation; surfalize sums ~1e5..1e6 cell areas ≈ 1 and subtracts 1, which leaves an absolute
    // error ~N·ε ≈ 1e-10 in the ratio (1e-8 %): compared in absolute terms to 1e-8 %.
    let sdr_peer = sf["Sdr"].as_f64().unwrap_or(1.0);
    check("Sdr", r.sdr * 100.0, &sf["Sdr"], (1e-8 / sdr_peer.abs()).max(1e-9));
    // Sk family: core limits (Sk, Smr1, Smr2) vs the independent ISO implementation on point quantiles, 1 %,
    // where it and surfalize agree to 1 % (not on tiny grids). The tail quantities Spk, Svk and Vmp, Vvv are
    // checked against a dense test-local sum over all sorted points instead: both peers sample the curve at 10^4
    // levels, which over-weights the extreme points of heavy-tailed files (metropro Sku 52: peers' Spk 2.2x, Vmp
    // +21 % high; see the report).
    let iso = &entry["iso_ref_on_points_quantile"]["lsq"];
    let agree = ["Sk", "Smr1", "Smr2"]
        .iter()
        .all(|k| match (iso[k].as_f64(), sf[k].as_f64()) {
            (Some(a), Some(b)) => rel(a, b) < 0.01,
            _ => false,
        })
        && {
            // ... and the ST bearing-area construction picks the same 40 % window (within 5 points of mr); on the
            // levelled sinusoid the first and last windows nearly tie and the peers pick 0.9 % vs 58 %.
            let st = &entry["iso_ref_on_ST_bearing_area"]["window_start_mr"];
            matches!((st.as_f64(), iso["window_start_mr"].as_f64()), (Some(a), Some(b)) if (a - b).abs() < 5.0)
        };
    if agree && nx * ny > 1000 {
        check("Sk", r.sk / UM, &iso["Sk"], 0.01);
        check("Smr1", r.smr1 * 100.0, &iso["Smr1"], 0.01);
        check("Smr2", r.smr2 * 100.0, &iso["Smr2"], 0.01);
    }
    if nx * ny > 1000 {
        let mut sorted: Vec<f64> = z_um.to_vec();
        let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
        sorted.iter_mut().for_each(|v| *v -= mean);
        sorted.sort_by(|a, b| b.total_cmp(a));
        let n = sorted.len() as f64;
        let at = |mr: f64| sorted[((mr * n) as usize).min(sorted.len() - 1)];
        let above = |c: f64| sorted.iter().map(|v| (v - c).max(0.0)).sum::<f64>() / n;
        let below = |c: f64| sorted.iter().map(|v| (c - v).max(0.0)).sum::<f64>() / n;
        // Dense sums at our own core limits (c = upper/lower limit from Sk and the 40 % line are not exposed, so
        // the limits are taken as the heights at our Smr1/Smr2): Spk, Svk to 0.5 % (one-point quantile offset).
        let jv = |v: f64| serde_json::Value::from(v);
        if agree && r.smr1 > 0.0 {
            check("Spk*", r.spk / UM, &jv(2.0 * above(at(r.smr1)) / r.smr1), 5e-3);
        }
        if agree && r.smr2 < 1.0 {
            check("Svk*", r.svk / UM, &jv(2.0 * below(at(r.smr2)) / (1.0 - r.smr2)), 5e-3);
        }
        check("Vmp*", r.vmp / UM, &jv(above(at(0.10))), 5e-3);
        check("Vvv*", r.vvv / UM, &jv(below(at(0.80))), 5e-3);
        // Core volumes are insensitive to the tails: surfalize, 1 %.
        check("Vmc", r.vmc / UM, &sf["Vmc"], 0.01);
        check("Vvc", r.vvc / UM, &sf["Vvc"], 0.01);
        // Sal: same unbiased linear ACF; ray crossing by linear vs cubic interpolation: 1 %. (Str differs where
        // the region is not convex: we take the first crossing along each ray, surfalize the sample nearest the
        // threshold anywhere on it; al3d 0.46 vs 0.27. Str is checked on gauss_iso_256 only.)
        check("Sal", r.sal / UM, &sf["Sal"], 0.01);
    }
    checks
}

/// Peer agreement on the synthetic fixtures (levelled here with the test-local plane, as the peers did).
#[test]
fn synthetic_fixtures_agree_with_peers() {
    let mut bad = Vec::new();
    for name in ["gauss_iso_256", "sinusoid_256"] {
        let (mut z, map) = synthetic(name);
        let (ny, nx) = map.heights().dim();
        remove_ls_plane(&mut z, ny, nx, 1.0, 1.0);
        bad.extend(compare_with_peers(name, &z, ny, nx, 1.0, 1.0));
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The fill the peer applied, where it was recorded (`tests/it/data/<stem>_nearest_fill.txt`: one line
/// `row col source_row source_col` per non-measured point, see the file's header).
fn recorded_fill(name: &str) -> Option<Vec<(usize, usize, usize, usize)>> {
    let stem = name.rsplit_once('.').map_or(name, |(s, _)| s);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/it/data/{stem}_nearest_fill.txt"));
    let text = std::fs::read_to_string(path).ok()?;
    Some(
        text.lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(|l| {
                let v: Vec<usize> = l.split_whitespace().map(|s| s.parse().unwrap()).collect();
                (v[0], v[1], v[2], v[3])
            })
            .collect(),
    )
}

/// Peer agreement on the instrument files: every file peer_values.json has values for, read by topo's
/// readers (Set TOPO_PEER_DUMPS=<dir> to run it instead on the peers' own loaded arrays dumped as
/// <dir>/<stem>_filled.npy (µm, NaN-filled by surfalize; `<stem>` = file name with '.' replaced by '_'),
/// which is how the numbers in the shared report were produced.)
///
/// Files with non-measured points (KautschukInfiniteFocus.x3p 5296, sur-2.sur 117) were filled by the
/// peers with scipy's KD-tree nearest neighbour, whose choice among equidistant neighbours is its tree
/// traversal's. For sur-2 that choice is recorded (`tests/it/data/sur-2_nearest_fill.txt`) and the file
/// is compared exactly like the others: it matters there (Sku 790, the holes sit in pits up to 1.2 µm deep
/// on a 17 nm Sq surface; our four tie rules span Sku 799..907 and put the peer's 789 outside, so a
/// re-derived fill disagrees with the peer although the reader is right). For Kautschuk it is not
/// recorded: it is compared on the envelope of four tie rules, each peer value within the range our values
/// take over the rules widened by the usual tolerance (the rules move its parameters by < 1e-6).
#[test]
fn instrument_files_agree_with_peers() {
    let pv = common::peer_values();
    let dumps = std::env::var_os("TOPO_PEER_DUMPS").map(std::path::PathBuf::from);
    let mut bad = Vec::new();
    let mut compared = Vec::new();
    for (name, v) in pv.as_object().unwrap() {
        if name.starts_with('_') || v["canonical_loader"].as_str() == Some("numpy .npy") {
            continue;
        }
        let (ny, nx, z, dx, dy) = if let Some(d) = &dumps {
            let (ny, nx, z) = common::read_npy_f64(&d.join(format!("{}_filled.npy", name.replace('.', "_"))));
            (ny, nx, z, v["dx_um"].as_f64().unwrap(), v["dy_um"].as_f64().unwrap())
        } else {
            let scan = topo::formats::read(&common::sample(name), &Default::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let m = &scan.map;
            (
                m.ny(),
                m.nx(),
                m.heights().iter().map(|h| h / UM).collect::<Vec<f64>>(),
                m.dx() / UM,
                m.dy() / UM,
            )
        };
        let holes = z.iter().filter(|v| !v.is_finite()).count();
        if dumps.is_none() {
            assert_eq!(
                holes as u64,
                v["nan_filled"].as_u64().unwrap_or(0),
                "{name}: non-measured points"
            );
        }
        compared.push(name.clone());
        let recorded = recorded_fill(name);
        if holes == 0 || recorded.is_some() {
            let mut z = z;
            if let Some(fill) = recorded {
                assert_eq!(fill.len(), holes, "{name}: recorded fill");
                for (i, j, a, b) in fill {
                    assert!(
                        !z[i * nx + j].is_finite() && z[a * nx + b].is_finite(),
                        "{name}: fill ({i},{j}) <- ({a},{b})"
                    );
                    z[i * nx + j] = z[a * nx + b];
                }
            }
            remove_ls_plane(&mut z, ny, nx, dx, dy);
            bad.extend(compare_with_peers(name, &z, ny, nx, dx, dy));
            continue;
        }
        let runs: Vec<Vec<Check>> = [Tie::First, Tie::Last, Tie::Lowest, Tie::Highest]
            .iter()
            .map(|&tie| {
                let mut zf = z.clone();
                assert_eq!(fill_nearest(&mut zf, ny, nx, tie), holes);
                remove_ls_plane(&mut zf, ny, nx, dx, dy);
                peer_checks(name, &zf, ny, nx, dx, dy)
            })
            .collect();
        for (k, c) in runs[0].iter().enumerate() {
            let ours: Vec<f64> = runs.iter().map(|r| r[k].ours).collect();
            let lo = ours.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ours.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let slack = c.tol * if c.peer == 0.0 { 1.0 } else { c.peer.abs() };
            eprintln!(
                "{name:32} {:6} ours {lo:<22.15e} .. {hi:<22.15e} (tie spread {:.2e}) peer {:<22.15e}",
                c.what,
                if c.peer == 0.0 {
                    hi - lo
                } else {
                    (hi - lo) / c.peer.abs()
                },
                c.peer
            );
            if c.fixed {
                if !(c.peer >= lo - slack && c.peer <= hi + slack) {
                    bad.push(format!(
                        "{name} {}: peer {} outside our tie-rule range {lo} .. {hi} (+- {slack})",
                        c.what, c.peer
                    ));
                }
            } else {
                // a reference computed from the same filled data: must hold for every tie rule
                for r in &runs {
                    if !(r[k].error() <= r[k].tol) {
                        bad.push(format!(
                            "{name} {}: ours {} vs {} on the same data",
                            c.what, r[k].ours, r[k].peer
                        ));
                    }
                }
            }
        }
    }
    eprintln!("compared with peers: {compared:?}");
    assert_eq!(
        compared.len(),
        8,
        "every instrument file with peer values: {compared:?}"
    );
    assert!(bad.is_empty(), "{bad:#?}");
}
