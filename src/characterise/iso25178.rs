//! ISO 25178-2 height (Sq, Ssk, Sku, Sp, Sv, Sz, Sa), hybrid (Sdq, Sdr), spatial (Sal, Str, Std) and feature
//! (Spd, Spc, S10z, S5p, S5v) parameters.
//!
//! Conventions shared by every function here:
//! * input heights in metres on the [`HeightMap`] grid (`(ny, nx)`, rows = y, x = j·dx, y = i·dy); results in SI
//!   (m, 1/m, 1/m², dimensionless ratios as fractions, angles in degrees);
//! * mask-aware: non-measured points (NaN) are skipped; a difference, cell or neighbourhood is used only when every
//!   point it needs is measured;
//! * heights are taken about the mean of the valid points (the reference plane of a levelled map).
use crate::surface::filter::big_vec;
use crate::surface::{HeightMap, SurfaceError};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Height parameters (ISO 25178-2:2012 §4.1), metres except the dimensionless Ssk, Sku.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightParams {
    /// Mean of the valid heights, m (the reference for all others).
    pub mean: f64,
    /// Arithmetic mean height Sa = mean |z - mean|, m.
    pub sa: f64,
    /// Root mean square height Sq, m (population normalisation 1/N, as ISO and both peers).
    pub sq: f64,
    /// Skewness Ssk = mean((z - mean)³) / Sq³.
    pub ssk: f64,
    /// Kurtosis Sku = mean((z - mean)⁴) / Sq⁴ (3 for a Gaussian surface).
    pub sku: f64,
    /// Maximum peak height Sp = max z - mean, m.
    pub sp: f64,
    /// Maximum pit depth Sv = mean - min z, m (positive).
    pub sv: f64,
    /// Maximum height Sz = Sp + Sv, m.
    pub sz: f64,
}

/// Height parameters of the valid points, about their mean (ISO 25178-2:2012 §4.1.1–4.1.7).
///
/// # Errors
/// [`SurfaceError::TooFewPoints`] with no valid point.
pub fn height_parameters(map: &HeightMap) -> Result<HeightParams, SurfaceError> {
    // Two passes over memory (sum, then central moments), each split into chunks run in parallel and
    // vectorised over LANES independent accumulators; chunked (pairwise-like) summation is also more accurate
    // than one running sum. Order does not matter, so the memory order of the array is used as it is.
    let z = map.heights();
    let owned;
    let zs: &[f64] = match z.as_slice_memory_order() {
        Some(s) => s,
        None => {
            owned = z.iter().copied().collect::<Vec<f64>>();
            &owned
        }
    };
    let complete = map.is_complete();
    let (sum, n) = zs
        .par_chunks(CHUNK)
        .map(|c| {
            if complete {
                (sum_lanes(c), c.len())
            } else {
                sum_count(c)
            }
        })
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if n == 0 {
        return Err(SurfaceError::TooFewPoints {
            what: "height parameters",
            needed: 1,
            have: 0,
        });
    }
    let mean = sum / n as f64;
    let m = zs
        .par_chunks(CHUNK)
        .map(|c| {
            if complete {
                with_avx2(|| central_moments::<false>(c, mean))
            } else {
                with_avx2(|| central_moments::<true>(c, mean))
            }
        })
        .reduce(
            || [0.0, 0.0, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY],
            |a, b| {
                [
                    a[0] + b[0],
                    a[1] + b[1],
                    a[2] + b[2],
                    a[3] + b[3],
                    a[4].min(b[4]),
                    a[5].max(b[5]),
                ]
            },
        );
    let [s1, s2, s3, s4, lo, hi] = m;
    let nf = n as f64;
    let sq = (s2 / nf).sqrt();
    Ok(HeightParams {
        mean,
        sa: s1 / nf,
        sq,
        ssk: s3 / nf / (sq * sq * sq),
        sku: s4 / nf / (sq * sq * sq * sq),
        sp: hi - mean,
        sv: mean - lo,
        sz: hi - lo,
    })
}

/// Points per parallel work item of the streaming kernels (fits L2 together with its accumulators).
const CHUNK: usize = 1 << 16;
/// Independent accumulators per kernel: lets the compiler keep a SIMD register of partial sums.
const LANES: usize = 4;

/// Sum and count of the finite values of `c`.
/// Σ c over LANES independent accumulators (a single running sum is bound by the add latency).
fn sum_lanes(c: &[f64]) -> f64 {
    let mut s = [0.0f64; LANES];
    let mut it = c.chunks_exact(LANES);
    for b in &mut it {
        for l in 0..LANES {
            s[l] += b[l];
        }
    }
    s.iter().sum::<f64>() + it.remainder().iter().sum::<f64>()
}

fn sum_count(c: &[f64]) -> (f64, usize) {
    let mut s = [0.0f64; LANES];
    let mut k = [0usize; LANES];
    let mut it = c.chunks_exact(LANES);
    for b in &mut it {
        for l in 0..LANES {
            let ok = b[l].is_finite();
            s[l] += if ok { b[l] } else { 0.0 };
            k[l] += ok as usize;
        }
    }
    let (mut st, mut kt) = (s.iter().sum::<f64>(), k.iter().sum::<usize>());
    for &v in it.remainder() {
        if v.is_finite() {
            st += v;
            kt += 1;
        }
    }
    (st, kt)
}

