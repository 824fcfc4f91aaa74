//! Special functions shared by several effects (kept here so that physics and characterisation both use
//! one accurate implementation).

/// Upper normal tail Q(x) = erfc(x/√2)/2, relative error ≲ 1e-15.
pub fn normal_tail(x: f64) -> f64 {
    0.5 * erfc(x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Complementary error function, relative error ≲ 1e-15: erfc(x) = Γ(1/2, x²)/√π, the lower incomplete
/// gamma series for x² < 1.5 and its Legendre continued fraction (modified Lentz) otherwise.
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    let z = x * x;
    let sqrt_pi = std::f64::consts::PI.sqrt();
    if z < 1.5 {
        // γ(1/2, z)/Γ(1/2) = z^{1/2} e^{−z}/Γ(1/2) Σ z^k / (1/2 (3/2) … (1/2 + k)); positive terms.
        let mut term = 2.0; // 1/a with a = 1/2
        let mut sum = term;
        let mut k = 1.0;
        while term > sum * 1e-17 {
            term *= z / (0.5 + k);
            sum += term;
            k += 1.0;
        }
        1.0 - x * (-z).exp() * sum / sqrt_pi
    } else {
        if z > 750.0 {
            return 0.0;
        }
        // Γ(a, z) = e^{−z} z^a / (z + 1 − a − 1(1−a)/(z + 3 − a − 2(2−a)/(z + 5 − a − …))), a = 1/2.
        let a = 0.5;
        let tiny = 1e-300;
        let mut b = z + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..300 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        x * (-z).exp() * h / sqrt_pi
    }
}

/// ln Γ(x) for x > 0, relative error ≲ 2e-15: Lanczos approximation with g = 7, n = 9 (Lanczos 1964,
/// SIAM J. Numer. Anal. B 1, 86; coefficients as tabulated by Godfrey 2001). NaN for x ≤ 0.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if !(x > 0.0) {
        return f64::NAN;
    }
    if x < 0.5 {
        // Reflection Γ(x)Γ(1−x) = π / sin(πx) keeps the series in its accurate range.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised incomplete beta function I_x(a, b) for a, b > 0 and 0 ≤ x ≤ 1 (NaN outside).
///
/// Continued fraction DLMF 8.17.22 evaluated by the modified Lentz method (Press et al., Numerical Recipes
/// 3rd ed., §6.4), using the symmetry I_x(a,b) = 1 − I_{1−x}(b,a) for x > (a+1)/(a+b+2) where the
/// fraction converges fast; relative error ≲ 1e-14 for the t and F distributions' arguments.
pub fn reg_inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if !(a > 0.0 && b > 0.0) || !(0.0..=1.0).contains(&x) {
        return f64::NAN;
    }
    if x == 0.0 || x == 1.0 {
        return x;
    }
    // Prefactor x^a (1−x)^b / (a B(a,b)), in logs to avoid overflow for large a, b.
    let ln_front = a * x.ln() + b * (1.0 - x).ln() + ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b);
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b;
    }
    ln_front.exp() * beta_cf(a, b, x) / a
}

