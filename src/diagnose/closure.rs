//! How far an effect closes the gap (diagnosis.md §4, issue 16 §2.4): closure
//! C = (S_before − S_after)/(S_before − S_noise) on held-out data, with a percentile bootstrap interval over
//! load points.
use super::{check_range, DiagnoseError};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One held-out load point's misfits (one channel, or several channels summed with their weights).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadPointMisfit {
    /// Misfit before (the baseline's prediction), Σ r²/σ̂², σ² units.
    pub before: f64,
    /// Misfit after (with the candidate effect), σ² units.
    pub after: f64,
    /// Expected misfit of the truth itself, σ² units: the number of samples (N · 1 per channel in σ̂ units;
    /// 1 for a blow-by value; Σ_c w_c N_c with channel weights).
    pub samples: f64,
}

/// Bootstrap settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapSettings {
    /// Resamples of the load points.
    pub draws: usize,
    /// Central coverage of the interval (0.95: the 2.5 % and 97.5 % percentiles).
    pub level: f64,
    /// Seed of the resampling (ChaCha8): the interval is deterministic.
    pub seed: u64,
}

impl Default for BootstrapSettings {
    fn default() -> Self {
        BootstrapSettings {
            draws: 2000,
            level: 0.95,
            seed: 16,
        }
    }
}

/// Closure with its bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosureEstimate {
    /// C on all load points.
    pub value: f64,
    /// Lower percentile of the bootstrap distribution.
    pub low: f64,
    /// Upper percentile.
    pub high: f64,
    /// Resamples whose S_before did not exceed S_noise (C undefined there; left out of the percentiles).
    pub undefined_draws: usize,
}

fn sums(points: &[LoadPointMisfit], pick: impl Iterator<Item = usize>) -> (f64, f64, f64) {
    pick.fold((0.0, 0.0, 0.0), |(b, a, n), i| {
        (b + points[i].before, a + points[i].after, n + points[i].samples)
    })
}

fn validate(points: &[LoadPointMisfit]) -> Result<(), DiagnoseError> {
    if points.is_empty() {
        return Err(DiagnoseError::Empty { what: "load points" });
    }
    for (index, p) in points.iter().enumerate() {
        for (what, value) in [
            ("misfit before", p.before),
            ("misfit after", p.after),
            ("samples", p.samples),
        ] {
            if !value.is_finite() {
                return Err(DiagnoseError::NonFinite { what, index, value });
            }
            if value < 0.0 {
                return Err(DiagnoseError::OutOfRange {
                    what,
                    value,
                    low: 0.0,
                    high: f64::INFINITY,
                });
            }
        }
    }
    Ok(())
}

/// Closure C = (S_before − S_after)/(S_before − S_noise) (diagnosis.md §4) with S = Σ over the load points:
/// 1 when the effect brings the misfit down to noise, 0 when it does not help, < 0 when it makes the
/// prediction worse.
///
/// # Errors
/// [`DiagnoseError`] for no load points, a NaN or negative misfit, and [`DiagnoseError::NoGap`] when
/// S_before ≤ S_noise (nothing to close).
pub fn closure(points: &[LoadPointMisfit]) -> Result<f64, DiagnoseError> {
    validate(points)?;
    let (b, a, n) = sums(points, 0..points.len());
    if b <= n {
        return Err(DiagnoseError::NoGap { before: b, noise: n });
    }
    Ok((b - a) / (b - n))
}

/// [`closure`] with a percentile bootstrap interval over load points: `settings.draws` resamples of the K
/// load points with replacement (seeded, so the interval is reproducible), C of each, the (1 ± level)/2
/// percentiles (linear interpolation between order statistics). Load points are the resampled unit because
/// the residual is correlated along the crank angle but independent between load points.
///
/// # Errors
/// As [`closure`]; [`DiagnoseError`] for no draws, a level outside (0, 1), or when no resample has a gap.
pub fn closure_interval(
    points: &[LoadPointMisfit],
    settings: &BootstrapSettings,
) -> Result<ClosureEstimate, DiagnoseError> {
    let value = closure(points)?;
    if settings.draws == 0 {
        return Err(DiagnoseError::NonPositive {
            what: "bootstrap draws",
            value: 0.0,
        });
    }
    check_range("bootstrap level", settings.level, f64::EPSILON, 1.0 - f64::EPSILON)?;
    let k = points.len();
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let mut draws = Vec::with_capacity(settings.draws);
    let mut undefined = 0;
    for _ in 0..settings.draws {
        let (b, a, n) = sums(points, (0..k).map(|_| rng.random_range(0..k)));
        if b > n {
            draws.push((b - a) / (b - n));
        } else {
            undefined += 1;
        }
    }
    if draws.is_empty() {
        let (b, _, n) = sums(points, 0..k);
        return Err(DiagnoseError::NoGap { before: b, noise: n });
    }
    draws.sort_by(f64::total_cmp);
    let tail = 0.5 * (1.0 - settings.level);
    Ok(ClosureEstimate {
        value,
        low: percentile(&draws, tail),
        high: percentile(&draws, 1.0 - tail),
        undefined_draws: undefined,
    })
}

