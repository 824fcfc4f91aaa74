//! The measurement chain applied to a simulated periodic trace, no re-simulation (diagnosis.md §6, issue 16
//! §1): a first-order sensor lag, a TDC phasing error, an offset and gain. A trace is one full cycle on a
//! uniform grid (sample j at θ₀ + j·Δθ, N·Δθ = 720°), periodic: sample N is sample 0 again.
use super::{check_finite, check_positive, check_range, DiagnoseError};

/// Largest sensor time constant of the library, s (20 ms: a slow, badly mounted pressure transducer; a
/// piezo-resistive 2nd-land sensor is ~0.1 ms).
pub const TAU_MAX: f64 = 0.020;
/// Largest TDC phasing error, degrees either way (a bench's TDC determination is good to a fraction of a
/// degree; 3° is a gross error).
pub const DELTA_MAX_DEG: f64 = 3.0;
/// Gain range of a channel's calibration, dimensionless.
pub const GAIN_BOUNDS: (f64, f64) = (0.8, 1.2);
/// Offset bound in units of the channel's noise σ̂, either way.
pub const OFFSET_BOUND_SIGMAS: f64 = 5.0;

/// First-order sensor lag τ ẏ + y = x applied to a periodic trace, exact discretisation on the uniform
/// time step Δt = `step_rad`/`omega` (diagnosis.md §6): y_n = y_{n−1} + (1 − e^{−Δt/τ})(x_n − y_{n−1}).
///
/// Started periodic by solving the start exactly: one pass from y₋₁ = 0 ends at P, and the periodic start is
/// y₋₁ = P / (1 − e^{−NΔt/τ}) (the recursion is linear), so no transient is left at any τ. The mean of the
/// trace is kept (DC gain 1). A sinusoid of angular frequency Ω (rad/s) comes out with amplitude
/// 1/√(1 + (Ωτ)²) and phase −atan(Ωτ) as Δt → 0; on the grid exactly b/(1 − a e^{−iΩΔt}) with a = e^{−Δt/τ},
/// b = 1 − a.
///
/// `trace`: one cycle of samples, any unit (returned in the same); `step_rad`: crank step, rad; `omega`: crank
/// speed, rad/s (2π·rpm/60); `tau`: time constant, s (0 returns the trace unchanged).
///
/// # Errors
/// [`DiagnoseError`] for an empty or non-finite trace, a non-positive step or speed, a negative or
/// non-finite τ.
pub fn sensor_lag(trace: &[f64], step_rad: f64, omega: f64, tau: f64) -> Result<Vec<f64>, DiagnoseError> {
    check_finite("trace", trace)?;
    check_positive("step_rad", step_rad)?;
    check_positive("omega", omega)?;
    check_range("tau", tau, 0.0, f64::MAX)?;
    if tau == 0.0 {
        return Ok(trace.to_vec());
    }
    let dt = step_rad / omega;
    // expm1 keeps b and 1 − a^N accurate when Δt ≪ τ.
    let b = -(-dt / tau).exp_m1();
    let one_minus_an = -(-(trace.len() as f64) * dt / tau).exp_m1();
    let run = |y_start: f64, out: &mut Vec<f64>| {
        out.clear();
        let mut y = y_start;
        for &x in trace {
            y += b * (x - y);
            out.push(y);
        }
        y
    };
    let mut out = Vec::with_capacity(trace.len());
    let end = run(0.0, &mut out);
    run(end / one_minus_an, &mut out);
    Ok(out)
}

