//! Areal material ratio curve; ISO 13565-2 Sk family, ISO 13565-3 Spq/Svq/Smq; Smr(c), Smc(mr), Sxp, Vmp, Vmc,
//! Vvc, Vvv.
//!
//! The curve is that of **all** valid heights (no level sampling): point i of N (descending height) sits at
//! material ratio mr_i = (i + ½)/N, and the curve is linear between points. Areas and volumes are exact sums
//! over the points (the material above a level c is Σ max(z - c, 0)/N), so dense tails are honoured; a peer
//! that sampled the curve sparsely got Spk 9× wrong. Heights are taken about the mean of the valid points.
//! Material ratios are fractions in [0, 1] in this module (×100 for the ISO percentages).
//!
//! # Numerics: histogram plus exact in-bin refinement, no full sort
//! The heights are binned once into ~N/64 equal-width bins (counts and sums per bin; bins are in height
//! order, so the rank range of every bin is known). A query needs exact sorted values only in the bins it
//! touches (the bin of a level c, the bins of the ranks around a material ratio, the bins where the
//! least-gradient window can lie); those bins are gathered in one pass over the heights and sorted, and kept
//! for later queries. Every result is then the same as from the fully sorted heights, except, above
//! [`EXACT_WINDOW_MAX`] points, the slope of the Sk equivalent line: it takes the bins strictly inside the 40 %
//! window by count and sum plus an estimate of each bin's in-bin term for points spread uniformly over the
//! bin (Σz needs no order; the in-bin term Σ(mr - m̄r_b)(z - z̄_b) is at most about (c/M)² of the total for
//! bins of c points in a window of M: ~1e-8 relative on a continuous 2048² map, more where tie groups of
//! quantised heights fill single bins).
//!
//! Cost: the Sk family reads the heights three times (sum/min/max, histogram, one gather), each pass in
//! explicit AVX2 vectors where the CPU has them (portable loops otherwise, same results): the histogram
//! updates one interleaved [sum, count] cache line per point, and the gather screens eight points at a time
//! against the runs of wanted bins, so only the few % of points near them are binned again.
use crate::surface::{HeightMap, SurfaceError};
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// The areal material ratio (Abbott–Firestone) curve of one height map (ISO 25178-2:2012 §3.3.3, §4.5).
#[derive(Debug)]
pub struct MaterialRatioCurve<'a> {
    /// The finite heights, raw (not about the mean), any order, m.
    z: Cow<'a, [f64]>,
    /// Mean of `z`, m.
    mean: f64,
    /// Highest and lowest raw height, m.
    top: f64,
    bot: f64,
    /// Bins per unit height (1/m): bin(v) = min(⌊(top - v)·scale⌋, nb - 1); bin 0 holds the highest points.
    scale: f64,
    /// cnt[b] = number of points in bins < b (length nb + 1), i.e. the rank of the first point of bin b.
    cnt: Vec<usize>,
    /// sum[b] = Σ (z - mean) over bins < b (length nb + 1), m.
    sum: Vec<f64>,
    /// Bins gathered so far: their heights about the mean, descending.
    cache: Mutex<BTreeMap<usize, Arc<Vec<f64>>>>,
}

impl Clone for MaterialRatioCurve<'_> {
    fn clone(&self) -> Self {
        Self {
            z: self.z.clone(),
            mean: self.mean,
            top: self.top,
            bot: self.bot,
            scale: self.scale,
            cnt: self.cnt.clone(),
            sum: self.sum.clone(),
            cache: Mutex::new(self.cache.lock().map(|c| c.clone()).unwrap_or_default()),
        }
    }
}

impl PartialEq for MaterialRatioCurve<'_> {
    /// Same heights (in the same order) = same curve; the cache of gathered bins does not take part.
    fn eq(&self, o: &Self) -> bool {
        self.z == o.z
    }
}

/// Up to this many points the Sk equivalent line is fitted point by point over the whole 40 % window (every
/// bin gathered: exact); above it the window interior is taken bin by bin (see the module doc).
const EXACT_WINDOW_MAX: usize = 1 << 20;

/// Bins gathered either side of each estimated Smr level (see `sk_family`).
const LEVEL_MARGIN: usize = 8;
/// Points per parallel work item of the streaming passes over the heights (sum, max, min).
const CHUNK: usize = 1 << 16;
/// Smallest part and most parts of the histogram and gather passes (see [`pass_part_len`]).
const PASS_PART_MIN: usize = 1 << 18;
const PASS_PARTS_MAX: usize = 8;

/// Points per part of the histogram and gather passes over `n` heights. Each part builds its own histogram
/// (each 1/32 of the whole map's bytes, so parts are few and large), merged in part order; the partition depends on
/// `n` alone, never on the thread count, so the bin sums have the same bits at any thread count. Up to
/// PASS_PARTS_MAX parts of at least PASS_PART_MIN points: 4 at 1024², 8 at 2048².
fn pass_part_len(n: usize) -> usize {
    let parts = n.div_ceil(PASS_PART_MIN).clamp(1, PASS_PARTS_MAX);
    n.div_ceil(parts).max(1)
}

/// Σv, max v, min v of finite values, in 4 independent lanes (the explicit AVX2 kernel when the CPU has it).
fn sum_max_min(c: &[f64]) -> (f64, f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the only requirement for calling the AVX2 kernel is a CPU with AVX2, checked on the line
        // above (std caches the check).
        return unsafe { avx2::sum_max_min(c) };
    }
    sum_max_min_lanes(c)
}

