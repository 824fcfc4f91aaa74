//! Areal material ratio curve; ISO 13565-2 Sk family, ISO 13565-3 Spq/Svq/Smq; Smr(c), Smc(mr), Sxp, Vmp, Vmc,
//! Vvc, Vvv.
//!
//! The curve is built from **all** valid heights sorted (no level sampling): point i of N (descending height)
//! sits at material ratio mr_i = (i + ½)/N, and the curve is linear between points. Areas and volumes are exact
//! sums over the points (the material above a level c is Σ max(z - c, 0)/N), so dense tails are honoured; a
//! peer that sampled the curve sparsely got Spk 9× wrong. Heights are taken about the mean of the valid points.
//! Material ratios are fractions in [0, 1] in this module (×100 for the ISO percentages).
use crate::surface::{HeightMap, SurfaceError};

/// The areal material ratio (Abbott–Firestone) curve of one height map (ISO 25178-2:2012 §3.3.3, §4.5).
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialRatioCurve {
    /// Valid heights about their mean, descending, m.
    z: Vec<f64>,
    /// prefix[k] = Σ_{i<k} z[i], m (for O(log N) volumes).
    prefix: Vec<f64>,
}

impl MaterialRatioCurve {
    /// Curve of the valid heights of `map`, about their mean.
    ///
    /// # Errors
    /// [`SurfaceError::TooFewPoints`] with fewer than 2 valid points.
    pub fn new(map: &HeightMap) -> Result<Self, SurfaceError> {
        Self::from_heights(map.heights().iter().copied().filter(|z| z.is_finite()).collect())
    }

    /// Curve of a set of heights (m, any order, non-finite values dropped), about their mean.
    ///
    /// # Errors
    /// [`SurfaceError::TooFewPoints`] with fewer than 2 finite heights.
    pub fn from_heights(mut z: Vec<f64>) -> Result<Self, SurfaceError> {
        z.retain(|v| v.is_finite());
        if z.len() < 2 {
            return Err(SurfaceError::TooFewPoints {
                what: "material ratio curve",
                needed: 2,
                have: z.len(),
            });
        }
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        sort_f64_desc(&mut z);
        let mut prefix = Vec::with_capacity(z.len() + 1);
        let mut acc = 0.0;
        prefix.push(0.0);
        for v in z.iter_mut() {
            *v -= mean;
            acc += *v;
            prefix.push(acc);
        }
        Ok(Self { z, prefix })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.z.len()
    }

    /// Always false (a curve has at least 2 points); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }

    /// The heights about the mean, descending, m.
    pub fn heights_desc(&self) -> &[f64] {
        &self.z
    }

    /// Smc(mr): the height c (m, about the mean) at which the material ratio is `mr` (fraction; clamped to
    /// [0, 1]); ISO 25178-2 §4.5.2 inverse areal material ratio.
    pub fn height_at(&self, mr: f64) -> f64 {
        let n = self.z.len();
        let u = mr.clamp(0.0, 1.0) * n as f64 - 0.5;
        if u <= 0.0 {
            return self.z[0];
        }
        if u >= (n - 1) as f64 {
            return self.z[n - 1];
        }
        let k = u.floor() as usize;
        let t = u - k as f64;
        self.z[k] + t * (self.z[k + 1] - self.z[k])
    }

    /// Smr(c): material ratio (fraction) at height `c` (m, about the mean); ISO 25178-2 §4.5.1. 0 above the
    /// highest point, 1 below the lowest, the inverse of [`Self::height_at`] in between.
    pub fn ratio_at(&self, c: f64) -> f64 {
        let n = self.z.len();
        if c >= self.z[0] {
            return 0.0;
        }
        if c <= self.z[n - 1] {
            return 1.0;
        }
        // k = number of points strictly above c (≥ 1 and ≤ n-1 here).
        let k = self.z.partition_point(|&v| v > c);
        let (hi, lo) = (self.z[k - 1], self.z[k]);
        let u = (k - 1) as f64 + if hi > lo { (hi - c) / (hi - lo) } else { 0.0 };
        ((u + 0.5) / n as f64).clamp(0.0, 1.0)
    }

