//! Roughness-trend regressions: each output against each of Sa, Sk, Spk, Svk alone, and against the four
//! standardised together, per dynamics model and load point and pooled over load points.
use super::data::{Group, NamedColumn, Summary};
use super::ols::{finite_rows, ols_with_intercept, standardise, vif, OlsFit};

/// Name of the multiple-regression predictor set (the four parameters as z-scores).
pub const MULTIPLE: &str = "multiple_standardised";

/// One coefficient of one fit (or one error row when the fit could not be made: `status = "error"`).
#[derive(Debug, Clone, PartialEq)]
pub struct TrendRow {
    /// Output column, e.g. `fmep_bar_total`.
    pub output: String,
    /// Its unit.
    pub output_unit: String,
    /// Dynamics model.
    pub dynamics: String,
    /// Load point; `None` = pooled over all load points.
    pub load_point: Option<i64>,
    /// `Sa_um`, `Sk_um`, `Spk_um`, `Svk_um` (single-variable fits) or [`MULTIPLE`].
    pub predictor_set: String,
    /// `intercept` or a predictor name (empty on an error row).
    pub term: String,
    /// Unit of the estimate: output unit per predictor unit (single), output unit per standard deviation of
    /// the predictor (multiple), output unit for the intercept.
    pub estimate_unit: String,
    /// Rows used in the fit.
    pub n: usize,
    /// Rows of the group left out because a value was NaN.
    pub n_dropped: usize,
    /// Rows of the group left out because their case did not end periodic (0 with
    /// [`super::AnalyseOptions::include_non_periodic`]).
    pub n_excluded_not_periodic: usize,
    /// Rows in the fit whose case did not end periodic (only with `include_non_periodic`).
    pub n_not_periodic_in_fit: usize,
    /// Coefficient estimate.
    pub estimate: f64,
    /// Its standard error.
    pub std_error: f64,
    /// t statistic.
    pub t_value: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Lower end of the 95 % interval.
    pub ci_low: f64,
    /// Upper end of the 95 % interval.
    pub ci_high: f64,
    /// R² of the fit.
    pub r_squared: f64,
    /// Adjusted R².
    pub adj_r_squared: f64,
    /// p-value of the fit's overall F test.
    pub f_p_value: f64,
    /// Residual standard deviation, output unit.
    pub residual_sd: f64,
    /// Variance-inflation factor of the term in the multiple fit (NaN otherwise).
    pub vif: f64,
    /// Mean of the predictor over the rows used (µm; NaN for the intercept).
    pub predictor_mean: f64,
    /// Sample standard deviation of the predictor over the rows used (µm): divide a standardised slope by it
    /// to get the slope per µm.
    pub predictor_sd: f64,
    /// `"ok"` or `"error"`.
    pub status: String,
    /// Why the fit failed (error rows), or a note (rows dropped); empty otherwise.
    pub message: String,
}

/// A successful single-variable fit kept for plotting: the data and the fit.
#[derive(Debug, Clone)]
pub struct SingleFit {
    /// Output name.
    pub output: String,
    /// Predictor name.
    pub predictor: String,
    /// Dynamics model.
    pub dynamics: String,
    /// Load point (`None` = pooled).
    pub load_point: Option<i64>,
    /// (x, y) points used.
    pub points: Vec<(f64, f64)>,
    /// Load point of each point (all equal except in the pooled fit).
    pub point_load_points: Vec<i64>,
    /// The fit (coefficients intercept, slope).
    pub fit: OlsFit,
}

/// All trend rows plus the single-variable fits (for plots).
#[derive(Debug, Clone, Default)]
pub struct Trends {
    /// Table rows in output × group × predictor-set × term order.
    pub rows: Vec<TrendRow>,
    /// The successful single-variable fits.
    pub single: Vec<SingleFit>,
}

