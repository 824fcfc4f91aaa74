//! Building blocks of `topo diagnose` (issue 16): the measurement chain applied to a simulated trace
//! ([`chain`]), windows of significant residual ([`windows`]), closure with a bootstrap interval over load
//! points ([`closure`]) and the held-out ranking and verdict ([`score`]).
//!
//! Each function is a pure function over numbers: traces are `&[f64]` on the bench's uniform periodic grid
//! (one full cycle, [−360°, 360°) as in [`crate::bench_data::Trace`]), misfits are in noise units
//! (Σ r²/σ̂²). The method and its formulas are `../shared/reference/diagnosis.md` (cited as §n). Bad input
//! (empty traces, non-positive σ, mismatched lengths, NaN) returns a [`DiagnoseError`]; nothing panics.
pub mod chain;
pub mod closure;
pub mod run;
pub mod score;
pub mod windows;

pub use chain::{crank_phasing, offset_gain, sensor_lag, ChainEffect, ParameterBound};
pub use closure::{closure, closure_interval, BootstrapSettings, ClosureEstimate, LoadPointMisfit};
pub use score::{
    correlation_length, effective_samples, penalised_misfit, verdict, CandidateScore, CorrelationMethod, Verdict,
    VerdictSettings,
};
pub use windows::{
    significant_windows, smoothed_z, threshold, windows_from_z, Kernel, Sign, Window, WindowRules, WindowSettings,
};

/// A diagnosis building block was given input it cannot work with. Each variant names the argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DiagnoseError {
    /// An input sequence (trace, residual, list of load points or candidates) is empty.
    #[error("diagnose: {what} is empty (a trace needs at least one cycle of samples)")]
    Empty {
        /// The argument.
        what: &'static str,
    },
    /// A value is NaN or infinite.
    #[error("diagnose: {what}[{index}] is {value} (NaN or infinite): remove or interpolate the bad sample")]
    NonFinite {
        /// The argument.
        what: &'static str,
        /// Index of the first bad value (0 for a scalar).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A quantity that must be positive (σ, step, crank speed) is not.
    #[error("diagnose: {what} = {value} must be positive")]
    NonPositive {
        /// The argument.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A value lies outside its admissible range.
    #[error("diagnose: {what} = {value} is outside [{low}, {high}]")]
    OutOfRange {
        /// The argument.
        what: &'static str,
        /// The value.
        value: f64,
        /// Lower end of the range.
        low: f64,
        /// Upper end of the range.
        high: f64,
    },
    /// A sequence is shorter than the method needs.
    #[error("diagnose: {what} has {found} values, needs at least {needed}")]
    TooShort {
        /// The argument.
        what: &'static str,
        /// The least number of values.
        needed: usize,
        /// The number given.
        found: usize,
    },
    /// Two sequences that go together have different lengths.
    #[error("diagnose: {what} has {found} values, expected {expected}")]
    LengthMismatch {
        /// The argument.
        what: &'static str,
        /// The length required (from the other argument).
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// Closure is undefined: the misfit before is not above the noise level, so there is no gap to close.
    #[error("diagnose: misfit before {before} is not above the noise level {noise}: no gap to close (verdict no_gap)")]
    NoGap {
        /// Σ misfit before, σ² units.
        before: f64,
        /// Σ expected misfit of the truth (the sample count), σ² units.
        noise: f64,
    },
}

/// Every value of `values` finite, else the first bad one as [`DiagnoseError::NonFinite`]; empty refused.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), DiagnoseError> {
    if values.is_empty() {
        return Err(DiagnoseError::Empty { what });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DiagnoseError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// `value` finite and > 0.
pub(crate) fn check_positive(what: &'static str, value: f64) -> Result<(), DiagnoseError> {
    if !value.is_finite() {
        return Err(DiagnoseError::NonFinite { what, index: 0, value });
    }
    if value <= 0.0 {
        return Err(DiagnoseError::NonPositive { what, value });
    }
    Ok(())
}

/// `value` finite and in [low, high].
pub(crate) fn check_range(what: &'static str, value: f64, low: f64, high: f64) -> Result<(), DiagnoseError> {
    if !value.is_finite() {
        return Err(DiagnoseError::NonFinite { what, index: 0, value });
    }
    if value < low || value > high {
        return Err(DiagnoseError::OutOfRange { what, value, low, high });
    }
    Ok(())
}