    /// Material volume above level `c` per unit area, Σ max(z - c, 0)/N (m³/m² = m).
    pub fn material_above(&self, c: f64) -> f64 {
        let k = self.z.partition_point(|&v| v > c);
        (self.prefix[k] - c * k as f64) / self.z.len() as f64
    }

    /// Void volume below level `c` per unit area, Σ max(c - z, 0)/N (m³/m² = m).
    pub fn void_below(&self, c: f64) -> f64 {
        let n = self.z.len();
        let k = self.z.partition_point(|&v| v >= c);
        (c * (n - k) as f64 - (self.prefix[n] - self.prefix[k])) / n as f64
    }

    /// Vm(mr): material volume at material ratio `mr` (ISO 25178-2 §4.5.4), m³/m².
    pub fn vm(&self, mr: f64) -> f64 {
        self.material_above(self.height_at(mr))
    }

    /// Vv(mr): void volume at material ratio `mr` (ISO 25178-2 §4.5.5), m³/m².
    pub fn vv(&self, mr: f64) -> f64 {
        self.void_below(self.height_at(mr))
    }

    /// Volume parameters with the ISO 25178-3 defaults p = 10 %, q = 80 %.
    pub fn volumes(&self) -> VolumeParams {
        let (p, q) = (0.10, 0.80);
        let (vmp, vmq) = (self.vm(p), self.vm(q));
        let (vvp, vvq) = (self.vv(p), self.vv(q));
        VolumeParams {
            vmp,
            vmc: vmq - vmp,
            vvc: vvp - vvq,
            vvv: vvq,
        }
    }

    /// Sxp(p, q) = Smc(p) - Smc(q), m (ISO 25178-2 §4.5.3; ISO 25178-3 defaults p = 2.5 %, q = 50 %).
    pub fn sxp(&self, p: f64, q: f64) -> f64 {
        self.height_at(p) - self.height_at(q)
    }

    /// The ISO 13565-2 Sk family, constructed as in ../shared/reference/surfaces.md steps 1–6:
    /// 1. the curve above; 2. over all windows [a, a + 40 %] (in whole points, a = point index) the secant with
    ///    the least gradient, z(a) - z(a + 40 %); ties (within 1e-12 of the height range, e.g. a sampled
    ///    sinusoid whose first and last windows are mirror images) keep the first window;
    /// 3. the equivalent straight line = least-squares fit of z on mr over the points inside that window;
    /// 4. its values at mr = 0 and 100 % are the core limits, Sk = their difference;
    /// 5. Smr1, Smr2 = material ratios at the limits (0 / 100 % when outside the data);
    /// 6. Spk = 2 A1 / Smr1, Svk = 2 A2 / (1 - Smr2), A1 (A2) the exact area between the curve and the upper
    ///    (lower) limit above (below) it.
    pub fn sk_family(&self) -> SkFamily {
        let n = self.z.len();
        let z = &self.z;
        let w = ((0.4 * n as f64).round() as usize).clamp(1, n - 1);
        let tol = 1e-12 * (z[0] - z[n - 1]).abs();
        let (mut best, mut best_d) = (0usize, f64::INFINITY);
        for a in 0..n - w {
            let d = z[a] - z[a + w];
            if d < best_d - tol {
                best = a;
                best_d = d;
            }
        }
        // Least squares z = c0 + c1·mr over points best..=best+w, mr_i = (i + ½)/N; centred sums for accuracy.
        let m = (w + 1) as f64;
        let xbar = (best as f64 + 0.5 * w as f64 + 0.5) / n as f64;
        let ybar = (self.prefix[best + w + 1] - self.prefix[best]) / m;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (i, &y) in z.iter().enumerate().skip(best).take(w + 1) {
            let dx = (i as f64 + 0.5) / n as f64 - xbar;
            sxy += dx * (y - ybar);
            sxx += dx * dx;
        }
        let slope = sxy / sxx;
        let upper = ybar - slope * xbar;
        let lower = upper + slope;
        let smr1 = self.ratio_at(upper);
        let smr2 = self.ratio_at(lower);
        let a1 = self.material_above(upper);
        let a2 = self.void_below(lower);
        let spk = if smr1 > 0.0 { 2.0 * a1 / smr1 } else { 0.0 };
        let svk = if smr2 < 1.0 { 2.0 * a2 / (1.0 - smr2) } else { 0.0 };
        SkFamily {
            sk: upper - lower,
            spk,
            svk,
            smr1,
            smr2,
            window_start: best as f64 / n as f64,
        }
    }

