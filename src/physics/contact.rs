//! The asperity-contact interface (thesis 2.16–2.17): nominal contact pressure and real contact area ratio
//! as functions of the mean-plane separation.

/// An asperity contact curve. `h` is the mean-plane separation in metres (≥ 0 not required: a curve must
/// define an extension below its table, documented by the implementation).
pub trait ContactCurve: Send + Sync {
    /// Nominal asperity contact pressure p_c(h), Pa (load per nominal area). Non-increasing in h.
    fn pressure(&self, h: f64) -> f64;
    /// Real contact area ratio A_c/A(h), in [0, 1]. Non-increasing in h.
    fn area_ratio(&self, h: f64) -> f64;
    /// dp_c/dh, Pa/m (≤ 0), for Newton iterations. Default: central difference over 1 nm.
    fn pressure_slope(&self, h: f64) -> f64 {
        let d = 1e-9;
        (self.pressure(h + d) - self.pressure(h - d)) / (2.0 * d)
    }
}

/// No contact at all (ideally smooth surfaces): zero pressure and area.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoContact;

impl ContactCurve for NoContact {
    fn pressure(&self, _: f64) -> f64 {
        0.0
    }
    fn area_ratio(&self, _: f64) -> f64 {
        0.0
    }
    fn pressure_slope(&self, _: f64) -> f64 {
        0.0
    }
}

/// A contact curve whose composite roughness σ is scaled by `scale` (s): p_c(h) = p_inner(h / s),
/// dp_c/dh = p_inner'(h / s) / s, A_c/A(h) = (A_c/A)_inner(h / s). Exact for a curve that depends on h
/// only through h/σ at fixed dimensionless summit statistics (Greenwood–Tripp with ηβσ and σ/β held: thesis
/// 2.16–2.17); for a measured or elastic-plastic curve a stand-in for a rougher or smoother surface.
pub struct ScaledContact<'a> {
    inner: &'a dyn ContactCurve,
    scale: f64,
}

impl<'a> ScaledContact<'a> {
    /// `inner` with its roughness scaled by `scale` (> 0, dimensionless).
    pub fn new(inner: &'a dyn ContactCurve, scale: f64) -> Self {
        ScaledContact { inner, scale }
    }
}

impl ContactCurve for ScaledContact<'_> {
    fn pressure(&self, h: f64) -> f64 {
        self.inner.pressure(h / self.scale)
    }
    fn area_ratio(&self, h: f64) -> f64 {
        self.inner.area_ratio(h / self.scale)
    }
    fn pressure_slope(&self, h: f64) -> f64 {
        self.inner.pressure_slope(h / self.scale) / self.scale
    }
}

/// A contact curve tabulated once for fast evaluation in the film solver's Newton loop: ln p_c(h) by cubic
/// Hermite interpolation on h in [-6 sigma, 40 sigma] with step sigma/64, nodes from the curve's own pressure
/// and slope (d ln p/dh = p'/p). Pressure and slope are the interpolant's (consistent for Newton).
/// Interpolation error of ln p is h^4/384 max|(ln p)''''| ~ 1e-10 for a Gaussian-tail curve such as
/// Greenwood–Tripp, i.e. ~1e-10 relative in p; outside the table, where the curve is not positive, or
/// for a curve with kinks (check the error yourself), use the inner curve directly. Area ratio: the
/// inner curve's.
pub struct CachedContact<'a> {
    inner: &'a dyn ContactCurve,
    h0: f64,
    inv_dh: f64,
    dh: f64,
    y: Vec<f64>,
    dy: Vec<f64>,
}

impl<'a> CachedContact<'a> {
    /// Tabulate `inner` for roughness `sigma` (m). With sigma <= 0 (or not finite) nothing is tabulated and
    /// every call goes to `inner`. The table ends before the first node where p <= 0 or p' >= 0.
    pub fn new(inner: &'a dyn ContactCurve, sigma: f64) -> Self {
        let mut c = CachedContact {
            inner,
            h0: 0.0,
            inv_dh: 0.0,
            dh: 0.0,
            y: Vec::new(),
            dy: Vec::new(),
        };
        if !(sigma.is_finite() && sigma > 0.0) {
            return c;
        }
        c.dh = sigma / 64.0;
        c.inv_dh = 1.0 / c.dh;
        c.h0 = -6.0 * sigma;
        for k in 0..=(46 * 64) {
            let h = c.h0 + k as f64 * c.dh;
            let (p, dp) = (inner.pressure(h), inner.pressure_slope(h));
            if !(p > 0.0 && p.is_finite() && dp < 0.0 && dp.is_finite()) {
                break;
            }
            c.y.push(p.ln());
            c.dy.push(dp / p);
        }
        c
    }

    /// ln p and d ln p/dh of the interpolant, or None outside the table.
    #[inline]
    fn eval(&self, h: f64) -> Option<(f64, f64)> {
        let s = (h - self.h0) * self.inv_dh;
        // also rejects NaN and huge s before the cast (an infinite gap saturates `as usize`)
        if !(s >= 0.0 && s < (self.y.len() as f64 - 1.0)) {
            return None;
        }
        let k = s as usize;
        if k + 1 >= self.y.len() {
            return None;
        }
        let t = s - k as f64;
        let (y0, y1, m0, m1) = (self.y[k], self.y[k + 1], self.dy[k] * self.dh, self.dy[k + 1] * self.dh);
        let (t2, t3) = (t * t, t * t * t);
        let y =
            (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * m0 + (3.0 * t2 - 2.0 * t3) * y1 + (t3 - t2) * m1;
        let dy = ((6.0 * t2 - 6.0 * t) * (y0 - y1) + (3.0 * t2 - 4.0 * t + 1.0) * m0 + (3.0 * t2 - 2.0 * t) * m1)
            * self.inv_dh;
        Some((y, dy))
    }
}

impl ContactCurve for CachedContact<'_> {
    fn pressure(&self, h: f64) -> f64 {
        match self.eval(h) {
            Some((y, _)) => y.exp(),
            None => self.inner.pressure(h),
        }
    }
    fn area_ratio(&self, h: f64) -> f64 {
        self.inner.area_ratio(h)
    }
    fn pressure_slope(&self, h: f64) -> f64 {
        match self.eval(h) {
            Some((y, dy)) => y.exp() * dy,
            None => self.inner.pressure_slope(h),
        }
    }
}
