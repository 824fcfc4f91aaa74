//! Ordinary least squares by Householder QR (nalgebra), with the classical inference quantities.
//!
//! Model y = Xβ + ε, ε ~ N(0, σ²I). With X = QR (thin), β̂ = R⁻¹Qᵀy (never the normal equations, which
//! square the condition number), s² = ‖y − Xβ̂‖²/(n − k), Cov(β̂) = s²(XᵀX)⁻¹ = s² R⁻¹R⁻ᵀ, t_j = β̂_j/SE_j
//! with n − k degrees of freedom (e.g. Montgomery, Peck & Vining, *Introduction to Linear Regression
//! Analysis*, 5th ed., §3.2–3.3). Units: whatever the caller's columns are in; coefficients come out in
//! y-unit per x-unit.
use crate::special::{reg_inc_beta, student_t_quantile, student_t_two_sided_p};
use nalgebra::{DMatrix, DVector};

/// Why a regression cannot be fitted. Each message says what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OlsError {
    /// Fewer rows than coefficients + 1 (no degree of freedom left for the residual variance).
    #[error("{n} usable rows for {k} coefficients: need at least {} (add surfaces or drop predictors)", k + 1)]
    TooFewRows {
        /// usable (finite) rows
        n: usize,
        /// coefficients including the intercept
        k: usize,
    },
    /// A predictor takes one value on every usable row, so its slope is undefined.
    #[error("predictor `{name}` is constant ({value}) on all {n} usable rows: its slope is undefined")]
    ConstantPredictor {
        /// predictor name
        name: String,
        /// the constant value
        value: f64,
        /// usable rows
        n: usize,
    },
    /// The design matrix is rank deficient (a predictor is a linear combination of the others).
    #[error("predictors are collinear (design matrix rank deficient, |R_jj|/max|R_ii| = {ratio:.1e} at `{name}`)")]
    Collinear {
        /// the first predictor found dependent on the previous ones
        name: String,
        /// its pivot relative to the largest pivot
        ratio: f64,
    },
    /// Inputs of different lengths (a bug in the caller).
    #[error("column `{name}` has {got} rows, the response has {expected}")]
    Length {
        /// column name
        name: String,
        /// its length
        got: usize,
        /// the response length
        expected: usize,
    },
}

/// One fitted linear model with inference; coefficient vectors are ordered as the design columns
/// (intercept first when [`ols_with_intercept`] built it).
#[derive(Debug, Clone, PartialEq)]
pub struct OlsFit {
    /// Rows used.
    pub n: usize,
    /// Residual degrees of freedom n − k.
    pub dof: usize,
    /// Coefficient estimates β̂.
    pub coef: Vec<f64>,
    /// Standard errors √diag(s²(XᵀX)⁻¹).
    pub se: Vec<f64>,
    /// t statistics β̂/SE.
    pub t: Vec<f64>,
    /// Two-sided p-values P(|T_{n−k}| ≥ |t|).
    pub p: Vec<f64>,
    /// Lower ends of the 95 % intervals β̂ − t_{0.975,n−k}·SE.
    pub ci_low: Vec<f64>,
    /// Upper ends of the 95 % intervals β̂ + t_{0.975,n−k}·SE.
    pub ci_high: Vec<f64>,
    /// Coefficient of determination 1 − SSE/SST (SST about the mean of y; model with intercept).
    pub r2: f64,
    /// Adjusted R² = 1 − (1 − R²)(n − 1)/(n − k).
    pub adj_r2: f64,
    /// Residual standard deviation s = √(SSE/(n − k)), y units.
    pub sigma: f64,
    /// Overall F statistic (R²/(k−1)) / ((1−R²)/(n−k)) against the intercept-only model (NaN when k = 1).
    pub f_stat: f64,
    /// p-value of the F statistic, I_{d2/(d2+d1F)}(d2/2, d1/2) (A&S 26.6.2); NaN when k = 1.
    pub f_p: f64,
    /// (XᵀX)⁻¹ = R⁻¹R⁻ᵀ, k × k, for confidence bands of the mean response.
    pub xtx_inv: DMatrix<f64>,
    /// t_{0.975, n−k}, the quantile the intervals use.
    pub t_crit: f64,
}