    /// ISO 13565-3 probability-plot parameters Spq, Svq, Smq.
    ///
    /// The curve is plotted as height against the standard normal deviate x = Φ⁻¹(mr) at M = min(N, 4000)
    /// equally spaced material ratios; deviates beyond ±3 (the outer 0.13 % of each tail, dominated by single
    /// outliers) are dropped. Region choice (ISO 13565-3 leaves it to the user): the points are split at the
    /// break that minimises the total squared residual of two straight lines, the upper (plateau) line over the
    /// points left of the break and the lower (valley) line right of it, each holding at least 10 % of the points.
    /// Spq = -slope of the plateau line, Svq = -slope of the valley line (m per unit deviate; both equal Sq for a
    /// Gaussian surface), Smq = Φ(x) at the intersection of the two lines (fraction; NaN when parallel).
    pub fn probability_family(&self) -> ProbabilityFamily {
        let n = self.z.len();
        let m = n.min(4000);
        let mut xs = Vec::with_capacity(m);
        let mut ys = Vec::with_capacity(m);
        for k in 0..m {
            let mr = (k as f64 + 0.5) / m as f64;
            let x = inverse_normal_cdf(mr);
            if x.abs() <= 3.0 {
                xs.push(x);
                ys.push(self.height_at(mr));
            }
        }
        let nn = xs.len();
        if nn < 10 {
            return ProbabilityFamily {
                spq: f64::NAN,
                svq: f64::NAN,
                smq: f64::NAN,
            };
        }
        // Prefix sums of 1, x, y, x², xy, y² for O(1) segment fits.
        let mut ps = vec![[0.0f64; 5]; nn + 1];
        for i in 0..nn {
            let (x, y) = (xs[i], ys[i]);
            let p = ps[i];
            ps[i + 1] = [p[0] + x, p[1] + y, p[2] + x * x, p[3] + x * y, p[4] + y * y];
        }
        let fit = |a: usize, b: usize| -> (f64, f64, f64) {
            // Least squares y = c0 + c1 x over points a..b: (c0, c1, residual sum of squares).
            let k = (b - a) as f64;
            let s: Vec<f64> = (0..5).map(|t| ps[b][t] - ps[a][t]).collect();
            let sxx = s[2] - s[0] * s[0] / k;
            let sxy = s[3] - s[0] * s[1] / k;
            let syy = s[4] - s[1] * s[1] / k;
            let c1 = sxy / sxx;
            let c0 = (s[1] - c1 * s[0]) / k;
            (c0, c1, (syy - c1 * sxy).max(0.0))
        };
        let minseg = (nn / 10).max(3);
        let (mut best, mut best_r) = (minseg, f64::INFINITY);
        for b in minseg..=nn - minseg {
            let r = fit(0, b).2 + fit(b, nn).2;
            if r < best_r {
                best_r = r;
                best = b;
            }
        }
        let (p0, p1, _) = fit(0, best);
        let (v0, v1, _) = fit(best, nn);
        let smq = if (p1 - v1).abs() > 0.0 {
            normal_cdf((v0 - p0) / (p1 - v1))
        } else {
            f64::NAN
        };
        ProbabilityFamily {
            spq: -p1,
            svq: -v1,
            smq,
        }
    }
}

/// The ISO 13565-2 (areal: ISO 25178-2 §4.5) Sk family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkFamily {
    /// Core height Sk, m.
    pub sk: f64,
    /// Reduced peak height Spk, m.
    pub spk: f64,
    /// Reduced valley depth Svk, m.
    pub svk: f64,
    /// Material ratio at the upper core limit Smr1, fraction.
    pub smr1: f64,
    /// Material ratio at the lower core limit Smr2, fraction.
    pub smr2: f64,
    /// Start of the least-gradient 40 % window, fraction.
    pub window_start: f64,
}