/// Σ|d|, Σd², Σd³, Σd⁴ (d = z - mean) and min, max of the finite values of `c` (of all values when not
/// `MASKED`: the caller knows they are all finite, and the loop has no selects).
#[inline(always)]
fn central_moments<const MASKED: bool>(c: &[f64], mean: f64) -> [f64; 6] {
    let (mut s1, mut s2, mut s3, mut s4) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
    let (mut lo, mut hi) = ([f64::INFINITY; LANES], [f64::NEG_INFINITY; LANES]);
    let mut it = c.chunks_exact(LANES);
    for b in &mut it {
        for l in 0..LANES {
            let v = b[l];
            let ok = !MASKED || v.is_finite();
            let d = if ok { v - mean } else { 0.0 };
            let d2 = d * d;
            s1[l] += d.abs();
            s2[l] += d2;
            s3[l] += d2 * d;
            s4[l] += d2 * d2;
            // Plain comparisons (not f64::min/max, whose NaN rules cost extra instructions per lane).
            let (vl, vh) = if ok { (v, v) } else { (f64::INFINITY, f64::NEG_INFINITY) };
            lo[l] = if vl < lo[l] { vl } else { lo[l] };
            hi[l] = if vh > hi[l] { vh } else { hi[l] };
        }
    }
    let mut r = [
        s1.iter().sum::<f64>(),
        s2.iter().sum::<f64>(),
        s3.iter().sum::<f64>(),
        s4.iter().sum::<f64>(),
        lo.iter().copied().fold(f64::INFINITY, f64::min),
        hi.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    ];
    for &v in it.remainder() {
        if v.is_finite() {
            let d = v - mean;
            let d2 = d * d;
            r[0] += d.abs();
            r[1] += d2;
            r[2] += d2 * d;
            r[3] += d2 * d2;
            r[4] = r[4].min(v);
            r[5] = r[5].max(v);
        }
    }
    r
}

/// Hybrid parameters (ISO 25178-2:2012 §4.3): root mean square gradient and developed area ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridParams {
    /// Root mean square gradient Sdq (dimensionless, m/m).
    pub sdq: f64,
    /// Developed interfacial area ratio Sdr as a fraction (×100 for the ISO percentage).
    pub sdr: f64,
}

/// Sdq and Sdr in one pass.
///
/// * Sdq stencil (surfalize's): forward differences, each direction averaged over its own valid pairs,
///   Sdq = sqrt(mean((Δz/dx)²) over the row pairs + mean((Δz/dy)²) over the column pairs) (ISO 25178-2 §4.3.1).
///   SurfaceTopography instead trims both to the (nx-1)(ny-1) common cells; the two differ by ~1e-4 relative.
/// * Sdr: each grid cell whose four corners are measured is split into two triangles along either diagonal and
///   the two triangulations are averaged (= half the sum of the four corner triangles, as surfalize);
///   Sdr = (developed area / projected area of those cells) - 1 (ISO 25178-2 §4.3.2).
///
/// # Errors
/// [`SurfaceError::TooFewPoints`] when no valid difference exists in either direction.
pub fn hybrid_parameters(map: &HeightMap) -> Result<HybridParams, SurfaceError> {
    let zstd = map.heights().as_standard_layout();
    let z = zstd.as_slice().expect("standard layout after as_standard_layout");
    let (ny, nx) = map.heights().dim();
    let (dx, dy) = (map.dx(), map.dy());
    let complete = map.is_complete();
    // One fused pass: row i contributes its x differences and the y differences and cells to row i + 1.
    let acc = (0..ny)
        .into_par_iter()
        .with_min_len(16)
        .map_init(
            || vec![0.0f64; nx],
            |buf, i| {
                let a = &z[i * nx..(i + 1) * nx];
                let c = (i + 1 < ny).then(|| &z[(i + 1) * nx..(i + 2) * nx]);
                if complete {
                    hybrid_row_complete(a, c, dx, dy, buf)
                } else {
                    hybrid_row_masked(a, c, dx, dy)
                }
            },
        )
        .reduce(HybridAcc::default, HybridAcc::add);
    if acc.nxp + acc.nyp == 0 {
        return Err(SurfaceError::TooFewPoints {
            what: "Sdq",
            needed: 2,
            have: map.n_valid(),
        });
    }
    let mx = if acc.nxp > 0 { acc.gx2 / acc.nxp as f64 } else { 0.0 };
    let my = if acc.nyp > 0 { acc.gy2 / acc.nyp as f64 } else { 0.0 };
    let sdr = if acc.ncell > 0 {
        acc.area / acc.ncell as f64
    } else {
        f64::NAN
    };
    Ok(HybridParams {
        sdq: (mx + my).sqrt(),
        sdr,
    })
}

/// Partial sums of [`hybrid_parameters`]: Σ(Δz/dx)², pairs, Σ(Δz/dy)², pairs, Σ cell area excess, cells.
#[derive(Default, Clone, Copy)]
struct HybridAcc {
    gx2: f64,
    nxp: usize,
    gy2: f64,
    nyp: usize,
    area: f64,
    ncell: usize,
}

impl HybridAcc {
    fn add(self, o: Self) -> Self {
        Self {
            gx2: self.gx2 + o.gx2,
            nxp: self.nxp + o.nxp,
            gy2: self.gy2 + o.gy2,
            nyp: self.nyp + o.nyp,
            area: self.area + o.area,
            ncell: self.ncell + o.ncell,
        }
    }
}

/// Area excess of one cell over the flat cell (corners a b / c d = (i,j) (i,j+1) / (i+1,j) (i+1,j+1)), in units
/// of the flat cell: half the sum of the four corner triangles' excesses.
#[inline(always)]
fn cell_excess(a: f64, b: f64, c: f64, d: f64, dx: f64, dy: f64, inv_cz: f64) -> f64 {
    // Corner triangles: normal of (dx, 0, dzx) × (0, dy, dzy) = (-dy dzx, -dx dzy, dx dy).
    let xb = (dy * (b - a)) * (dy * (b - a));
    let xt = (dy * (d - c)) * (dy * (d - c));
    let yl = (dx * (c - a)) * (dx * (c - a));
    let yr = (dx * (d - b)) * (dx * (d - b));
    // Excess over the flat cell, sqrt(1+u) - 1 = u / (sqrt(1+u) + 1): no cancellation on nearly flat
    // surfaces, where Sdr ~ 1e-6 would otherwise lose digits.
    let ex = |u: f64| u / ((1.0 + u).sqrt() + 1.0);
    0.25 * (ex((xb + yl) * inv_cz) + ex((xb + yr) * inv_cz) + ex((xt + yr) * inv_cz) + ex((xt + yl) * inv_cz))
}

