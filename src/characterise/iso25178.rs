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
/// One pass over the heights when a sample of them brackets the mean closely enough (power sums about the
/// sample mean, shifted to the exact mean algebraically; Sa exact through the few points near the mean), else
/// two (the mean, then the sums about it); both give the same results to rounding.
///
/// # Errors
/// [`SurfaceError::TooFewPoints`] with no valid point.
pub fn height_parameters(map: &HeightMap) -> Result<HeightParams, SurfaceError> {
    let z = map.heights();
    let owned;
    let zs: &[f64] = match z.as_slice_memory_order() {
        Some(s) => s,
        None => {
            owned = z.iter().copied().collect::<Vec<f64>>();
            &owned
        }
    };
    // Order does not matter, so the memory order of the array is used as it is. The AVX-512 kernel skips NaN
    // points at no extra cost (mask registers), so it runs masked without the scan of the 4 MB mask (at 2048²)
    // that is_complete costs.
    let complete = !masked_kernel_is_free() && map.is_complete();
    let c = match one_pass_sums(zs, complete) {
        Some(c) => c,
        None => two_pass_sums(zs, complete),
    };
    if c.n == 0 {
        return Err(SurfaceError::TooFewPoints {
            what: "height parameters",
            needed: 1,
            have: 0,
        });
    }
    let nf = c.n as f64;
    let sq = (c.m2 / nf).sqrt();
    Ok(HeightParams {
        mean: c.mean,
        sa: c.abs / nf,
        sq,
        ssk: c.m3 / nf / (sq * sq * sq),
        sku: c.m4 / nf / (sq * sq * sq * sq),
        sp: c.hi - c.mean,
        sv: c.mean - c.lo,
        sz: c.hi - c.lo,
    })
}

/// Points per parallel work item of the streaming kernels (fits L2 together with its accumulators).
const CHUNK: usize = 1 << 16;
/// Independent accumulators per kernel: lets the compiler keep a SIMD register of partial sums.
const LANES: usize = 4;
/// Points per block of the one-pass kernel: the power sums and the band scan read a block in turn, the second
/// time from L1 (8 KB).
const BLOCK: usize = 1024;
/// Points per granule of the band scan: a granule is kept whole when one of its points is in the band, so
/// the scan needs one test and one unconditional store per granule instead of a data-dependent branch per point.
const GRANULE: usize = 8;
/// Size of the strided sample that places the reference and the band of the one-pass kernel.
const SAMPLE: usize = 1 << 14;
/// Band half-width in standard errors of the sample mean: the pass falls back to two passes only when the
/// sample mean misses the mean by more than this (for independent points, a 6σ event).
const BAND_SE: f64 = 6.0;

/// Central sums of the valid heights: count, mean, Σ|z - mean|, Σ(z - mean)^2..4, min, max.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CentralSums {
    n: usize,
    mean: f64,
    abs: f64,
    m2: f64,
    m3: f64,
    m4: f64,
    lo: f64,
    hi: f64,
}

/// Power sums of e = z - r over a set of points (r a reference height): count, Σe, Σe², Σe³, Σe⁴, Σ|e|,
/// Σsgn(e) (sgn(0) = 1: only used where it cancels, see [`one_pass_sums`]), min z, max z.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PowerSums {
    n: usize,
    s: [f64; 4],
    abs: f64,
    sgn: f64,
    lo: f64,
    hi: f64,
}

impl PowerSums {
    const EMPTY: Self = Self {
        n: 0,
        s: [0.0; 4],
        abs: 0.0,
        sgn: 0.0,
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
    };