/// The ISO 13565-3 probability-plot parameters (see [`MaterialRatioCurve::probability_family`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbabilityFamily {
    /// Plateau root mean square roughness Spq, m.
    pub spq: f64,
    /// Valley root mean square roughness Svq, m.
    pub svq: f64,
    /// Material ratio at the plateau–valley intersection Smq, fraction.
    pub smq: f64,
}

/// Volume parameters (ISO 25178-2 §4.5.4–4.5.5), m³/m² (= m; 1 ml/m² = 1 µm³/µm² = 1e-6 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeParams {
    /// Peak material volume Vmp = Vm(10 %).
    pub vmp: f64,
    /// Core material volume Vmc = Vm(80 %) - Vm(10 %).
    pub vmc: f64,
    /// Core void volume Vvc = Vv(10 %) - Vv(80 %).
    pub vvc: f64,
    /// Pit void volume Vvv = Vv(80 %).
    pub vvv: f64,
}

/// Standard normal CDF Φ(x) = erfc(−x/√2)/2 (relative error ≲ 1e-15, [`crate::special::erfc`]).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * crate::special::erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Inverse standard normal CDF Φ⁻¹(p) for p in (0, 1), relative error < 1.2e-9 (P. J. Acklam's rational
/// approximation, 2003); ±∞ at 0 and 1.
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.383577518672690e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
}

/// Stable LSD radix sort of u64 keys by their high 32 bits, ascending: three 11-bit digit passes (bits 32..65),
/// passes where every key shares the digit are skipped. Keys equal in the high bits keep their input order, so
/// keys built as `(q << 32) | index` from ascending indices come out fully sorted.
fn radix_sort_high32(keys: &mut Vec<u64>) {
    const BITS: u32 = 11;
    const NB: usize = 1 << BITS;
    let n = keys.len();
    if n < 2 {
        return;
    }
    let shifts: &[u32] = &[32, 43, 54];
    let np = shifts.len();
    let mut hist = vec![0usize; NB * np];
    for &k in keys.iter() {
        for (p, &sh) in shifts.iter().enumerate() {
            hist[p * NB + ((k >> sh) as usize & (NB - 1))] += 1;
        }
    }
    let mut buf = vec![0u64; n];
    for (p, &shift) in shifts.iter().enumerate() {
        let h = &mut hist[p * NB..(p + 1) * NB];
        if h.iter().any(|&c| c == n) {
            continue;
        }
        let mut acc = 0;
        for c in h.iter_mut() {
            let t = *c;
            *c = acc;
            acc += t;
        }
        for &k in keys.iter() {
            let d = (k >> shift) as usize & (NB - 1);
            buf[h[d]] = k;
            h[d] += 1;
        }
        std::mem::swap(keys, &mut buf);
    }
}