/// [`HybridAcc`] of row `a` (and the cells between it and the next row `c`) on a fully measured map: no
/// branches and no reductions inside the loops, so they vectorise; `buf` (length ≥ nx) holds the cell terms.
fn hybrid_row_complete(a: &[f64], c: Option<&[f64]>, dx: f64, dy: f64, buf: &mut [f64]) -> HybridAcc {
    with_avx2(
        #[inline(always)]
        || {
            let nx = a.len();
            let inv_cz = 1.0 / ((dx * dy) * (dx * dy));
            let mut r = HybridAcc {
                gx2: sum_sq_diff(&a[..nx - 1], &a[1..]) / (dx * dx),
                nxp: nx - 1,
                ..HybridAcc::default()
            };
            if let Some(c) = c {
                r.gy2 = sum_sq_diff(a, c) / (dy * dy);
                r.nyp = nx;
                let n = nx - 1;
                let cells = buf[..n]
                    .iter_mut()
                    .zip(a[..n].iter().zip(&a[1..]))
                    .zip(c[..n].iter().zip(&c[1..]));
                for ((o, (&p, &q)), (&u, &v)) in cells {
                    *o = cell_excess(p, q, u, v, dx, dy, inv_cz);
                }
                r.area = lane_sum(&buf[..n]);
                r.ncell = n;
            }
            r
        },
    )
}

/// Σ (q_k - p_k)² over two equally long slices, in independent lanes (vectorises).
#[inline(always)]
fn sum_sq_diff(p: &[f64], q: &[f64]) -> f64 {
    let mut s = [0.0f64; LANES];
    let (pc, qc) = (p.chunks_exact(LANES), q.chunks_exact(LANES));
    let (pr, qr) = (pc.remainder(), qc.remainder());
    for (x, y) in pc.zip(qc) {
        for l in 0..LANES {
            let d = y[l] - x[l];
            s[l] += d * d;
        }
    }
    let mut t = s.iter().sum::<f64>();
    for (x, y) in pr.iter().zip(qr) {
        t += (y - x) * (y - x);
    }
    t
}

/// Σ v in independent lanes (vectorises).
#[inline(always)]
fn lane_sum(v: &[f64]) -> f64 {
    let mut s = [0.0f64; LANES];
    let it = v.chunks_exact(LANES);
    let rem = it.remainder();
    for x in it {
        for l in 0..LANES {
            s[l] += x[l];
        }
    }
    s.iter().sum::<f64>() + rem.iter().sum::<f64>()
}

/// Run `f` in a function compiled for AVX2 when the CPU has it (std caches the runtime check), else as built
/// for the baseline target: the streaming kernels are inlined into it and use 4-wide vectors.
#[inline(always)]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the only requirement for calling `avx2` is a CPU with AVX2, checked on the line above.
            return unsafe { avx2(f) };
        }
    }
    f()
}

/// [`HybridAcc`] of row `a` and the cells to row `c`, skipping every difference or cell with a NaN point.
fn hybrid_row_masked(a: &[f64], c: Option<&[f64]>, dx: f64, dy: f64) -> HybridAcc {
    let nx = a.len();
    let inv_cz = 1.0 / ((dx * dy) * (dx * dy));
    let mut r = HybridAcc::default();
    for j in 0..nx {
        let p = a[j];
        if !p.is_finite() {
            continue;
        }
        if j + 1 < nx && a[j + 1].is_finite() {
            let g = (a[j + 1] - p) / dx;
            r.gx2 += g * g;
            r.nxp += 1;
        }
        if let Some(c) = c {
            let q = c[j];
            if q.is_finite() {
                let g = (q - p) / dy;
                r.gy2 += g * g;
                r.nyp += 1;
                if j + 1 < nx && a[j + 1].is_finite() && c[j + 1].is_finite() {
                    r.area += cell_excess(p, a[j + 1], q, c[j + 1], dx, dy, inv_cz);
                    r.ncell += 1;
                }
            }
        }
    }
    r
}

/// Spatial parameters (ISO 25178-2:2012 §4.2) from the autocorrelation function and the angular spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialParams {
    /// Autocorrelation length Sal, m: shortest lag at which the ACF falls to the threshold s.
    pub sal: f64,
    /// Texture aspect ratio Str = shortest / longest decay length; NaN when the region where ACF > s touches the
    /// border of the lag domain (the slowest decay is then not contained in the field, so Str is undetermined).
    pub str_ratio: f64,
    /// Texture direction Std, degrees in [0, 180): direction of the lay (the grooves), counter-clockwise from +x
    /// towards +y (y = row index direction); perpendicular to the maximum of the angular amplitude spectrum.
    pub std_deg: f64,
}