impl OlsFit {
    /// Fitted mean response at design row `x0` (length k, same column order) and the half-width of its
    /// 95 % confidence interval t_{0.975,n−k} · s · √(x0ᵀ(XᵀX)⁻¹x0).
    pub fn mean_response(&self, x0: &[f64]) -> (f64, f64) {
        let k = self.coef.len();
        if x0.len() != k {
            return (f64::NAN, f64::NAN);
        }
        let v = DVector::from_column_slice(x0);
        let yhat = v.dot(&DVector::from_column_slice(&self.coef));
        let q = (v.transpose() * &self.xtx_inv * &v)[(0, 0)];
        (yhat, self.t_crit * self.sigma * q.max(0.0).sqrt())
    }
}

/// Relative pivot below which the design is called rank deficient: well above the ~1e-16 rounding of QR on
/// standardised columns, well below any pair of real roughness parameters (|r| = 1 − 1e-20).
const RANK_TOL: f64 = 1e-10;

/// Fit y = Xβ by QR. `names` label the columns of `x` for error messages.
///
/// # Errors
/// [`OlsError::TooFewRows`] when n ≤ k; [`OlsError::Collinear`] when a pivot |R_jj| is below 1e-10 of the
/// largest; [`OlsError::Length`] on mismatched sizes.
pub fn ols(x: &DMatrix<f64>, y: &[f64], names: &[&str]) -> Result<OlsFit, OlsError> {
    let (n, k) = x.shape();
    if y.len() != n {
        return Err(OlsError::Length {
            name: "design".into(),
            got: n,
            expected: y.len(),
        });
    }
    if n <= k {
        return Err(OlsError::TooFewRows { n, k });
    }
    let yv = DVector::from_column_slice(y);
    let qr = x.clone().qr();
    let r = qr.r();
    let rmax = (0..k).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
    for j in 0..k {
        let ratio = if rmax > 0.0 { r[(j, j)].abs() / rmax } else { 0.0 };
        if !(ratio > RANK_TOL) {
            return Err(OlsError::Collinear {
                name: names.get(j).copied().unwrap_or("?").to_string(),
                ratio,
            });
        }
    }
    let qty = qr.q().transpose() * &yv;
    let beta = r.solve_upper_triangular(&qty).ok_or_else(|| OlsError::Collinear {
        name: "?".into(),
        ratio: 0.0,
    })?;
    let rinv = r
        .solve_upper_triangular(&DMatrix::identity(k, k))
        .ok_or_else(|| OlsError::Collinear {
            name: "?".into(),
            ratio: 0.0,
        })?;
    let xtx_inv = &rinv * rinv.transpose();
    let resid = &yv - x * &beta;
    let sse = resid.norm_squared();
    let dof = n - k;
    let s2 = sse / dof as f64;
    let ybar = yv.mean();
    let sst: f64 = yv.iter().map(|v| (v - ybar) * (v - ybar)).sum();
    // A constant response has SST = 0: every R² definition is 0/0; report the fit as explaining nothing new.
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN };
    let adj_r2 = 1.0 - (1.0 - r2) * (n as f64 - 1.0) / dof as f64;
    let t_crit = student_t_quantile(0.975, dof as f64);
    let (mut se, mut t, mut p, mut lo, mut hi) = (vec![], vec![], vec![], vec![], vec![]);
    for j in 0..k {
        let sej = (s2 * xtx_inv[(j, j)]).max(0.0).sqrt();
        let tj = beta[j] / sej;
        se.push(sej);
        t.push(tj);
        // A perfect fit (s = 0) gives t = ±inf and p = 0, which is what the data say.
        p.push(if tj.is_nan() {
            f64::NAN
        } else {
            student_t_two_sided_p(tj, dof as f64)
        });
        lo.push(beta[j] - t_crit * sej);
        hi.push(beta[j] + t_crit * sej);
    }
    let (f_stat, f_p) = if k > 1 {
        let d1 = (k - 1) as f64;
        let d2 = dof as f64;
        let f = (r2 / d1) / ((1.0 - r2) / d2);
        let pf = if f.is_finite() {
            reg_inc_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f))
        } else if f.is_nan() {
            f64::NAN
        } else {
            0.0
        };
        (f, pf)
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(OlsFit {
        n,
        dof,
        coef: beta.iter().copied().collect(),
        se,
        t,
        p,
        ci_low: lo,
        ci_high: hi,
        r2,
        adj_r2,
        sigma: s2.sqrt(),
        f_stat,
        f_p,
        xtx_inv,
        t_crit,
    })
}