/// Sort finite f64 values in descending order, exactly: one counting-sort pass into ~N/32 equal-width height
/// buckets (a monotone map, so bucket order is height order), then a comparison sort inside each bucket, which
/// fits in cache. Two passes over memory instead of a radix sort's four or more; heavy-tailed maps just make
/// the core buckets larger (a comparison sort is the worst case).
pub fn sort_f64_desc(v: &mut [f64]) {
    let n = v.len();
    if n < 2 {
        return;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in v.iter() {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !(hi > lo) || !(hi - lo).is_finite() {
        v.sort_unstable_by(|a, b| b.total_cmp(a));
        return;
    }
    let nb = (n / 32).clamp(16, 1 << 22);
    let scale = nb as f64 / (hi - lo);
    let bucket = |x: f64| (((hi - x) * scale) as usize).min(nb - 1);
    let mut start = vec![0usize; nb + 1];
    for &x in v.iter() {
        start[bucket(x) + 1] += 1;
    }
    for b in 0..nb {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut out = vec![0.0f64; n];
    for &x in v.iter() {
        let b = bucket(x);
        out[fill[b]] = x;
        fill[b] += 1;
    }
    for b in 0..nb {
        let seg = &mut out[start[b]..start[b + 1]];
        if seg.len() > 1 {
            seg.sort_unstable_by(|a, b| b.total_cmp(a));
        }
    }
    v.copy_from_slice(&out);
}

/// Indices of `z` (row-major, NaN allowed: they go last) in descending height order. Heights are quantised to
/// 32 bits over their range for the sort (ties within range/4.3e9 are broken by index), which is far below
/// any pruning threshold of the feature parameters that use it.
///
/// # Panics
/// Never for fewer than 2³² points (u32 indices); larger maps are not supported by the callers.
pub fn argsort_desc(z: &[f64]) -> Vec<u32> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in z.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let scale = if hi > lo {
        (u32::MAX - 1) as f64 / (hi - lo)
    } else {
        0.0
    };
    // Keys in ascending index order: the stable sort on the height bits then breaks ties by index.
    let mut keys: Vec<u64> = z
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            // Descending: high heights get small keys; NaN gets the largest key (sorted last).
            let q = if v.is_finite() {
                ((hi - v) * scale) as u64
            } else {
                u32::MAX as u64
            };
            (q << 32) | i as u64
        })
        .collect();
    radix_sort_high32(&mut keys);
    keys.into_iter().map(|k| (k & 0xffff_ffff) as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// argsort_desc against a comparison sort of (height desc, index asc), with many exact ties and NaN.
    #[test]
    fn argsort_matches_comparison_sort_with_ties() {
        let z: Vec<f64> = (0..50_000)
            .map(|i| {
                if i % 97 == 0 {
                    f64::NAN
                } else {
                    ((i * 7919) % 1013) as f64 * 1e-7 - 3e-5
                }
            })
            .collect();
        let got = argsort_desc(&z);
        let mut want: Vec<u32> = (0..z.len() as u32).collect();
        let key = |i: u32| {
            if z[i as usize].is_finite() {
                -z[i as usize]
            } else {
                f64::INFINITY
            }
        };
        want.sort_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
        assert_eq!(got, want);
    }

    #[test]
    fn radix_sort_matches_comparison_sort() {
        let mut v: Vec<f64> = (0..10007)
            .map(|i| ((i as f64 * 0.7123).sin() * 1e-6) * if i % 3 == 0 { -1e3 } else { 1.0 })
            .collect();
        v.push(0.0);
        v.push(-0.0);
        let mut w = v.clone();
        sort_f64_desc(&mut v);
        w.sort_by(|a, b| b.total_cmp(a));
        for (a, b) in v.iter().zip(&w) {
            assert_eq!(a, b);
        }
    }

    #[test]
    fn inverse_normal_roundtrip() {
        for &p in &[1e-6, 0.01, 0.2, 0.5, 0.77, 0.999] {
            let x = inverse_normal_cdf(p);
            assert!((normal_cdf(x) - p).abs() < 2e-7 * p.max(1e-3), "{p}");
        }
        assert!((inverse_normal_cdf(0.975) - 1.959963984540054).abs() < 1e-8);
    }

    /// Uniform heights on [-1, 1]: the curve is a straight line, so the 40 % window fit is the line itself:
    /// Sk = 2, Spk = Svk = 0, Smr1 = 0, Smr2 = 1; Vm(10 %) = 0.1·0.1 = 0.01 (triangle 0.1 × 0.2 / 2).
    #[test]
    fn uniform_distribution_sk_and_volumes() {
        let n = 100_000;
        let z: Vec<f64> = (0..n).map(|i| 1.0 - 2.0 * (i as f64 + 0.5) / n as f64).collect();
        let c = MaterialRatioCurve::from_heights(z).unwrap();
        let sk = c.sk_family();
        assert!((sk.sk - 2.0).abs() < 1e-9, "{sk:?}");
        assert!(sk.spk.abs() < 1e-6 && sk.svk.abs() < 1e-6);
        assert!((c.vm(0.1) - 0.01).abs() < 1e-6);
        assert!((c.vv(0.8) - 0.04).abs() < 1e-6);
        assert!((c.ratio_at(c.height_at(0.3)) - 0.3).abs() < 1e-12);
    }
}
