//! Where the residual is significant (diagnosis.md §2): the residual r_j = y_j − s_j on the bench grid, in
//! noise units and smoothed over a short kernel, against a family-wise threshold over the whole bench
//! folder; exceedances become windows, merged across small gaps and dropped when shorter than the kernel.
use super::{check_finite, check_positive, check_range, DiagnoseError};
use crate::special::normal_upper_quantile;

/// Family-wise false-alarm probability per bench folder (issue 16 §2: ≤ 5 %).
pub const ALPHA: f64 = 0.05;
/// Windows of the same sign closer than this merge, degrees (diagnosis.md §2: "~1°").
pub const MERGE_GAP_DEG: f64 = 1.0;

/// The smoothing kernel over ±`half_width` samples, normalised to Σw = 1 and applied periodically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    /// Equal weights 1/(2k+1): ‖w‖₂² = 1/(2k+1).
    Boxcar {
        /// k, samples either side.
        half_width: usize,
    },
    /// Gaussian weights exp(−m²/(2s²)) with s = k/2.5 samples, truncated at ±k and renormalised.
    Gaussian {
        /// k, samples either side.
        half_width: usize,
    },
}

impl Kernel {
    /// k, samples either side.
    pub fn half_width(&self) -> usize {
        match *self {
            Kernel::Boxcar { half_width } | Kernel::Gaussian { half_width } => half_width,
        }
    }

    /// Number of samples the kernel spans, 2k + 1.
    pub fn support(&self) -> usize {
        2 * self.half_width() + 1
    }

    /// The weights w_{−k} … w_k (Σ = 1).
    pub fn weights(&self) -> Vec<f64> {
        let k = self.half_width() as f64;
        let raw: Vec<f64> = (0..self.support())
            .map(|i| match self {
                Kernel::Boxcar { .. } => 1.0,
                Kernel::Gaussian { .. } if k == 0.0 => 1.0,
                Kernel::Gaussian { .. } => {
                    let s = k / 2.5;
                    let m = i as f64 - k;
                    (-0.5 * (m / s).powi(2)).exp()
                }
            })
            .collect();
        let sum: f64 = raw.iter().sum();
        raw.into_iter().map(|w| w / sum).collect()
    }

    /// ‖w‖₂: the smoothed white noise has σ_w = σ̂‖w‖₂ (diagnosis.md §2).
    pub fn norm(&self) -> f64 {
        self.weights().iter().map(|w| w * w).sum::<f64>().sqrt()
    }

    /// Effective width 1/‖w‖₂², samples: the number of independent samples one smoothed value averages
    /// ((Σw)²/Σw²; 2k + 1 for the boxcar). N_eff = N / width in [`threshold`].
    pub fn width(&self) -> f64 {
        1.0 / self.norm().powi(2)
    }
}

/// How exceedances become windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowRules {
    /// Runs of the same sign separated by fewer degrees than this (the span of the samples below the
    /// threshold between them) merge, degrees.
    pub merge_gap_deg: f64,
    /// Windows of fewer samples than this (after merging) are dropped: a physical event lasts at least the
    /// kernel, a noise excursion at a high level mostly does not. The rule is load-bearing: N_eff = N/width
    /// undercounts the tests of a smoothed trace (a smooth Gaussian process crosses a high level t about t
    /// times as often as N_eff independent samples exceed it, Rice's formula), so without it the per-folder
    /// false-alarm rate of [`threshold`] is several times α; with it, far below α.
    pub min_samples: usize,
}

/// Everything [`significant_windows`] needs besides the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSettings {
    /// Smoothing kernel.
    pub kernel: Kernel,
    /// Family-wise false-alarm probability per bench folder.
    pub alpha: f64,
    /// M, the number of traces (channels × load points) tested in the bench folder.
    pub traces_per_folder: usize,
    /// Merging and dropping.
    pub rules: WindowRules,
}

impl WindowSettings {
    /// α = [`ALPHA`], merging across [`MERGE_GAP_DEG`], windows shorter than the kernel's support dropped.
    pub fn new(kernel: Kernel, traces_per_folder: usize) -> Self {
        WindowSettings {
            kernel,
            alpha: ALPHA,
            traces_per_folder,
            rules: WindowRules {
                merge_gap_deg: MERGE_GAP_DEG,
                min_samples: kernel.support(),
            },
        }
    }
}

/// Sign of a window's residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// Measured above simulated.
    Positive,
    /// Measured below simulated.
    Negative,
}