    fn add(self, o: Self) -> Self {
        Self {
            n: self.n + o.n,
            s: [
                self.s[0] + o.s[0],
                self.s[1] + o.s[1],
                self.s[2] + o.s[2],
                self.s[3] + o.s[3],
            ],
            abs: self.abs + o.abs,
            sgn: self.sgn + o.sgn,
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// Central sums about the exact mean m = r + Σe/n: the power sums shifted by d = m - r (binomial
    /// expansion of Σ(e - d)^k; |d| is a fraction of Sq here, so nothing cancels). `abs` is left as Σ|e|: the
    /// caller corrects it.
    fn central(&self, r: f64) -> CentralSums {
        let nf = self.n as f64;
        let [s1, s2, s3, s4] = self.s;
        let d = if self.n > 0 { s1 / nf } else { 0.0 };
        CentralSums {
            n: self.n,
            mean: r + d,
            abs: self.abs,
            m2: s2 - d * s1,
            m3: s3 - 3.0 * d * s2 + 3.0 * d * d * s1 - nf * d * d * d,
            m4: s4 - 4.0 * d * s3 + 6.0 * d * d * s2 - 4.0 * d * d * d * s1 + nf * d * d * d * d,
            lo: self.lo,
            hi: self.hi,
        }
    }
}

/// [`PowerSums`] of the finite values of `c` about `r` (of all values when not `MASKED`: the caller knows they
/// are all finite, and the loop has no selects), vectorised over LANES accumulators.
#[inline(always)]
fn power_sums<const MASKED: bool>(c: &[f64], r: f64) -> PowerSums {
    let z = [0.0f64; LANES];
    // The count is an f64 lane too (exact below 2^53): a usize lane among the f64 ones stops the vectoriser.
    let (mut s1, mut s2, mut s3, mut s4, mut ab, mut sg, mut k) = (z, z, z, z, z, z, z);
    let (mut lo, mut hi) = ([f64::INFINITY; LANES], [f64::NEG_INFINITY; LANES]);
    let mut it = c.chunks_exact(LANES);
    for b in &mut it {
        for l in 0..LANES {
            let v = b[l];
            let ok = !MASKED || v.is_finite();
            let e = if ok { v - r } else { 0.0 };
            let e2 = e * e;
            s1[l] += e;
            s2[l] += e2;
            s3[l] += e2 * e;
            s4[l] += e2 * e2;
            ab[l] += e.abs();
            sg[l] += if ok { 1.0f64.copysign(e) } else { 0.0 };
            if MASKED {
                k[l] += if ok { 1.0 } else { 0.0 };
            }
            // Plain comparisons (not f64::min/max, whose NaN rules cost extra instructions per lane).
            let (vl, vh) = if ok { (v, v) } else { (f64::INFINITY, f64::NEG_INFINITY) };
            lo[l] = if vl < lo[l] { vl } else { lo[l] };
            hi[l] = if vh > hi[l] { vh } else { hi[l] };
        }
    }
    let sum = |a: [f64; LANES]| a.iter().sum::<f64>();
    let mut p = PowerSums {
        n: if MASKED {
            sum(k) as usize
        } else {
            c.len() - it.remainder().len()
        },
        s: [sum(s1), sum(s2), sum(s3), sum(s4)],
        abs: sum(ab),
        sgn: sum(sg),
        lo: lo.iter().copied().fold(f64::INFINITY, f64::min),
        hi: hi.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    };
    for &v in it.remainder() {
        if v.is_finite() {
            let e = v - r;
            p = p.add(PowerSums {
                n: 1,
                s: [e, e * e, e * e * e, e * e * e * e],
                abs: e.abs(),
                sgn: 1.0f64.copysign(e),
                lo: v,
                hi: v,
            });
        }
    }
    p
}

/// Copy into `out` (from its start) every GRANULE-point granule of `c` that holds a point within `band` of
/// `r`, and the tail of `c` after the last whole granule; returns the number of values copied. NaN points are
/// never within the band. Branch-free: every granule is stored at the write position, which advances only
/// past the kept ones (they are rare, so the stores mostly hit the same L1 line).
#[inline(always)]
fn band_granules(c: &[f64], r: f64, band: f64, out: &mut [f64; BLOCK + GRANULE]) -> usize {
    const H: usize = GRANULE / LANES;
    let mut k = 0;
    let mut it = c.chunks_exact(GRANULE);
    for g in &mut it {
        // Lane-wise least |z - r| over the granule, then one test of the LANES minima.
        let mut near = [f64::INFINITY; LANES];
        for h in 0..H {
            for l in 0..LANES {
                let a = (g[h * LANES + l] - r).abs();
                near[l] = if a < near[l] { a } else { near[l] };
            }
        }
        let hit = near.iter().fold(false, |h, &a| h | (a <= band));
        out[k..k + GRANULE].copy_from_slice(g);
        k += GRANULE * hit as usize;
    }
    let tail = it.remainder();
    out[k..k + tail.len()].copy_from_slice(tail);
    k + tail.len()
}

/// Power sums of one chunk about `r`, and the band candidates (see [`band_granules`]) appended to `band_out`;
/// BLOCK points at a time so that the band scan reads them from L1.
#[inline(always)]
fn chunk_one_pass<const MASKED: bool>(c: &[f64], r: f64, band: f64, band_out: &mut Vec<f64>) -> PowerSums {
    let mut p = PowerSums::EMPTY;
    let mut buf = [0.0f64; BLOCK + GRANULE];
    for b in c.chunks(BLOCK) {
        p = p.add(power_sums::<MASKED>(b, r));
        let k = band_granules(b, r, band, &mut buf);
        band_out.extend_from_slice(&buf[..k]);
    }
    p
}

/// Σ over the values of `v` within `band` of `r` of |z - m| - |z - r| + sgn(z - r)·(m - r) (NaN values
/// skipped): the correction that turns Σ|z - r| into Σ|z - m| (see [`one_pass_sums`]).
#[inline(always)]
fn band_correction(v: &[f64], r: f64, band: f64, m: f64) -> f64 {
    let d = m - r;
    let mut s = [0.0f64; LANES];
    let mut it = v.chunks_exact(LANES);
    for b in &mut it {
        for l in 0..LANES {
            let e = b[l] - r;
            let t = (b[l] - m).abs() - e.abs() + 1.0f64.copysign(e) * d;
            s[l] += if e.abs() <= band { t } else { 0.0 };
        }
    }
    let mut t = s.iter().sum::<f64>();
    for &z in it.remainder() {
        let e = z - r;
        if e.abs() <= band {
            t += (z - m).abs() - e.abs() + 1.0f64.copysign(e) * d;
        }
    }
    t
}

/// Whether [`chunk_one_pass_fast`] runs the AVX-512 kernel, whose masked form costs the same as the unmasked.
fn masked_kernel_is_free() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        has!("avx512f") && has!("avx512dq")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// [`chunk_one_pass`] (with `BAND`; without it just the power sums), by the AVX2 kernel when the CPU has it.
fn chunk_one_pass_fast<const MASKED: bool, const BAND: bool>(
    c: &[f64],
    r: f64,
    band: f64,
    out: &mut Vec<f64>,
) -> PowerSums {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if masked_kernel_is_free() {
            // SAFETY: the only requirement for calling the AVX-512 kernel is a CPU with AVX-512F and DQ, checked
            // on the line above (std caches the check).
            return unsafe { avx512::chunk_one_pass::<MASKED, BAND>(c, r, band, out) };
        }
        if has!("avx2") && has!("fma") {
            // SAFETY: the only requirement for calling the AVX2 kernel is a CPU with AVX2 and FMA, checked on
            // the line above.
            return unsafe { avx2::chunk_one_pass::<MASKED, BAND>(c, r, band, out) };
        }
    }
    if BAND {
        chunk_one_pass::<MASKED>(c, r, band, out)
    } else {
        power_sums::<MASKED>(c, r)
    }
}

/// Append to `out` the values of `cand` and `rest` within `w` of `r`: the band values of one block of a SIMD
/// kernel, by a branch-free compaction through `kept` (which holds `cand.len() + rest.len()` values); the
/// candidates are a few % of the points.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn keep_band(cand: &[f64], rest: &[f64], r: f64, w: f64, kept: &mut [f64], out: &mut Vec<f64>) {
    let mut j = 0;
    for &x in cand.iter().chain(rest) {
        kept[j] = x;
        j += ((x - r).abs() <= w) as usize;
    }
    out.extend_from_slice(&kept[..j]);
}