/// Fit y = β₀ + Σ β_j x_j: builds the design [1, x_1, …, x_p] and calls [`ols`]. `predictors` are
/// `(name, values)`; every column must have y's length and be finite (see [`finite_rows`]).
///
/// # Errors
/// As [`ols`], plus [`OlsError::ConstantPredictor`] (checked first, so the message names the column).
pub fn ols_with_intercept(predictors: &[(&str, &[f64])], y: &[f64]) -> Result<OlsFit, OlsError> {
    let n = y.len();
    for (name, col) in predictors {
        if col.len() != n {
            return Err(OlsError::Length {
                name: (*name).into(),
                got: col.len(),
                expected: n,
            });
        }
    }
    let k = predictors.len() + 1;
    if n <= k {
        return Err(OlsError::TooFewRows { n, k });
    }
    for (name, col) in predictors {
        let first = col[0];
        if col.iter().all(|&v| v == first) {
            return Err(OlsError::ConstantPredictor {
                name: (*name).into(),
                value: first,
                n,
            });
        }
    }
    let x = DMatrix::from_fn(n, k, |i, j| if j == 0 { 1.0 } else { predictors[j - 1].1[i] });
    let mut names = vec!["intercept"];
    names.extend(predictors.iter().map(|(n, _)| *n));
    ols(&x, y, &names)
}

/// Variance-inflation factors VIF_j = 1/(1 − R²_j), R²_j of predictor j regressed (with intercept) on the
/// other predictors (Montgomery, Peck & Vining §9.4.1); ∞ when R²_j = 1 to rounding.
///
/// # Errors
/// As [`ols_with_intercept`] for the auxiliary regressions; fewer than two predictors give VIF = 1.
pub fn vif(predictors: &[(&str, &[f64])]) -> Result<Vec<f64>, OlsError> {
    if predictors.len() < 2 {
        return Ok(vec![1.0; predictors.len()]);
    }
    let mut out = Vec::with_capacity(predictors.len());
    for j in 0..predictors.len() {
        let others: Vec<(&str, &[f64])> = predictors
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != j)
            .map(|(_, p)| *p)
            .collect();
        let r2 = match ols_with_intercept(&others, predictors[j].1) {
            Ok(fit) => fit.r2,
            // x_j exactly a combination of the others: infinite inflation.
            Err(OlsError::Collinear { .. }) => 1.0,
            Err(e) => return Err(e),
        };
        out.push(if r2 >= 1.0 { f64::INFINITY } else { 1.0 / (1.0 - r2) });
    }
    Ok(out)
}

/// z-scores (x − x̄)/s with the sample standard deviation s (n − 1 denominator); returns (z, x̄, s).
/// s = 0 (constant column) returns z of NaN so that the regression reports the constant predictor.
pub fn standardise(x: &[f64]) -> (Vec<f64>, f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    let sd = var.sqrt();
    if !(sd > 0.0) {
        return (x.to_vec(), mean, sd);
    }
    (x.iter().map(|v| (v - mean) / sd).collect(), mean, sd)
}

/// Indices of rows where every given column is finite (rows with NaN/inf in any column are left out).
pub fn finite_rows(columns: &[&[f64]]) -> Vec<usize> {
    let n = columns.first().map_or(0, |c| c.len());
    (0..n)
        .filter(|&i| columns.iter().all(|c| c.get(i).is_some_and(|v| v.is_finite())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_inputs_are_errors_not_panics() {
        let y = [1.0, 2.0, 3.0];
        let x = [1.0, 2.0, 3.0];
        // n = 3, k = 3: no residual dof.
        let e = ols_with_intercept(&[("a", &x), ("b", &[3.0, 1.0, 2.0])], &y).unwrap_err();
        assert!(matches!(e, OlsError::TooFewRows { n: 3, k: 3 }), "{e}");
        let e = ols_with_intercept(&[("Sa_um", &[0.2, 0.2, 0.2, 0.2])], &[1.0, 2.0, 3.0, 4.0]).unwrap_err();
        assert!(
            e.to_string().contains("Sa_um") && e.to_string().contains("constant"),
            "{e}"
        );
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        let b: Vec<f64> = a.iter().map(|v| 2.0 * v + 1.0).collect();
        let e = ols_with_intercept(&[("a", &a), ("b", &b)], &[1.0, 3.0, 2.0, 5.0, 4.0]).unwrap_err();
        assert!(matches!(e, OlsError::Collinear { .. }), "{e}");
        assert_eq!(vif(&[("a", &a), ("b", &b)]).unwrap()[0], f64::INFINITY);
        let e = ols_with_intercept(&[("a", &a[..4])], &y).unwrap_err();
        assert!(matches!(e, OlsError::Length { .. }));
        assert_eq!(
            finite_rows(&[&[1.0, f64::NAN, 3.0], &[1.0, 2.0, f64::INFINITY]]),
            vec![0]
        );
    }
}
