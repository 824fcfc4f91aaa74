//! Held-out ranking of candidate effects (diagnosis.md §3) and the verdict (issue 16 §2.5): a BIC-like
//! penalised misfit with the number of independent samples estimated from the residual's autocorrelation,
//! and the verdict class as a pure function of the candidates' scores, intervals and closures.
use super::{check_finite, check_range, DiagnoseError};

/// Smallest closure of an `explained` verdict (issue 16 §2.5).
pub const CLOSURE_EXPLAINED: f64 = 0.7;

/// BIC-like penalised misfit S_E + p_E · ln(n_eff) (diagnosis.md §3): `misfit` the held-out Σ r²/σ̂² (σ²
/// units), `parameters` the effect's fitted parameters p_E, `n_eff` the number of independent samples
/// ([`effective_samples`]).
///
/// # Errors
/// [`DiagnoseError`] for a NaN or negative misfit or n_eff < 1.
pub fn penalised_misfit(misfit: f64, parameters: usize, n_eff: f64) -> Result<f64, DiagnoseError> {
    check_range("misfit", misfit, 0.0, f64::MAX)?;
    check_range("n_eff", n_eff, 1.0, f64::MAX)?;
    Ok(misfit + parameters as f64 * n_eff.ln())
}

/// How the correlation length of a residual is read from its autocorrelation ρ(h).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CorrelationMethod {
    /// The first lag h ≥ 1 with ρ(h) < 1/e (at most N/2).
    FirstBelowInvE,
    /// (1 + ρ₁)/(1 − ρ₁), the variance inflation of a mean under an AR(1) process (ρ₁ clamped to ≥ 0).
    Ar1,
}

/// Correlation length of a residual, samples (≥ 1): from its autocorrelation
/// ρ(h) = Σ_j d_j d_{j+h} / Σ_j d_j², d = r − r̄, taken circularly (the residual is one periodic cycle)
/// (diagnosis.md §3: n_eff ≈ N / correlation length).
///
/// # Errors
/// [`DiagnoseError`] for fewer than 2 samples, NaN, or a constant residual (no autocorrelation).
pub fn correlation_length(residual: &[f64], method: CorrelationMethod) -> Result<f64, DiagnoseError> {
    check_finite("residual", residual)?;
    let n = residual.len();
    if n < 2 {
        return Err(DiagnoseError::TooShort {
            what: "residual",
            needed: 2,
            found: n,
        });
    }
    let mean = residual.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = residual.iter().map(|r| r - mean).collect();
    let c0: f64 = d.iter().map(|v| v * v).sum();
    if !(c0 > 0.0) {
        return Err(DiagnoseError::NonPositive {
            what: "residual variance",
            value: c0,
        });
    }
    let rho = |h: usize| (0..n).map(|j| d[j] * d[(j + h) % n]).sum::<f64>() / c0;
    Ok(match method {
        CorrelationMethod::FirstBelowInvE => {
            let inv_e = (-1.0_f64).exp();
            (1..=(n / 2).max(1)).find(|&h| rho(h) < inv_e).unwrap_or((n / 2).max(1)) as f64
        }
        CorrelationMethod::Ar1 => {
            let r1 = rho(1).max(0.0);
            if r1 >= 1.0 - 1e-12 {
                n as f64
            } else {
                ((1.0 + r1) / (1.0 - r1)).min(n as f64)
            }
        }
    })
}

/// Number of independent samples of a residual, N / [`correlation_length`] (≥ 1).
///
/// # Errors
/// As [`correlation_length`].
pub fn effective_samples(residual: &[f64], method: CorrelationMethod) -> Result<f64, DiagnoseError> {
    Ok((residual.len() as f64 / correlation_length(residual, method)?).max(1.0))
}

/// One candidate (an effect or a pair) as the verdict sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateScore {
    /// Ranking score: the held-out misfit (σ² units), penalised ([`penalised_misfit`]) when candidates differ
    /// in parameter count. Lower is better.
    pub misfit: f64,
    /// Lower end of the score's bootstrap interval (same units).
    pub misfit_low: f64,
    /// Upper end of the interval.
    pub misfit_high: f64,
    /// Closure C of the candidate on the held-out data ([`super::closure::closure`]).
    pub closure: f64,
}

/// Thresholds of the verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerdictSettings {
    /// Smallest closure of an `explained` verdict.
    pub closure_min: f64,
}

impl Default for VerdictSettings {
    fn default() -> Self {
        VerdictSettings {
            closure_min: CLOSURE_EXPLAINED,
        }
    }
}

/// The verdict of a channel or of the folder (issue 16 §2.5). Indices refer to the candidates slice given to
/// [`verdict`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// No significant gap.
    NoGap,
    /// One candidate closes the gap (C ≥ the threshold) and is clearly ahead of every other.
    Explained {
        /// The candidate.
        best: usize,
    },
    /// The best candidate closes the gap but others cannot be told apart from it.
    Ambiguous {
        /// The inseparable set, best first, then by score.
        candidates: Vec<usize>,
    },
    /// A significant gap that no candidate closes (the open set), or no candidates at all.
    Unexplained,
}