/// The streaming kernel of [`height_parameters`] in explicit AVX2 vectors (4 points per register). Written
/// with intrinsics because the auto-vectoriser packs the four power sums of one point into a register
/// (one point per iteration) instead of one power sum of four points: 3-4x slower.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::{PowerSums, BLOCK};
    use std::arch::x86_64::*;

    /// The four lanes of `x` combined by `f` (a horizontal sum, min or max).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn lanes(x: __m256d, f: impl Fn(__m128d, __m128d) -> __m128d) -> f64 {
        let s = f(_mm256_castpd256_pd128(x), _mm256_extractf128_pd::<1>(x));
        _mm_cvtsd_f64(f(s, _mm_unpackhi_pd(s, s)))
    }

    /// Same as [`super::chunk_one_pass`] (`BAND`) or [`super::power_sums`] (not `BAND`), up to rounding (FMA,
    /// order of the additions).
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn chunk_one_pass<const MASKED: bool, const BAND: bool>(
        c: &[f64],
        r: f64,
        w: f64,
        out: &mut Vec<f64>,
    ) -> PowerSums {
        let (rv, wv, one) = (_mm256_set1_pd(r), _mm256_set1_pd(w), _mm256_set1_pd(1.0));
        let (sign, zero) = (_mm256_set1_pd(-0.0), _mm256_setzero_pd());
        let (mut s1, mut s2, mut s3, mut s4) = (zero, zero, zero, zero);
        let (mut ab, mut sg, mut cnt) = (zero, zero, zero);
        let (mut lo, mut hi) = (_mm256_set1_pd(f64::INFINITY), _mm256_set1_pd(f64::NEG_INFINITY));
        // Candidates (granules of 4 with a point in the band) and kept values of one block, on the stack.
        let mut cand = [0.0f64; BLOCK];
        let mut kept = [0.0f64; BLOCK];
        let mut tail = PowerSums::EMPTY;
        for b in c.chunks(BLOCK) {
            let mut k = 0;
            let mut it = b.chunks_exact(4);
            for g in &mut it {
                let v = _mm256_set_pd(g[3], g[2], g[1], g[0]);
                let raw = _mm256_sub_pd(v, rv);
                let e = if MASKED {
                    let ok = _mm256_cmp_pd::<_CMP_ORD_Q>(v, v);
                    cnt = _mm256_add_pd(cnt, _mm256_and_pd(one, ok));
                    _mm256_and_pd(raw, ok)
                } else {
                    raw
                };
                let e2 = _mm256_mul_pd(e, e);
                s1 = _mm256_add_pd(s1, e);
                s2 = _mm256_add_pd(s2, e2);
                s3 = _mm256_fmadd_pd(e2, e, s3);
                s4 = _mm256_fmadd_pd(e2, e2, s4);
                let a = _mm256_andnot_pd(sign, e);
                ab = _mm256_add_pd(ab, a);
                // sgn(e) = ±1 (e masked to +0 at NaN points, so MASKED also removes their +1 below).
                let sgn = _mm256_or_pd(one, _mm256_and_pd(sign, e));
                sg = _mm256_add_pd(
                    sg,
                    if MASKED {
                        _mm256_and_pd(sgn, _mm256_cmp_pd::<_CMP_ORD_Q>(v, v))
                    } else {
                        sgn
                    },
                );
                // min/max return the second operand when the first is NaN: NaN points leave them unchanged.
                lo = _mm256_min_pd(v, lo);
                hi = _mm256_max_pd(v, hi);
                if BAND {
                    // |raw| is NaN at NaN points, never ≤ w.
                    let near = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_andnot_pd(sign, raw), wv);
                    cand[k..k + 4].copy_from_slice(g);
                    k += 4 * (_mm256_movemask_pd(near) != 0) as usize;
                }
            }
            let rest = it.remainder();
            tail = tail.add(super::power_sums::<MASKED>(rest, r));
            if BAND {
                super::keep_band(&cand[..k], rest, r, w, &mut kept, out);
            }
        }
        let add = |x, y| _mm_add_pd(x, y);
        let whole = c.len() - c.chunks(BLOCK).map(|b| b.len() % 4).sum::<usize>();
        PowerSums {
            n: if MASKED { lanes(cnt, add) as usize } else { whole },
            s: [lanes(s1, add), lanes(s2, add), lanes(s3, add), lanes(s4, add)],
            abs: lanes(ab, add),
            sgn: lanes(sg, add),
            lo: lanes(lo, |x, y| _mm_min_pd(x, y)),
            hi: lanes(hi, |x, y| _mm_max_pd(x, y)),
        }
        .add(tail)
    }
}

