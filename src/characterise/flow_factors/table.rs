//! Tabulated flow factors (from the numerical route) with monotone interpolation in H.
use super::{FlowFactorError, NumericFlowFactors};
use crate::physics::FlowFactors;

/// Monotone piecewise-cubic Hermite interpolant (PCHIP; Fritsch & Carlson 1980, derivatives by the
/// weighted harmonic mean of Fritsch & Butland 1984, one-sided three-point end slopes limited as in
/// Moler's `pchip`). Monotone data give a monotone interpolant; local extrema stay at the nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    d: Vec<f64>,
    /// (n − 1) / (x_last − x_0): the interval of t if the nodes were uniform, the start of the search
    /// (the flow-factor levels are uniform or nearly, so the search is a step or two instead of a bisection)
    inv_mean_step: f64,
}

impl Pchip {
    /// Interpolant through (x_k, y_k); `x` strictly increasing, at least 2 points, all finite.
    ///
    /// # Errors
    /// [`FlowFactorError::BadArgument`] otherwise.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, FlowFactorError> {
        let n = x.len();
        if n < 2 || y.len() != n {
            return Err(FlowFactorError::BadArgument {
                what: "pchip",
                detail: format!("{} abscissae, {} values: need ≥ 2 of each, equal counts", n, y.len()),
            });
        }
        if x.iter().chain(&y).any(|v| !v.is_finite()) || x.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FlowFactorError::BadArgument {
                what: "pchip",
                detail: "abscissae must be finite and strictly increasing, values finite".into(),
            });
        }
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let del: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
        let mut d = vec![0.0; n];
        if n == 2 {
            d[0] = del[0];
            d[1] = del[0];
        } else {
            for k in 1..n - 1 {
                if del[k - 1] * del[k] > 0.0 {
                    let w1 = 2.0 * h[k] + h[k - 1];
                    let w2 = h[k] + 2.0 * h[k - 1];
                    d[k] = (w1 + w2) / (w1 / del[k - 1] + w2 / del[k]);
                }
            }
            let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
                let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
                if s * d0 <= 0.0 {
                    0.0
                } else if d0 * d1 <= 0.0 && s.abs() > 3.0 * d0.abs() {
                    3.0 * d0
                } else {
                    s
                }
            };
            d[0] = end(h[0], h[1], del[0], del[1]);
            d[n - 1] = end(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
        }
        let inv_mean_step = (n - 1) as f64 / (x[n - 1] - x[0]);
        Ok(Self { x, y, d, inv_mean_step })
    }

    /// Value and derivative at `t`, clamped to the node range.
    pub fn eval_with_slope(&self, t: f64) -> (f64, f64) {
        let n = self.x.len();
        let t = t.clamp(self.x[0], self.x[n - 1]);
        let k = self.interval(t);
        let h = self.x[k + 1] - self.x[k];
        let s = (t - self.x[k]) / h;
        let (y0, y1, d0, d1) = (self.y[k], self.y[k + 1], self.d[k] * h, self.d[k + 1] * h);
        let s2 = s * s;
        let s3 = s2 * s;
        let v =
            (2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (s3 - 2.0 * s2 + s) * d0 + (-2.0 * s3 + 3.0 * s2) * y1 + (s3 - s2) * d1;
        let dv = ((6.0 * s2 - 6.0 * s) * y0
            + (3.0 * s2 - 4.0 * s + 1.0) * d0
            + (-6.0 * s2 + 6.0 * s) * y1
            + (3.0 * s2 - 2.0 * s) * d1)
            / h;
        (v, dv)
    }

    /// The interval k with x_k <= t < x_{k+1} of a `t` within the nodes (k = n − 2 at the last node).
    fn interval(&self, t: f64) -> usize {
        let n = self.x.len();
        let mut k = (((t - self.x[0]) * self.inv_mean_step) as usize).min(n - 2);
        while k > 0 && self.x[k] > t {
            k -= 1;
        }
        while k + 2 < n && self.x[k + 1] <= t {
            k += 1;
        }
        k
    }

    /// Value at `t` (clamped to the node range).
    pub fn eval(&self, t: f64) -> f64 {
        self.eval_with_slope(t).0
    }

    /// First and last abscissa.
    pub fn range(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }
}

/// One tabulated factor with its extensions.
#[derive(Debug, Clone, PartialEq)]
struct Column {
    p: Pchip,
    /// smooth-surface limit (1 or 0)
    limit: f64,
    /// decay length of the upper tail
    tail: f64,
    /// whether below the table the factor goes to 0 at the percolation node (else held constant)
    to_zero: bool,
    /// the interpolant at the first and the last node (the extensions start from them: most of a ring
    /// face's gap lies above the table, so they are read on every film solve)
    at_lo: f64,
    at_hi: f64,
}

impl Column {
    fn new(h: &[f64], v: Vec<f64>, limit: f64, percolation: Option<f64>) -> Result<Self, FlowFactorError> {
        let (mut x, mut y) = (h.to_vec(), v);
        let mut to_zero = false;
        if let Some(hc) = percolation {
            // prepend the percolation node (max(H_c, 0), 0) when the table ends above it with φ > 0
            let hc = hc.max(0.0);
            if y[0] > 0.0 && hc < x[0] {
                x.insert(0, hc);
                y.insert(0, 0.0);
            }
            to_zero = true;
        }
        let p = Pchip::new(x, y)?;
        let (_, hi) = p.range();
        let (v, dv) = p.eval_with_slope(hi);
        // tail L + (v − L) e^{−(H−H_max)/ℓ}, ℓ matching the end slope when it points towards the limit
        let tail = if (v - limit) * dv < 0.0 {
            (-(v - limit) / dv).clamp(0.05 * hi, 10.0 * hi)
        } else {
            hi
        };
        let (lo, _) = p.range();
        let at_lo = p.eval(lo);
        Ok(Self {
            p,
            limit,
            tail,
            to_zero,
            at_lo,
            at_hi: v,
        })
    }

