//! `trends.parquet`: one row per output × dynamics × load point (or pooled) × predictor set × term, with
//! units in the field metadata (`topo:unit`) and the estimate's unit in its own column (it differs per row).
use super::trends::TrendRow;
use crate::tables::{field, table_metadata, TableError};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Schema};
use std::path::PathBuf;
use std::sync::Arc;

/// Build the `trends.parquet` batch. `source` names the summary file the trends were computed from (schema
/// metadata `topo:source`); `include_non_periodic` whether rows that are not periodic were fitted (schema
/// metadata `topo:non_periodic_rows`).
///
/// # Errors
/// [`TableError::Encode`] if Arrow rejects the columns (a bug).
pub fn trends_batch(rows: &[TrendRow], source: &str, include_non_periodic: bool) -> Result<RecordBatch, TableError> {
    let s = |f: &dyn Fn(&TrendRow) -> &str| -> ArrayRef { Arc::new(StringArray::from_iter_values(rows.iter().map(f))) };
    let f = |g: &dyn Fn(&TrendRow) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(rows.iter().map(g))) };
    let per_row = "per row: see estimate_unit";
    let fields = vec![
        field("output", DataType::Utf8, false, "", "output column of summary.parquet (unit in its name and in output_unit)"),
        field("output_unit", DataType::Utf8, false, "", "unit of the output"),
        field("dynamics", DataType::Utf8, false, "", "ring-dynamics model: 2d or 3d"),
        field("group", DataType::Utf8, false, "", "load point number as text, or `pooled` (all load points together)"),
        field("load_point", DataType::Int64, true, "", "load point; null when pooled"),
        field("pooled", DataType::Boolean, false, "", "true when the fit uses all load points together"),
        field("predictor_set", DataType::Utf8, false, "", "Sa_um, Sk_um, Spk_um, Svk_um (single-variable OLS) or multiple_standardised (OLS on the four as z-scores)"),
        field("term", DataType::Utf8, false, "", "intercept or the predictor the coefficient belongs to (empty on an error row)"),
        field("estimate_unit", DataType::Utf8, false, "", "unit of estimate, std_error, ci_low, ci_high: output per predictor unit (single), output per standard deviation (multiple), output (intercept)"),
        field("n", DataType::UInt32, false, "", "rows (surfaces) used in the fit"),
        field("n_dropped", DataType::UInt32, false, "", "rows of the group left out because a value was NaN"),
        field("n_excluded_not_periodic", DataType::UInt32, false, "", "rows of the group left out because their case did not end periodic (summary column periodic = 0); 0 with --include-non-periodic"),
        field("n_not_periodic_in_fit", DataType::UInt32, false, "", "rows in the fit whose case did not end periodic (only with --include-non-periodic)"),
        field("estimate", DataType::Float64, false, per_row, "OLS coefficient (QR least squares)"),
        field("std_error", DataType::Float64, false, per_row, "standard error sqrt(s^2 (X'X)^-1)_jj"),
        field("t_value", DataType::Float64, false, "", "t statistic estimate/std_error"),
        field("p_value", DataType::Float64, false, "", "two-sided p-value, Student t with n - k degrees of freedom"),
        field("ci_low", DataType::Float64, false, per_row, "lower end of the 95 % interval, estimate - t_{0.975,n-k} std_error"),
        field("ci_high", DataType::Float64, false, per_row, "upper end of the 95 % interval"),
        field("r_squared", DataType::Float64, false, "", "coefficient of determination of the fit"),
        field("adj_r_squared", DataType::Float64, false, "", "adjusted R^2 = 1 - (1 - R^2)(n - 1)/(n - k)"),
        field("f_p_value", DataType::Float64, false, "", "p-value of the fit's overall F test against the intercept-only model"),
        field("residual_sd", DataType::Float64, false, "output unit", "residual standard deviation sqrt(SSE/(n - k)), in output_unit"),
        field("vif", DataType::Float64, false, "", "variance-inflation factor 1/(1 - R_j^2) of the term in the multiple fit; NaN otherwise"),
        field("predictor_mean", DataType::Float64, false, "um", "mean of the term's predictor over the rows used"),
        field("predictor_sd", DataType::Float64, false, "um", "sample standard deviation of the term's predictor (divide a standardised slope by it for the slope per um)"),
        field("status", DataType::Utf8, false, "", "ok, or error when the fit could not be made"),
        field("message", DataType::Utf8, false, "", "why the fit failed, or a note on left-out rows"),
    ];
    let cols: Vec<ArrayRef> = vec![
        s(&|r| &r.output),
        s(&|r| &r.output_unit),
        s(&|r| &r.dynamics),
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| {
            r.load_point.map_or_else(|| "pooled".to_string(), |l| l.to_string())
        }))),
        Arc::new(Int64Array::from(rows.iter().map(|r| r.load_point).collect::<Vec<_>>())),
        Arc::new(BooleanArray::from(
            rows.iter().map(|r| r.load_point.is_none()).collect::<Vec<_>>(),
        )),
        s(&|r| &r.predictor_set),
        s(&|r| &r.term),
        s(&|r| &r.estimate_unit),
        Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.n as u32))),
        Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.n_dropped as u32))),
        Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.n_excluded_not_periodic as u32),
        )),
        Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.n_not_periodic_in_fit as u32),
        )),
        f(&|r| r.estimate),
        f(&|r| r.std_error),
        f(&|r| r.t_value),
        f(&|r| r.p_value),
        f(&|r| r.ci_low),
        f(&|r| r.ci_high),
        f(&|r| r.r_squared),
        f(&|r| r.adj_r_squared),
        f(&|r| r.f_p_value),
        f(&|r| r.residual_sd),
        f(&|r| r.vif),
        f(&|r| r.predictor_mean),
        f(&|r| r.predictor_sd),
        s(&|r| &r.status),
        s(&|r| &r.message),
    ];
    let schema = Schema::new(fields).with_metadata(table_metadata(
        "trends",
        &[
            ("topo:source", source.to_string()),
            (
                "topo:non_periodic_rows",
                if include_non_periodic {
                    "included in the fits (--include-non-periodic); counted in n_not_periodic_in_fit"
                } else {
                    "left out of the fits; counted in n_excluded_not_periodic"
                }
                .to_string(),
            ),
            (
                "topo:method",
                "OLS by Householder QR (nalgebra); SE from s^2 (X'X)^-1; 95 % intervals and p-values from the Student t distribution (regularised incomplete beta, special.rs); multiple fit on z-scores (sample SD) of Sa, Sk, Spk, Svk with VIF from auxiliary regressions".to_string(),
            ),
        ],
    ));
    RecordBatch::try_new(Arc::new(schema), cols).map_err(|e| TableError::Encode {
        path: PathBuf::from("trends.parquet"),
        detail: e.to_string(),
    })
}