/// Portable [`sum_max_min`].
fn sum_max_min_lanes(c: &[f64]) -> (f64, f64, f64) {
    const L: usize = 4;
    let (mut s, mut hi, mut lo) = ([0.0f64; L], [f64::NEG_INFINITY; L], [f64::INFINITY; L]);
    let it = c.chunks_exact(L);
    let rem = it.remainder();
    for x in it {
        for l in 0..L {
            s[l] += x[l];
            hi[l] = if x[l] > hi[l] { x[l] } else { hi[l] };
            lo[l] = if x[l] < lo[l] { x[l] } else { lo[l] };
        }
    }
    let mut r = (
        s.iter().sum::<f64>(),
        hi.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        lo.iter().copied().fold(f64::INFINITY, f64::min),
    );
    for &v in rem {
        r = (r.0 + v, r.1.max(v), r.2.min(v));
    }
    r
}

/// The bin of `v` below `top` at `scale` bins per metre, clamped to nb - 1 (bin 0 holds the highest points).
/// Through i32: x86 converts f64 to i32 in one instruction, to u64 in several (the histogram pass was bound by
/// it); both truncate, and (top - v)·scale is in [0, nb] ⊂ i32 here, so the bin is the same.
#[inline(always)]
fn bin_index(v: f64, top: f64, scale: f64, nb: usize) -> usize {
    (((top - v) * scale) as i32).clamp(0, nb as i32 - 1) as usize
}

/// Histogram of `c` in `nb` bins: per bin [Σ(v - mean), count], interleaved so that a point updates one cache
/// line, with the count in f64 (exact below 2^53) for the same reason.
fn histogram(c: &[f64], top: f64, scale: f64, nb: usize, mean: f64) -> Vec<[f64; 2]> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the only requirement for calling the AVX2 kernel is a CPU with AVX2, checked on the line
        // above.
        return unsafe { avx2::histogram(c, top, scale, nb, mean) };
    }
    let mut h = vec![[0.0f64; 2]; nb];
    for &v in c {
        let e = &mut h[bin_index(v, top, scale, nb)];
        e[0] += v - mean;
        e[1] += 1.0;
    }
    h
}

/// At most four runs of bins (first bin, last - first) holding every bin of `bins` (sorted, distinct, < nb):
/// runs of consecutive bins are joined across their smallest gaps until four remain (the bins of the joined
/// gaps are rejected later by the slot table). Unused runs start past the last bin, so they match nothing.
fn wanted_runs(bins: &[usize], nb: usize) -> [(i32, u32); 4] {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &b in bins {
        match runs.last_mut() {
            Some(r) if r.1 + 1 == b => r.1 = b,
            _ => runs.push((b, b)),
        }
    }
    while runs.len() > 4 {
        let g = (1..runs.len()).min_by_key(|&i| runs[i].0 - runs[i - 1].1).unwrap_or(1);
        runs[g - 1].1 = runs[g].1;
        runs.remove(g);
    }
    let mut out = [(nb as i32 + 1, 0); 4];
    for (o, &(b0, b1)) in out.iter_mut().zip(&runs) {
        *o = (b0 as i32, (b1 - b0) as u32);
    }
    out
}

/// Whether bin `b` is in one of `runs` (see [`wanted_runs`]).
#[inline(always)]
fn in_runs(b: usize, runs: &[(i32, u32); 4]) -> bool {
    runs.iter().any(|&(b0, len)| (b as i32).wrapping_sub(b0) as u32 <= len)
}

