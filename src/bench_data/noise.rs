//! White-noise standard deviation of a sampled smooth trace, from its high-order differences.
//!
//! For white noise of variance σ², the k-th forward difference Δᵏy has variance C(2k, k)·σ² (the sum of
//! the squared binomial coefficients), while a smooth signal's Δᵏs ≈ hᵏ s⁽ᵏ⁾ vanishes with the step h.
//! The estimate is robust: σ̂ = 1.4826 · MAD(Δᵏy) / √C(2k, k) (MAD about the median; 1.4826 = 1/Φ⁻¹(3/4)
//! makes it consistent for Gaussian noise), so the few samples where the signal's own high derivatives
//! dominate (the combustion rise, friction reversals at the dead centres) do not bias it
//! (diagnosis.md §1, with k = 4 instead of 2: a smooth trace's part falls as h⁴).
//!
//! Blow-by has one value per load point, so no such estimate exists: `bench.toml`'s `noise.blowby_rel`,
//! else [`DEFAULT_BLOWBY_REL`].

/// Order of the differences. 4 suppresses a smooth trace's curvature far below the noise at the bench
/// steps (≤ 1°) while a sharp feature spreads over only 5 samples; on the twin-dev folders orders 2, 3, 4
/// and 6 agree within 2 % (pooled over load points), so the choice is not critical.
pub const DIFFERENCE_ORDER: usize = 4;

/// Relative blow-by noise assumed when `bench.toml` gives none: 1.5 %, the middle of the 1–2 % that a
/// blow-by meter's repeatability gives (diagnosis.md §1) and the twin-dev bench's stated value.
pub const DEFAULT_BLOWBY_REL: f64 = 0.015;

/// Consistency factor of the MAD for Gaussian data, 1/Φ⁻¹(3/4).
const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// The k-th forward differences of `y` (length n − k; empty when n ≤ k).
pub fn differences(y: &[f64], order: usize) -> Vec<f64> {
    let mut d = y.to_vec();
    for _ in 0..order {
        if d.len() <= 1 {
            return Vec::new();
        }
        d = d.windows(2).map(|w| w[1] - w[0]).collect();
    }
    d
}

/// C(2k, k): var(Δᵏ of unit white noise).
fn difference_variance_factor(order: usize) -> f64 {
    (1..=order).fold(1.0, |c, i| c * (order + i) as f64 / i as f64)
}

/// Median of `v` (reordered in place); `None` when empty.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let n = v.len();
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        Some(hi)
    } else {
        let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(0.5 * (lo + hi))
    }
}

/// Robust white-noise σ from the pooled k-th differences of several traces (each differenced on its own;
/// a trace shorter than k + 1 samples adds nothing). `None` when fewer than 8 differences result.
pub fn white_noise_sigma<'a>(traces: impl IntoIterator<Item = &'a [f64]>) -> Option<f64> {
    let mut d: Vec<f64> = traces
        .into_iter()
        .flat_map(|t| differences(t, DIFFERENCE_ORDER))
        .collect();
    if d.len() < 8 {
        return None;
    }
    let m = median(&mut d)?;
    let mut dev: Vec<f64> = d.iter().map(|x| (x - m).abs()).collect();
    let mad = median(&mut dev)?;
    Some(MAD_TO_SIGMA * mad / difference_variance_factor(DIFFERENCE_ORDER).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variance_factor_is_the_central_binomial() {
        // Σ_j C(k, j)² = C(2k, k): 2, 6, 20, 70 for k = 1..4.
        for (k, c) in [(1, 2.0), (2, 6.0), (3, 20.0), (4, 70.0)] {
            assert_eq!(difference_variance_factor(k), c);
        }
    }

    #[test]
    fn differences_of_a_cubic_vanish_at_order_four() {
        let y: Vec<f64> = (0..20).map(|i| (i as f64).powi(3) - 2.0 * i as f64).collect();
        assert!(differences(&y, 4).iter().all(|&d| d.abs() < 1e-9));
        // Third differences of t³ are 3! = 6.
        assert!(differences(&y, 3).iter().all(|&d| (d - 6.0).abs() < 1e-9));
    }

    #[test]
    fn median_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }
}