/// The AVX2 kernel in AVX-512 vectors: 8 points per register and 32 registers (the AVX2 kernel spills its
/// constants), about 1.5x faster where the CPU has it.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{PowerSums, BLOCK};
    use std::arch::x86_64::*;

    /// Same as [`super::avx2::chunk_one_pass`], up to the order of the additions.
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn chunk_one_pass<const MASKED: bool, const BAND: bool>(
        c: &[f64],
        r: f64,
        w: f64,
        out: &mut Vec<f64>,
    ) -> PowerSums {
        let (rv, wv, one) = (_mm512_set1_pd(r), _mm512_set1_pd(w), _mm512_set1_pd(1.0));
        let (sign, zero) = (_mm512_set1_pd(-0.0), _mm512_setzero_pd());
        let (mut s1, mut s2, mut s3, mut s4) = (zero, zero, zero, zero);
        let (mut ab, mut sg, mut cnt) = (zero, zero, 0usize);
        let (mut lo, mut hi) = (_mm512_set1_pd(f64::INFINITY), _mm512_set1_pd(f64::NEG_INFINITY));
        let mut cand = [0.0f64; BLOCK];
        let mut kept = [0.0f64; BLOCK];
        let mut tail = PowerSums::EMPTY;
        for b in c.chunks(BLOCK) {
            let mut k = 0;
            let mut it = b.chunks_exact(8);
            for g in &mut it {
                let v = _mm512_set_pd(g[7], g[6], g[5], g[4], g[3], g[2], g[1], g[0]);
                let raw = _mm512_sub_pd(v, rv);
                // e = raw at measured points, +0 at NaN ones (then |e| = 0, sgn below masked out).
                let ok = if MASKED {
                    _mm512_cmp_pd_mask::<_CMP_ORD_Q>(v, v)
                } else {
                    0xff
                };
                let e = if MASKED { _mm512_maskz_mov_pd(ok, raw) } else { raw };
                if MASKED {
                    cnt += ok.count_ones() as usize;
                }
                let e2 = _mm512_mul_pd(e, e);
                s1 = _mm512_add_pd(s1, e);
                s2 = _mm512_add_pd(s2, e2);
                s3 = _mm512_fmadd_pd(e2, e, s3);
                s4 = _mm512_fmadd_pd(e2, e2, s4);
                ab = _mm512_add_pd(ab, _mm512_abs_pd(e));
                let sgn = _mm512_or_pd(one, _mm512_and_pd(sign, e));
                sg = if MASKED {
                    _mm512_mask_add_pd(sg, ok, sg, sgn)
                } else {
                    _mm512_add_pd(sg, sgn)
                };
                lo = _mm512_min_pd(v, lo);
                hi = _mm512_max_pd(v, hi);
                if BAND {
                    // Kept by halves of four (as the AVX2 kernel): groups of eight would double the candidates.
                    let near = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(_mm512_abs_pd(raw), wv);
                    cand[k..k + 4].copy_from_slice(&g[..4]);
                    k += 4 * (near & 0x0f != 0) as usize;
                    cand[k..k + 4].copy_from_slice(&g[4..]);
                    k += 4 * (near & 0xf0 != 0) as usize;
                }
            }
            let rest = it.remainder();
            tail = tail.add(super::power_sums::<MASKED>(rest, r));
            if BAND {
                super::keep_band(&cand[..k], rest, r, w, &mut kept, out);
            }
        }
        let whole = c.len() - c.chunks(BLOCK).map(|b| b.len() % 8).sum::<usize>();
        PowerSums {
            n: if MASKED { cnt } else { whole },
            s: [
                _mm512_reduce_add_pd(s1),
                _mm512_reduce_add_pd(s2),
                _mm512_reduce_add_pd(s3),
                _mm512_reduce_add_pd(s4),
            ],
            abs: _mm512_reduce_add_pd(ab),
            sgn: _mm512_reduce_add_pd(sg),
            lo: _mm512_reduce_min_pd(lo),
            hi: _mm512_reduce_max_pd(hi),
        }
        .add(tail)
    }
}