/// The AVX2 kernels of the passes over the heights. Written with intrinsics: the auto-vectoriser packs the
/// statistics of one point into a register instead of one statistic of four points.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use crate::characterise::iso25178::avx2::lanes;
    use std::arch::x86_64::*;

    /// [`super::sum_max_min`] (same up to the order of the additions).
    #[target_feature(enable = "avx2")]
    pub(super) fn sum_max_min(c: &[f64]) -> (f64, f64, f64) {
        let mut s = _mm256_setzero_pd();
        let (mut hi, mut lo) = (_mm256_set1_pd(f64::NEG_INFINITY), _mm256_set1_pd(f64::INFINITY));
        let mut it = c.chunks_exact(4);
        for g in &mut it {
            let v = _mm256_set_pd(g[3], g[2], g[1], g[0]);
            s = _mm256_add_pd(s, v);
            hi = _mm256_max_pd(v, hi);
            lo = _mm256_min_pd(v, lo);
        }
        let mut r = (
            lanes(s, |x, y| _mm_add_pd(x, y)),
            lanes(hi, |x, y| _mm_max_pd(x, y)),
            lanes(lo, |x, y| _mm_min_pd(x, y)),
        );
        for &v in it.remainder() {
            r = (r.0 + v, r.1.max(v), r.2.min(v));
        }
        r
    }

    /// [`super::histogram`], the bins of four points computed at once (truncating conversion and clamp, as
    /// [`super::bin_index`]); the same counts and sums.
    #[target_feature(enable = "avx2")]
    pub(super) fn histogram(c: &[f64], top: f64, scale: f64, nb: usize, mean: f64) -> Vec<[f64; 2]> {
        let mut h = vec![[0.0f64; 2]; nb];
        let (tv, sv) = (_mm256_set1_pd(top), _mm256_set1_pd(scale));
        let (lo, hi) = (_mm_setzero_si128(), _mm_set1_epi32(nb as i32 - 1));
        let mut it = c.chunks_exact(4);
        for g in &mut it {
            let t = _mm256_mul_pd(_mm256_sub_pd(tv, _mm256_set_pd(g[3], g[2], g[1], g[0])), sv);
            let b = _mm_min_epi32(_mm_max_epi32(_mm256_cvttpd_epi32(t), lo), hi);
            let idx = [
                _mm_extract_epi32::<0>(b),
                _mm_extract_epi32::<1>(b),
                _mm_extract_epi32::<2>(b),
                _mm_extract_epi32::<3>(b),
            ];
            for (&v, &k) in g.iter().zip(&idx) {
                let e = &mut h[k as usize];
                e[0] += v - mean;
                e[1] += 1.0;
            }
        }
        for &v in it.remainder() {
            let e = &mut h[super::bin_index(v, top, scale, nb)];
            e[0] += v - mean;
            e[1] += 1.0;
        }
        h
    }

    /// The groups of four points of `c` of which one lies in a wanted bin ([`super::in_runs`] of its
    /// [`super::bin_index`], eight bins at once in 32-bit lanes). They are collected branch-free (every group
    /// is stored, the write position advances past the hits only) and handed to `take` a block at a time,
    /// with the tail of `c`: a data-dependent branch per group mispredicted on every hit.
    #[target_feature(enable = "avx2")]
    pub(super) fn scan_runs(
        c: &[f64],
        top: f64,
        scale: f64,
        nb: usize,
        runs: &[(i32, u32); 4],
        mut take: impl FnMut(&[f64]),
    ) {
        const BLOCK: usize = 1024;
        let (tv, sv) = (_mm256_set1_pd(top), _mm256_set1_pd(scale));
        let (lo, hi) = (_mm256_setzero_si256(), _mm256_set1_epi32(nb as i32 - 1));
        let start: [__m256i; 4] = std::array::from_fn(|i| _mm256_set1_epi32(runs[i].0));
        let len: [__m256i; 4] = std::array::from_fn(|i| _mm256_set1_epi32(runs[i].1 as i32));
        let bins = |g: &[f64]| {
            let t = _mm256_mul_pd(_mm256_sub_pd(tv, _mm256_set_pd(g[3], g[2], g[1], g[0])), sv);
            _mm256_cvttpd_epi32(t)
        };
        let mut cand = [0.0f64; BLOCK];
        for blk in c.chunks(BLOCK) {
            let mut k = 0;
            let mut it = blk.chunks_exact(8);
            for g in &mut it {
                let b = _mm256_set_m128i(bins(&g[4..]), bins(&g[..4]));
                let b = _mm256_min_epi32(_mm256_max_epi32(b, lo), hi);
                // b in [s, s + len] ⟺ (b - s) as u32 ≤ len ⟺ min_u32(b - s, len) == b - s
                let inside = |i: usize| {
                    let d = _mm256_sub_epi32(b, start[i]);
                    _mm256_cmpeq_epi32(_mm256_min_epu32(d, len[i]), d)
                };
                let any = _mm256_or_si256(
                    _mm256_or_si256(inside(0), inside(1)),
                    _mm256_or_si256(inside(2), inside(3)),
                );
                // Kept by halves of four: groups of eight would double the candidates to bin again.
                let m = _mm256_movemask_ps(_mm256_castsi256_ps(any));
                cand[k..k + 4].copy_from_slice(&g[..4]);
                k += 4 * (m & 0x0f != 0) as usize;
                cand[k..k + 4].copy_from_slice(&g[4..]);
                k += 4 * (m & 0xf0 != 0) as usize;
            }
            take(&cand[..k]);
            take(it.remainder());
        }
    }
}

impl<'a> MaterialRatioCurve<'a> {
    /// Curve of the valid heights of `map`, about their mean (borrows the heights of a complete map).
    ///
    /// # Errors
    /// [`SurfaceError::TooFewPoints`] with fewer than 2 valid points.
    pub fn new(map: &'a HeightMap) -> Result<Self, SurfaceError> {
        match map.heights().as_slice_memory_order() {
            Some(s) if map.is_complete() => Self::build(Cow::Borrowed(s)),
            _ => Self::from_heights(map.valid_heights()),
        }
    }