impl Verdict {
    /// The key of `diagnosis.json`: `no_gap`, `explained`, `ambiguous`, `unexplained`.
    pub fn key(&self) -> &'static str {
        match self {
            Verdict::NoGap => "no_gap",
            Verdict::Explained { .. } => "explained",
            Verdict::Ambiguous { .. } => "ambiguous",
            Verdict::Unexplained => "unexplained",
        }
    }
}

/// The verdict from the candidates' held-out scores (issue 16 §2.5, diagnosis.md §3–4):
/// - `gap` false (no window, no significant blow-by residual): [`Verdict::NoGap`];
/// - the best candidate (lowest score; the first on a tie) has C < `closure_min`, or there are no
///   candidates: [`Verdict::Unexplained`];
/// - every other candidate's score lies above the best's interval: [`Verdict::Explained`];
/// - else [`Verdict::Ambiguous`] with the best and every candidate whose score lies inside the best's
///   interval (score ≤ its upper end), whatever their own closure.
///
/// # Errors
/// [`DiagnoseError`] for a NaN score, interval or closure, or an interval with low > high.
pub fn verdict(gap: bool, candidates: &[CandidateScore], settings: &VerdictSettings) -> Result<Verdict, DiagnoseError> {
    check_range("closure_min", settings.closure_min, f64::MIN, f64::MAX)?;
    for (index, c) in candidates.iter().enumerate() {
        for (what, value) in [
            ("candidate misfit", c.misfit),
            ("candidate misfit_low", c.misfit_low),
            ("candidate misfit_high", c.misfit_high),
            ("candidate closure", c.closure),
        ] {
            if !value.is_finite() {
                return Err(DiagnoseError::NonFinite { what, index, value });
            }
        }
        if c.misfit_low > c.misfit_high {
            return Err(DiagnoseError::OutOfRange {
                what: "candidate misfit_low",
                value: c.misfit_low,
                low: f64::NEG_INFINITY,
                high: c.misfit_high,
            });
        }
    }
    if !gap {
        return Ok(Verdict::NoGap);
    }
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    // Stable sort: a tie keeps the earlier candidate first.
    order.sort_by(|&i, &j| candidates[i].misfit.total_cmp(&candidates[j].misfit));
    let Some(&best) = order.first() else {
        return Ok(Verdict::Unexplained);
    };
    if candidates[best].closure < settings.closure_min {
        return Ok(Verdict::Unexplained);
    }
    let edge = candidates[best].misfit_high;
    let set: Vec<usize> = order
        .into_iter()
        .filter(|&i| i == best || candidates[i].misfit <= edge)
        .collect();
    Ok(if set.len() == 1 {
        Verdict::Explained { best }
    } else {
        Verdict::Ambiguous { candidates: set }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn penalty_is_p_ln_n() {
        assert!((penalised_misfit(100.0, 3, 2f64.exp()).unwrap() - 106.0).abs() < 1e-12);
        assert_eq!(penalised_misfit(42.0, 0, 1000.0).unwrap(), 42.0);
        assert!(matches!(
            penalised_misfit(1.0, 1, 0.5),
            Err(DiagnoseError::OutOfRange { .. })
        ));
        assert!(matches!(
            penalised_misfit(f64::NAN, 1, 5.0),
            Err(DiagnoseError::NonFinite { .. })
        ));
    }

    #[test]
    fn correlation_length_of_a_sinusoid_is_its_closed_form() {
        // Circular autocorrelation of sin(2π m j/N) is cos(2π m h/N) exactly: first below 1/e at the smallest h
        // > acos(1/e) N/(2π m) = 38.009 → 39 (N = 1000, m = 5); AR(1): (1 + cos(2πm/N))/(1 − cos(2πm/N)).
        let (n, m) = (1000, 5.0);
        let w = 2.0 * std::f64::consts::PI * m / n as f64;
        let r: Vec<f64> = (0..n).map(|j| (w * j as f64).sin()).collect();
        assert_eq!(correlation_length(&r, CorrelationMethod::FirstBelowInvE).unwrap(), 39.0);
        // AR(1) on 50 periods (ρ₁ = cos(0.1π) = 0.951, L = 39.9; at m = 5 L would exceed N and be capped).
        let w50 = 2.0 * std::f64::consts::PI * 50.0 / n as f64;
        let r50: Vec<f64> = (0..n).map(|j| (w50 * j as f64).sin()).collect();
        let ar1 = (1.0 + w50.cos()) / (1.0 - w50.cos());
        assert!((correlation_length(&r50, CorrelationMethod::Ar1).unwrap() / ar1 - 1.0).abs() < 1e-9);
        assert_eq!(correlation_length(&r, CorrelationMethod::Ar1).unwrap(), n as f64);
        assert!((effective_samples(&r, CorrelationMethod::FirstBelowInvE).unwrap() - 1000.0 / 39.0).abs() < 1e-12);
    }

    #[test]
    fn correlation_length_of_noise_processes() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 400_000;
        let e: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        // White: ρ(1) ≈ 0 ± 0.0016 → 1 sample both ways.
        assert_eq!(correlation_length(&e, CorrelationMethod::FirstBelowInvE).unwrap(), 1.0);
        assert!((correlation_length(&e, CorrelationMethod::Ar1).unwrap() - 1.0).abs() < 0.01);
        // AR(1) with φ = 0.8: ρ(h) = 0.8^h crosses 1/e between h = 4 (0.41) and 5 (0.33) → 5; (1+φ)/(1−φ) = 9,
        // s.e. ≈ 2/(1−φ)² · √((1−φ²)/N) ≈ 0.05.
        let mut x = 0.0;
        let ar: Vec<f64> = e
            .iter()
            .map(|&v| {
                x = 0.8 * x + v;
                x
            })
            .collect();
        assert_eq!(correlation_length(&ar, CorrelationMethod::FirstBelowInvE).unwrap(), 5.0);
        assert!((correlation_length(&ar, CorrelationMethod::Ar1).unwrap() - 9.0).abs() < 0.3);
        // Boxcar-smoothed white noise of width 10: ρ(h) = 1 − h/10 → first below 1/e at h = 7.
        let sm: Vec<f64> = (0..n).map(|j| (0..10).map(|i| e[(j + i) % n]).sum()).collect();
        assert_eq!(correlation_length(&sm, CorrelationMethod::FirstBelowInvE).unwrap(), 7.0);
        assert!(matches!(
            correlation_length(&[1.0; 5], CorrelationMethod::Ar1),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            correlation_length(&[1.0], CorrelationMethod::Ar1),
            Err(DiagnoseError::TooShort { .. })
        ));
    }

    fn cand(misfit: f64, low: f64, high: f64, closure: f64) -> CandidateScore {
        CandidateScore {
            misfit,
            misfit_low: low,
            misfit_high: high,
            closure,
        }
    }

    #[test]
    fn verdict_branches() {
        let s = VerdictSettings::default();
        // explained: best C = 0.85, interval [950, 1050], runner-up at 1200 outside it.
        let cands = [
            cand(1200.0, 1100.0, 1300.0, 0.6),
            cand(1000.0, 950.0, 1050.0, 0.85),
            cand(3000.0, 2500.0, 3500.0, 0.1),
        ];
        assert_eq!(verdict(true, &cands, &s).unwrap(), Verdict::Explained { best: 1 });
        // no_gap wins over everything.
        assert_eq!(verdict(false, &cands, &s).unwrap(), Verdict::NoGap);
        // ambiguous: a runner-up inside the best's interval, even with C < 0.7; the far one stays out.
        let cands = [
            cand(1030.0, 980.0, 1090.0, 0.68),
            cand(1000.0, 950.0, 1050.0, 0.85),
            cand(3000.0, 2500.0, 3500.0, 0.1),
            cand(1050.0, 990.0, 1110.0, 0.8),
        ];
        assert_eq!(
            verdict(true, &cands, &s).unwrap(),
            Verdict::Ambiguous {
                candidates: vec![1, 0, 3]
            }
        );
        // unexplained: best C below 0.7 (the open set), or no candidate at all.
        let cands = [cand(1000.0, 950.0, 1050.0, 0.5), cand(1500.0, 1400.0, 1600.0, 0.2)];
        assert_eq!(verdict(true, &cands, &s).unwrap(), Verdict::Unexplained);
        assert_eq!(verdict(true, &[], &s).unwrap(), Verdict::Unexplained);
        assert_eq!(verdict(false, &[], &s).unwrap(), Verdict::NoGap);
        // Boundaries: C exactly at the threshold explains; a runner-up exactly at the upper end is inseparable.
        assert_eq!(
            verdict(true, &[cand(10.0, 9.0, 11.0, 0.7)], &s).unwrap(),
            Verdict::Explained { best: 0 }
        );
        let tie = [cand(10.0, 9.0, 11.0, 0.9), cand(11.0, 10.0, 12.0, 0.8)];
        assert_eq!(
            verdict(true, &tie, &s).unwrap(),
            Verdict::Ambiguous { candidates: vec![0, 1] }
        );
        assert_eq!(Verdict::Ambiguous { candidates: vec![] }.key(), "ambiguous");
        assert_eq!(Verdict::NoGap.key(), "no_gap");
    }

    #[test]
    fn verdict_refuses_bad_numbers() {
        let s = VerdictSettings::default();
        assert!(matches!(
            verdict(true, &[cand(f64::NAN, 1.0, 2.0, 0.9)], &s),
            Err(DiagnoseError::NonFinite { index: 0, .. })
        ));
        assert!(matches!(
            verdict(true, &[cand(1.0, 3.0, 2.0, 0.9)], &s),
            Err(DiagnoseError::OutOfRange { .. })
        ));
    }
}