/// Reference height r, band half-width and the share of the sample inside the band, for [`one_pass_sums`]:
/// mean and BAND_SE standard errors of the mean of a stratified sample of SAMPLE points (one per stratum of
/// n/SAMPLE points, at a golden-ratio offset inside it so that no period of the surface aliases with the sample
/// grid; all points when n ≤ SAMPLE). None when fewer than 16 sampled points are finite.
fn sample_reference(z: &[f64]) -> Option<(f64, f64, f64)> {
    let picked: Vec<f64> = sample_indices(z.len())
        .map(|i| z[i])
        .filter(|v| v.is_finite())
        .collect();
    if picked.len() < 16 {
        return None;
    }
    let k = picked.len() as f64;
    let r = picked.iter().sum::<f64>() / k;
    let var = picked.iter().map(|v| (v - r) * (v - r)).sum::<f64>() / (k - 1.0);
    let w = BAND_SE * (var / k).sqrt();
    let inside = picked.iter().filter(|v| (*v - r).abs() <= w).count() as f64;
    Some((r, w, inside / k))
}

/// The indices of the sample of [`sample_reference`] in an array of `n` points (ascending, < n).
fn sample_indices(n: usize) -> impl Iterator<Item = usize> {
    let m = n.min(SAMPLE);
    // Strata of n/m points (some one longer), accumulated in integers; the offset inside stratum k is
    // frac(k·φ) (Weyl sequence, 32-bit fixed point) of its width. No division or float rounding per point.
    const PHI32: u64 = 0x9E37_79B9; // 2^32 (√5 - 1)/2
    let (step, extra) = if m > 0 { (n / m, n % m) } else { (0, 0) };
    let (mut start, mut carry) = (0usize, 0usize);
    (0..m).map(move |k| {
        let mut width = step;
        carry += extra;
        if carry >= m {
            carry -= m;
            width += 1;
        }
        let frac = (k as u64).wrapping_mul(PHI32) & 0xffff_ffff;
        let i = start + ((frac * width as u64) >> 32) as usize;
        start += width;
        i
    })
}

/// Central sums in ONE pass over memory (the heights are 32 MB at 2048²; a second pass would read them again
/// from DRAM), or None when the sample misses the mean (then [`two_pass_sums`]).
///
/// Power sums of e = z - r about a reference r from [`sample_reference`] are shifted to the exact mean
/// algebraically ([`PowerSums::central`]). Σ|z - m| cannot be shifted: but for every point outside the band
/// |z - r| > w, where w ≥ |m - r| is the band half-width, z - m has the sign of z - r and
/// |z - m| = |z - r| - sgn(z - r)(m - r). So Σ|z - r| and Σsgn(z - r) over all points, plus the exact terms of
/// the few points inside the band (collected during the pass, [`band_granules`]), give Σ|z - m| exactly
/// ([`band_correction`] swaps the linear term for the exact one on those points).
fn one_pass_sums(z: &[f64], complete: bool) -> Option<CentralSums> {
    let (r, w, frac) = sample_reference(z)?;
    // Room for twice the sampled band share of a chunk: the band buffers are then allocated once, small
    // enough for the allocator to reuse them from call to call (one large buffer grown by doubling cost
    // fresh pages and copies on every call).
    let room = ((2.0 * frac * CHUNK as f64) as usize + 2 * BLOCK).min(CHUNK);
    let parts: Vec<(PowerSums, Option<Vec<f64>>)> = z
        .par_chunks(CHUNK)
        .map(|c| {
            let mut band = Vec::with_capacity(room);
            let q = if complete {
                chunk_one_pass_fast::<false, true>(c, r, w, &mut band)
            } else {
                chunk_one_pass_fast::<true, true>(c, r, w, &mut band)
            };
            // A band holding more than a quarter of the chunk (e.g. a surface with most points at one height)
            // is not worth keeping: dropped at once, and the caller uses two passes.
            (q, (band.len() <= c.len() / 4 + BLOCK).then_some(band))
        })
        .collect();
    if parts.iter().any(|p| p.1.is_none()) {
        return None;
    }
    let p = parts.iter().fold(PowerSums::EMPTY, |a, b| a.add(b.0));
    let mut c = p.central(r);
    if c.n == 0 || !((c.mean - r).abs() <= w) {
        return None;
    }
    let fix: f64 = parts
        .iter()
        .filter_map(|p| p.1.as_deref())
        .map(|b| band_correction(b, r, w, c.mean))
        .sum();
    c.abs = p.abs - p.sgn * (c.mean - r) + fix;
    Some(c)
}