/// Sal, Str (threshold `s`, ISO default 0.2) and Std.
///
/// ACF: linear (non-circular) autocorrelation of the mean-removed heights by a zero-padded FFT, each lag divided
/// by the number of overlapping valid point pairs (the unbiased estimator, as surfalize; mask-aware through the
/// autocorrelation of the mask), then normalised to 1 at zero lag. The decay region is the 4-connected region
/// around zero lag where ACF > s; along the ray from zero lag to every pixel just outside it the first crossing
/// of s is located by bilinear interpolation; Sal = the shortest of these decay lengths, Str = shortest/longest.
/// Std: amplitude |F| of the DFT of the (unpadded) mean-removed heights, summed in 0.5° bins of direction
/// (ISO 25178-2 §4.2.3, angular amplitude density); Std = angle of the maximum + 90° (the lay is
/// perpendicular to the wave vector), mod 180.
///
/// # Errors
/// [`SurfaceError::TooFewPoints`] for fewer than 2×2 points or fewer than 4 valid ones;
/// [`SurfaceError::BadArgument`] for `s` outside (0, 1).
pub fn spatial_parameters(map: &HeightMap, s: f64) -> Result<SpatialParams, SurfaceError> {
    if !(s > 0.0 && s < 1.0) {
        return Err(SurfaceError::BadArgument {
            what: "Sal/Str threshold s",
            detail: format!("{s}: must lie in (0, 1)"),
        });
    }
    let (ny, nx) = map.heights().dim();
    let nv = map.n_valid();
    if ny < 2 || nx < 2 || nv < 4 {
        return Err(SurfaceError::TooFewPoints {
            what: "Sal/Str",
            needed: 4,
            have: nv,
        });
    }
    let mean = map.heights().iter().filter(|z| z.is_finite()).sum::<f64>() / nv as f64;
    let f: Vec<f64> = map
        .heights()
        .iter()
        .map(|&z| if z.is_finite() { z - mean } else { 0.0 })
        .collect();
    let mut planner = FftPlanner::<f64>::new();
    // Std from the DFT of the data itself (no padding).
    let std_deg = texture_direction(
        &half_spectrum(&f, ny, nx, ny, nx, &mut planner),
        ny,
        nx,
        map.dx(),
        map.dy(),
    );
    let mask: Option<Vec<f64>> =
        (!map.is_complete()).then(|| map.valid().iter().map(|&v| if v { 1.0 } else { 0.0 }).collect());
    // Lags cropped to a quarter of the field first; when the decay region reaches the crop border, again with
    // every lag. Same result: the region, its rays and the border test only read lags inside the array they
    // are given. Lags up to r need a padding to n + r only (the circular correlation of the padded arrays is
    // the linear one for |τ| ≤ m − n), so the cropped pass transforms (n + n/4)² instead of (2n)² points.
    let (mut ry, mut rx) = (
        (ny - 1).min(((ny - 1) / 4).max(32)),
        (nx - 1).min(((nx - 1) / 4).max(32)),
    );
    let (short, long, touches) = loop {
        let (ly, lx) = (2 * ry + 1, 2 * rx + 1);
        let (my, mx) = (next_fast_len(ny + ry), next_fast_len(nx + rx));
        let mut acf = padded_autocorrelation(&f, ny, nx, my, mx, ry, rx, &mut planner);
        match mask.as_deref() {
            None => {
                for (r, row) in acf.chunks_mut(lx).enumerate() {
                    let cy = (ny - (r as isize - ry as isize).unsigned_abs()) as f64;
                    for (c, v) in row.iter_mut().enumerate() {
                        let cx = (nx - (c as isize - rx as isize).unsigned_abs()) as f64;
                        *v /= cy * cx;
                    }
                }
            }
            Some(m) => {
                let counts = padded_autocorrelation(m, ny, nx, my, mx, ry, rx, &mut planner);
                // Counts are integers computed in floating point; lags with (almost) no overlapping pair are
                // undefined.
                for (v, &c) in acf.iter_mut().zip(&counts) {
                    *v = if c > 0.5 { *v / c } else { f64::NAN };
                }
            }
        }
        let c0 = acf[ry * lx + rx];
        for v in acf.iter_mut() {
            *v /= c0;
        }
        let r = decay_lengths(&acf, ly, lx, ry, rx, s, map.dx(), map.dy());
        if r.2 && (ry < ny - 1 || rx < nx - 1) {
            (ry, rx) = (ny - 1, nx - 1);
            continue;
        }
        break r;
    };
    let str_ratio = if touches || !(long > 0.0) {
        f64::NAN
    } else {
        short / long
    };
    Ok(SpatialParams {
        sal: short,
        str_ratio,
        std_deg,
    })
}

/// Smallest n' ≥ n whose prime factors are 2, 3, 5 (fast rustfft sizes).
fn next_fast_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut k = m;
        for p in [2, 3, 5] {
            while k % p == 0 {
                k /= p;
            }
        }
        if k == 1 {
            return m;
        }
        m += 1;
    }
}

/// 2-D DFT of the real (ny, nx) array `f` zero-padded to (my, mx), kept for kx = 0..=mx/2 (Hermitian half),
/// stored column-major: element (kx, ky) at `kx*my + ky`. Two real rows are transformed as one complex row.
fn half_spectrum(
    f: &[f64],
    ny: usize,
    nx: usize,
    my: usize,
    mx: usize,
    planner: &mut FftPlanner<f64>,
) -> Vec<Complex64> {
    let nh = mx / 2 + 1;
    let row_fft = planner.plan_fft_forward(mx);
    let col_fft = planner.plan_fft_forward(my);
    let npairs = ny.div_ceil(2);
    // Row spectra, row-major (ny rows padded to even) × nh.
    let mut rows = big_vec(2 * npairs * nh, Complex64::new(0.0, 0.0));
    rows.par_chunks_mut(2 * nh).enumerate().for_each_init(
        || {
            (
                vec![Complex64::new(0.0, 0.0); mx],
                vec![Complex64::new(0.0, 0.0); row_fft.get_inplace_scratch_len()],
            )
        },
        |(buf, scratch), (p, out)| {
            let (r0, r1) = (2 * p, 2 * p + 1);
            for (j, b) in buf.iter_mut().enumerate() {
                let a = if j < nx { f[r0 * nx + j] } else { 0.0 };
                let c = if j < nx && r1 < ny { f[r1 * nx + j] } else { 0.0 };
                *b = Complex64::new(a, c);
            }
            row_fft.process_with_scratch(buf, scratch);
            // Unpack: X1 = (C[k] + conj C[-k]) / 2, X2 = (C[k] - conj C[-k]) / 2i.
            for k in 0..nh {
                let ck = buf[k];
                let cm = buf[(mx - k) % mx].conj();
                out[k] = (ck + cm) * 0.5;
                let d = (ck - cm) * 0.5;
                out[nh + k] = Complex64::new(d.im, -d.re);
            }
        },
    );
    let mut t = big_vec(nh * my, Complex64::new(0.0, 0.0));
    // Columns in blocks of COLS: each row contributes COLS contiguous values (a column at a time would read
    // one value per row, a cache and TLB miss each).
    const COLS: usize = 16;
    t.par_chunks_mut(my * COLS).enumerate().for_each_init(
        || vec![Complex64::new(0.0, 0.0); col_fft.get_inplace_scratch_len()],
        |scratch, (b, cols)| {
            let k0 = b * COLS;
            let nc = cols.len() / my;
            for r in 0..ny {
                for (q, &v) in rows[r * nh + k0..r * nh + k0 + nc].iter().enumerate() {
                    cols[q * my + r] = v;
                }
            }
            for col in cols.chunks_mut(my) {
                col_fft.process_with_scratch(col, scratch);
            }
        },
    );
    t
}