    /// Curve of a set of heights (m, any order, non-finite values dropped), about their mean.
    ///
    /// # Errors
    /// [`SurfaceError::TooFewPoints`] with fewer than 2 finite heights.
    pub fn from_heights(mut z: Vec<f64>) -> Result<MaterialRatioCurve<'static>, SurfaceError> {
        z.retain(|v| v.is_finite());
        MaterialRatioCurve::build(Cow::Owned(z))
    }

    /// Histogram of finite heights `z`.
    fn build(z: Cow<'a, [f64]>) -> Result<Self, SurfaceError> {
        let n = z.len();
        if n < 2 {
            return Err(SurfaceError::TooFewPoints {
                what: "material ratio curve",
                needed: 2,
                have: n,
            });
        }
        // Fixed CHUNKs, their partial sums added in chunk order: the same bits at any thread count.
        let (total, top, bot) = z
            .par_chunks(CHUNK)
            .map(sum_max_min)
            .collect::<Vec<_>>()
            .into_iter()
            .fold((0.0, f64::NEG_INFINITY, f64::INFINITY), |a, b| {
                (a.0 + b.0, a.1.max(b.1), a.2.min(b.2))
            });
        let mean = total / n as f64;
        let nb = (n / 64).clamp(16, 1 << 20);
        let scale = if top > bot { nb as f64 / (top - bot) } else { 0.0 };
        // One histogram per part of the heights (a partition fixed by n alone), merged in part order.
        let part = pass_part_len(n);
        let hists: Vec<Vec<[f64; 2]>> = z.par_chunks(part).map(|c| histogram(c, top, scale, nb, mean)).collect();
        let (mut cnt, mut sum) = (vec![0usize; nb + 1], vec![0.0f64; nb + 1]);
        for b in 0..nb {
            let (s, k) = hists.iter().fold((0.0, 0.0), |(s, k), h| (s + h[b][0], k + h[b][1]));
            cnt[b + 1] = cnt[b] + k as usize;
            sum[b + 1] = sum[b] + s;
        }
        Ok(Self {
            z,
            mean,
            top,
            bot,
            scale,
            cnt,
            sum,
            cache: Mutex::new(BTreeMap::new()),
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.z.len()
    }

    /// Always false (a curve has at least 2 points); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }

    fn nb(&self) -> usize {
        self.cnt.len() - 1
    }

    /// Bin of a height `c` about the mean.
    fn bin_of(&self, c: f64) -> usize {
        let v = (((self.top - (c + self.mean)) * self.scale).max(0.0)) as usize;
        v.min(self.nb() - 1)
    }

    /// Bin holding rank `k` (0 = highest point).
    fn bin_of_rank(&self, k: usize) -> usize {
        self.cnt.partition_point(|&c| c <= k) - 1
    }

    /// Gather the heights of every bin in `bins` not cached yet, in one pass over the heights, and sort them.
    fn ensure(&self, bins: impl IntoIterator<Item = usize>) {
        let nb = self.nb();
        let missing: Vec<usize> = {
            let cache = self.cache.lock().expect("material ratio cache");
            let mut m: Vec<usize> = bins.into_iter().filter(|b| *b < nb && !cache.contains_key(b)).collect();
            m.sort_unstable();
            m.dedup();
            m
        };
        if missing.is_empty() {
            return;
        }
        // Slot s of bin missing[s] owns flat[off[s]..off[s + 1]] (its count: known from the histogram); every
        // other bin maps to the trash slot, one cell at the end that is overwritten.
        let trash = missing.len();
        let mut slot = vec![trash as u32; nb];
        let mut off = Vec::with_capacity(trash + 1);
        off.push(0);
        for (i, &b) in missing.iter().enumerate() {
            slot[b] = i as u32;
            off.push(off[i] + self.cnt[b + 1] - self.cnt[b]);
        }
        let runs = wanted_runs(&missing, nb);
        let part = pass_part_len(self.z.len());
        let got: Vec<(Vec<f64>, Vec<usize>)> = self
            .z
            .par_chunks(part)
            .map(|c| self.gather(c, &slot, &off, &runs))
            .collect();
        let mut merged: Vec<(usize, Vec<f64>)> = missing
            .iter()
            .enumerate()
            .map(|(i, &b)| {
                let mut v = Vec::with_capacity(off[i + 1] - off[i]);
                for (flat, fill) in &got {
                    v.extend_from_slice(&flat[off[i]..off[i] + fill[i]]);
                }
                (b, v)
            })
            .collect();
        merged
            .par_iter_mut()
            // The heights are finite, so partial_cmp orders them totally (±0 compare equal, harmlessly); it
            // sorts twice as fast as total_cmp.
            .for_each(|(_, v)| v.sort_unstable_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal)));
        let mut cache = self.cache.lock().expect("material ratio cache");
        for (b, v) in merged {
            debug_assert_eq!(v.len(), self.cnt[b + 1] - self.cnt[b]);
            cache.insert(b, Arc::new(v));
        }
    }

    /// The heights (about the mean) of the points of `c` in the gathered bins, stored by slot: slot s (see
    /// `ensure`) fills flat[off[s]..] and returns its fill count. Points are first screened against the `runs`
    /// of gathered bins, eight at a time in AVX2 when the CPU has it (a pass at memory speed); the store is
    /// branch-free (points of other bins go to the trash cell).
    fn gather(&self, c: &[f64], slot: &[u32], off: &[usize], runs: &[(i32, u32); 4]) -> (Vec<f64>, Vec<usize>) {
        let (top, scale, mean, nb) = (self.top, self.scale, self.mean, self.nb());
        let trash = off.len() - 1;
        let mut flat = vec![0.0f64; off[trash] + 1];
        let mut fill = vec![0usize; trash + 1];
        let mut take = |g: &[f64]| {
            for &v in g {
                let s = slot[bin_index(v, top, scale, nb)] as usize;
                flat[off[s] + fill[s]] = v - mean;
                fill[s] += (s != trash) as usize;
            }
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the only requirement for calling the AVX2 kernel is a CPU with AVX2, checked on the line
            // above.
            unsafe { avx2::scan_runs(c, top, scale, nb, runs, &mut take) };
            return (flat, fill);
        }
        for g in c.chunks(8) {
            if g.iter().any(|&v| in_runs(bin_index(v, top, scale, nb), runs)) {
                take(g);
            }
        }
        (flat, fill)
    }

    /// The sorted heights of bin `b` (about the mean, descending); gathers it if needed.
    fn bin_values(&self, b: usize) -> Arc<Vec<f64>> {
        if let Some(v) = self.cache.lock().expect("material ratio cache").get(&b) {
            return v.clone();
        }
        self.ensure([b]);
        self.cache.lock().expect("material ratio cache")[&b].clone()
    }

    /// Height of rank `k` (0 = highest), about the mean.
    fn at_rank(&self, k: usize) -> f64 {
        let b = self.bin_of_rank(k);
        self.bin_values(b)[k - self.cnt[b]]
    }

    /// Σ of the `k` highest heights about the mean.
    fn top_sum(&self, k: usize) -> f64 {
        if k == 0 {
            return 0.0;
        }
        if k >= self.len() {
            return self.sum[self.nb()];
        }
        let b = self.bin_of_rank(k);
        let inside = k - self.cnt[b];
        self.sum[b] + self.bin_values(b)[..inside].iter().sum::<f64>()
    }

    /// The bins a rank-pair query at material ratio `mr` reads (see [`Self::height_at`]).
    fn bins_for_ratio(&self, mr: f64) -> [usize; 2] {
        let n = self.len();
        let u = (mr.clamp(0.0, 1.0) * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
        let k = u.floor() as usize;
        [self.bin_of_rank(k), self.bin_of_rank((k + 1).min(n - 1))]
    }

    /// The bins a level query at `c` reads: the bin of c and the nearest non-empty bins above and below it.
    fn bins_for_level(&self, c: f64) -> [usize; 3] {
        let b = self.bin_of(c);
        let above = (0..b).rev().find(|&q| self.cnt[q + 1] > self.cnt[q]).unwrap_or(b);
        let below = (b + 1..self.nb()).find(|&q| self.cnt[q + 1] > self.cnt[q]).unwrap_or(b);
        [above, b, below]
    }

    /// Smc(mr): the height c (m, about the mean) at which the material ratio is `mr` (fraction; clamped to
    /// [0, 1]); ISO 25178-2 §4.5.2 inverse areal material ratio.
    pub fn height_at(&self, mr: f64) -> f64 {
        let n = self.len();
        let u = mr.clamp(0.0, 1.0) * n as f64 - 0.5;
        if u <= 0.0 {
            return self.top - self.mean;
        }
        if u >= (n - 1) as f64 {
            return self.bot - self.mean;
        }
        self.ensure(self.bins_for_ratio(mr));
        let k = u.floor() as usize;
        let t = u - k as f64;
        let (a, b) = (self.at_rank(k), self.at_rank(k + 1));
        a + t * (b - a)
    }

    /// Number of points strictly above level `c` (about the mean).
    fn count_above(&self, c: f64) -> usize {
        let b = self.bin_of(c);
        self.cnt[b] + self.bin_values(b).partition_point(|&v| v > c)
    }

    /// Smr(c): material ratio (fraction) at height `c` (m, about the mean); ISO 25178-2 §4.5.1. 0 above the
    /// highest point, 1 below the lowest, the inverse of [`Self::height_at`] in between.
    pub fn ratio_at(&self, c: f64) -> f64 {
        let n = self.len();
        if c >= self.top - self.mean {
            return 0.0;
        }
        if c <= self.bot - self.mean {
            return 1.0;
        }
        self.ensure(self.bins_for_level(c));
        // k = number of points strictly above c (≥ 1 and ≤ n-1 here).
        let k = self.count_above(c).clamp(1, n - 1);
        let (hi, lo) = (self.at_rank(k - 1), self.at_rank(k));
        let u = (k - 1) as f64 + if hi > lo { (hi - c) / (hi - lo) } else { 0.0 };
        ((u + 0.5) / n as f64).clamp(0.0, 1.0)
    }

    /// Material volume above level `c` per unit area, Σ max(z - c, 0)/N (m³/m² = m).
    pub fn material_above(&self, c: f64) -> f64 {
        let b = self.bin_of(c);
        let v = self.bin_values(b);
        let inside = v.partition_point(|&x| x > c);
        let k = self.cnt[b] + inside;
        (self.sum[b] + v[..inside].iter().sum::<f64>() - c * k as f64) / self.len() as f64
    }

    /// Void volume below level `c` per unit area, Σ max(c - z, 0)/N (m³/m² = m).
    pub fn void_below(&self, c: f64) -> f64 {
        let n = self.len();
        let b = self.bin_of(c);
        let v = self.bin_values(b);
        let inside = v.partition_point(|&x| x >= c);
        let k = self.cnt[b] + inside;
        let above = self.sum[b] + v[..inside].iter().sum::<f64>();
        (c * (n - k) as f64 - (self.sum[self.nb()] - above)) / n as f64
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
        self.ensure(self.bins_for_ratio(p).into_iter().chain(self.bins_for_ratio(q)));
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
        self.ensure(self.bins_for_ratio(p).into_iter().chain(self.bins_for_ratio(q)));
        self.height_at(p) - self.height_at(q)
    }

    /// The ISO 13565-2 Sk family, constructed as in ../shared/reference/surfaces.md steps 1–6:
    /// 1. the curve above; 2. over all windows [a, a + 40 %] (in whole points, a = point index) the secant with
    ///    the least gradient, z(a) - z(a + 40 %); ties (windows within 1e-12 of the height range of the least,
    ///    e.g. a sampled sinusoid whose first and last windows are mirror images) keep the first window;
    /// 3. the equivalent straight line = least-squares fit of z on mr over the points inside that window;
    /// 4. its values at mr = 0 and 100 % are the core limits, Sk = their difference;
    /// 5. Smr1, Smr2 = material ratios at the limits (0 / 100 % when outside the data);
    /// 6. Spk = 2 A1 / Smr1, Svk = 2 A2 / (1 - Smr2), A1 (A2) the exact area between the curve and the upper
    ///    (lower) limit above (below) it.
    ///
    /// Step 2 without a sort: for each run of windows whose two ends stay in the same two bins, the bins bound
    /// the secant; only runs whose lower bound is within the tie tolerance of the least upper bound can hold
    /// the least window, and only their bins are gathered and scanned exactly.
    pub fn sk_family(&self) -> SkFamily {
        let n = self.len();
        let nb = self.nb();
        let w = ((0.4 * n as f64).round() as usize).clamp(1, n - 1);
        let tol = 1e-12 * (self.top - self.bot).abs();
        // Height bounds of bin b about the mean, widened by 1e-6 of a bin for the rounding of the binning.
        let (hb, m) = if self.scale > 0.0 {
            (1.0 / self.scale, 1e-6 / self.scale)
        } else {
            (0.0, 0.0)
        };
        let hi = |b: usize| self.top - self.mean - b as f64 * hb + m;
        let lo = |b: usize| self.top - self.mean - (b + 1) as f64 * hb - m;
        // Runs (a0, a1, bin of a, bin of a + w) for a in 0..=n-1-w.
        let last = n - 1 - w;
        let mut runs = Vec::new();
        let (mut a, mut bt, mut bb) = (0usize, self.bin_of_rank(0), self.bin_of_rank(w));
        while a <= last {
            let a1 = self.cnt[bt + 1].min(self.cnt[bb + 1] - w).min(last + 1);
            runs.push((a, a1, bt, bb));
            a = a1;
            if a > last {
                break;
            }
            while self.cnt[bt + 1] <= a {
                bt += 1;
            }
            while self.cnt[bb + 1] <= a + w {
                bb += 1;
            }
        }
        let ubest = runs.iter().map(|r| hi(r.2) - lo(r.3)).fold(f64::INFINITY, f64::min);
        let cand: Vec<_> = runs.into_iter().filter(|r| lo(r.2) - hi(r.3) <= ubest + tol).collect();
        let next_nonempty = |b: usize| (b + 1..nb).find(|&q| self.cnt[q + 1] > self.cnt[q]).unwrap_or(b);
        // The levels where the equivalent line will meet the curve (Smr1, Smr2) are only known after the
        // secants; estimated from the histogram alone (window at the first candidate, bins by count and sum),
        // a few bins either side of them are gathered in the same pass as the candidates. This only
        // decides what is cached: a level outside the estimate costs a second pass, never accuracy.
        let level_bins: Vec<usize> = cand
            .first()
            .map(|r| {
                let (upper, lower) = self.line_estimate(r.0, w);
                [upper, lower]
                    .into_iter()
                    .flat_map(|c| {
                        let b = self.bin_of(c);
                        b.saturating_sub(LEVEL_MARGIN)..(b + LEVEL_MARGIN + 1).min(nb)
                    })
                    .collect()
            })
            .unwrap_or_default();
        self.ensure(
            cand.iter()
                .flat_map(|r| [r.2, r.3, next_nonempty(r.3)])
                .chain(level_bins),
        );
        // Exact secants of the candidate runs, each run's two bins fetched once.
        let (mut dmin, mut ds) = (f64::INFINITY, Vec::with_capacity(cand.len()));
        for r in &cand {
            let (vt, vb) = (self.bin_values(r.2), self.bin_values(r.3));
            let (ot, ob) = (self.cnt[r.2], self.cnt[r.3]);
            let d: Vec<f64> = (r.0..r.1).map(|a| vt[a - ot] - vb[a + w - ob]).collect();
            dmin = d.iter().copied().fold(dmin, f64::min);
            ds.push(d);
        }
        let best = cand
            .iter()
            .zip(&ds)
            .find_map(|(r, d)| d.iter().position(|&v| v <= dmin + tol).map(|p| r.0 + p))
            .unwrap_or(0);
        // Least squares z = c0 + c1·mr over points best..=best+w, mr_i = (i + ½)/N; centred sums for accuracy.
        let mcount = (w + 1) as f64;
        let end = best + w + 1;
        let xbar = (best as f64 + 0.5 * w as f64 + 0.5) / n as f64;
        let ybar = (self.top_sum(end) - self.top_sum(best)) / mcount;
        let sxx = (mcount * mcount - 1.0) * mcount / (12.0 * n as f64 * n as f64);
        let (b0, b1) = (self.bin_of_rank(best), self.bin_of_rank(end - 1));
        let mut sxy = 0.0;
        // The two end bins point by point (they are sorted); the bins between by count and sum.
        let mut point_terms = |from: usize, to: usize| {
            let b = self.bin_of_rank(from);
            let (v, o) = (self.bin_values(b), self.cnt[b]);
            for i in from..to {
                sxy += ((i as f64 + 0.5) / n as f64 - xbar) * (v[i - o] - ybar);
            }
        };
        if b0 == b1 {
            point_terms(best, end);
        } else {
            point_terms(best, self.cnt[b0 + 1]);
            point_terms(self.cnt[b1], end);
            if n <= EXACT_WINDOW_MAX {
                // The bins between point by point too: exact.
                self.ensure(b0 + 1..b1);
                for b in b0 + 1..b1 {
                    if self.cnt[b + 1] > self.cnt[b] {
                        point_terms(self.cnt[b], self.cnt[b + 1]);
                    }
                }
            } else {
                let h = if self.scale > 0.0 { 1.0 / self.scale } else { 0.0 };
                for b in b0 + 1..b1 {
                    let c = (self.cnt[b + 1] - self.cnt[b]) as f64;
                    if c > 0.0 {
                        let xb = (self.cnt[b] as f64 + 0.5 * (c - 1.0) + 0.5) / n as f64;
                        sxy += (xb - xbar) * (self.sum[b + 1] - self.sum[b] - c * ybar);
                        // In-bin term Σ(mr - mr_b)(z - z_b) for c uniform order statistics over the bin width h
                        // (E z_(t) falls by h/(c+1) per point): -(h/(c+1)) c (c²-1) / (12 N).
                        sxy -= h / (c + 1.0) * c * (c * c - 1.0) / (12.0 * n as f64);
                    }
                }
            }
        }
        let slope = sxy / sxx;
        let upper = ybar - slope * xbar;
        let lower = upper + slope;
        self.ensure(self.bins_for_level(upper).into_iter().chain(self.bins_for_level(lower)));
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

    /// The equivalent line's levels at mr = 0 and 1 (upper, lower; m about the mean) for the window of `w` + 1
    /// points from rank `best`, from the histogram alone: each bin's points at its count-weighted mean rank
    /// and their sum (a bin cut by the window at its centre height). An estimate for prefetching only.
    fn line_estimate(&self, best: usize, w: usize) -> (f64, f64) {
        let n = self.len() as f64;
        let end = best + w + 1;
        let centre = |b: usize| {
            let h = if self.scale > 0.0 { 1.0 / self.scale } else { 0.0 };
            self.top - self.mean - (b as f64 + 0.5) * h
        };
        let (b0, b1) = (self.bin_of_rank(best), self.bin_of_rank(end - 1));
        // per bin: (count, mean rank, sum of heights) of its points inside the window
        let part = |b: usize| {
            let (k0, k1) = (self.cnt[b].max(best), self.cnt[b + 1].min(end));
            let c = k1.saturating_sub(k0) as f64;
            let whole = k0 == self.cnt[b] && k1 == self.cnt[b + 1];
            let sum = if whole {
                self.sum[b + 1] - self.sum[b]
            } else {
                c * centre(b)
            };
            (c, 0.5 * (k0 + k1) as f64, sum)
        };
        let mcount = (w + 1) as f64;
        let xbar = (best as f64 + 0.5 * w as f64 + 0.5) / n;
        let ybar = (b0..=b1).map(|b| part(b).2).sum::<f64>() / mcount;
        let sxx = (mcount * mcount - 1.0) * mcount / (12.0 * n * n);
        let sxy: f64 = (b0..=b1)
            .map(|b| {
                let (c, k, sum) = part(b);
                (k / n - xbar) * (sum - c * ybar)
            })
            .sum();
        let slope = sxy / sxx;
        let upper = ybar - slope * xbar;
        (upper, upper + slope)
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
        let n = self.len();
        let m = n.min(4000);
        self.ensure((0..m).flat_map(|k| self.bins_for_ratio((k as f64 + 0.5) / m as f64)));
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

    /// The old full-sort construction (sorted heights, prefix sums), kept here as the reference the histogram
    /// curve must reproduce: (window start index, Sk, Spk, Svk, Smr1, Smr2).
    fn sorted_reference(z: &[f64]) -> (usize, f64, f64, f64, f64, f64) {
        let n = z.len();
        let mean = z.iter().sum::<f64>() / n as f64;
        let mut s: Vec<f64> = z.iter().map(|v| v - mean).collect();
        s.sort_by(|a, b| b.total_cmp(a));
        let w = ((0.4 * n as f64).round() as usize).clamp(1, n - 1);
        let tol = 1e-12 * (s[0] - s[n - 1]);
        let dmin = (0..n - w).map(|a| s[a] - s[a + w]).fold(f64::INFINITY, f64::min);
        let best = (0..n - w).find(|&a| s[a] - s[a + w] <= dmin + tol).unwrap();
        let pts: Vec<(f64, f64)> = (best..=best + w).map(|i| ((i as f64 + 0.5) / n as f64, s[i])).collect();
        let (xb, yb) = (
            pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64,
            pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - xb) * (p.1 - yb)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - xb) * (p.0 - xb)).sum();
        let upper = yb - sxy / sxx * xb;
        let lower = upper + sxy / sxx;
        let ratio = |c: f64| {
            let k = s.partition_point(|&v| v > c);
            if k == 0 {
                return 0.0;
            }
            if k == n {
                return 1.0;
            }
            let (hi, lo) = (s[k - 1], s[k]);
            (((k - 1) as f64 + if hi > lo { (hi - c) / (hi - lo) } else { 0.0 }) + 0.5) / n as f64
        };
        let a1: f64 = s.iter().map(|&v| (v - upper).max(0.0)).sum::<f64>() / n as f64;
        let a2: f64 = s.iter().map(|&v| (lower - v).max(0.0)).sum::<f64>() / n as f64;
        let (m1, m2) = (ratio(upper), ratio(lower));
        let spk = if m1 > 0.0 { 2.0 * a1 / m1 } else { 0.0 };
        let svk = if m2 < 1.0 { 2.0 * a2 / (1.0 - m2) } else { 0.0 };
        (best, upper - lower, spk, svk, m1, m2)
    }

    /// Histogram curve = full sort: same least-gradient window (exact scan of the candidate bins), Sk family to
    /// 1e-9 relative (the window interior is summed by bins: the bound in the module doc is ~1e-8 here), and
    /// height_at / ratio_at / material_above to rounding, on a skewed heavy-tailed sample with repeated values.
    #[test]
    fn histogram_curve_matches_full_sort() {
        for npts in [300_000usize, 1_100_000] {
            histogram_curve_case(npts);
        }
    }

    fn histogram_curve_case(npts: usize) {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let z: Vec<f64> = (0..npts)
            .map(|i| {
                let u: f64 = StandardNormal.sample(&mut rng);
                let v = if u < -1.0 { -1.0 + 3.0 * (u + 1.0) } else { 0.6 * u };
                let v = if i % 10 == 0 { (v * 20.0).round() / 20.0 } else { v };
                v * 1e-6
            })
            .collect();
        let c = MaterialRatioCurve::from_heights(z.clone()).unwrap();
        let sk = c.sk_family();
        let (best, rsk, rspk, rsvk, rm1, rm2) = sorted_reference(&z);
        assert_eq!(sk.window_start, best as f64 / z.len() as f64);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-30);
        let errs = (rel(sk.sk, rsk), rel(sk.spk, rspk), rel(sk.svk, rsvk));
        // Exact fit up to EXACT_WINDOW_MAX (rounding: 1e-9); above it the in-bin estimate, whose error is at
        // most (c/M)² ≈ (1000/440k)² ≈ 5e-6 for this sample's tie groups of ~1000 equal heights per bin.
        let tol = if npts <= EXACT_WINDOW_MAX { 1e-9 } else { 1e-5 };
        assert!(
            errs.0 < tol && errs.1 < tol && errs.2 < tol,
            "{npts}: {sk:?} rel errors {errs:?}"
        );
        assert!(
            (sk.smr1 - rm1).abs() < tol && (sk.smr2 - rm2).abs() < tol,
            "{sk:?} {rm1} {rm2}"
        );
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let mut s: Vec<f64> = z.iter().map(|v| v - mean).collect();
        s.sort_by(|a, b| b.total_cmp(a));
        for &mr in &[0.001f64, 0.1, 0.37, 0.8, 0.999] {
            let u = mr * s.len() as f64 - 0.5;
            let k = u.floor() as usize;
            let want = s[k] + (u - k as f64) * (s[k + 1] - s[k]);
            // the mean is summed in parallel chunks here and serially in the test: a few ulp
            assert!((c.height_at(mr) - want).abs() < 1e-12 * 1e-6, "height_at({mr})");
            let lvl = want + 1e-9; // between points, off the tie groups of the rounded heights
            let k = s.partition_point(|&v| v > lvl);
            let r = ((k - 1) as f64 + (s[k - 1] - lvl) / (s[k - 1] - s[k]) + 0.5) / s.len() as f64;
            assert!((c.ratio_at(lvl) - r).abs() < 1e-12, "ratio_at at {mr}");
            let above: f64 = s.iter().map(|&v| (v - want).max(0.0)).sum::<f64>() / s.len() as f64;
            // Σz - c·k cancels near mr = 1 (and the test sums serially): rounding, 1e-9 relative
            let got = c.material_above(want);
            assert!(
                (got - above).abs() < 1e-9 * above,
                "material_above at {mr}: {got} vs {above}"
            );
        }
    }

    /// The gather (run screening, slots, trash cell) returns exactly each requested bin's points: bins are
    /// asked in more than four runs (joined across gaps), including the first and the last bin (which also
    /// takes the lowest point, at t = nb), on heights with ties and an odd count (kernel tails). Checked
    /// against the bins' rank ranges in the fully sorted heights.
    #[test]
    fn gathered_bins_equal_sorted_rank_ranges() {
        let n = 100_003;
        let z: Vec<f64> = (0..n)
            .map(|i| {
                let u = ((i as f64) * 0.618_033_988_749_894_9).fract();
                let v = (u - 0.5).powi(3) * 1e-5;
                if i % 7 == 0 {
                    (v * 1e7).round() * 1e-7
                } else {
                    v
                }
            })
            .collect();
        let c = MaterialRatioCurve::from_heights(z.clone()).unwrap();
        let mean = c.mean;
        let mut s: Vec<f64> = z.iter().map(|v| v - mean).collect();
        s.sort_by(|a, b| b.total_cmp(a));
        let nb = c.nb();
        let bins = [0, 1, 2, 40, 41, 300, 777, 778, 779, 1200, nb / 2, nb - 2, nb - 1];
        c.ensure(bins);
        for b in bins {
            let got = c.bin_values(b);
            assert_eq!(got.len(), c.cnt[b + 1] - c.cnt[b], "bin {b}");
            assert_eq!(&got[..], &s[c.cnt[b]..c.cnt[b + 1]], "bin {b}");
        }
        assert!(c.cnt[nb] - c.cnt[nb - 1] > 0, "the lowest point is in the last bin");
    }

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

    /// Thread-count independence (ARCHITECTURE.md): the curve of 1.1 M skewed heights (several parts of
    /// the histogram and gather passes, the exact-window limit exceeded) gives the same bits for the Sk
    /// family, the probability family, the volumes, Sxp and a few levels with 1 and with 4 threads.
    #[test]
    fn curve_has_the_same_bits_at_1_and_4_threads() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13565);
        let z: Vec<f64> = (0..1_100_000)
            .map(|_| {
                let u: f64 = StandardNormal.sample(&mut rng);
                1e-6 * if u < -1.0 { -0.6 + 4.0 * (u + 1.0) } else { 0.6 * u }
            })
            .collect();
        let all = |z: Vec<f64>| -> Vec<u64> {
            let c = MaterialRatioCurve::from_heights(z).unwrap();
            let (sk, pq, v) = (c.sk_family(), c.probability_family(), c.volumes());
            [
                sk.sk,
                sk.spk,
                sk.svk,
                sk.smr1,
                sk.smr2,
                sk.window_start,
                pq.spq,
                pq.svq,
                pq.smq,
                v.vmp,
                v.vmc,
                v.vvc,
                v.vvv,
                c.sxp(0.025, 0.5),
                c.material_above(0.3e-6),
                c.void_below(-1e-6),
                c.ratio_at(0.1e-6),
                c.height_at(0.37),
            ]
            .iter()
            .map(|x| x.to_bits())
            .collect()
        };
        let pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("rayon pool")
        };
        let one = pool(1).install(|| all(z.clone()));
        let four = pool(4).install(|| all(z.clone()));
        let differ: Vec<usize> = (0..one.len()).filter(|&i| one[i] != four[i]).collect();
        assert!(
            differ.is_empty(),
            "outputs {differ:?} (in the order of the list) differ"
        );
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