/// TDC phasing error δ: y(θ) = x(θ + δ) on the periodic trace (diagnosis.md §6; features appear δ early for
/// δ > 0). Interpolation: 4-point cubic Lagrange on the periodic samples (exact for cubics, error ≤
/// 0.5625/24 · Δθ⁴ · max|x⁗|), so a shift by a whole number of steps is an exact index shift.
///
/// `trace`: one cycle, any unit; `step_deg`: grid step, degrees; `delta_deg`: phasing, degrees (any size; the
/// trace wraps). A fractional part of δ/Δθ within 1e-9 of a whole number counts as whole, so that δ given
/// in degrees hits the grid despite rounding.
///
/// # Errors
/// [`DiagnoseError`] for a non-finite trace, fewer than 4 samples, a non-positive step, a non-finite δ.
pub fn crank_phasing(trace: &[f64], step_deg: f64, delta_deg: f64) -> Result<Vec<f64>, DiagnoseError> {
    check_finite("trace", trace)?;
    if trace.len() < 4 {
        return Err(DiagnoseError::TooShort {
            what: "trace",
            needed: 4,
            found: trace.len(),
        });
    }
    check_positive("step_deg", step_deg)?;
    check_range("delta_deg", delta_deg, f64::MIN, f64::MAX)?;
    let n = trace.len() as i64;
    let s = delta_deg / step_deg;
    let mut whole = s.floor();
    let mut f = s - whole;
    if f < 1e-9 {
        f = 0.0;
    } else if f > 1.0 - 1e-9 {
        whole += 1.0;
        f = 0.0;
    }
    // Reduce the whole shift modulo N first so that the index arithmetic stays small.
    let whole = (whole % n as f64) as i64;
    // Lagrange weights of the nodes −1, 0, 1, 2 at f ∈ [0, 1).
    let w = [
        -f * (f - 1.0) * (f - 2.0) / 6.0,
        (f + 1.0) * (f - 1.0) * (f - 2.0) / 2.0,
        -(f + 1.0) * f * (f - 2.0) / 2.0,
        (f + 1.0) * f * (f - 1.0) / 6.0,
    ];
    let at = |i: i64| trace[i.rem_euclid(n) as usize];
    Ok((0..n)
        .map(|j| {
            let k = j + whole;
            if f == 0.0 {
                at(k)
            } else {
                w[0] * at(k - 1) + w[1] * at(k) + w[2] * at(k + 1) + w[3] * at(k + 2)
            }
        })
        .collect())
}

/// Offset and gain of a channel: y = g·x + b (diagnosis.md §6; the pegging error of the cylinder pressure is
/// an offset of pcyl, a blow-by meter's calibration a gain). `gain` dimensionless, `offset` in the trace's
/// unit.
///
/// # Errors
/// [`DiagnoseError`] for an empty or non-finite trace, or a non-finite gain or offset.
pub fn offset_gain(trace: &[f64], gain: f64, offset: f64) -> Result<Vec<f64>, DiagnoseError> {
    check_finite("trace", trace)?;
    check_range("gain", gain, f64::MIN, f64::MAX)?;
    check_range("offset", offset, f64::MIN, f64::MAX)?;
    Ok(trace.iter().map(|&x| gain * x + offset).collect())
}

/// A measurement-chain effect of the library (issue 16 §1), applied to the simulated trace of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChainEffect {
    /// First-order lag of a pressure sensor ([`sensor_lag`]).
    SensorLag {
        /// Time constant, s; bounds [0, [`TAU_MAX`]].
        tau_s: f64,
    },
    /// TDC offset of all traces ([`crank_phasing`]).
    CrankPhasing {
        /// Phasing, degrees; bounds ±[`DELTA_MAX_DEG`].
        delta_deg: f64,
    },
    /// Calibration of one channel ([`offset_gain`]).
    SensorOffset {
        /// Gain, dimensionless; bounds [`GAIN_BOUNDS`].
        gain: f64,
        /// Offset in the channel's SI unit (Pa, N, m³/s); bounds ±[`OFFSET_BOUND_SIGMAS`] σ̂.
        offset: f64,
    },
}

/// One fit parameter of an effect with its physical bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterBound {
    /// The parameter's name, as in [`ChainEffect::parameter_names`].
    pub name: &'static str,
    /// Lower bound, in the parameter's unit.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