/// Percentile p of sorted values, linear between order statistics (Hyndman & Fan type 7).
pub(crate) fn percentile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let i = h.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};

    fn lp(before: f64, after: f64, samples: f64) -> LoadPointMisfit {
        LoadPointMisfit { before, after, samples }
    }

    #[test]
    fn closure_on_hand_computed_cases() {
        // (300 + 500 − 150 − 250)/(300 + 500 − 100 − 200) = 400/500.
        let pts = [lp(300.0, 150.0, 100.0), lp(500.0, 250.0, 200.0)];
        assert!((closure(&pts).unwrap() - 0.8).abs() < 1e-15);
        // After = noise: C = 1; unchanged: C = 0; worse: (200 − 300)/(200 − 100) = −1.
        assert!((closure(&[lp(300.0, 100.0, 100.0), lp(900.0, 200.0, 200.0)]).unwrap() - 1.0).abs() < 1e-15);
        assert_eq!(
            closure(&[lp(300.0, 300.0, 100.0), lp(900.0, 900.0, 200.0)]).unwrap(),
            0.0
        );
        assert!((closure(&[lp(200.0, 300.0, 100.0)]).unwrap() + 1.0).abs() < 1e-15);
    }

    #[test]
    fn bootstrap_of_two_load_points_spans_the_two_pure_resamples() {
        // K = 2: resamples {1,1} (p 1/4, C = 150/200 = 0.75), {2,2} (1/4, C = 300/300 = 1), {1,2} (1/2, C =
        // 450/500 = 0.9). Each end holds ~25 % of the draws, so the 2.5 %/97.5 % percentiles are 0.75 and 1.
        let pts = [lp(300.0, 150.0, 100.0), lp(500.0, 200.0, 200.0)];
        let est = closure_interval(&pts, &BootstrapSettings::default()).unwrap();
        assert!((est.value - 0.9).abs() < 1e-15);
        assert!(
            (est.low - 0.75).abs() < 1e-15 && (est.high - 1.0).abs() < 1e-15,
            "{est:?}"
        );
        assert_eq!(est.undefined_draws, 0);
        // Seeded: the same settings give the same interval.
        assert_eq!(est, closure_interval(&pts, &BootstrapSettings::default()).unwrap());
        // Identical load points: no spread.
        let same = [lp(400.0, 250.0, 100.0); 5];
        let est = closure_interval(&same, &BootstrapSettings::default()).unwrap();
        assert!((est.low - 0.5).abs() < 1e-15 && (est.high - 0.5).abs() < 1e-15);
    }

    #[test]
    fn bootstrap_interval_covers_the_truth_at_about_its_nominal_rate() {
        // K = 8 held-out load points of N = 1440 samples; residual before a_k f_j + e_j, after the effect
        // (1 − q) a_k f_j + e_j with the same noise (a held-out prediction sees the same measurement), f = 1 on
        // 200 samples, a_k ~ U(0.5, 1.5) per load point. Then E S_before − N = Σ a_k² Σ f² and
        // E S_after − N = (1 − q)² Σ a_k² Σ f²: the true closure is 1 − (1 − q)² = 0.75 whatever the a_k.
        let (k, n, q) = (8, 1440, 0.5);
        let truth = 1.0 - (1.0 - q) * (1.0 - q);
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let replicates = 400;
        let mut covered = 0;
        let mut width = 0.0;
        for r in 0..replicates {
            let pts: Vec<LoadPointMisfit> = (0..k)
                .map(|_| {
                    let a = rng.random_range(0.5..1.5);
                    let (mut before, mut after) = (0.0, 0.0);
                    for j in 0..n {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        let f = if j < 200 { 1.0 } else { 0.0 };
                        before += (a * f + e).powi(2);
                        after += ((1.0 - q) * a * f + e).powi(2);
                    }
                    lp(before, after, n as f64)
                })
                .collect();
            let est = closure_interval(
                &pts,
                &BootstrapSettings {
                    seed: r,
                    ..Default::default()
                },
            )
            .unwrap();
            covered += usize::from(est.low <= truth && truth <= est.high);
            width += est.high - est.low;
        }
        let rate = covered as f64 / replicates as f64;
        eprintln!(
            "closure bootstrap: coverage {covered}/{replicates} = {rate:.3}, mean width {:.3}",
            width / 400.0
        );
        // Percentile bootstrap over only 8 units undercovers a little (its variance is (K−1)/K of the true
        // one); 0.85–0.99 is "roughly nominal", ± 3 binomial s.e. (0.011) around that.
        assert!((0.85..=0.99).contains(&rate), "coverage {rate}");
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(closure(&[]), Err(DiagnoseError::Empty { .. })));
        assert!(matches!(
            closure(&[lp(100.0, 50.0, 100.0)]),
            Err(DiagnoseError::NoGap { .. })
        ));
        assert!(matches!(
            closure(&[lp(f64::NAN, 50.0, 100.0)]),
            Err(DiagnoseError::NonFinite { .. })
        ));
        assert!(matches!(
            closure(&[lp(200.0, -1.0, 100.0)]),
            Err(DiagnoseError::OutOfRange { .. })
        ));
        let pts = [lp(300.0, 150.0, 100.0)];
        let bad = BootstrapSettings {
            draws: 0,
            ..Default::default()
        };
        assert!(matches!(
            closure_interval(&pts, &bad),
            Err(DiagnoseError::NonPositive { .. })
        ));
        let bad = BootstrapSettings {
            level: 1.0,
            ..Default::default()
        };
        assert!(matches!(
            closure_interval(&pts, &bad),
            Err(DiagnoseError::OutOfRange { .. })
        ));
    }
}