/// Linear autocorrelation of the real (ny, nx) array `g` for the lags |τy| ≤ ry, |τx| ≤ rx, through the
/// power spectrum of `g` zero-padded to (my, mx): row-major (2ry+1, 2rx+1) with zero lag at (ry, rx),
/// unnormalised by the pair count. Exact (no wrap-around) when my ≥ ny + ry and mx ≥ nx + rx: the circular
/// correlation of the padded arrays is the linear one for |τ| ≤ m − n.
#[allow(clippy::too_many_arguments)]
fn padded_autocorrelation(
    g: &[f64],
    ny: usize,
    nx: usize,
    my: usize,
    mx: usize,
    ry: usize,
    rx: usize,
    planner: &mut FftPlanner<f64>,
) -> Vec<f64> {
    let mut spec = half_spectrum(g, ny, nx, my, mx, planner);
    for c in spec.iter_mut() {
        *c = Complex64::new(c.norm_sqr(), 0.0);
    }
    inverse_columns(&mut spec, my, planner);
    correlation_rows(&spec, ry, rx, my, mx, planner)
}

/// First half of the inverse 2-D DFT of a [`half_spectrum`]-layout array: the inverse DFT of every column, in
/// place.
fn inverse_columns(p: &mut [Complex64], my: usize, planner: &mut FftPlanner<f64>) {
    let col_ifft = planner.plan_fft_inverse(my);
    p.par_chunks_mut(my).for_each_init(
        || vec![Complex64::new(0.0, 0.0); col_ifft.get_inplace_scratch_len()],
        |scratch, col| col_ifft.process_with_scratch(col, scratch),
    );
}

/// Second half, for the lags |τy| ≤ ry, |τx| ≤ rx only (the rows of the other lags are never transformed):
/// row-major (2ry+1, 2rx+1) with zero lag at (ry, rx), divided by my·mx. `p` has been through
/// [`inverse_columns`].
fn correlation_rows(
    p: &[Complex64],
    ry: usize,
    rx: usize,
    my: usize,
    mx: usize,
    planner: &mut FftPlanner<f64>,
) -> Vec<f64> {
    let nh = mx / 2 + 1;
    let row_ifft = planner.plan_fft_inverse(mx);
    let (ly, lx) = (2 * ry + 1, 2 * rx + 1);
    let norm = 1.0 / (my as f64 * mx as f64);
    let mut out = vec![0.0f64; ly * lx];
    // Output row r is lag τy = r - ry, i.e. spectrum row (τy mod my); two rows per complex transform.
    out.par_chunks_mut(2 * lx).enumerate().for_each_init(
        || {
            (
                vec![Complex64::new(0.0, 0.0); mx],
                vec![Complex64::new(0.0, 0.0); row_ifft.get_inplace_scratch_len()],
            )
        },
        |(buf, scratch), (pi, o)| {
            let r0 = 2 * pi;
            let r1 = r0 + 1;
            let yrow = |r: usize| ((r as isize - ry as isize).rem_euclid(my as isize)) as usize;
            let y0 = yrow(r0);
            let y1 = if r1 < ly { Some(yrow(r1)) } else { None };
            for (k, b) in buf.iter_mut().enumerate() {
                // Hermitian extension in kx: G(-kx, y) = conj G(kx, y).
                let (kk, conj) = if k < nh { (k, false) } else { (mx - k, true) };
                let g0 = p[kk * my + y0];
                let g1 = y1.map_or(Complex64::new(0.0, 0.0), |y| p[kk * my + y]);
                let (g0, g1) = if conj { (g0.conj(), g1.conj()) } else { (g0, g1) };
                *b = g0 + Complex64::new(-g1.im, g1.re);
            }
            row_ifft.process_with_scratch(buf, scratch);
            for c in 0..lx {
                let x = ((c as isize - rx as isize).rem_euclid(mx as isize)) as usize;
                o[c] = buf[x].re * norm;
                if y1.is_some() {
                    o[lx + c] = buf[x].im * norm;
                }
            }
        },
    );
    out
}