/// One window of significant residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Crank angle of the first sample in the window, degrees.
    pub start_deg: f64,
    /// Crank angle of the last sample, degrees; a window that wraps past the end of the cycle continues
    /// beyond it (end_deg − 720° is the angle in the cycle).
    pub end_deg: f64,
    /// Smoothed z of largest magnitude in the window (σ_w units), signed.
    pub peak_z: f64,
    /// Crank angle of that peak, degrees, in the cycle.
    pub peak_deg: f64,
    /// Sign of the residual.
    pub sign: Sign,
    /// Number of samples from start to end.
    pub samples: usize,
}

/// The family-wise threshold t = Φ⁻¹(1 − α/(2 N_eff M)), N_eff = max(1, N / width) (diagnosis.md §2): a
/// Bonferroni bound over N_eff independent two-sided tests in each of M traces. A scalar per load point
/// (blow-by) is N = 1 with `Kernel::Boxcar { half_width: 0 }`.
///
/// # Errors
/// [`DiagnoseError`] for N = 0, M = 0 or α outside (0, 1).
pub fn threshold(n_samples: usize, kernel: Kernel, traces_per_folder: usize, alpha: f64) -> Result<f64, DiagnoseError> {
    if n_samples == 0 {
        return Err(DiagnoseError::Empty { what: "residual" });
    }
    if traces_per_folder == 0 {
        return Err(DiagnoseError::NonPositive {
            what: "traces_per_folder",
            value: 0.0,
        });
    }
    check_range("alpha", alpha, f64::MIN_POSITIVE, 1.0 - f64::EPSILON)?;
    let n_eff = (n_samples as f64 / kernel.width()).max(1.0);
    Ok(normal_upper_quantile(alpha / (2.0 * n_eff * traces_per_folder as f64)))
}

/// The smoothed residual in its own noise units: z_j = (w ∗ r)_j / (σ̂ ‖w‖₂), the convolution periodic over
/// the cycle (diagnosis.md §2). `residual` and `sigma` in the channel's unit (Pa, N).
///
/// # Errors
/// [`DiagnoseError`] for an empty or non-finite residual, σ̂ ≤ 0, or fewer samples than the kernel spans.
pub fn smoothed_z(residual: &[f64], sigma: f64, kernel: Kernel) -> Result<Vec<f64>, DiagnoseError> {
    check_finite("residual", residual)?;
    check_positive("sigma", sigma)?;
    if residual.len() < kernel.support() {
        return Err(DiagnoseError::TooShort {
            what: "residual",
            needed: kernel.support(),
            found: residual.len(),
        });
    }
    let w = kernel.weights();
    let scale = 1.0 / (sigma * kernel.norm());
    let n = residual.len();
    let k = kernel.half_width();
    Ok((0..n)
        .map(|j| {
            let s: f64 = w
                .iter()
                .enumerate()
                .map(|(i, wi)| wi * residual[(j + n + i - k) % n])
                .sum();
            s * scale
        })
        .collect())
}