impl ChainEffect {
    /// The effect's key in `simulate.toml [effects]` and `diagnosis.json`: `sensor_lag`, `crank_phasing`,
    /// `sensor_offset`.
    pub fn name(&self) -> &'static str {
        match self {
            ChainEffect::SensorLag { .. } => "sensor_lag",
            ChainEffect::CrankPhasing { .. } => "crank_phasing",
            ChainEffect::SensorOffset { .. } => "sensor_offset",
        }
    }

    /// The parameters' names with their units, in the order of [`ChainEffect::parameters`].
    pub fn parameter_names(&self) -> &'static [&'static str] {
        match self {
            ChainEffect::SensorLag { .. } => &["tau_s"],
            ChainEffect::CrankPhasing { .. } => &["delta_deg"],
            ChainEffect::SensorOffset { .. } => &["gain", "offset"],
        }
    }

    /// The parameter values (s, degrees, dimensionless and the channel's SI unit).
    pub fn parameters(&self) -> Vec<f64> {
        match *self {
            ChainEffect::SensorLag { tau_s } => vec![tau_s],
            ChainEffect::CrankPhasing { delta_deg } => vec![delta_deg],
            ChainEffect::SensorOffset { gain, offset } => vec![gain, offset],
        }
    }

    /// The same effect with new parameter values (a fit's trial point), in the order of
    /// [`ChainEffect::parameter_names`].
    ///
    /// # Errors
    /// [`DiagnoseError::LengthMismatch`] for the wrong number of values, `NonFinite` for NaN.
    pub fn with_parameters(&self, values: &[f64]) -> Result<ChainEffect, DiagnoseError> {
        let expected = self.parameter_names().len();
        if values.len() != expected {
            return Err(DiagnoseError::LengthMismatch {
                what: "effect parameters",
                expected,
                found: values.len(),
            });
        }
        check_finite("effect parameters", values)?;
        Ok(match self {
            ChainEffect::SensorLag { .. } => ChainEffect::SensorLag { tau_s: values[0] },
            ChainEffect::CrankPhasing { .. } => ChainEffect::CrankPhasing { delta_deg: values[0] },
            ChainEffect::SensorOffset { .. } => ChainEffect::SensorOffset {
                gain: values[0],
                offset: values[1],
            },
        })
    }

    /// The same effect switched off: τ = 0, δ = 0, g = 1 and b = 0 (the trace unchanged; a fit's start).
    pub fn neutral(&self) -> ChainEffect {
        match self {
            ChainEffect::SensorLag { .. } => ChainEffect::SensorLag { tau_s: 0.0 },
            ChainEffect::CrankPhasing { .. } => ChainEffect::CrankPhasing { delta_deg: 0.0 },
            ChainEffect::SensorOffset { .. } => ChainEffect::SensorOffset { gain: 1.0, offset: 0.0 },
        }
    }

    /// The physical bounds of each parameter; `sigma` is the channel's noise σ̂ (its SI unit), which scales
    /// the offset's bound (unused by the other effects).
    ///
    /// # Errors
    /// [`DiagnoseError::NonPositive`] for σ̂ ≤ 0 (also when the effect does not use it: a σ̂ ≤ 0 is a bug
    /// upstream).
    pub fn bounds(&self, sigma: f64) -> Result<Vec<ParameterBound>, DiagnoseError> {
        check_positive("sigma", sigma)?;
        Ok(match self {
            ChainEffect::SensorLag { .. } => vec![ParameterBound {
                name: "tau_s",
                low: 0.0,
                high: TAU_MAX,
            }],
            ChainEffect::CrankPhasing { .. } => {
                vec![ParameterBound {
                    name: "delta_deg",
                    low: -DELTA_MAX_DEG,
                    high: DELTA_MAX_DEG,
                }]
            }
            ChainEffect::SensorOffset { .. } => vec![
                ParameterBound {
                    name: "gain",
                    low: GAIN_BOUNDS.0,
                    high: GAIN_BOUNDS.1,
                },
                ParameterBound {
                    name: "offset",
                    low: -OFFSET_BOUND_SIGMAS * sigma,
                    high: OFFSET_BOUND_SIGMAS * sigma,
                },
            ],
        })
    }

    /// Apply the effect to a simulated periodic trace: `step_rad` the grid step, rad; `omega` the crank speed,
    /// rad/s (used by the lag only).
    ///
    /// # Errors
    /// As [`sensor_lag`], [`crank_phasing`], [`offset_gain`].
    pub fn apply(&self, trace: &[f64], step_rad: f64, omega: f64) -> Result<Vec<f64>, DiagnoseError> {
        match *self {
            ChainEffect::SensorLag { tau_s } => sensor_lag(trace, step_rad, omega, tau_s),
            ChainEffect::CrankPhasing { delta_deg } => {
                check_positive("step_rad", step_rad)?;
                crank_phasing(trace, step_rad.to_degrees(), delta_deg)
            }
            ChainEffect::SensorOffset { gain, offset } => offset_gain(trace, gain, offset),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// 1600 rpm in rad/s.
    const OMEGA: f64 = 1600.0 * 2.0 * PI / 60.0;

    /// Grid of n samples over the cycle [−2π, 2π) rad.
    fn grid(n: usize) -> (Vec<f64>, f64) {
        let step = 4.0 * PI / n as f64;
        ((0..n).map(|j| -2.0 * PI + j as f64 * step).collect(), step)
    }

    /// Amplitude and phase of harmonic m (m half-orders: cos(mθ/2)) of y: y ≈ A sin(mθ/2 + φ); exact DFT
    /// projection on the full period.
    fn amp_phase(y: &[f64], theta: &[f64], m: f64) -> (f64, f64) {
        let n = y.len() as f64;
        let (mut s, mut c) = (0.0, 0.0);
        for (&v, &t) in y.iter().zip(theta) {
            s += v * (0.5 * m * t).sin();
            c += v * (0.5 * m * t).cos();
        }
        let (a_cos, a_sin) = (2.0 * s / n, 2.0 * c / n);
        (a_cos.hypot(a_sin), a_sin.atan2(a_cos))
    }

    #[test]
    fn sensor_lag_of_a_sinusoid_has_the_continuous_amplitude_and_phase() {
        // 0.01° grid; harmonic m = 8 (4th order) at 1600 rpm: Ω = 4ω; τ with Ωτ = 1 and Ωτ = 0.3.
        let (theta, step) = grid(72_000);
        let m = 8.0;
        let big_omega = 0.5 * m * OMEGA;
        for &wt in &[1.0, 0.3, 3.0] {
            let tau = wt / big_omega;
            let x: Vec<f64> = theta.iter().map(|&t| 2.5 + (0.5 * m * t).sin()).collect();
            let y = sensor_lag(&x, step, OMEGA, tau).unwrap();
            let (a, phi) = amp_phase(&y, &theta, m);
            // The discrete scheme lags by about half a step more than the ODE: phase error ≈ ΩΔt/2 =
            // m·Δθ/4 ≈ 3.5e-4 rad; amplitude error of the same order relative. 1e-3 bounds both.
            assert!(
                (a - 1.0 / (1.0 + wt * wt).sqrt()).abs() < 1e-3,
                "Ωτ={wt}: amplitude {a}"
            );
            assert!((phi + f64::atan(wt)).abs() < 1e-3, "Ωτ={wt}: phase {phi}");
            // DC gain 1: the mean passes unchanged (sum of the sinusoid over the period is 0).
            let mean = y.iter().sum::<f64>() / y.len() as f64;
            assert!((mean - 2.5).abs() < 1e-9, "mean {mean}");
        }
    }

    #[test]
    fn sensor_lag_matches_the_exact_discrete_transfer_function() {
        // Coarse 1° grid, τ = 20 ms (a^N = e^{−75 ms/20 ms} ≈ 0.024: a start at 0 or 'two cycles' leaves a
        // visible transient). With the periodic start the output is H·x exactly: H = b/(1 − a e^{−iΩΔt}).
        let (theta, step) = grid(720);
        let tau = TAU_MAX;
        let m = 3.0;
        let x: Vec<f64> = theta.iter().map(|&t| (0.5 * m * t).sin()).collect();
        let y = sensor_lag(&x, step, OMEGA, tau).unwrap();
        let dt = step / OMEGA;
        let a = (-dt / tau).exp();
        let b = 1.0 - a;
        let wd = 0.5 * m * step; // ΩΔt
                                 // H = b / ((1 − a cos wd) + i a sin wd)
        let (re, im) = (1.0 - a * wd.cos(), a * wd.sin());
        let mag = b / re.hypot(im);
        let phase = -im.atan2(re);
        for (j, (&yj, &t)) in y.iter().zip(&theta).enumerate() {
            let exact = mag * (0.5 * m * t + phase).sin();
            assert!((yj - exact).abs() < 1e-12, "j={j}: {yj} vs {exact}");
        }
    }

    #[test]
    fn sensor_lag_periodic_start_is_the_settled_cycle() {
        // An independent recursion run from zero over 60 cycles (transient a^{60N} ≈ 1e-98) gives the settled
        // cycle; the periodic start must reproduce it, and its last sample must feed its first.
        let (theta, step) = grid(1440);
        let x: Vec<f64> = theta
            .iter()
            .map(|&t| (3.0 * t).cos() + (t - 1.0).max(0.0).powi(2))
            .collect();
        let tau = 0.015;
        let y = sensor_lag(&x, step, OMEGA, tau).unwrap();
        let a = (-(step / OMEGA) / tau).exp();
        let mut yy = 0.0;
        let mut last = vec![0.0; x.len()];
        for _ in 0..60 {
            for (j, &xj) in x.iter().enumerate() {
                yy = a * yy + (1.0 - a) * xj;
                last[j] = yy;
            }
        }
        for j in 0..x.len() {
            assert!((y[j] - last[j]).abs() < 1e-12, "j={j}");
        }
        let first = a * y[x.len() - 1] + (1.0 - a) * x[0];
        assert!((first - y[0]).abs() < 1e-12);
    }

    #[test]
    fn crank_phasing_by_whole_steps_is_an_exact_shift() {
        let x: Vec<f64> = (0..1440).map(|j| ((j * 7919) % 1000) as f64 * 0.37).collect(); // not smooth
        let step_deg = 0.5;
        for &k in &[3_i64, -5, 1440 + 2, 0] {
            let y = crank_phasing(&x, step_deg, k as f64 * step_deg).unwrap();
            for j in 0..x.len() {
                let src = (j as i64 + k).rem_euclid(x.len() as i64) as usize;
                assert_eq!(y[j].to_bits(), x[src].to_bits(), "k={k}, j={j}");
            }
        }
        // δ = 0.3° on a 0.1° grid: 0.3/0.1 = 2.9999999999999996 in floating point, still a whole shift.
        let y = crank_phasing(&x, 0.1, 0.3).unwrap();
        assert_eq!(y[0], x[3]);
    }

    #[test]
    fn crank_phasing_matches_the_shifted_function_at_fourth_order() {
        // x(θ) = Σ sin(kθ + c): the shifted function is known; the error bound of the 4-point Lagrange
        // interpolant is 0.5625/24 · Δθ⁴ · max|x⁗| with max|x⁗| ≤ Σ k⁴ (θ in rad).
        let ks = [1.0_f64, 4.5, 10.0];
        let f = |t: f64| ks.iter().map(|&k| (k * t + 0.3 * k).sin()).sum::<f64>();
        let d4: f64 = ks.iter().map(|k| k.powi(4)).sum();
        let delta_deg = 0.37;
        let mut errors = Vec::new();
        for &n in &[720_usize, 1440] {
            let (theta, step) = grid(n);
            let x: Vec<f64> = theta.iter().map(|&t| f(t)).collect();
            let y = crank_phasing(&x, step.to_degrees(), delta_deg).unwrap();
            let err = theta
                .iter()
                .zip(&y)
                .map(|(&t, &v)| (v - f(t + delta_deg.to_radians())).abs())
                .fold(0.0, f64::max);
            let bound = 0.5625 / 24.0 * step.powi(4) * d4;
            assert!(err <= bound, "n={n}: error {err:e} > bound {bound:e}");
            errors.push(err);
        }
        // Fourth order: halving the step divides the error by ~16 (12 allows the non-asymptotic part).
        assert!(errors[0] / errors[1] > 12.0, "order ratio {}", errors[0] / errors[1]);
    }

    #[test]
    fn crank_phasing_then_unphasing_returns_the_trace() {
        let (theta, step) = grid(1440);
        let x: Vec<f64> = theta
            .iter()
            .map(|&t| 1.0 + (2.0 * t).sin() + 0.3 * (9.0 * t).cos())
            .collect();
        let d = 1.23;
        let there = crank_phasing(&x, step.to_degrees(), d).unwrap();
        let back = crank_phasing(&there, step.to_degrees(), -d).unwrap();
        // Two interpolations, each within 0.5625/24 Δθ⁴ Σ A k⁴ (≈ 8.9e-7 here).
        let bound = 2.0 * 0.5625 / 24.0 * step.powi(4) * (16.0 + 0.3 * 9f64.powi(4));
        let err = x.iter().zip(&back).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < bound, "{err:e} vs {bound:e}");
        assert!(
            err > 0.0,
            "a fractional shift must interpolate (else the test checks nothing)"
        );
        // δ > 0 moves features early: the peak of a bump at 100° appears at 100° − δ.
        let bump: Vec<f64> = (0..1440)
            .map(|j| (-((j as f64 * 0.5 - 360.0 - 100.0) / 5.0).powi(2)).exp())
            .collect();
        let early = crank_phasing(&bump, 0.5, 2.0).unwrap();
        let peak = (0..1440).max_by(|&a, &b| early[a].total_cmp(&early[b])).unwrap();
        assert!((peak as f64 * 0.5 - 360.0 - 98.0).abs() < 1e-9);
    }

    #[test]
    fn offset_gain_and_effect_values() {
        let x = [1.0, -2.0, 3.5];
        for (y, exact) in offset_gain(&x, 1.1, -0.5).unwrap().iter().zip([0.6, -2.7, 3.35]) {
            assert!((y - exact).abs() < 1e-15);
        }
        let e = ChainEffect::SensorOffset {
            gain: 1.1,
            offset: -0.5,
        };
        assert_eq!(e.apply(&x, 0.01, 100.0).unwrap(), offset_gain(&x, 1.1, -0.5).unwrap());
        assert_eq!(e.name(), "sensor_offset");
        assert_eq!(e.parameter_names(), &["gain", "offset"]);
        assert_eq!(e.with_parameters(&e.parameters()).unwrap(), e);
        let b = e.bounds(0.07e5).unwrap();
        assert_eq!((b[0].low, b[0].high), (0.8, 1.2));
        assert!((b[1].high - 5.0 * 0.07e5).abs() < 1e-9 && b[1].low == -b[1].high);
        // Each effect's neutral value lies inside its bounds and leaves the trace unchanged.
        let (theta, step) = grid(720);
        let x: Vec<f64> = theta.iter().map(|t| t.sin()).collect();
        for eff in [
            ChainEffect::SensorLag { tau_s: 1e-3 },
            ChainEffect::CrankPhasing { delta_deg: 1.0 },
            ChainEffect::SensorOffset { gain: 1.0, offset: 1.0 },
        ] {
            let n = eff.neutral();
            for (v, bd) in n.parameters().iter().zip(n.bounds(1.0).unwrap()) {
                assert!(*v >= bd.low && *v <= bd.high, "{}", eff.name());
            }
            assert_eq!(n.apply(&x, step, OMEGA).unwrap(), x, "{}", eff.name());
        }
        // Phasing through `apply` converts the step from rad to degrees: one whole step is an index shift.
        let shifted = ChainEffect::CrankPhasing { delta_deg: 1.0 }
            .apply(&x, step, OMEGA)
            .unwrap();
        assert_eq!(shifted[0], x[1]);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            sensor_lag(&[], 0.01, 100.0, 1e-3),
            Err(DiagnoseError::Empty { .. })
        ));
        assert!(matches!(
            sensor_lag(&[1.0, f64::NAN], 0.01, 100.0, 1e-3),
            Err(DiagnoseError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            sensor_lag(&[1.0], 0.0, 100.0, 1e-3),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            sensor_lag(&[1.0], 0.01, -1.0, 1e-3),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            sensor_lag(&[1.0], 0.01, 100.0, -1e-3),
            Err(DiagnoseError::OutOfRange { .. })
        ));
        assert!(matches!(
            crank_phasing(&[1.0, 2.0], 0.5, 0.1),
            Err(DiagnoseError::TooShort { needed: 4, .. })
        ));
        assert!(matches!(
            crank_phasing(&[1.0; 8], -0.5, 0.1),
            Err(DiagnoseError::NonPositive { .. })
        ));
        assert!(matches!(
            crank_phasing(&[1.0; 8], 0.5, f64::INFINITY),
            Err(DiagnoseError::NonFinite { .. })
        ));
        assert!(matches!(offset_gain(&[], 1.0, 0.0), Err(DiagnoseError::Empty { .. })));
        let e = ChainEffect::SensorLag { tau_s: 0.0 };
        assert!(matches!(
            e.with_parameters(&[1.0, 2.0]),
            Err(DiagnoseError::LengthMismatch { .. })
        ));
        assert!(matches!(e.bounds(0.0), Err(DiagnoseError::NonPositive { .. })));
    }
}