/// Texture direction (degrees, lay direction) from a half spectrum, see [`spatial_parameters`].
fn texture_direction(spec: &[Complex64], my: usize, mx: usize, dx: f64, dy: f64) -> f64 {
    const NB: usize = 360; // 0.5° bins over [0, 180)
    let nh = mx / 2 + 1;
    let bins = spec
        .par_chunks(my)
        .enumerate()
        .fold(
            || [0.0f64; NB],
            |mut bins, (k, col)| {
                let fx = k as f64 / (mx as f64 * dx);
                for (ky, c) in col.iter().enumerate() {
                    if k == 0 && ky == 0 {
                        continue;
                    }
                    let kys = if ky <= my / 2 { ky as f64 } else { ky as f64 - my as f64 };
                    let fy = kys / (my as f64 * dy);
                    let mut th = fast_atan2(fy, fx).to_degrees();
                    if th < 0.0 {
                        th += 180.0;
                    }
                    // th / 0.5 >= 0: floor(x + 0.5) rounds it half up, as round() does, without the libm call
                    let b = ((th / 0.5 + 0.5) as usize) % NB;
                    // |F| as sqrt(re² + im²) (no overflow at these magnitudes; hypot is several times slower)
                    bins[b] += (c.re * c.re + c.im * c.im).sqrt();
                }
                bins
            },
        )
        .reduce(
            || [0.0f64; NB],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b.iter()) {
                    *x += y;
                }
                a
            },
        );
    debug_assert_eq!(spec.len(), nh * my);
    let (imax, _) = bins
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
    (imax as f64 * 0.5 + 90.0) % 180.0
}

/// atan2 with absolute error below 2e-5 rad (far below the 0.5° = 8.7e-3 rad bins it feeds): octant reduction
/// and the minimax polynomial of Abramowitz & Stegun 4.4.49 on [0, 1].
fn fast_atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    let (t, swap) = if ay > ax { (ax / ay, true) } else { (ay / ax, false) };
    let t2 = t * t;
    let mut a = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))));
    if swap {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

/// Shortest and longest decay length (m) of the normalised ACF (row-major, ly × lx, zero lag at (cy, cx)) to
/// `s`, and whether the decay region touches the lag-domain border.
#[allow(clippy::too_many_arguments)]
fn decay_lengths(
    acf: &[f64],
    ly: usize,
    lx: usize,
    cy: usize,
    cx: usize,
    s: f64,
    dx: f64,
    dy: f64,
) -> (f64, f64, bool) {
    // 4-connected flood fill of ACF > s from zero lag.
    let mut region = vec![false; ly * lx];
    let mut stack = vec![cy * lx + cx];
    region[cy * lx + cx] = true;
    let mut touches = false;
    let mut edge = Vec::new();
    while let Some(p) = stack.pop() {
        let (r, c) = (p / lx, p % lx);
        if r == 0 || c == 0 || r == ly - 1 || c == lx - 1 {
            touches = true;
        }
        let nb = [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)];
        for (rr, cc) in nb {
            if rr >= ly || cc >= lx {
                continue;
            }
            let q = rr * lx + cc;
            if region[q] {
                continue;
            }
            if acf[q] > s {
                region[q] = true;
                stack.push(q);
            } else {
                edge.push(q);
            }
        }
    }
    edge.sort_unstable();
    edge.dedup();
    let at = |y: f64, x: f64| -> f64 {
        // Bilinear interpolation inside the lag domain.
        let (y0, x0) = (y.floor().max(0.0) as usize, x.floor().max(0.0) as usize);
        let (y0, x0) = (y0.min(ly - 2), x0.min(lx - 2));
        let (ty, tx) = (y - y0 as f64, x - x0 as f64);
        let v = |r: usize, c: usize| acf[r * lx + c];
        (1.0 - ty) * ((1.0 - tx) * v(y0, x0) + tx * v(y0, x0 + 1))
            + ty * ((1.0 - tx) * v(y0 + 1, x0) + tx * v(y0 + 1, x0 + 1))
    };
    let (mut short, mut long) = (f64::INFINITY, 0.0f64);
    for &q in &edge {
        let (r, c) = ((q / lx) as f64 - cy as f64, (q % lx) as f64 - cx as f64);
        let len_px = (r * r + c * c).sqrt();
        let n = (4.0 * len_px).ceil().max(1.0) as usize;
        let mut prev = 1.0;
        let mut tcross = 1.0;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            let v = at(cy as f64 + t * r, cx as f64 + t * c);
            if !(v > s) {
                // Linear interpolation of the crossing between the last sample above and this one.
                let t0 = (k - 1) as f64 / n as f64;
                tcross = if v.is_finite() && prev > v {
                    t0 + (prev - s) / (prev - v) / n as f64
                } else {
                    t
                };
                break;
            }
            prev = v;
        }
        let d = tcross * ((r * dy).powi(2) + (c * dx).powi(2)).sqrt();
        short = short.min(d);
        long = long.max(d);
    }
    if edge.is_empty() {
        return (f64::NAN, f64::NAN, true);
    }
    (short, long, touches)
}

/// Feature parameters (ISO 25178-2:2012 §4.4) from the peaks and pits that survive Wolf pruning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureParams {
    /// Density of significant peaks Spd, 1/m² (per unit valid area).
    pub spd: f64,
    /// Arithmetic mean peak curvature Spc = -mean((z_xx + z_yy)/2) at significant peaks, 1/m.
    pub spc: f64,
    /// Five-point peak height S5p: mean height above the mean plane of the 5 highest significant peaks, m.
    pub s5p: f64,
    /// Five-point pit depth S5v: mean depth below the mean plane of the 5 deepest significant pits, m.
    pub s5v: f64,
    /// Ten-point height S10z = S5p + S5v, m.
    pub s10z: f64,
    /// Number of significant peaks found.
    pub n_peaks: usize,
    /// Number of significant pits found.
    pub n_pits: usize,
}