/// Windows where |z| > `threshold` on a periodic trace of smoothed z values (sample j at `start_deg` +
/// j·`step_deg`): runs of the same sign, merged when the gap between them (across the cycle end too) is less
/// than `rules.merge_gap_deg`, then dropped when shorter than `rules.min_samples`. Opposite signs never merge:
/// a phase error shows as a +/− pair and the attribution wants both lobes. Sorted by start.
///
/// # Errors
/// [`DiagnoseError`] for an empty or non-finite z, a non-positive threshold or step, a negative merge gap.
pub fn windows_from_z(
    z: &[f64],
    threshold: f64,
    start_deg: f64,
    step_deg: f64,
    rules: WindowRules,
) -> Result<Vec<Window>, DiagnoseError> {
    check_finite("z", z)?;
    check_positive("threshold", threshold)?;
    check_positive("step_deg", step_deg)?;
    check_range("start_deg", start_deg, f64::MIN, f64::MAX)?;
    check_range("merge_gap_deg", rules.merge_gap_deg, 0.0, f64::MAX)?;
    let n = z.len();
    let sign_of = |v: f64| {
        if v > threshold {
            Some(Sign::Positive)
        } else if v < -threshold {
            Some(Sign::Negative)
        } else {
            None
        }
    };
    // Runs (first, last, sign) with last possibly ≥ n for one wrapped across the cycle end.
    let mut runs: Vec<(usize, usize, Sign)> = Vec::new();
    for (j, &v) in z.iter().enumerate() {
        let Some(s) = sign_of(v) else { continue };
        match runs.last_mut() {
            Some(r) if r.2 == s && r.1 + 1 == j => r.1 = j,
            _ => runs.push((j, j, s)),
        }
    }
    // A gap of g samples below the threshold spans g·Δθ; merge when that is under the rule's gap (with a
    // relative tolerance so that "1°" on a 0.5° grid does not hinge on rounding).
    let merges = |gap_samples: usize| (gap_samples as f64) * step_deg < rules.merge_gap_deg * (1.0 - 1e-12);
    let mut merged: Vec<(usize, usize, Sign)> = Vec::new();
    for r in runs {
        match merged.last_mut() {
            Some(m) if m.2 == r.2 && merges(r.0 - m.1 - 1) => m.1 = r.1,
            _ => merged.push(r),
        }
    }
    if merged.len() >= 2 {
        let (first, last) = (merged[0], merged[merged.len() - 1]);
        if first.2 == last.2 && merges(first.0 + n - last.1 - 1) {
            merged.pop();
            merged[0] = (last.0, first.1 + n, first.2);
            merged.rotate_left(1);
        }
    }
    Ok(merged
        .into_iter()
        .filter(|&(a, b, _)| b - a + 1 >= rules.min_samples)
        .map(|(a, b, sign)| {
            // The first sample of largest |z| (max_by would keep the last of equal ones).
            let peak = (a..=b).fold(a, |p, i| if z[i % n].abs() > z[p % n].abs() { i } else { p });
            Window {
                start_deg: start_deg + a as f64 * step_deg,
                end_deg: start_deg + b as f64 * step_deg,
                peak_z: z[peak % n],
                peak_deg: start_deg + (peak % n) as f64 * step_deg,
                sign,
                samples: b - a + 1,
            }
        })
        .collect())
}