/// Central sums in two passes: the mean, then the sums about it (shifted by the rounding residue of the
/// mean, [`PowerSums::central`]). Σ|z - mean| is about the first-pass mean, which differs from the returned
/// one by rounding only.
fn two_pass_sums(z: &[f64], complete: bool) -> CentralSums {
    // Partial sums of fixed CHUNKs added in chunk order (not rayon's reduce, whose tree follows the work
    // stealing): the same bits at any thread count.
    let (sum, n) = z
        .par_chunks(CHUNK)
        .map(|c| if complete { (lane_sum(c), c.len()) } else { sum_count(c) })
        .collect::<Vec<_>>()
        .into_iter()
        .fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let mean = if n > 0 { sum / n as f64 } else { 0.0 };
    let p = z
        .par_chunks(CHUNK)
        .map(|c| {
            if complete {
                chunk_one_pass_fast::<false, false>(c, mean, 0.0, &mut Vec::new())
            } else {
                chunk_one_pass_fast::<true, false>(c, mean, 0.0, &mut Vec::new())
            }
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(PowerSums::EMPTY, PowerSums::add);
    p.central(mean)
}

/// Sum and count of the finite values of `c`.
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
    // Fixed blocks of HYBRID_ROWS rows, each summed row by row, the blocks added in order: the same bits at
    // any thread count.
    let acc = (0..ny.div_ceil(HYBRID_ROWS))
        .into_par_iter()
        .map_init(
            || vec![0.0f64; nx],
            |buf, blk| {
                (blk * HYBRID_ROWS..((blk + 1) * HYBRID_ROWS).min(ny)).fold(HybridAcc::default(), |acc, i| {
                    let a = &z[i * nx..(i + 1) * nx];
                    let c = (i + 1 < ny).then(|| &z[(i + 1) * nx..(i + 2) * nx]);
                    acc.add(if complete {
                        hybrid_row_complete(a, c, dx, dy, buf)
                    } else {
                        hybrid_row_masked(a, c, dx, dy)
                    })
                })
            },
        )
        .collect::<Vec<_>>()
        .into_iter()
        .fold(HybridAcc::default(), HybridAcc::add);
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

/// Rows per work item of [`hybrid_parameters`] (a fixed block: its partial sums are added in block order).
const HYBRID_ROWS: usize = 16;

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

/// Bins of the angular amplitude spectrum of [`texture_direction`]: 0.5° over [0, 180).
const DIRECTION_BINS: usize = 360;

/// Texture direction (degrees, lay direction) from a half spectrum, see [`spatial_parameters`].
fn texture_direction(spec: &[Complex64], my: usize, mx: usize, dx: f64, dy: f64) -> f64 {
    let bins = angular_spectrum(spec, my, mx, dx, dy);
    let (imax, _) = bins
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
    (imax as f64 * 0.5 + 90.0) % 180.0
}

/// Σ|F| of a half spectrum (layout of [`half_spectrum`]) in [`DIRECTION_BINS`] bins of wave-vector direction
/// (ISO 25178-2 §4.2.3, angular amplitude density), the zero frequency left out.
fn angular_spectrum(spec: &[Complex64], my: usize, mx: usize, dx: f64, dy: f64) -> [f64; DIRECTION_BINS] {
    const NB: usize = DIRECTION_BINS;
    // Columns kx in fixed blocks of COLS, each binned column by column, the blocks' bins added in block
    // order: the same bits at any thread count (rayon's fold/reduce would follow the work stealing).
    const COLS: usize = 16;
    let nh = mx / 2 + 1;
    debug_assert_eq!(spec.len(), nh * my);
    let partial: Vec<[f64; NB]> = spec
        .par_chunks(my * COLS)
        .enumerate()
        .map(|(blk, cols)| {
            let mut bins = [0.0f64; NB];
            for (q, col) in cols.chunks(my).enumerate() {
                let k = blk * COLS + q;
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
            }
            bins
        })
        .collect();
    let mut bins = [0.0f64; NB];
    for p in &partial {
        for (x, y) in bins.iter_mut().zip(p) {
            *x += y;
        }
    }
    bins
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

    /// Σ by compensated (Neumaier) summation: the reference must not carry the rounding it is meant to judge
    /// (a serial sum of 1e5 equal terms is off by ~1e-12 relative).
    fn neumaier(v: impl Iterator<Item = f64>) -> f64 {
        let (mut s, mut comp) = (0.0f64, 0.0f64);
        for x in v {
            let t = s + x;
            comp += if s.abs() >= x.abs() { (s - t) + x } else { (x - t) + s };
            s = t;
        }
        s + comp
    }

    /// Straightforward two-pass reference for the height parameters of the finite values of `z`: the values
    /// are first taken about `shift` (exact: the test surfaces keep shift/2 ≤ z ≤ 2·shift, Sterbenz), so that a
    /// large offset costs the reference no digits (the mean of a 1 mm offset map cannot be held closer than
    /// 1e-19 m, 3e-12 of Ssk at 0.1 µm roughness); then compensated sums. (mean, Sa, Sq, Ssk, Sku, Sp, Sv).
    fn reference_heights(z: &[f64], shift: f64) -> [f64; 7] {
        let v: Vec<f64> = z.iter().filter(|x| x.is_finite()).map(|&x| x - shift).collect();
        assert!(z.iter().filter(|x| x.is_finite()).zip(&v).all(|(a, b)| b + shift == *a));
        let n = v.len() as f64;
        let mean = neumaier(v.iter().copied()) / n;
        let m = |k: i32| neumaier(v.iter().map(|x| (x - mean).powi(k))) / n;
        let sa = neumaier(v.iter().map(|x| (x - mean).abs())) / n;
        let sq = m(2).sqrt();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        [
            shift + mean,
            sa,
            sq,
            m(3) / sq.powi(3),
            m(4) / sq.powi(4),
            hi - mean,
            mean - lo,
        ]
    }

    /// Seeded test surfaces of ny × nx points (not multiples of 4 or of BLOCK, so every kernel tail runs).
    fn test_surface(kind: &str, ny: usize, nx: usize) -> Vec<f64> {
        use rand::{RngExt, SeedableRng};
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(25178);
        (0..ny * nx)
            .map(|i| {
                let u: f64 = StandardNormal.sample(&mut rng);
                match kind {
                    "gauss" => 1e-6 * u,
                    // a levelled 1 mm offset on 0.1 µm roughness: z - mean cancels 4 digits
                    "offset" => 1e-3 + 1e-7 * u,
                    // plateau honed: fine plateau, deep valleys below u = -1 (Ssk ≈ -2)
                    "plateau" => 1e-6 * if u < -1.0 { -0.6 + 4.0 * (u + 1.0) } else { 0.6 * u },
                    // masked: a block and 10 % scattered points not measured
                    "masked" => {
                        let (r, c) = (i / nx, i % nx);
                        if rng.random_range(0.0..1.0) < 0.1 || (r > ny / 3 && r < ny / 2 && c < nx / 4) {
                            f64::NAN
                        } else {
                            1e-6 * u + 3e-6
                        }
                    }
                    _ => unreachable!("test surface {kind}"),
                }
            })
            .collect()
    }

    fn assert_heights_match(what: &str, h: &HeightParams, want: [f64; 7]) {
        let got = [h.mean, h.sa, h.sq, h.ssk, h.sku, h.sp, h.sv];
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            // Rounding of sums over ~4e5 points: 1e-12 relative. Ssk (k = 3) is judged against 1: its rounding
            // error is relative to Σ|d|³ ~ N Sq³, not to a near-zero Σd³. The mean against Sq: the offset map's
            // mean is 1e-3 m, and what matters is its error in units of the roughness.
            let scale = match k {
                0 => h.sq,
                3 => w.abs().max(1.0),
                _ => w.abs(),
            };
            assert!((g - w).abs() <= 1e-12 * scale, "{what}: parameter {k}: {g:e} vs {w:e}");
        }
        assert!((h.sz - (want[5] + want[6])).abs() <= 1e-12 * h.sz, "{what}: Sz");
    }

    /// The one-pass height parameters equal a straightforward two-pass computation on a Gaussian surface, a
    /// surface with a large offset (cancellation), a skewed plateau-honed surface and a masked map; and on
    /// each the one-pass path is the one that ran (the sample bracketed the mean), and the portable kernel
    /// agrees with the AVX2 one.
    #[test]
    fn one_pass_height_parameters_match_two_pass_reference() {
        let (ny, nx) = (601, 703);
        for kind in ["gauss", "offset", "plateau", "masked"] {
            let z = test_surface(kind, ny, nx);
            let map = HeightMap::new(Array2::from_shape_vec((ny, nx), z.clone()).unwrap(), 1e-6, 1e-6).unwrap();
            let complete = kind != "masked";
            assert_eq!(map.is_complete(), complete);
            assert!(one_pass_sums(&z, complete).is_some(), "{kind}: one pass did not run");
            let h = height_parameters(&map).unwrap();
            let shift = if kind == "offset" { 1e-3 } else { 0.0 };
            assert_heights_match(kind, &h, reference_heights(&z, shift));
            if kind == "plateau" {
                assert!(h.ssk < -1.0, "plateau surface should be skewed: {}", h.ssk);
            }
            // Every kernel this CPU has, on one chunk, against the portable one: same sums to rounding, same
            // band values; the masked form also on a complete map (the AVX-512 path runs it there).
            let (r, w, _) = sample_reference(&z).unwrap();
            let c = &z[..CHUNK + 5];
            let (mut b1, mut b2) = (Vec::new(), Vec::new());
            let want = if complete {
                chunk_one_pass::<false>(c, r, w, &mut b1)
            } else {
                chunk_one_pass::<true>(c, r, w, &mut b1)
            };
            let keep = |b: &[f64]| -> Vec<f64> { b.iter().copied().filter(|x| (x - r).abs() <= w).collect() };
            let mut kernels: Vec<(&str, PowerSums)> =
                vec![("masked portable", chunk_one_pass::<true>(c, r, w, &mut b2))];
            assert_eq!(keep(&b1), keep(&b2), "{kind}: masked portable band");
            b2.clear();
            kernels.push(("best", chunk_one_pass_fast::<true, true>(c, r, w, &mut b2)));
            assert_eq!(keep(&b1), keep(&b2), "{kind}: best kernel band");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                for masked in [false, true] {
                    if masked || complete {
                        b2.clear();
                        // SAFETY: the CPU has AVX2 and FMA (checked above).
                        let p = unsafe {
                            if masked {
                                avx2::chunk_one_pass::<true, true>(c, r, w, &mut b2)
                            } else {
                                avx2::chunk_one_pass::<false, true>(c, r, w, &mut b2)
                            }
                        };
                        assert_eq!(keep(&b1), keep(&b2), "{kind}: AVX2 band (masked {masked})");
                        kernels.push(("AVX2", p));
                    }
                }
            }
            for (name, p) in kernels {
                assert_eq!((p.n, p.lo, p.hi), (want.n, want.lo, want.hi), "{kind}: {name}");
                for (a, b) in [
                    (p.s[1], want.s[1]),
                    (p.s[3], want.s[3]),
                    (p.abs, want.abs),
                    (p.sgn, want.sgn),
                ] {
                    assert!(
                        (a - b).abs() <= 1e-12 * b.abs(),
                        "{kind}: {name} {a:e} vs portable {b:e}"
                    );
                }
            }
        }
    }

    /// A surface whose mean the sample misses (a tall ridge on every point between the sampled ones of one
    /// region) and one whose band would hold most points (60 % at one height): both fall back to two passes,
    /// with the same results as the reference.
    #[test]
    fn height_parameters_fall_back_to_two_passes() {
        let (ny, nx) = (601, 703);
        let n = ny * nx;
        let mut z = test_surface("gauss", ny, nx);
        let sampled: std::collections::HashSet<usize> = sample_indices(n).collect();
        for (i, v) in z.iter_mut().enumerate().skip(n / 2).take(n / 50) {
            if !sampled.contains(&i) {
                *v = 1e-3;
            }
        }
        assert!(
            one_pass_sums(&z, true).is_none(),
            "the sample should have missed the ridge"
        );
        let map = HeightMap::new(Array2::from_shape_vec((ny, nx), z.clone()).unwrap(), 1e-6, 1e-6).unwrap();
        assert_heights_match("ridge", &height_parameters(&map).unwrap(), reference_heights(&z, 0.0));
        let flat: Vec<f64> = (0..n)
            .map(|i| match i % 5 {
                0 => 1e-6,
                1 => -1e-6,
                _ => 0.0,
            })
            .collect();
        assert!(
            one_pass_sums(&flat, true).is_none(),
            "a band of 60 % of the points should be given up"
        );
        let map = HeightMap::new(Array2::from_shape_vec((ny, nx), flat.clone()).unwrap(), 1e-6, 1e-6).unwrap();
        assert_heights_match("flat", &height_parameters(&map).unwrap(), reference_heights(&flat, 0.0));
    }

    /// `f` in a local rayon pool of `threads` threads.
    fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("rayon pool")
            .install(f)
    }

    fn central_bits(c: &CentralSums) -> [u64; 8] {
        [
            c.n as u64,
            c.mean.to_bits(),
            c.abs.to_bits(),
            c.m2.to_bits(),
            c.m3.to_bits(),
            c.m4.to_bits(),
            c.lo.to_bits(),
            c.hi.to_bits(),
        ]
    }

    /// Thread-count independence (ARCHITECTURE.md): the two-pass sums over 7 chunks of a complete and of a
    /// masked map have the same bits with 1 and with 4 threads.
    #[test]
    fn two_pass_sums_have_the_same_bits_at_1_and_4_threads() {
        let (ny, nx) = (601, 703);
        for (kind, complete) in [("gauss", true), ("masked", false)] {
            let z = test_surface(kind, ny, nx);
            assert!(z.len() > 6 * CHUNK, "several work items");
            let one = on_threads(1, || two_pass_sums(&z, complete));
            let four = on_threads(4, || two_pass_sums(&z, complete));
            assert_eq!(central_bits(&one), central_bits(&four), "{kind}: {one:?} vs {four:?}");
        }
    }

    /// The same for Sdq and Sdr (601 rows: many row blocks), complete and masked.
    #[test]
    fn hybrid_parameters_have_the_same_bits_at_1_and_4_threads() {
        let (ny, nx) = (601, 703);
        for kind in ["gauss", "masked"] {
            let z = test_surface(kind, ny, nx);
            let map = HeightMap::new(Array2::from_shape_vec((ny, nx), z).unwrap(), 1e-6, 1.3e-6).unwrap();
            let one = on_threads(1, || hybrid_parameters(&map).unwrap());
            let four = on_threads(4, || hybrid_parameters(&map).unwrap());
            assert_eq!(
                [one.sdq.to_bits(), one.sdr.to_bits()],
                [four.sdq.to_bits(), four.sdr.to_bits()],
                "{kind}: {one:?} vs {four:?}"
            );
        }
    }

    /// The same for the angular amplitude spectrum behind Std (352 spectrum columns).
    #[test]
    fn angular_spectrum_has_the_same_bits_at_1_and_4_threads() {
        let (ny, nx) = (601, 703);
        let f = test_surface("gauss", ny, nx);
        let spec = half_spectrum(&f, ny, nx, ny, nx, &mut FftPlanner::new());
        let bits = |b: [f64; DIRECTION_BINS]| b.map(f64::to_bits);
        let one = on_threads(1, || angular_spectrum(&spec, ny, nx, 1e-6, 1e-6));
        let four = on_threads(4, || angular_spectrum(&spec, ny, nx, 1e-6, 1e-6));
        let differ = one
            .iter()
            .zip(&four)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert!(bits(one) == bits(four), "{differ} of {DIRECTION_BINS} bins differ");
    }

    #[test]
    fn height_parameters_of_two_levels() {
        let z = Array2::from_shape_vec((1, 4), vec![1.0, -1.0, 1.0, -1.0]).unwrap();
        let h = height_parameters(&HeightMap::new(z, 1.0, 1.0).unwrap()).unwrap();
        assert_eq!((h.sa, h.sq, h.sp, h.sv, h.sku), (1.0, 1.0, 1.0, 1.0, 1.0));
    }
}