/// The continued fraction of DLMF 8.17.22 (1/(1+ d1/(1+ d2/(1+ …)))), modified Lentz.
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..1000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        // Even step d_{2m} = m(b−m)x / ((a+2m−1)(a+2m)).
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        h *= d * c;
        // Odd step d_{2m+1} = −(a+m)(a+b+m)x / ((a+2m)(a+2m+1)).
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// Student t cumulative distribution P(T ≤ t) with `nu` > 0 degrees of freedom:
/// P(T > |t|) = I_{ν/(ν+t²)}(ν/2, 1/2)/2 (Abramowitz & Stegun 26.7.1 with 26.5.27).
pub fn student_t_cdf(t: f64, nu: f64) -> f64 {
    if t.is_nan() || !(nu > 0.0) {
        return f64::NAN;
    }
    if t.is_infinite() {
        return if t > 0.0 { 1.0 } else { 0.0 };
    }
    let tail = 0.5 * reg_inc_beta(0.5 * nu, 0.5, nu / (nu + t * t));
    if t > 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// Two-sided p-value P(|T| ≥ |t|) of a t statistic with `nu` degrees of freedom, I_{ν/(ν+t²)}(ν/2, 1/2)
/// (A&S 26.7.1). Computed directly (not as 1 − cdf) so that small p-values keep their relative accuracy.
pub fn student_t_two_sided_p(t: f64, nu: f64) -> f64 {
    if t.is_nan() || !(nu > 0.0) {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    reg_inc_beta(0.5 * nu, 0.5, nu / (nu + t * t))
}

/// Quantile t_p of the Student t distribution with `nu` > 0 degrees of freedom (P(T ≤ t_p) = p, 0 < p < 1):
/// bracketing bisection on [`student_t_cdf`] refined by Newton steps on the density
/// f(t) = Γ((ν+1)/2)/(√(νπ) Γ(ν/2)) (1 + t²/ν)^{−(ν+1)/2}; absolute error ≲ 1e-12 · max(1, |t_p|).
pub fn student_t_quantile(p: f64, nu: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) || !(nu > 0.0) {
        return f64::NAN;
    }
    if p == 0.5 {
        return 0.0;
    }
    if p < 0.5 {
        return -student_t_quantile(1.0 - p, nu);
    }
    // Bracket: the cdf is increasing; grow the upper end until it passes p.
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while student_t_cdf(hi, nu) < p {
        lo = hi;
        hi *= 2.0;
        if hi > 1e300 {
            return f64::INFINITY;
        }
    }
    let ln_norm = ln_gamma(0.5 * (nu + 1.0)) - ln_gamma(0.5 * nu) - 0.5 * (nu * std::f64::consts::PI).ln();
    let mut t = 0.5 * (lo + hi);
    for _ in 0..200 {
        // Work with the upper tail so that p near 1 keeps precision.
        let q = 0.5 * reg_inc_beta(0.5 * nu, 0.5, nu / (nu + t * t));
        let f = q - (1.0 - p); // > 0 when t is too small
        if f > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let dens = (ln_norm - 0.5 * (nu + 1.0) * (1.0 + t * t / nu).ln()).exp();
        let newton = t + f / dens;
        // Accept the Newton step only inside the bracket, else bisect.
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - t).abs() <= 1e-14 * t.abs().max(1.0) {
            return next;
        }
        t = next;
    }
    t
}

/// Standard normal quantile Φ⁻¹(p) for 0 < p < 1 (NaN outside, ±∞ at 0 and 1), absolute error ≲ 1e-15 ·
/// max(1, |x|): Acklam's rational approximation (relative error 1.15e-9) refined by two Halley steps on
/// [`normal_tail`]. For p close to 1 prefer [`normal_upper_quantile`] of the tail 1 − p, which keeps the
/// digits that forming 1 − p loses.
pub fn normal_quantile(p: f64) -> f64 {
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p <= 0.5 {
        normal_lower_quantile(p)
    } else {
        // 1 − p is exact for p ≥ 1/2 (Sterbenz), so no digits are lost here.
        -normal_lower_quantile(1.0 - p)
    }
}

/// Upper normal quantile x with Q(x) = P(Z > x) = q, 0 < q < 1, i.e. Φ⁻¹(1 − q) computed from q itself:
/// accurate for tiny tails (q = 1e-300 gives 37.04…). NaN outside [0, 1].
pub fn normal_upper_quantile(q: f64) -> f64 {
    -normal_quantile(q)
}