    fn eval(&self, h: f64) -> f64 {
        let (lo, hi) = self.p.range();
        if h > hi {
            self.limit + (self.at_hi - self.limit) * (-(h - hi) / self.tail).exp()
        } else if h < lo {
            if self.to_zero {
                0.0
            } else {
                self.at_lo
            }
        } else {
            self.p.eval(h)
        }
    }
}

/// Flow factors tabulated against H = h/σ (from [`super::compute_flow_factors`]) and interpolated by
/// [`Pchip`] (monotone in H). Extensions: above the table every factor approaches its smooth-surface
/// limit (1 for φ_x, φ_y, φ_f, φ_fp; 0 for φ_s, φ_fs) as L + (φ_max − L) e^{−(H − H_max)/ℓ}, ℓ chosen so
/// the slope is continuous when the table's end slope points towards the limit (else ℓ = H_max);
/// below the table φ_x and φ_y continue through the node (max(H_c, 0), 0) at the percolation threshold
/// H_c of their direction and are 0 below it; the other factors are held at their first tabulated value.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowFactorTable {
    cols: [Column; 6],
    /// percolation thresholds (x, y) the table was built with
    percolation: (f64, f64),
}

impl FlowFactorTable {
    /// Table from explicit columns: H ascending (≥ 2 levels), and the six factors at those H; `percolation`
    /// = (H_c,x, H_c,y).
    ///
    /// # Errors
    /// [`FlowFactorError::BadArgument`] for too few, unsorted or non-finite entries.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        h: &[f64],
        phi_x: Vec<f64>,
        phi_y: Vec<f64>,
        phi_s: Vec<f64>,
        phi_f: Vec<f64>,
        phi_fs: Vec<f64>,
        phi_fp: Vec<f64>,
        percolation: (f64, f64),
    ) -> Result<Self, FlowFactorError> {
        Ok(Self {
            cols: [
                Column::new(h, phi_x, 1.0, Some(percolation.0))?,
                Column::new(h, phi_y, 1.0, Some(percolation.1))?,
                Column::new(h, phi_s, 0.0, None)?,
                Column::new(h, phi_f, 1.0, None)?,
                Column::new(h, phi_fs, 0.0, None)?,
                Column::new(h, phi_fp, 1.0, None)?,
            ],
            percolation,
        })
    }

    /// Table of a numerical result (sliding along x: φ_s = φ_s,x, φ_fs = φ_fs,x, φ_fp = φ_fp,x).
    ///
    /// # Errors
    /// [`FlowFactorError::BadArgument`] when the result has fewer than 2 levels.
    pub fn from_numeric(r: &NumericFlowFactors) -> Result<Self, FlowFactorError> {
        let h: Vec<f64> = r.levels.iter().map(|l| l.h_over_sigma).collect();
        let col = |f: fn(&super::FlowFactorLevel) -> f64| r.levels.iter().map(f).collect::<Vec<f64>>();
        Self::new(
            &h,
            col(|l| l.phi_x),
            col(|l| l.phi_y),
            col(|l| l.phi_s_x),
            col(|l| l.phi_f),
            col(|l| l.phi_fs_x),
            col(|l| l.phi_fp_x),
            (r.percolation_x, r.percolation_y),
        )
    }

    /// The percolation thresholds (H_c,x, H_c,y) used for the lower extension.
    pub fn percolation(&self) -> (f64, f64) {
        self.percolation
    }
}

impl FlowFactors for FlowFactorTable {
    fn phi_x(&self, h: f64) -> f64 {
        self.cols[0].eval(h)
    }
    fn phi_y(&self, h: f64) -> f64 {
        self.cols[1].eval(h)
    }
    fn phi_s(&self, h: f64) -> f64 {
        self.cols[2].eval(h)
    }
    fn phi_f(&self, h: f64) -> f64 {
        self.cols[3].eval(h)
    }
    fn phi_fs(&self, h: f64) -> f64 {
        self.cols[4].eval(h)
    }
    fn phi_fp(&self, h: f64) -> f64 {
        self.cols[5].eval(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guessed-and-stepped interval search equals a bisection (largest k with x_k <= t, at most n − 2)
    /// on uniform, nearly uniform and badly non-uniform nodes, at the nodes themselves, between them and at
    /// the ends.
    #[test]
    fn interval_search_matches_bisection() {
        let grids: [Vec<f64>; 4] = [
            (0..15).map(|k| 0.5 + k as f64 * 5.5 / 14.0).collect(),
            vec![0.0, 0.5, 0.8929, 1.2857, 1.6786, 2.0714, 6.0],
            vec![0.0, 0.01, 0.5, 0.51, 3.0, 10.0],
            vec![1.0, 2.0],
        ];
        for x in grids {
            let n = x.len();
            let y: Vec<f64> = x.iter().map(|v| v * v).collect();
            let p = Pchip::new(x.clone(), y).unwrap();
            let mut ts: Vec<f64> = x.clone();
            ts.extend(
                x.windows(2)
                    .flat_map(|w| [0.5 * (w[0] + w[1]), w[0] + 1e-12, w[1] - 1e-12]),
            );
            for t in ts {
                let t = t.clamp(x[0], x[n - 1]);
                let expect = x.partition_point(|&v| v <= t).saturating_sub(1).min(n - 2);
                assert_eq!(p.interval(t), expect, "t = {t} on {x:?}");
            }
        }
    }
}