/// Spd, Spc, S5p, S5v, S10z with Wolf pruning at `pruning` × Sz (ISO 25178-3 default 0.05).
///
/// Peaks are 8-neighbour local maxima. Their significance is decided by the merge tree of the 8-connected
/// super-level sets, built with a union–find over the points in descending height order: when a point joins two
/// hills, the hill with the lower peak ends there and its prominence (peak - saddle height) is recorded. A peak is
/// significant when its prominence is at least `pruning`·Sz — the result of Wolf pruning (ISO 25178-2 §4.4,
/// ISO 25178-3 A.2), which merges every motif lower than the threshold into its neighbour. The highest hill of
/// each connected valid area counts as significant. Pits: the same on -z. Differences from surfalize: peaks on the
/// border row/column are not counted, but a hill whose motif merely touches the border is kept (surfalize drops
/// it), so for small fields Spd here is somewhat larger. Spc uses the 5-point Laplacian with dx, dy at the peak.
///
/// # Errors
/// [`SurfaceError::TooFewPoints`] with fewer than 3×3 points; [`SurfaceError::BadArgument`] for `pruning` < 0.
pub fn feature_parameters(map: &HeightMap, pruning: f64) -> Result<FeatureParams, SurfaceError> {
    let (ny, nx) = map.heights().dim();
    if ny < 3 || nx < 3 {
        return Err(SurfaceError::TooFewPoints {
            what: "feature parameters",
            needed: 9,
            have: map.n_valid(),
        });
    }
    if !(pruning >= 0.0) {
        return Err(SurfaceError::BadArgument {
            what: "Wolf pruning",
            detail: format!("{pruning}: must be >= 0"),
        });
    }
    let h = height_parameters(map)?;
    let thr = pruning * h.sz;
    let z = map
        .heights()
        .as_slice_memory_order()
        .map(|s| s.to_vec())
        .unwrap_or_else(|| map.heights().iter().copied().collect());
    let order = super::material_ratio::argsort_desc(&z);
    let complete = map.is_complete();
    // Peaks and pits are independent merge trees: one per core.
    let (peaks, pits) = rayon::join(
        || significant_extrema(&z, order.iter().copied(), ny, nx, thr, false, complete),
        || significant_extrema(&z, order.iter().rev().copied(), ny, nx, thr, true, complete),
    );
    let (dx, dy) = (map.dx(), map.dy());
    let mut kappa = 0.0;
    for &p in &peaks {
        let (i, j) = (p / nx, p % nx);
        let zxx = (z[p - 1] - 2.0 * z[p] + z[p + 1]) / (dx * dx);
        let zyy = (z[p - nx] - 2.0 * z[p] + z[p + nx]) / (dy * dy);
        debug_assert!(i > 0 && j > 0);
        kappa += -0.5 * (zxx + zyy);
    }
    let mut ph: Vec<f64> = peaks.iter().map(|&p| z[p] - h.mean).collect();
    ph.sort_unstable_by(|a, b| b.total_cmp(a));
    let mut vd: Vec<f64> = pits.iter().map(|&p| h.mean - z[p]).collect();
    vd.sort_unstable_by(|a, b| b.total_cmp(a));
    let mean5 = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v[..v.len().min(5)].iter().sum::<f64>() / v.len().min(5) as f64
        }
    };
    let (s5p, s5v) = (mean5(&ph), mean5(&vd));
    let area = map.n_valid() as f64 * dx * dy;
    Ok(FeatureParams {
        spd: peaks.len() as f64 / area,
        spc: if peaks.is_empty() {
            f64::NAN
        } else {
            kappa / peaks.len() as f64
        },
        s5p,
        s5v,
        s10z: s5p + s5v,
        n_peaks: peaks.len(),
        n_pits: pits.len(),
    })
}

/// Interior 8-neighbour extrema (maxima when `order` is descending in z) with prominence ≥ `thr`, by union–find
/// over `order` (indices into the row-major `z`). `pits` only changes the sign used for prominence;
/// `complete` = every height is finite.
#[allow(clippy::too_many_arguments)]
fn significant_extrema(
    z: &[f64],
    order: impl Iterator<Item = u32>,
    ny: usize,
    nx: usize,
    thr: f64,
    pits: bool,
    complete: bool,
) -> Vec<usize> {
    const NONE: u32 = u32::MAX;
    let n = z.len();
    let sgn = if pits { -1.0 } else { 1.0 };
    let mut parent = vec![NONE; n]; // NONE = not yet processed
    let mut top = vec![0u32; n]; // for a root: index of its highest (extreme) point
    let mut significant = Vec::new();
    fn find(parent: &mut [u32], mut a: u32) -> u32 {
        while parent[a as usize] != a {
            let g = parent[parent[a as usize] as usize];
            parent[a as usize] = g;
            a = g;
        }
        a
    }
    let mut roots = [0u32; 8];
    for p in order {
        let pu = p as usize;
        // (On a complete map every point is valid: no random read of its height just to check that.)
        if !complete && !z[pu].is_finite() {
            continue;
        }
        let (i, j) = (pu / nx, pu % nx);
        let mut nr = 0;
        for di in -1i64..=1 {
            for dj in -1i64..=1 {
                if di == 0 && dj == 0 {
                    continue;
                }
                let (ii, jj) = (i as i64 + di, j as i64 + dj);
                if ii < 0 || jj < 0 || ii >= ny as i64 || jj >= nx as i64 {
                    continue;
                }
                let q = ii as usize * nx + jj as usize;
                if parent[q] == NONE {
                    continue;
                }
                let r = find(&mut parent, q as u32);
                if !roots[..nr].contains(&r) {
                    roots[nr] = r;
                    nr += 1;
                }
            }
        }
        if nr == 0 {
            parent[pu] = p;
            top[pu] = p;
            continue;
        }
        // The hill with the most extreme peak survives; the others end at this saddle.
        let mut best = roots[0];
        for &r in &roots[1..nr] {
            if sgn * z[top[r as usize] as usize] > sgn * z[top[best as usize] as usize] {
                best = r;
            }
        }
        for &r in &roots[..nr] {
            if r != best {
                let t = top[r as usize] as usize;
                if sgn * (z[t] - z[pu]) >= thr && is_interior_extremum(z, t, ny, nx, pits) {
                    significant.push(t);
                }
                parent[r as usize] = best;
            }
        }
        parent[pu] = best;
    }
    // Surviving roots: the highest hill of each connected valid area.
    for p in 0..n {
        if parent[p] == p as u32 && is_interior_extremum(z, top[p] as usize, ny, nx, pits) {
            significant.push(top[p] as usize);
        }
    }
    significant
}