/// Windows of significant residual in one trace (diagnosis.md §2): [`smoothed_z`], [`threshold`] with N the
/// trace's length, [`windows_from_z`]. `residual` = measured − simulated on the bench grid (sample j at
/// `start_deg` + j·`step_deg`), `sigma` the channel's σ̂, both in the channel's unit.
///
/// # Errors
/// As the three steps.
pub fn significant_windows(
    residual: &[f64],
    sigma: f64,
    start_deg: f64,
    step_deg: f64,
    settings: &WindowSettings,
) -> Result<Vec<Window>, DiagnoseError> {
    let z = smoothed_z(residual, sigma, settings.kernel)?;
    let t = threshold(
        residual.len(),
        settings.kernel,
        settings.traces_per_folder,
        settings.alpha,
    )?;
    windows_from_z(&z, t, start_deg, step_deg, settings.rules)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::special::normal_tail;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    const N: usize = 1440; // 0.5° over the cycle, the bench grid
    const STEP_DEG: f64 = 0.5;
    const START_DEG: f64 = -360.0;

    fn noise(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
        (0..n).map(|_| StandardNormal.sample(rng)).collect()
    }

    #[test]
    fn kernels_are_normalised_with_the_stated_norms() {
        let b = Kernel::Boxcar { half_width: 2 };
        assert!((b.weights().iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((b.norm() - (1.0 / 5.0_f64).sqrt()).abs() < 1e-15 && (b.width() - 5.0).abs() < 1e-12);
        let g = Kernel::Gaussian { half_width: 4 };
        let w = g.weights();
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15 && w.len() == 9);
        // A Gaussian of s samples has Σw² ≈ 1/(2√π s) (untruncated, s = 1.6 here: width ≈ 5.67; truncation at
        // ±2.5 s changes it by ~1 %).
        assert!(
            (g.width() / (2.0 * std::f64::consts::PI.sqrt() * 1.6) - 1.0).abs() < 0.02,
            "{}",
            g.width()
        );
        assert_eq!(Kernel::Gaussian { half_width: 0 }.weights(), vec![1.0]);
    }

    #[test]
    fn threshold_is_the_bonferroni_quantile() {
        // N = 1440, boxcar ±2 (width 5) → N_eff = 288; M = 24; α = 0.05: q = 0.05/(2·288·24) = 3.6169e-6,
        // t = Φ⁻¹(1 − q) = 4.486690722893932 (mpmath, 30 digits).
        let t = threshold(N, Kernel::Boxcar { half_width: 2 }, 24, 0.05).unwrap();
        assert!((t - 4.486_690_722_893_932).abs() < 1e-12, "{t}");
        assert!((normal_tail(t) / (0.05 / (2.0 * 288.0 * 24.0)) - 1.0).abs() < 1e-12);
        // A kernel wider than the trace still tests at least one sample.
        let t1 = threshold(3, Kernel::Boxcar { half_width: 2 }, 1, 0.05).unwrap();
        assert!((t1 - 1.959_963_984_540_054).abs() < 1e-12);
    }

    #[test]
    fn smoothed_white_noise_has_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let sigma = 0.07e5;
        let r: Vec<f64> = noise(&mut rng, 200_000).into_iter().map(|e| sigma * e).collect();
        for kernel in [Kernel::Boxcar { half_width: 3 }, Kernel::Gaussian { half_width: 4 }] {
            let z = smoothed_z(&r, sigma, kernel).unwrap();
            let var = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
            // Correlated samples: var's standard error ≈ √(2·width/N) ≈ 0.008; 0.03 is ~4 of them.
            assert!((var - 1.0).abs() < 0.03, "{kernel:?}: var {var}");
        }
    }

    /// Folders with at least one window out of `folders` pure-noise folders of `traces` traces each.
    fn folders_alarmed(kernel: Kernel, folders: usize, traces: usize, min_samples: Option<usize>, seed: u64) -> usize {
        let mut settings = WindowSettings::new(kernel, traces);
        if let Some(m) = min_samples {
            settings.rules.min_samples = m;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..folders)
            .filter(|_| {
                let mut alarm = false;
                for _ in 0..traces {
                    // Draw every trace even after an alarm so that folders stay independent of each other.
                    let r = noise(&mut rng, N);
                    alarm |= !significant_windows(&r, 1.0, START_DEG, STEP_DEG, &settings)
                        .unwrap()
                        .is_empty();
                }
                alarm
            })
            .count()
    }

    /// Wilson score interval of k successes in n at z = 1.96.
    fn wilson(k: usize, n: usize) -> (f64, f64) {
        let (k, n, z) = (k as f64, n as f64, 1.96_f64);
        let p = k / n;
        let c = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
        let h = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
        (c - h, c + h)
    }

    #[test]
    fn false_alarm_rate_per_folder_is_at_most_alpha() {
        // The key property (issue 16 §2): pure white noise in 400 folders × 24 traces (3 channels × 8 load
        // points) × 1440 samples. Pass when the count of alarmed folders is not significantly above α·400
        // (one-sided binomial, z = 2.576: ≤ 20 + 11.2).
        let (folders, traces) = (400, 24);
        let limit = ALPHA * folders as f64 + 2.576 * (folders as f64 * ALPHA * (1.0 - ALPHA)).sqrt();
        for (kernel, seed) in [
            (Kernel::Boxcar { half_width: 2 }, 1),
            (Kernel::Gaussian { half_width: 3 }, 2),
        ] {
            let k = folders_alarmed(kernel, folders, traces, None, seed);
            let raw = folders_alarmed(kernel, folders, traces, Some(1), seed);
            let (lo, hi) = wilson(k, folders);
            let (rlo, rhi) = wilson(raw, folders);
            eprintln!(
                "{kernel:?}: false alarms {k}/{folders} = {:.4} (95 % Wilson [{lo:.4}, {hi:.4}]); without the drop \
                 rule {raw}/{folders} = {:.4} [{rlo:.4}, {rhi:.4}]",
                k as f64 / folders as f64,
                raw as f64 / folders as f64
            );
            assert!(
                (k as f64) <= limit,
                "{kernel:?}: {k} alarmed folders of {folders} (limit {limit:.1})"
            );
        }
    }

    #[test]
    fn a_planted_bump_is_found_with_its_extent() {
        // 5σ flat bump on [100°, 110°) over white noise, 50 seeds, both signs: one window, the right sign,
        // edges within 1.5° (the kernel's ±1° blurs an edge by at most its half-width plus noise jitter).
        let settings = WindowSettings::new(Kernel::Boxcar { half_width: 2 }, 24);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for seed in 0..50 {
            let sign = if seed % 2 == 0 { 1.0 } else { -1.0 };
            let sigma = 0.07e5;
            let r: Vec<f64> = noise(&mut rng, N)
                .into_iter()
                .enumerate()
                .map(|(j, e)| {
                    let th = START_DEG + j as f64 * STEP_DEG;
                    sigma * (e + if (100.0..110.0).contains(&th) { 5.0 * sign } else { 0.0 })
                })
                .collect();
            let w = significant_windows(&r, sigma, START_DEG, STEP_DEG, &settings).unwrap();
            assert_eq!(w.len(), 1, "seed {seed}: {w:?}");
            let w = w[0];
            assert_eq!(w.sign, if sign > 0.0 { Sign::Positive } else { Sign::Negative });
            assert!(
                (w.start_deg - 100.0).abs() <= 1.5 && (w.end_deg - 109.5).abs() <= 1.5,
                "seed {seed}: {w:?}"
            );
            // Inside, the smoothed z is 5·√5 ≈ 11.2 (± noise of 1).
            assert!(w.peak_z * sign > 9.0 && w.peak_z.signum() == sign, "{w:?}");
            assert!((100.0..110.0).contains(&w.peak_deg));
        }
    }

    #[test]
    fn windows_merge_across_small_gaps_and_short_ones_drop() {
        let n = 200;
        let mut z = vec![0.0; n];
        let mut set = |a: usize, b: usize, v: f64| z[a..=b].iter_mut().for_each(|x| *x = v);
        set(10, 19, 5.0); // } one sample (0.5°) apart: merge into 10..=30
        set(21, 30, 6.0); // }
        set(40, 49, 5.0); // } two samples (1.0°, not < 1°): stay apart
        set(52, 61, 5.0); // }
        set(70, 72, 5.0); // three samples < 5: dropped
        set(80, 89, -5.0); // } opposite signs one sample apart: not merged
        set(91, 95, 5.0); // }
        set(110, 112, -4.0); // } two short runs that merge into 7 samples: kept (merge before drop)
        set(114, 116, -7.0); // }
        set(197, 199, 4.0); // } across the cycle end, one sample apart: one window 197..=202
        set(1, 3, 4.0); //     }
        let rules = WindowRules {
            merge_gap_deg: 1.0,
            min_samples: 5,
        };
        let w = windows_from_z(&z, 3.0, -360.0, 0.5, rules).unwrap();
        let spans: Vec<(f64, f64, Sign, usize)> =
            w.iter().map(|w| (w.start_deg, w.end_deg, w.sign, w.samples)).collect();
        let at = |j: f64| -360.0 + 0.5 * j;
        use Sign::*;
        assert_eq!(
            spans,
            vec![
                (at(10.0), at(30.0), Positive, 21),
                (at(40.0), at(49.0), Positive, 10),
                (at(52.0), at(61.0), Positive, 10),
                (at(80.0), at(89.0), Negative, 10),
                (at(91.0), at(95.0), Positive, 5),
                (at(110.0), at(116.0), Negative, 7),
                (at(197.0), at(203.0), Positive, 7),
            ]
        );
        assert_eq!((w[0].peak_z, w[0].peak_deg), (6.0, at(21.0)));
        assert_eq!((w[5].peak_z, w[5].peak_deg), (-7.0, at(114.0)));
        // Without merging, the pieces stand alone and the short ones drop.
        let apart = windows_from_z(
            &z,
            3.0,
            -360.0,
            0.5,
            WindowRules {
                merge_gap_deg: 0.0,
                min_samples: 5,
            },
        )
        .unwrap();
        let starts: Vec<f64> = apart.iter().map(|w| w.start_deg).collect();
        assert_eq!(starts, [10.0, 21.0, 40.0, 52.0, 80.0, 91.0].map(at));
        // A trace above threshold everywhere is one window.
        let all = windows_from_z(&[5.0; 20], 3.0, 0.0, 1.0, rules).unwrap();
        assert_eq!(all.len(), 1);
        assert_eq!(all[0].samples, 20);
    }

    #[test]
    fn bad_input_is_an_error() {
        let k = Kernel::Boxcar { half_width: 2 };
        let s = WindowSettings::new(k, 4);
        assert!(matches!(
            significant_windows(&[], 1.0, 0.0, 0.5, &s),
            Err(DiagnoseError::Empty { .. })
        ));
        assert!(matches!(
            significant_windows(&[0.0; 10], 0.0, 0.0, 0.5, &s),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            significant_windows(&[0.0; 3], 1.0, 0.0, 0.5, &s),
            Err(DiagnoseError::TooShort { .. })
        ));
        assert!(matches!(
            significant_windows(&[0.0, f64::NAN, 0.0, 0.0, 0.0], 1.0, 0.0, 0.5, &s),
            Err(DiagnoseError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            threshold(10, k, 0, 0.05),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            threshold(10, k, 1, 1.5),
            Err(DiagnoseError::OutOfRange { .. })
        ));
        assert!(matches!(
            windows_from_z(&[1.0], 3.0, 0.0, 0.0, s.rules),
            Err(DiagnoseError::NonPositive { .. })
        ));
    }
}