/// Φ⁻¹(p) for 0 ≤ p ≤ 1/2 (x ≤ 0), where Φ(x) = Q(−x) keeps full relative accuracy.
fn normal_lower_quantile(p: f64) -> f64 {
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 0.5 {
        return 0.0;
    }
    // P. J. Acklam (2003), "An algorithm for computing the inverse normal cumulative distribution function".
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_690e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let mut x = if p < 0.024_25 {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // Halley on Φ(x) − p (cubic convergence: one step takes 1e-9 to ~1e-27, the second guards the far tail).
    for _ in 0..2 {
        let e = normal_tail(-x) - p;
        let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
        if !u.is_finite() {
            break;
        }
        x -= u / (1.0 + 0.5 * x * u);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        // Γ(n) = (n−1)!, Γ(1/2) = √π: exact values, so 1e-13 relative covers only the approximation error.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(11.0) - 3_628_800f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(0.1) - 2.252_712_651_734_206).abs() < 1e-13); // ln Γ(0.1), DLMF/A&S table value
    }

    #[test]
    fn incomplete_beta_closed_forms() {
        // I_x(1, b) = 1 − (1−x)^b and I_x(a, 1) = x^a (DLMF 8.17.1 special cases).
        for &x in &[0.01, 0.3, 0.5, 0.77, 0.999] {
            assert!(
                (reg_inc_beta(1.0, 3.5, x) - (1.0 - (1.0 - x).powf(3.5))).abs() < 1e-14,
                "x={x}"
            );
            assert!((reg_inc_beta(2.5, 1.0, x) - x.powf(2.5)).abs() < 1e-14, "x={x}");
        }
        // Symmetry I_x(a,b) = 1 − I_{1−x}(b,a).
        let (a, b, x) = (4.2, 7.9, 0.35);
        assert!((reg_inc_beta(a, b, x) + reg_inc_beta(b, a, 1.0 - x) - 1.0).abs() < 1e-14);
        assert!(reg_inc_beta(-1.0, 1.0, 0.5).is_nan() && reg_inc_beta(1.0, 1.0, 1.5).is_nan());
    }

    #[test]
    fn t_quantiles_match_published_tables() {
        // Student t table (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2), 6 decimals as printed: 5e-7 is the rounding.
        for &(p, nu, t) in &[
            (0.975, 10.0, 2.228_139),
            (0.975, 3.0, 3.182_446),
            (0.975, 1.0, 12.706_205),
            (0.95, 5.0, 2.015_048),
            (0.995, 20.0, 2.845_340),
            (0.975, 100.0, 1.983_972),
            (0.999, 13.0, 3.851_982),
        ] {
            let q = student_t_quantile(p, nu);
            assert!((q - t).abs() < 5e-7, "t_{{{p},{nu}}} = {q}, table {t}");
            assert!((student_t_quantile(1.0 - p, nu) + t).abs() < 5e-7);
        }
        // ν = 1 is Cauchy: t_p = tan(π(p − 1/2)) exactly.
        let p = 0.9;
        assert!((student_t_quantile(p, 1.0) - (std::f64::consts::PI * (p - 0.5)).tan()).abs() < 1e-11);
        // ν = 2 closed form: t_p = (2p−1) √(2 / (4p(1−p))).
        let p = 0.975_f64;
        let exact = (2.0 * p - 1.0) * (2.0 / (4.0 * p * (1.0 - p))).sqrt();
        assert!((student_t_quantile(p, 2.0) - exact).abs() < 1e-11);
    }

    #[test]
    fn t_p_values_match_closed_forms() {
        // ν = 1: P(|T| ≥ t) = 1 − 2 atan(t)/π; ν = 2: P(|T| ≥ t) = 1 − t/√(2 + t²).
        for &t in &[0.1, 1.0, 2.5, 10.0] {
            let p1 = 1.0 - 2.0 * f64::atan(t) / std::f64::consts::PI;
            assert!((student_t_two_sided_p(t, 1.0) - p1).abs() < 1e-14 * p1.max(1e-3) * 1e3);
            let p2 = 1.0 - t / (2.0 + t * t).sqrt();
            assert!((student_t_two_sided_p(-t, 2.0) - p2).abs() < 1e-13);
        }
        // Small tails keep relative accuracy: ν = 2, t = 1e4 -> p = 1 − t/√(2+t²) ≈ 1/t² = 1e-8.
        let t = 1e4_f64;
        let exact = 1.0 / (t * t); // leading term; next term relative 1.5/t² = 1.5e-8
        assert!((student_t_two_sided_p(t, 2.0) / exact - 1.0).abs() < 1e-7);
        // Table: two-sided p at t = 2.228139 with ν = 10 is 0.05.
        assert!((student_t_two_sided_p(2.228_139, 10.0) - 0.05).abs() < 1e-7);
        assert!((student_t_cdf(0.0, 7.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn normal_quantiles_match_tables() {
        // Published values (e.g. Wichura 1988 AS241 test values, NIST handbook), 1e-12 covers rounding of
        // the printed digits to the 15–16 given here.
        for &(p, x) in &[
            (0.975, 1.959_963_984_540_054),
            (0.95, 1.644_853_626_951_472_2),
            (0.999, 3.090_232_306_167_813_5),
            (0.841_344_746_068_542_9, 1.0),
            (0.5, 0.0),
            (0.25, -0.674_489_750_196_081_7),
            (1e-10, -6.361_340_902_404_056),
        ] {
            let q = normal_quantile(p);
            assert!((q - x).abs() < 1e-12 * x.abs().max(1.0), "Φ⁻¹({p}) = {q}, table {x}");
        }
        // Φ⁻¹(1 − 1e-6) = 4.753424309 (brief / table); from the tail directly and via 1 − p.
        assert!((normal_upper_quantile(1e-6) - 4.753_424_308_822_899).abs() < 1e-12);
        assert!((normal_quantile(1.0 - 1e-6) - 4.753_424_308_822_899).abs() < 1e-9);
        // Round trip against the independent tail Q(x) = erfc(x/√2)/2 over the whole useful range.
        for i in 0..=380 {
            let x = -1.0 + 0.1 * i as f64; // to x = 37
            let q = normal_tail(x);
            assert!((normal_upper_quantile(q) - x).abs() < 1e-12 * x.abs().max(1.0), "x={x}");
        }
        assert!(normal_quantile(-0.1).is_nan() && normal_quantile(1.1).is_nan() && normal_quantile(f64::NAN).is_nan());
        assert!(normal_quantile(0.0) == f64::NEG_INFINITY && normal_quantile(1.0) == f64::INFINITY);
    }
}