struct Ctx<'a> {
    output: &'a NamedColumn,
    group: &'a Group,
    /// Per summary row: whether its case ended periodic (`None`: the summary does not say).
    periodic: Option<&'a [bool]>,
}

/// The rows of a fit: indices into the group's fitted rows, and how many were left out for NaN.
struct Used<'a> {
    keep: &'a [usize],
    dropped: usize,
}

impl Ctx<'_> {
    /// Rows left out of every fit of the group because not periodic.
    fn excluded(&self) -> usize {
        self.group.excluded().len()
    }

    fn base(&self, set: &str, used: &Used) -> TrendRow {
        let (n, n_dropped) = (used.keep.len(), used.dropped);
        let excluded = self.excluded();
        let in_fit = self
            .periodic
            .map_or(0, |per| used.keep.iter().filter(|&&i| !per[self.group.rows[i]]).count());
        let mut notes = Vec::new();
        if n_dropped > 0 {
            notes.push(format!("{n_dropped} rows with NaN left out"));
        }
        if excluded > 0 {
            notes.push(format!("{excluded} rows not periodic left out"));
        }
        if in_fit > 0 {
            notes.push(format!("{in_fit} rows not periodic fitted (include_non_periodic)"));
        }
        TrendRow {
            output: self.output.name.clone(),
            output_unit: self.output.unit.clone(),
            dynamics: self.group.dynamics.clone(),
            load_point: self.group.load_point,
            predictor_set: set.to_string(),
            term: String::new(),
            estimate_unit: String::new(),
            n,
            n_dropped,
            n_excluded_not_periodic: excluded,
            n_not_periodic_in_fit: in_fit,
            estimate: f64::NAN,
            std_error: f64::NAN,
            t_value: f64::NAN,
            p_value: f64::NAN,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
            r_squared: f64::NAN,
            adj_r_squared: f64::NAN,
            f_p_value: f64::NAN,
            residual_sd: f64::NAN,
            vif: f64::NAN,
            predictor_mean: f64::NAN,
            predictor_sd: f64::NAN,
            status: "ok".into(),
            message: notes.join("; "),
        }
    }

    fn error(&self, set: &str, used: &Used, message: String) -> TrendRow {
        let excluded = self.excluded();
        let message = if self.group.rows.is_empty() && excluded > 0 {
            format!(
                "all {excluded} rows of the group are not periodic and left out (`topo analyse --include-non-periodic` fits them): {message}"
            )
        } else if excluded > 0 {
            format!(
                "{message}; {excluded} rows not periodic left out (`topo analyse --include-non-periodic` fits them)"
            )
        } else {
            message
        };
        TrendRow {
            status: "error".into(),
            message,
            ..self.base(set, used)
        }
    }

    fn rows_of_fit(
        &self,
        set: &str,
        fit: &OlsFit,
        terms: &[(String, String, f64, f64, f64)],
        used: &Used,
    ) -> Vec<TrendRow> {
        terms
            .iter()
            .enumerate()
            .map(|(j, (term, unit, vif, mean, sd))| TrendRow {
                term: term.clone(),
                estimate_unit: unit.clone(),
                estimate: fit.coef[j],
                std_error: fit.se[j],
                t_value: fit.t[j],
                p_value: fit.p[j],
                ci_low: fit.ci_low[j],
                ci_high: fit.ci_high[j],
                r_squared: fit.r2,
                adj_r_squared: fit.adj_r2,
                f_p_value: fit.f_p,
                residual_sd: fit.sigma,
                vif: *vif,
                predictor_mean: *mean,
                predictor_sd: *sd,
                ..self.base(set, used)
            })
            .collect()
    }
}

fn per(unit_a: &str, unit_b: &str) -> String {
    match (unit_a.is_empty(), unit_b.is_empty()) {
        (_, true) => unit_a.to_string(),
        (true, false) => format!("1/{unit_b}"),
        (false, false) => format!("{unit_a}/{unit_b}"),
    }
}