/// Whether point `p` is off the border, has 8 valid neighbours and is strictly above (below for pits) all of them.
fn is_interior_extremum(z: &[f64], p: usize, ny: usize, nx: usize, pits: bool) -> bool {
    let (i, j) = (p / nx, p % nx);
    if i == 0 || j == 0 || i + 1 >= ny || j + 1 >= nx {
        return false;
    }
    let c = z[p];
    for q in [
        p - nx - 1,
        p - nx,
        p - nx + 1,
        p - 1,
        p + 1,
        p + nx - 1,
        p + nx,
        p + nx + 1,
    ] {
        let v = z[q];
        if !v.is_finite() || (!pits && v >= c) || (pits && v <= c) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn next_fast_len_is_smooth() {
        assert_eq!(next_fast_len(511), 512);
        assert_eq!(next_fast_len(13), 15);
        assert_eq!(next_fast_len(4095), 4096);
    }

    /// Direct linear autocorrelation Σ f(i, j) f(i + ty, j + tx) over the overlapping points.
    fn direct_correlation(f: &[f64], ny: usize, nx: usize, ty: isize, tx: isize) -> f64 {
        let mut d = 0.0;
        for i in 0..ny as isize {
            for j in 0..nx as isize {
                let (i2, j2) = (i + ty, j + tx);
                if i2 >= 0 && j2 >= 0 && i2 < ny as isize && j2 < nx as isize {
                    d += f[(i * nx as isize + j) as usize] * f[(i2 * nx as isize + j2) as usize];
                }
            }
        }
        d
    }

    /// The FFT correlation equals the direct sum on a small, non-symmetric array (both parities of ny), for
    /// every lag with the full 2n − 1 padding.
    #[test]
    fn fft_correlation_matches_direct_sum() {
        for &(ny, nx) in &[(3usize, 4usize), (4, 5)] {
            let f: Vec<f64> = (0..ny * nx).map(|k| ((k * 7 + 3) % 11) as f64 - 4.5).collect();
            let (my, mx) = (next_fast_len(2 * ny - 1), next_fast_len(2 * nx - 1));
            let acf = padded_autocorrelation(&f, ny, nx, my, mx, ny - 1, nx - 1, &mut FftPlanner::new());
            let lx = 2 * nx - 1;
            for ty in -(ny as isize - 1)..ny as isize {
                for tx in -(nx as isize - 1)..nx as isize {
                    let d = direct_correlation(&f, ny, nx, ty, tx);
                    let got = acf[((ty + ny as isize - 1) as usize) * lx + (tx + nx as isize - 1) as usize];
                    assert!((got - d).abs() < 1e-9, "lag ({ty},{tx}): {got} vs {d}");
                }
            }
        }
    }

    /// Cropped lags need a padding to n + r only: with (my, mx) = fast lengths ≥ (ny + ry, nx + rx) the
    /// correlation rows equal the direct linear sum for every |τy| ≤ ry, |τx| ≤ rx (and a padding one short
    /// of that would wrap: checked on a field whose ends differ).
    #[test]
    fn cropped_correlation_needs_padding_to_n_plus_r_only() {
        for &(ny, nx, ry, rx) in &[(13usize, 17usize, 4usize, 5usize), (16, 9, 3, 8), (7, 7, 6, 6)] {
            let f: Vec<f64> = (0..ny * nx)
                .map(|k| ((k * 7 + 3) % 11) as f64 - 4.5 + 0.1 * k as f64)
                .collect();
            let rows = |my, mx| padded_autocorrelation(&f, ny, nx, my, mx, ry, rx, &mut FftPlanner::new());
            let acf = rows(next_fast_len(ny + ry), next_fast_len(nx + rx));
            let short = rows(ny + ry - 1, nx + rx - 1);
            let mut wrapped = 0.0f64;
            let lx = 2 * rx + 1;
            for ty in -(ry as isize)..=ry as isize {
                for tx in -(rx as isize)..=rx as isize {
                    let d = direct_correlation(&f, ny, nx, ty, tx);
                    let k = ((ty + ry as isize) as usize) * lx + (tx + rx as isize) as usize;
                    assert!(
                        (acf[k] - d).abs() < 1e-8 * d.abs().max(1.0),
                        "{ny}x{nx} lag ({ty},{tx}): {} vs {d}",
                        acf[k]
                    );
                    wrapped = wrapped.max((short[k] - d).abs());
                }
            }
            assert!(
                wrapped > 1e-3,
                "{ny}x{nx}: one point less padding should wrap the largest lags"
            );
        }
    }

    #[test]
    fn fast_atan2_is_accurate() {
        for k in 0..2000 {
            let a = -3.14 + k as f64 * 0.00314;
            let (y, x) = (a.sin() * 2.5, a.cos() * 2.5);
            assert!((fast_atan2(y, x) - y.atan2(x)).abs() < 2e-5, "{a}");
        }
    }

    #[test]
    fn height_parameters_of_two_levels() {
        let z = Array2::from_shape_vec((1, 4), vec![1.0, -1.0, 1.0, -1.0]).unwrap();
        let h = height_parameters(&HeightMap::new(z, 1.0, 1.0).unwrap()).unwrap();
        assert_eq!((h.sa, h.sq, h.sp, h.sv, h.sku), (1.0, 1.0, 1.0, 1.0, 1.0));
    }
}