/// Run every regression on `summary`. Never fails: a fit that cannot be made becomes one row with
/// `status = "error"` and the reason in `message`.
pub fn compute_trends(summary: &Summary) -> Trends {
    let mut out = Trends::default();
    for output in &summary.outputs {
        for group in &summary.groups {
            let ctx = Ctx {
                output,
                group,
                periodic: summary.periodic.as_deref(),
            };
            let y_all: Vec<f64> = group.rows.iter().map(|&r| output.values[r]).collect();
            let x_all: Vec<Vec<f64>> = summary
                .predictors
                .iter()
                .map(|p| group.rows.iter().map(|&r| p.values[r]).collect())
                .collect();
            // Single-variable fits.
            for (p, x) in summary.predictors.iter().zip(&x_all) {
                let keep = finite_rows(&[&y_all, x]);
                let used = Used {
                    keep: &keep,
                    dropped: y_all.len() - keep.len(),
                };
                let y: Vec<f64> = keep.iter().map(|&i| y_all[i]).collect();
                let xv: Vec<f64> = keep.iter().map(|&i| x[i]).collect();
                match ols_with_intercept(&[(&p.name, &xv)], &y) {
                    Ok(fit) => {
                        let (_, mean, sd) = standardise(&xv);
                        let terms = [
                            (
                                "intercept".to_string(),
                                output.unit.clone(),
                                f64::NAN,
                                f64::NAN,
                                f64::NAN,
                            ),
                            (p.name.clone(), per(&output.unit, &p.unit), f64::NAN, mean, sd),
                        ];
                        out.rows.extend(ctx.rows_of_fit(&p.name, &fit, &terms, &used));
                        out.single.push(SingleFit {
                            output: output.name.clone(),
                            predictor: p.name.clone(),
                            dynamics: group.dynamics.clone(),
                            load_point: group.load_point,
                            points: xv.iter().copied().zip(y.iter().copied()).collect(),
                            point_load_points: keep.iter().map(|&i| summary.load_point[group.rows[i]]).collect(),
                            fit,
                        });
                    }
                    Err(e) => out.rows.push(ctx.error(&p.name, &used, e.to_string())),
                }
            }
            // Multiple regression on the standardised four.
            let mut cols: Vec<&[f64]> = vec![&y_all];
            cols.extend(x_all.iter().map(|v| v.as_slice()));
            let keep = finite_rows(&cols);
            let used = Used {
                keep: &keep,
                dropped: y_all.len() - keep.len(),
            };
            let y: Vec<f64> = keep.iter().map(|&i| y_all[i]).collect();
            let z: Vec<(Vec<f64>, f64, f64)> = x_all
                .iter()
                .map(|x| standardise(&keep.iter().map(|&i| x[i]).collect::<Vec<_>>()))
                .collect();
            let preds: Vec<(&str, &[f64])> = summary
                .predictors
                .iter()
                .zip(&z)
                .map(|(p, (zv, _, _))| (p.name.as_str(), zv.as_slice()))
                .collect();
            let fitted = ols_with_intercept(&preds, &y).and_then(|fit| vif(&preds).map(|v| (fit, v)));
            match fitted {
                Ok((fit, vifs)) => {
                    let mut terms = vec![(
                        "intercept".to_string(),
                        output.unit.clone(),
                        f64::NAN,
                        f64::NAN,
                        f64::NAN,
                    )];
                    for ((p, (_, mean, sd)), v) in summary.predictors.iter().zip(&z).zip(&vifs) {
                        terms.push((
                            p.name.clone(),
                            format!("{} per SD", output.unit).trim().to_string(),
                            *v,
                            *mean,
                            *sd,
                        ));
                    }
                    out.rows.extend(ctx.rows_of_fit(MULTIPLE, &fit, &terms, &used));
                }
                Err(e) => out.rows.push(ctx.error(MULTIPLE, &used, e.to_string())),
            }
        }
    }
    out
}
