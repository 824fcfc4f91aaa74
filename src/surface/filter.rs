//! ISO 16610-61 areal Gaussian and ISO 16610-71 robust Gaussian regression filters (mask-aware).
//!
//! # Weighting function
//! ISO 16610-61: `s(x, y) = exp(-pi (x^2 + y^2) / (alpha lc)^2) / (alpha lc)^2`, `alpha = sqrt(ln 2 / pi)`,
//! i.e. a Gaussian of standard deviation `sigma = alpha lc / sqrt(2 pi)` (about 0.187 lc) along each axis,
//! with amplitude transmission `exp(-pi (alpha lc / lambda)^2)`: 50 % at the cut-off `lc`. The kernel is
//! sampled at the grid spacing (`dx` along x, `dy` along y: anisotropic grids are handled) and truncated at
//! `round(4 sigma)` samples per side (the same truncation as scipy's `gaussian_filter`, used by surfalize).
//!
//! # Edges and non-measured points: local Gaussian regression
//! There is no periodic wrap-around. At every measured point the filter fits, by weighted least squares
//! with weights `s(x' - x, y' - y) m(x', y')` (`m` = 1 measured, 0 not), a local polynomial and returns
//! its value at the point (Gaussian regression filter, ISO 16610-28 end-effect handling by regression,
//! Seewig 2005, doi:10.1088/1742-6596/13/1/059):
//! * order 0 is the *normalised convolution* `(s * (m z)) / (s * m)`: the renormalised Gaussian of
//!   ISO 16610-28; it keeps constants but bends a tilted plane near an edge or hole (the one-sided window
//!   averages the ramp away from the point: about `0.8 sigma * slope` at a border);
//! * order 1 (local plane) reproduces any plane exactly everywhere, edges and holes included. In the
//!   interior of a complete map the window is symmetric, the slope terms decouple and the result equals
//!   the plain Gaussian convolution, so the ISO 16610-61 transmission is unchanged there.
//!
//! [`gaussian_lowpass`] uses order 1; [`gaussian_regression_lowpass`] lets the caller choose.
//! Non-measured points take no part and come out NaN.
//!
//! # Numerics
//! The kernel is separable, so every 2-D convolution is done as 1-D convolutions along rows, then along
//! columns. Long kernels use rustfft with zero padding to a fast length `>= n + h` (no wrap-around: a
//! circular convolution of that length equals the linear one on the `n` samples kept); short kernels
//! (at most [`DIRECT_MAX_TAPS`] taps, e.g. an S-filter) use direct summation. Two real signals travel as
//! the real and imaginary parts of one complex line (the kernels are real), and moment kernels are paired
//! the same way. FFT plans are made once per length; rayon runs over lines.
use super::{HeightMap, SurfaceError};
use ndarray::Array2;
use rayon::prelude::*;
use rustfft::num_complex::Complex64 as C;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Kernels with at most this many taps are applied by direct summation instead of FFT (measured
/// crossover on the development machine, `examples/bench_filters.rs`).
pub const DIRECT_MAX_TAPS: usize = 25;

/// The ISO 16610-61 Gaussian constant `alpha = sqrt(ln 2 / pi)` (about 0.4697).
pub fn gaussian_alpha() -> f64 {
    (std::f64::consts::LN_2 / std::f64::consts::PI).sqrt()
}

/// Amplitude transmission of the ISO 16610-61 Gaussian low-pass at wavelength `wavelength` for cut-off
/// `cutoff` (same units): `exp(-pi (alpha lc / lambda)^2)` (ISO 16610-61 / 16610-21 eq. (2)).
pub fn gaussian_transmission(cutoff: f64, wavelength: f64) -> f64 {
    (-std::f64::consts::PI * (gaussian_alpha() * cutoff / wavelength).powi(2)).exp()
}

/// Order of the local polynomial in the Gaussian regression filter (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegressionOrder {
    /// Local constant: normalised convolution (renormalised Gaussian, ISO 16610-28). Keeps constants only.
    Zero,
    /// Local plane: keeps planes exactly, also at edges and holes; equals the Gaussian in the interior.
    One,
}

// ---------------------------------------------------------------------------------------------------
// 1-D line convolution machinery
// ---------------------------------------------------------------------------------------------------

/// Kernel indices on an [`Axis`]: `g`, `g + i g1`, `g1`, `g2` with `g(k) = exp(-u^2/2)`, `u = k / sigma`,
/// `g_p = u^p g` (the moment kernels of the local regression).
const K_G0: usize = 0;
const K_G0_IG1: usize = 1;
const K_G1: usize = 2;
const K_G2: usize = 3;

enum Mode {
    Direct,
    Fft {
        len: usize,
        fwd: Arc<dyn Fft<f64>>,
        inv: Arc<dyn Fft<f64>>,
        scratch: usize,
    },
}

/// Convolution along one axis of length `n` with the Gaussian moment kernels of standard deviation
/// `sigma` samples.
struct Axis {
    n: usize,
    h: usize,
    mode: Mode,
    /// taps `k = -h..=h` of each kernel
    taps: Vec<Vec<C>>,
    /// FFT of each kernel placed circularly, divided by the FFT length (FFT mode only)
    spec: Vec<Vec<C>>,
}

/// Smallest `m >= n` of the form `2^a 3^b 5^c` (fast for rustfft).
fn fast_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r % p == 0 {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

impl Axis {
    fn new(n: usize, sigma: f64, planner: &mut FftPlanner<f64>) -> Self {
        // truncation at round(4 sigma) as scipy.ndimage (surfalize); taps beyond n-1 never meet data
        let h = ((4.0 * sigma).round() as usize).min(n.saturating_sub(1));
        let g = |k: isize| {
            let u = k as f64 / sigma;
            (u, (-0.5 * u * u).exp())
        };
        let defs: [fn(f64, f64) -> C; 4] = [
            |_, g| C::new(g, 0.0),
            |u, g| C::new(g, u * g),
            |u, g| C::new(u * g, 0.0),
            |u, g| C::new(u * u * g, 0.0),
        ];
        let hi = h as isize;
        let taps: Vec<Vec<C>> = defs
            .iter()
            .map(|f| {
                (-hi..=hi)
                    .map(|k| {
                        let (u, gk) = g(k);
                        f(u, gk)
                    })
                    .collect()
            })
            .collect();
        if 2 * h + 1 <= DIRECT_MAX_TAPS {
            return Self {
                n,
                h,
                mode: Mode::Direct,
                taps,
                spec: Vec::new(),
            };
        }
        let len = fast_len(n + h);
        let fwd = planner.plan_fft_forward(len);
        let inv = planner.plan_fft_inverse(len);
        let scratch = fwd.get_inplace_scratch_len().max(inv.get_inplace_scratch_len());
        let mut sc = vec![C::new(0.0, 0.0); scratch];
        let spec = taps
            .iter()
            .map(|t| {
                let mut buf = vec![C::new(0.0, 0.0); len];
                for (i, &v) in t.iter().enumerate() {
                    let k = i as isize - hi;
                    buf[k.rem_euclid(len as isize) as usize] = v / len as f64;
                }
                fwd.process_with_scratch(&mut buf, &mut sc);
                buf
            })
            .collect();
        Self {
            n,
            h,
            mode: Mode::Fft { len, fwd, inv, scratch },
            taps,
            spec,
        }
    }

    /// Length of the per-line work buffers.
    fn buf_len(&self) -> usize {
        match &self.mode {
            Mode::Direct => self.n,
            Mode::Fft { len, .. } => *len,
        }
    }

    fn scratch_len(&self) -> usize {
        match &self.mode {
            Mode::Direct => 0,
            Mode::Fft { scratch, .. } => *scratch,
        }
    }

    /// Prepare one input line (`n` values in `spec[..n]` on entry) for [`Self::apply`].
    fn forward(&self, spec: &mut [C], scratch: &mut [C]) {
        if let Mode::Fft { fwd, .. } = &self.mode {
            spec[self.n..].iter_mut().for_each(|v| *v = C::new(0.0, 0.0));
            fwd.process_with_scratch(spec, scratch);
        }
    }

    /// Convolve the prepared line with kernel `k`; the result is in `out[..n]`.
    fn apply(&self, k: usize, spec: &[C], out: &mut [C], scratch: &mut [C]) {
        match &self.mode {
            Mode::Direct => {
                let taps = &self.taps[k];
                let n = self.n;
                let h = self.h;
                for (i, o) in out[..n].iter_mut().enumerate() {
                    // out[i] = sum_t taps[t] * in[i - (t - h)], inside 0..n only (zero padding)
                    let lo = (i + h + 1).saturating_sub(n);
                    let hi = (i + h).min(2 * h);
                    let mut acc = C::new(0.0, 0.0);
                    if k == K_G0_IG1 {
                        for t in lo..=hi {
                            acc += taps[t] * spec[i + h - t];
                        }
                    } else {
                        // real kernel: half the multiplications
                        for t in lo..=hi {
                            acc += spec[i + h - t] * taps[t].re;
                        }
                    }
                    *o = acc;
                }
            }
            Mode::Fft { inv, .. } => {
                for ((o, s), g) in out.iter_mut().zip(spec).zip(&self.spec[k]) {
                    *o = s * g;
                }
                inv.process_with_scratch(out, scratch);
            }
        }
    }
}

/// First pass, along rows: line `r` (0..lines) is filled by `fill`, convolved with each kernel of `ks`;
/// outputs are interleaved: `out[(r * ks.len() + q) * n + i]`.
fn row_pass(lines: usize, axis: &Axis, ks: &[usize], fill: impl Fn(usize, &mut [C]) + Sync) -> Vec<C> {
    let n = axis.n;
    let nk = ks.len();
    let mut out = vec![C::new(0.0, 0.0); lines * nk * n];
    out.par_chunks_mut(nk * n).enumerate().for_each_init(
        || {
            (
                vec![C::new(0.0, 0.0); axis.buf_len()],
                vec![C::new(0.0, 0.0); axis.buf_len()],
                vec![C::new(0.0, 0.0); axis.scratch_len()],
            )
        },
        |(spec, work, scratch), (r, dst)| {
            fill(r, &mut spec[..n]);
            axis.forward(spec, scratch);
            for (q, &k) in ks.iter().enumerate() {
                axis.apply(k, spec, work, scratch);
                dst[q * n..(q + 1) * n].copy_from_slice(&work[..n]);
            }
        },
    );
    out
}

/// Final pass, along columns: each input (line-major, `lines` lines of `axis.n`) is prepared once per
/// line, the `(input, kernel)` pairs of `plan` are evaluated, and `combine(line, i, outputs)` turns the
/// outputs at point `i` into the result. Returns `lines * n` values, line-major.
fn final_pass(
    lines: usize,
    axis: &Axis,
    inputs: &[&[C]],
    plan: &[(usize, usize)],
    combine: impl Fn(usize, usize, &[C]) -> f64 + Sync,
) -> Vec<f64> {
    let n = axis.n;
    let bl = axis.buf_len();
    let mut out = vec![0.0; lines * n];
    out.par_chunks_mut(n).enumerate().for_each_init(
        || {
            (
                vec![C::new(0.0, 0.0); bl * inputs.len()],
                vec![C::new(0.0, 0.0); bl * plan.len()],
                vec![C::new(0.0, 0.0); plan.len()],
                vec![C::new(0.0, 0.0); axis.scratch_len()],
            )
        },
        |(specs, outs, vals, scratch), (l, dst)| {
            for (q, input) in inputs.iter().enumerate() {
                let s = &mut specs[q * bl..(q + 1) * bl];
                s[..n].copy_from_slice(&input[l * n..(l + 1) * n]);
                axis.forward(s, scratch);
            }
            for (p, &(q, k)) in plan.iter().enumerate() {
                axis.apply(
                    k,
                    &specs[q * bl..(q + 1) * bl],
                    &mut outs[p * bl..(p + 1) * bl],
                    scratch,
                );
            }
            for (i, d) in dst.iter_mut().enumerate() {
                for (p, v) in vals.iter_mut().enumerate() {
                    *v = outs[p * bl + i];
                }
                *d = combine(l, i, vals);
            }
        },
    );
    out
}

/// Values per block of [`ordered_sum`].
const SUM_BLOCK: usize = 1 << 16;

/// Σ z over fixed blocks of [`SUM_BLOCK`] values (each summed in 4 lanes), the block sums added in block
/// order: the same bits at any thread count (rayon's `sum` splits where work is stolen).
fn ordered_sum(z: &[f64]) -> f64 {
    z.par_chunks(SUM_BLOCK)
        .map(|c| {
            let mut s = [0.0f64; 4];
            let it = c.chunks_exact(4);
            let rem = it.remainder();
            for x in it {
                for (a, v) in s.iter_mut().zip(x) {
                    *a += v;
                }
            }
            (s[0] + s[1]) + (s[2] + s[3]) + rem.iter().sum::<f64>()
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// Transpose block `src[r * stride + offset + j]` (`rows` x `cols`) into `dst[j * rows + r]`.
fn transpose<T: Copy + Send + Sync + Default>(
    src: &[T],
    rows: usize,
    cols: usize,
    stride: usize,
    offset: usize,
) -> Vec<T> {
    const B: usize = 32;
    let mut dst = vec![T::default(); rows * cols];
    dst.par_chunks_mut(rows * B).enumerate().for_each(|(jb, chunk)| {
        let j0 = jb * B;
        let nj = chunk.len() / rows;
        for r0 in (0..rows).step_by(B) {
            for r in r0..(r0 + B).min(rows) {
                let s = &src[r * stride + offset + j0..r * stride + offset + j0 + nj];
                for (dj, &v) in s.iter().enumerate() {
                    chunk[dj * rows + r] = v;
                }
            }
        }
    });
    dst
}

/// Solve the 3x3 local-plane normal equations for the constant term; falls back to the zero-order value
/// when the window's points do not determine a plane (isolated points, a single valid line).
#[inline]
#[allow(clippy::too_many_arguments)]
fn plane_constant(a00: f64, a10: f64, a01: f64, a20: f64, a11: f64, a02: f64, f00: f64, f10: f64, f01: f64) -> f64 {
    // Cramer's rule on [a00 a10 a01; a10 a20 a11; a01 a11 a02] (c0 c1 c2)^T = (f00 f10 f01)^T
    let m11 = a20 * a02 - a11 * a11;
    let m12 = a10 * a02 - a11 * a01;
    let m13 = a10 * a11 - a20 * a01;
    let det = a00 * m11 - a10 * m12 + a01 * m13;
    let scale = a00 * a20 * a02;
    if !(det > 1e-9 * scale) {
        return f00 / a00;
    }
    (f00 * m11 - f10 * m12 + f01 * m13) / det
}

/// The two axes for `map` at `cutoff`.
fn axes(map: &HeightMap, cutoff: f64, what: &'static str) -> Result<(Axis, Axis), SurfaceError> {
    if !(cutoff.is_finite() && cutoff > 0.0) {
        return Err(SurfaceError::BadArgument {
            what,
            detail: format!("cut-off {cutoff} m must be positive and finite"),
        });
    }
    let sig = gaussian_alpha() * cutoff / (2.0 * std::f64::consts::PI).sqrt();
    let mut planner = FftPlanner::new();
    let ax = Axis::new(map.nx(), sig / map.dx(), &mut planner);
    let ay = Axis::new(map.ny(), sig / map.dy(), &mut planner);
    Ok((ax, ay))
}

/// Columns per work item of the column pass of [`plane_regression_complete`]: the block's results (1 MB at
/// 2048 rows) are written back row by row, 512 contiguous bytes per row (strided rows of fewer bytes cost a
/// TLB and cache miss each).
const COL_BLOCK: usize = 64;

/// Rows per work item of the row pass of [`plane_regression_complete`]: one tile of the intermediate
/// array, `ROW_BLOCK` consecutive complex values (512 bytes) per slot.
const ROW_BLOCK: usize = 32;

/// One column line of the column pass of [`plane_regression_complete`].
#[derive(Clone, Copy)]
enum Slot {
    /// Column `j` as `(g*z)(j) + i (g1*z)(j)`: an edge column, where the x slope term is needed.
    Single(usize),
    /// Columns `j` and `j + 1` as `(g*z)(j) + i (g*z)(j + 1)`: interior columns (full x window, first
    /// x moment 0), where `g1*z` is not needed.
    Pair(usize),
}

/// The slots of the column block `c0..c1` (x window half-width `h`, `nx` columns): interior columns in
/// pairs (an odd one left over is a single), edge columns single.
fn block_slots(c0: usize, c1: usize, h: usize, nx: usize, out: &mut Vec<Slot>) {
    let interior = |j: usize| j >= h && j + h < nx;
    let mut j = c0;
    while j < c1 {
        if interior(j) && j + 1 < c1 && interior(j + 1) {
            out.push(Slot::Pair(j));
            j += 2;
        } else {
            out.push(Slot::Single(j));
            j += 1;
        }
    }
}

/// `out = g (Ra + i Rb)`, where `Ra`, `Rb` are the spectra of the real parts of two complex lines given by
/// their spectra `a`, `b` (all of one length L): `Ra[k] = (A[k] + conj A[-k]) / 2`. The inverse of `out` is
/// then `g * Re(a) + i g * Re(b)` for a real kernel `g`.
fn paired_real_parts(a: &[C], b: &[C], g: &[C], out: &mut [C]) {
    let pair = |a: C, am: C, b: C, bm: C, g: C| {
        let (ra, rb) = ((a + am.conj()) * 0.5, (b + bm.conj()) * 0.5);
        (ra + C::new(-rb.im, rb.re)) * g
    };
    out[0] = pair(a[0], a[0], b[0], b[0], g[0]);
    // k and -k = L - k for k >= 1: the tails run forwards and backwards (no index modulo per element)
    let fwd = a[1..].iter().zip(&b[1..]);
    let bwd = a[1..].iter().rev().zip(b[1..].iter().rev());
    for ((o, &g), ((&ak, &bk), (&am, &bm))) in out[1..].iter_mut().zip(&g[1..]).zip(fwd.zip(bwd)) {
        *o = pair(ak, am, bk, bm, g);
    }
}

/// First-order Gaussian regression of a complete map with FFT-mode axes (same equations as the general
/// path of [`regression`], see the module doc), returning `z - w` instead of `w` when `highpass`:
/// * rows, two at a time as one complex line `z_r + i z_(r+1)`: one forward FFT, two inverse FFTs give the
///   x-convolutions `A = g*z` and `B = g1*z` of both rows. They are stored column-major by [`Slot`]: an
///   edge column as `A + i B`, two interior columns as `A_j + i A_(j+1)` (there the first x moment of the
///   window is 0, so `B` is not needed), written in blocks of [`ROW_BLOCK`] rows;
/// * columns, in blocks of [`COL_BLOCK`]: an interior pair needs one forward and two inverse FFTs for
///   `F00` (with `g`) and `F01` (with `g1`) of both columns; two edge columns need two forward FFTs, one
///   inverse each for `F00 + i F10`, and one shared inverse for both `F01` (the spectra of their real parts,
///   paired): 2.5 FFTs per edge column, 1.5 per interior column;
/// * the weight moments are products of 1-D edge profiles (all weights 1), and the 3x3 local-plane system is
///   solved per point; the block is written back row by row. In the interior the profiles are those of a
///   full window and the result is the plain Gaussian convolution.
fn plane_regression_complete(map: &HeightMap, ax: &Axis, ay: &Axis, highpass: bool) -> Array2<f64> {
    let (ny, nx) = (map.ny(), map.nx());
    let zstd = map.heights().as_standard_layout();
    let z = zstd.as_slice().expect("standard layout after as_standard_layout");
    // z - mean in the FFT lines: the rounding is then relative to the roughness, not to an offset.
    let mean = ordered_sum(z) / z.len() as f64;
    let profile = |a: &Axis, k: usize| -> Vec<f64> {
        let bl = a.buf_len();
        let mut spec = vec![C::new(0.0, 0.0); bl];
        let mut out = vec![C::new(0.0, 0.0); bl];
        let mut scratch = vec![C::new(0.0, 0.0); a.scratch_len()];
        spec[..a.n].iter_mut().for_each(|v| *v = C::new(1.0, 0.0));
        a.forward(&mut spec, &mut scratch);
        a.apply(k, &spec, &mut out, &mut scratch);
        out[..a.n].iter().map(|c| c.re).collect()
    };
    let (x0, mut x1, x2) = (profile(ax, K_G0), profile(ax, K_G1), profile(ax, K_G2));
    let (y0, y1, y2) = (profile(ay, K_G0), profile(ay, K_G1), profile(ay, K_G2));
    // Full x window: the first moment of the (antisymmetric) g1 is 0 exactly; the FFT leaves ~1e-16 of p0.
    let hx = ax.h;
    for (j, v) in x1.iter_mut().enumerate() {
        if j >= hx && j + hx < nx {
            *v = 0.0;
        }
    }
    // Per-row factors of the 3x3 solution (see the column pass): q0 q2 - q1², 1/(q0 (q0 q2 - q1²)), the
    // conditioning ratio (q0 q2 - q1²)/(q0 q2) (plane_constant's fallback test, factorised).
    let dqs: Vec<f64> = (0..ny).map(|i| y0[i] * y2[i] - y1[i] * y1[i]).collect();
    let inv_qs: Vec<f64> = (0..ny).map(|i| 1.0 / (y0[i] * dqs[i])).collect();
    let rqs: Vec<f64> = (0..ny).map(|i| dqs[i] / (y0[i] * y2[i])).collect();
    // Slots, block by block: block b owns slots blk[b]..blk[b + 1].
    let mut slots = Vec::with_capacity(nx);
    let mut blk = vec![0usize];
    for c0 in (0..nx).step_by(COL_BLOCK) {
        block_slots(c0, (c0 + COL_BLOCK).min(nx), hx, nx, &mut slots);
        blk.push(slots.len());
    }
    // Row pass, tiled: slot s of row i = rb * ROW_BLOCK + q is t[(rb * nslots + s) * ROW_BLOCK + q]; a work
    // item writes one tile (its rows of every slot), contiguous.
    let nslots = slots.len();
    // Row stride of the row pass's local results: nx + 8 keeps the 32 rows read per slot in distinct L1 sets.
    let ls = nx + 8;
    let mut t = big_vec(ny.div_ceil(ROW_BLOCK) * nslots * ROW_BLOCK, C::new(0.0, 0.0));
    {
        let (bl, sl) = (ax.buf_len(), ax.scratch_len());
        let slots = &slots[..];
        t.par_chunks_mut(nslots * ROW_BLOCK).enumerate().for_each_init(
            || {
                (
                    vec![C::new(0.0, 0.0); bl],
                    vec![C::new(0.0, 0.0); bl],
                    vec![C::new(0.0, 0.0); bl],
                    vec![C::new(0.0, 0.0); sl],
                    vec![0.0f64; ls * ROW_BLOCK],
                    vec![0.0f64; ls * ROW_BLOCK],
                )
            },
            |(spec, w0, w1, scratch, la, lb), (item, tile)| {
                let r0 = item * ROW_BLOCK;
                let r1 = (r0 + ROW_BLOCK).min(ny);
                let nr = r1 - r0;
                // la[q * ls + j] = (g*z)(row r0 + q, column j), lb the same with g1.
                for q in (0..nr).step_by(2) {
                    let two = q + 1 < nr;
                    let a = &z[(r0 + q) * nx..(r0 + q + 1) * nx];
                    if two {
                        let b = &z[(r0 + q + 1) * nx..(r0 + q + 2) * nx];
                        for ((s, &u), &v) in spec.iter_mut().zip(a).zip(b) {
                            *s = C::new(u - mean, v - mean);
                        }
                    } else {
                        for (s, &u) in spec.iter_mut().zip(a) {
                            *s = C::new(u - mean, 0.0);
                        }
                    }
                    ax.forward(spec, scratch);
                    ax.apply(K_G0, spec, w0, scratch);
                    ax.apply(K_G1, spec, w1, scratch);
                    for j in 0..nx {
                        la[q * ls + j] = w0[j].re;
                        lb[q * ls + j] = w1[j].re;
                        if two {
                            la[(q + 1) * ls + j] = w0[j].im;
                            lb[(q + 1) * ls + j] = w1[j].im;
                        }
                    }
                }
                for (s, slot) in slots.iter().enumerate() {
                    let dst = &mut tile[s * ROW_BLOCK..s * ROW_BLOCK + nr];
                    match *slot {
                        Slot::Single(j) => {
                            for (q, d) in dst.iter_mut().enumerate() {
                                *d = C::new(la[q * ls + j], lb[q * ls + j]);
                            }
                        }
                        Slot::Pair(j) => {
                            for (q, d) in dst.iter_mut().enumerate() {
                                *d = C::new(la[q * ls + j], la[q * ls + j + 1]);
                            }
                        }
                    }
                }
            },
        );
    }
    // Column pass straight into the row-major result: disjoint column blocks of one array.
    let mut out = Array2::from_shape_vec((ny, nx), big_vec(ny * nx, 0.0)).expect("ny * nx values");
    let blocks: Vec<_> = out.axis_chunks_iter_mut(ndarray::Axis(1), COL_BLOCK).collect();
    let (bl, sl) = (ay.buf_len(), ay.scratch_len());
    let (t, slots, blk) = (&t[..], &slots[..], &blk[..]);
    // Column stride of the block's results: ny + 8, not ny, so that the 64 values read per output row do
    // not all fall into one L1 cache set (a power-of-two ny would make the stride a multiple of 4 KB).
    let cs = ny + 8;
    let g1spec = match &ay.mode {
        Mode::Fft { .. } => &ay.spec[K_G1][..],
        Mode::Direct => unreachable!("plane_regression_complete needs FFT-mode axes"),
    };
    blocks.into_par_iter().enumerate().for_each_init(
        || {
            (
                [vec![C::new(0.0, 0.0); bl], vec![C::new(0.0, 0.0); bl]],
                [vec![C::new(0.0, 0.0); bl], vec![C::new(0.0, 0.0); bl]],
                vec![C::new(0.0, 0.0); bl],
                vec![C::new(0.0, 0.0); sl],
                vec![0.0f64; cs * COL_BLOCK],
            )
        },
        |(lines, c0s, c1, scratch, cols), (b, mut view)| {
            let j0 = b * COL_BLOCK;
            let nb = view.ncols();
            let prof = Profiles {
                y0: &y0,
                y1: &y1,
                y2: &y2,
                dqs: &dqs,
                inv_qs: &inv_qs,
                rqs: &rqs,
            };
            let px = |j: usize| [x0[j], x1[j], x2[j]];
            let col = |j: usize| (j - j0) * cs..(j - j0) * cs + ny;
            let load = |s: usize, line: &mut [C], scratch: &mut [C]| {
                for (rb, part) in line[..ny].chunks_mut(ROW_BLOCK).enumerate() {
                    let o = (rb * nslots + s) * ROW_BLOCK;
                    part.copy_from_slice(&t[o..o + part.len()]);
                }
                ay.forward(line, scratch);
            };
            let mut pending: Option<(usize, usize)> = None; // (slot, column) of a single waiting for a partner
            for s in blk[b]..blk[b + 1] {
                match slots[s] {
                    Slot::Pair(j) => {
                        load(s, &mut lines[0], scratch);
                        ay.apply(K_G0, &lines[0], &mut c0s[0], scratch);
                        ay.apply(K_G1, &lines[0], c1, scratch);
                        let (o0, o1) = (&c0s[0][..ny], &c1[..ny]);
                        solve_column(
                            px(j),
                            &prof,
                            &mut cols[col(j)],
                            o0.iter().zip(o1).map(|(a, c)| (a.re, 0.0, c.re)),
                        );
                        solve_column(
                            px(j + 1),
                            &prof,
                            &mut cols[col(j + 1)],
                            o0.iter().zip(o1).map(|(a, c)| (a.im, 0.0, c.im)),
                        );
                    }
                    Slot::Single(j) => match pending.take() {
                        None => {
                            load(s, &mut lines[1], scratch);
                            pending = Some((s, j));
                        }
                        Some((_, jp)) => {
                            load(s, &mut lines[0], scratch);
                            // F01 of both: inverse of g1 times the spectra of the real parts as one line.
                            let (la, lb) = (&lines[1], &lines[0]);
                            paired_real_parts(la, lb, g1spec, c1);
                            if let Mode::Fft { inv, .. } = &ay.mode {
                                inv.process_with_scratch(c1, scratch);
                            }
                            for q in 0..2 {
                                ay.apply(K_G0, &lines[1 - q], &mut c0s[q], scratch);
                            }
                            let (oa, ob, o1) = (&c0s[0][..ny], &c0s[1][..ny], &c1[..ny]);
                            solve_column(
                                px(jp),
                                &prof,
                                &mut cols[col(jp)],
                                oa.iter().zip(o1).map(|(a, c)| (a.re, a.im, c.re)),
                            );
                            solve_column(
                                px(j),
                                &prof,
                                &mut cols[col(j)],
                                ob.iter().zip(o1).map(|(a, c)| (a.re, a.im, c.im)),
                            );
                        }
                    },
                }
            }
            if let Some((_, j)) = pending {
                ay.apply(K_G0, &lines[1], &mut c0s[0], scratch);
                ay.apply(K_G1, &lines[1], c1, scratch);
                let (o0, o1) = (&c0s[0][..ny], &c1[..ny]);
                solve_column(
                    px(j),
                    &prof,
                    &mut cols[col(j)],
                    o0.iter().zip(o1).map(|(a, c)| (a.re, a.im, c.re)),
                );
            }
            // Back to the row-major result, row by row.
            // In 8-row strips: each column's 8 values are one cache line of `cols`, read once per strip.
            let mut strip = [[0.0f64; COL_BLOCK]; 8];
            for i0 in (0..ny).step_by(8) {
                let m = (ny - i0).min(8);
                for q in 0..nb {
                    let c = &cols[q * cs + i0..q * cs + i0 + m];
                    for (r, &v) in c.iter().enumerate() {
                        strip[r][q] = v + mean;
                    }
                }
                for (r, st) in strip.iter().enumerate().take(m) {
                    let i = i0 + r;
                    let mut row = view.row_mut(i);
                    let Some(dst) = row.as_slice_mut() else {
                        unreachable!("rows of a column block of a standard-layout array are contiguous")
                    };
                    if highpass {
                        let zr = &z[i * nx + j0..i * nx + j0 + nb];
                        for ((d, &v), &zz) in dst.iter_mut().zip(st).zip(zr) {
                            *d = zz - v;
                        }
                    } else {
                        dst.copy_from_slice(&st[..nb]);
                    }
                }
            }
        },
    );
    out
}

/// A vector of `n` copies of `v` whose memory the kernel is asked to back with transparent huge pages
/// (Linux `madvise(MADV_HUGEPAGE)`; a no-op elsewhere or when refused). The filter's intermediate arrays
/// are tens of MB, written once and read once: with 4 KB pages a fifth of the filter's time went to page
/// faults, and the strided tile reads of the column pass miss the TLB on every row.
pub(crate) fn big_vec<T: Clone>(n: usize, v: T) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(n);
    #[cfg(target_os = "linux")]
    {
        extern "C" {
            fn madvise(addr: *mut std::ffi::c_void, len: usize, advice: i32) -> i32;
        }
        const MADV_HUGEPAGE: i32 = 14;
        const HUGE: usize = 2 << 20;
        let start = out.as_mut_ptr() as usize;
        let end = start + n * std::mem::size_of::<T>();
        // the whole 2 MB pages inside the allocation (madvise wants a page-aligned start)
        let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if b > a {
            // SAFETY: [a, b) lies inside the allocation just made, not yet touched; madvise only changes how
            // the kernel backs those pages (a failure is harmless: ordinary pages).
            unsafe {
                madvise(a as *mut std::ffi::c_void, b - a, MADV_HUGEPAGE);
            }
        }
    }
    out.resize(n, v);
    out
}

/// The y edge profiles of [`plane_regression_complete`] and the per-row factors derived from them.
struct Profiles<'a> {
    y0: &'a [f64],
    y1: &'a [f64],
    y2: &'a [f64],
    dqs: &'a [f64],
    inv_qs: &'a [f64],
    rqs: &'a [f64],
}

/// The constant of the local plane at every row of one column, from that column's x profiles
/// `p = (p0, p1, p2)` and its `(F00, F10, F01)` per row (the 3x3 system of [`plane_constant`] with
/// separable moments), into `col` (without the mean).
#[inline]
fn solve_column(p: [f64; 3], pr: &Profiles, col: &mut [f64], f: impl Iterator<Item = (f64, f64, f64)>) {
    let [p0, p1, p2] = p;
    let dp = p0 * p2 - p1 * p1;
    let (inv_p, rp) = (1.0 / (p0 * dp), dp / (p0 * p2));
    for (i, (o, (f00, f10, f01))) in col.iter_mut().zip(f).enumerate() {
        let (q0, q1, q2, dq) = (pr.y0[i], pr.y1[i], pr.y2[i], pr.dqs[i]);
        // Separable moments: the determinant factorises, det = a00 (p0 p2 - p1²)(q0 q2 - q1²).
        *o = if rp * pr.rqs[i] > 1e-9 {
            let m11 = p0 * p2 * q0 * q2 - p1 * p1 * q1 * q1;
            (f00 * m11 - f10 * p0 * p1 * dq - f01 * q0 * q1 * dp) * inv_p * pr.inv_qs[i]
        } else {
            f00 / (p0 * q0)
        };
    }
}

/// Gaussian regression of `z` with point weights `w` (`None`: 1 on measured points, 0 elsewhere).
/// Returns the reference surface, NaN where not measured (or where the window holds no weight).
fn regression(map: &HeightMap, w: Option<&[f64]>, order: RegressionOrder, ax: &Axis, ay: &Axis) -> Array2<f64> {
    if order == RegressionOrder::One && w.is_none() && map.is_complete() {
        if let (Mode::Fft { .. }, Mode::Fft { .. }) = (&ax.mode, &ay.mode) {
            return plane_regression_complete(map, ax, ay, false);
        }
    }
    let (ny, nx) = (map.ny(), map.nx());
    // a HeightMap may hold a non-standard (e.g. Fortran-order) array: work on a row-major view
    let valid_std = map.valid().as_standard_layout();
    let valid = valid_std.as_slice().expect("standard layout after as_standard_layout");
    // Work on (z - mean) / rms: the filter is linear and keeps constants, and O(1) heights next to O(1)
    // weights in one complex FFT line keep the rounding of each relative to its own size.
    let (mut sum, mut sum2, mut cnt) = (0.0, 0.0, 0.0);
    for (&zz, &m) in map.heights().iter().zip(valid) {
        if m {
            sum += zz;
            cnt += 1.0;
        }
    }
    let mean = if cnt > 0.0 { sum / cnt } else { 0.0 };
    for (&zz, &m) in map.heights().iter().zip(valid) {
        if m {
            sum2 += (zz - mean) * (zz - mean);
        }
    }
    let rms = if cnt > 0.0 && sum2 > 0.0 {
        (sum2 / cnt).sqrt()
    } else {
        1.0
    };
    let zn: Vec<f64> = map.heights().iter().map(|&zz| (zz - mean) / rms).collect();
    let z = &zn[..];
    let weight = |idx: usize| match w {
        Some(w) => w[idx],
        None => {
            if valid[idx] {
                1.0
            } else {
                0.0
            }
        }
    };
    // a window whose total weight is below this fraction of a full window's holds no data
    let full: f64 = ax.taps[K_G0].iter().map(|c| c.re).sum::<f64>() * ay.taps[K_G0].iter().map(|c| c.re).sum::<f64>();
    let empty = 1e-12 * full;
    // combine closures get (column j = line, row i)
    let out_t: Vec<f64> = match order {
        RegressionOrder::Zero => {
            let rows = row_pass(ny, ax, &[K_G0], |r, line| {
                for (j, v) in line.iter_mut().enumerate() {
                    let idx = r * nx + j;
                    let wi = weight(idx);
                    *v = if wi > 0.0 {
                        C::new(wi * z[idx], wi)
                    } else {
                        C::new(0.0, 0.0)
                    };
                }
            });
            let t = transpose(&rows, ny, nx, nx, 0);
            drop(rows);
            final_pass(nx, ay, &[&t], &[(0, K_G0)], |j, i, o| {
                if !valid[i * nx + j] || !(o[0].im > empty) {
                    f64::NAN
                } else {
                    o[0].re / o[0].im
                }
            })
        }
        RegressionOrder::One if w.is_none() && map.is_complete() => {
            // weights all 1: the weight moments are products of 1-D edge profiles
            let profile = |a: &Axis, k: usize| -> Vec<f64> {
                let bl = a.buf_len();
                let mut spec = vec![C::new(0.0, 0.0); bl];
                let mut out = vec![C::new(0.0, 0.0); bl];
                let mut scratch = vec![C::new(0.0, 0.0); a.scratch_len()];
                spec[..a.n].iter_mut().for_each(|v| *v = C::new(1.0, 0.0));
                a.forward(&mut spec, &mut scratch);
                a.apply(k, &spec, &mut out, &mut scratch);
                out[..a.n].iter().map(|c| c.re).collect()
            };
            let (x0, x1, x2) = (profile(ax, K_G0), profile(ax, K_G1), profile(ax, K_G2));
            let (y0, y1, y2) = (profile(ay, K_G0), profile(ay, K_G1), profile(ay, K_G2));
            // rows: z with g + i g1 -> (g*z, g1*z)
            let rows = row_pass(ny, ax, &[K_G0_IG1], |r, line| {
                for (v, &zz) in line.iter_mut().zip(&z[r * nx..(r + 1) * nx]) {
                    *v = C::new(zz, 0.0);
                }
            });
            let t = transpose(&rows, ny, nx, nx, 0);
            drop(rows);
            final_pass(nx, ay, &[&t], &[(0, K_G0), (0, K_G1)], |j, i, o| {
                let (f00, f10, f01) = (o[0].re, o[0].im, o[1].re);
                plane_constant(
                    x0[j] * y0[i],
                    x1[j] * y0[i],
                    x0[j] * y1[i],
                    x2[j] * y0[i],
                    x1[j] * y1[i],
                    x0[j] * y2[i],
                    f00,
                    f10,
                    f01,
                )
            })
        }
        RegressionOrder::One => {
            let rows = row_pass(ny, ax, &[K_G0, K_G1, K_G2], |r, line| {
                for (j, v) in line.iter_mut().enumerate() {
                    let idx = r * nx + j;
                    let wi = weight(idx);
                    *v = if wi > 0.0 {
                        C::new(wi * z[idx], wi)
                    } else {
                        C::new(0.0, 0.0)
                    };
                }
            });
            let t0 = transpose(&rows, ny, nx, 3 * nx, 0);
            let t1 = transpose(&rows, ny, nx, 3 * nx, nx);
            let t2 = transpose(&rows, ny, nx, 3 * nx, 2 * nx);
            drop(rows);
            // (F00,A00) (F01,A01) (.,A02) (F10,A10) (.,A11) (.,A20)
            let plan = [(0, K_G0), (0, K_G1), (0, K_G2), (1, K_G0), (1, K_G1), (2, K_G0)];
            final_pass(nx, ay, &[&t0, &t1, &t2], &plan, |j, i, o| {
                if !valid[i * nx + j] || !(o[0].im > empty) {
                    return f64::NAN;
                }
                plane_constant(
                    o[0].im, o[3].im, o[1].im, o[5].im, o[4].im, o[2].im, o[0].re, o[3].re, o[1].re,
                )
            })
        }
    };
    let back: Vec<f64> = transpose(&out_t, nx, ny, ny, 0)
        .into_iter()
        .map(|v| v * rms + mean)
        .collect();
    let mut a = Array2::from_shape_vec((ny, nx), back).expect("shape matches");
    ndarray::Zip::from(&mut a).and(map.valid()).for_each(|v, &m| {
        if !m {
            *v = f64::NAN
        }
    });
    a
}

// ---------------------------------------------------------------------------------------------------
// Public filters
// ---------------------------------------------------------------------------------------------------

/// ISO 16610-61 areal Gaussian low-pass (the mean surface) at cut-off `cutoff` (m), with first-order
/// Gaussian regression at edges and holes (see the module doc): planes pass unchanged everywhere, the
/// interior of a complete map gets the plain Gaussian convolution (50 % transmission at `cutoff`).
/// Also the S-filter (small `cutoff` = lambda_s). Non-measured points stay NaN.
///
/// # Errors
/// [`SurfaceError::BadArgument`] for a non-positive or non-finite cut-off.
pub fn gaussian_lowpass(map: &HeightMap, cutoff: f64) -> Result<HeightMap, SurfaceError> {
    gaussian_regression_lowpass(map, cutoff, RegressionOrder::One)
}

/// ISO 16610-61 areal Gaussian low-pass at cut-off `cutoff` (m) with the chosen local regression order
/// at edges and holes: [`RegressionOrder::Zero`] is the normalised convolution `s*(m z) / s*m`
/// (ISO 16610-28 renormalisation), [`RegressionOrder::One`] the local-plane regression.
///
/// # Errors
/// [`SurfaceError::BadArgument`] for a non-positive or non-finite cut-off.
pub fn gaussian_regression_lowpass(
    map: &HeightMap,
    cutoff: f64,
    order: RegressionOrder,
) -> Result<HeightMap, SurfaceError> {
    let (ax, ay) = axes(map, cutoff, "Gaussian filter")?;
    Ok(map.map_heights(regression(map, None, order, &ax, &ay)))
}

/// ISO 16610-61 areal Gaussian high-pass: `map` minus [`gaussian_lowpass`] at `cutoff` (m); the roughness
/// (S-L) surface when `cutoff` is the L-filter nesting index lambda_c.
///
/// # Errors
/// As [`gaussian_lowpass`].
pub fn gaussian_highpass(map: &HeightMap, cutoff: f64) -> Result<HeightMap, SurfaceError> {
    let (ax, ay) = axes(map, cutoff, "Gaussian filter")?;
    // z - reference in place in the reference's buffer (NaN where either is NaN), one map_heights.
    if map.is_complete() {
        if let (Mode::Fft { .. }, Mode::Fft { .. }) = (&ax.mode, &ay.mode) {
            return Ok(map.map_heights(plane_regression_complete(map, &ax, &ay, true)));
        }
    }
    let mut r = regression(map, None, RegressionOrder::One, &ax, &ay);
    match (r.as_slice_mut(), map.heights().as_slice()) {
        (Some(rs), Some(zs)) => rs.par_iter_mut().zip(zs).for_each(|(w, &zz)| *w = zz - *w),
        _ => ndarray::Zip::from(&mut r)
            .and(map.heights())
            .for_each(|w, &zz| *w = zz - *w),
    }
    Ok(map.map_heights(r))
}

/// Settings of the robust Gaussian regression filter.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustOptions {
    /// Local regression order. Default [`RegressionOrder::Zero`] (Seewig's zero-order robust Gaussian
    /// regression: ISO 16610-61 transmission, about 4 FFT passes per iteration);
    /// [`RegressionOrder::One`] keeps planes exactly at edges and holes (same interior transmission,
    /// about 3x the cost). The second-order regression of ISO 16610-31 profiles (kernel constant
    /// 0.7309 lc instead of alpha lc, so that 50 % stays at lc) is not implemented.
    pub order: RegressionOrder,
    /// Convergence: stop when the largest change of the reference surface between two iterations is at
    /// most `tolerance` times the robust scale `1.4826 median|r|` (default 1e-3, dimensionless).
    pub tolerance: f64,
    /// Iterations allowed before [`SurfaceError::BadArgument`] reports non-convergence (default 50).
    pub max_iterations: usize,
}

impl Default for RobustOptions {
    fn default() -> Self {
        Self {
            order: RegressionOrder::Zero,
            tolerance: 1e-3,
            max_iterations: 50,
        }
    }
}

/// What [`robust_gaussian_lowpass_with`] returns.
#[derive(Debug, Clone)]
pub struct RobustResult {
    /// The robust reference (mean) surface, m; NaN where not measured.
    pub reference: HeightMap,
    /// Reweighting iterations done after the initial plain Gaussian.
    pub iterations: usize,
    /// Largest change of the reference in the last iteration, m.
    pub last_change: f64,
    /// Final Tukey biweight threshold `c = 4.4478 median|r|`, m.
    pub threshold: f64,
}

/// ISO 16610-71 robust Gaussian regression low-pass (reference surface) at cut-off `cutoff` (m), with
/// [`RobustOptions::default`].
///
/// # Errors
/// [`SurfaceError::BadArgument`] for a non-positive cut-off or when the iteration does not converge.
pub fn robust_gaussian_lowpass(map: &HeightMap, cutoff: f64) -> Result<HeightMap, SurfaceError> {
    Ok(robust_gaussian_lowpass_with(map, cutoff, &RobustOptions::default())?.reference)
}

/// ISO 16610-71 robust Gaussian regression filter (M-estimation by iteratively reweighted Gaussian
/// regression, ISO 16610-31 / ISO 16610-71; Seewig 2005, doi:10.1088/1742-6596/13/1/059):
///
/// 1. start with weights `d = 1` (the plain Gaussian regression);
/// 2. residual `r = z - w`; threshold `c = 4.4478 median|r|` (ISO 16610-31: `c = 3 sigma`,
///    `sigma = 1.4826 median|r|` for normal residuals);
/// 3. Tukey biweight `d = (1 - (r/c)^2)^2` for `|r| <= c`, else 0;
/// 4. new reference = Gaussian regression with weights `m d`; repeat 2–4 until the largest change of the
///    reference is at most `tolerance * 1.4826 median|r|` (or below 1e-12 of the height range, which is
///    rounding: a surface that is its own reference).
///
/// Deep valleys (honing grooves) get weight 0 and no longer pull the reference down (ISO 13565-1 asks for
/// this on stratified surfaces). Non-measured points stay NaN.
///
/// # Errors
/// [`SurfaceError::BadArgument`] for a non-positive cut-off, a non-positive tolerance, or when
/// `max_iterations` pass without convergence (the message names the last change and the target).
pub fn robust_gaussian_lowpass_with(
    map: &HeightMap,
    cutoff: f64,
    opts: &RobustOptions,
) -> Result<RobustResult, SurfaceError> {
    const WHAT: &str = "robust Gaussian filter";
    // ISO 16610-31: c = 3 * 1.4826 * median|r|, 1.4826 = 1/Phi^-1(3/4) makes the MAD a normal sigma
    // (the same 4.4478 appears in public ISO 16610-31 implementations, e.g. surfile's ProfileRobust)
    const C_BIWEIGHT: f64 = 4.4478;
    const MAD_TO_SIGMA: f64 = 1.4826;
    if !(opts.tolerance.is_finite() && opts.tolerance > 0.0) {
        return Err(SurfaceError::BadArgument {
            what: WHAT,
            detail: format!("tolerance {} must be positive", opts.tolerance),
        });
    }
    let (ax, ay) = axes(map, cutoff, WHAT)?;
    let z_std = map.heights().as_standard_layout();
    let z = z_std.as_slice().expect("standard layout after as_standard_layout");
    let valid_std = map.valid().as_standard_layout();
    let valid = valid_std.as_slice().expect("standard layout after as_standard_layout");
    let nvalid = map.n_valid();
    if nvalid == 0 {
        return Err(SurfaceError::TooFewPoints {
            what: WHAT,
            needed: 1,
            have: 0,
        });
    }
    // changes below 1e-12 of the height range are rounding (a surface that is its own reference)
    let (lo, hi) = z
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let floor = 1e-12 * (hi - lo);
    let mut reference = regression(map, None, opts.order, &ax, &ay);
    let mut weights = vec![0.0; z.len()];
    let mut absr: Vec<f64> = Vec::with_capacity(nvalid);
    let mut last_change = f64::INFINITY;
    let mut threshold = 0.0;
    for it in 1..=opts.max_iterations {
        let w = reference.as_slice().expect("standard layout");
        absr.clear();
        absr.extend(z.iter().zip(w).zip(valid).filter(|(_, &m)| m).map(|((a, b), _)| {
            let r = (a - b).abs();
            if r.is_finite() {
                r
            } else {
                f64::INFINITY
            }
        }));
        let mid = absr.len() / 2;
        let med = *absr.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
        threshold = C_BIWEIGHT * med;
        let scale = MAD_TO_SIGMA * med;
        if !(threshold > 0.0) {
            // at least half the points lie on the reference: it is already the robust fit
            return Ok(RobustResult {
                reference: map.map_heights(reference),
                iterations: it - 1,
                last_change: 0.0,
                threshold,
            });
        }
        weights
            .par_iter_mut()
            .zip(z.par_iter().zip(w.par_iter()).zip(valid.par_iter()))
            .for_each(|(d, ((a, b), &m))| {
                let u = (a - b) / threshold;
                *d = if m && u.abs() <= 1.0 {
                    (1.0 - u * u).powi(2)
                } else {
                    0.0
                };
            });
        let next = regression(map, Some(&weights), opts.order, &ax, &ay);
        last_change = next
            .iter()
            .zip(reference.iter())
            .zip(valid)
            .filter(|(_, &m)| m)
            .map(|((a, b), _)| {
                if a.is_finite() && b.is_finite() {
                    (a - b).abs()
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max);
        reference = next;
        if last_change <= opts.tolerance * scale || last_change <= floor {
            return Ok(RobustResult {
                reference: map.map_heights(reference),
                iterations: it,
                last_change,
                threshold,
            });
        }
    }
    Err(SurfaceError::BadArgument {
        what: WHAT,
        detail: format!(
            "not converged after {} iterations: the reference still moved by {:.3e} m (threshold c = {:.3e} m, \
             target {:.1e} x robust sigma); raise max_iterations or the tolerance",
            opts.max_iterations, last_change, threshold, opts.tolerance
        ),
    })
}

/// `map` minus its low-pass `reference` (the roughness surface), m; NaN where either is not defined.
pub fn subtract(map: &HeightMap, reference: &HeightMap) -> HeightMap {
    map.map_heights(map.heights() - reference.heights())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Thread-count independence (ARCHITECTURE.md): the complete-map FFT high-pass (the ingest L-filter of a
    /// plain Gaussian) gives the same bits with 1 and with 4 threads on 601 × 703 points.
    #[test]
    fn highpass_has_the_same_bits_at_1_and_4_threads() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let (ny, nx) = (601, 703);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16610);
        // roughness on a 50 µm offset and a tilt: the filter's mean removal matters
        let z = Array2::from_shape_fn((ny, nx), |(i, j)| {
            let u: f64 = StandardNormal.sample(&mut rng);
            5e-5 + 1e-9 * (i as f64 + 0.5 * j as f64) + 1e-6 * u
        });
        let map = HeightMap::new(z, 1e-6, 1e-6).unwrap();
        let pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("rayon pool")
        };
        let one = pool(1).install(|| gaussian_highpass(&map, 80e-6).unwrap());
        let four = pool(4).install(|| gaussian_highpass(&map, 80e-6).unwrap());
        let differ = one
            .heights()
            .iter()
            .zip(four.heights())
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(differ, 0, "{differ} of {} heights differ", ny * nx);
    }

    #[test]
    fn direct_and_fft_paths_agree() {
        // Same kernel through both code paths on a random line: only rounding may differ.
        let mut planner = FftPlanner::new();
        let n = 100;
        let sigma = 3.0; // 25 taps: direct by default
        let mut fft_axis = Axis::new(n, sigma, &mut planner);
        let direct = Axis::new(n, sigma, &mut planner);
        assert!(matches!(direct.mode, Mode::Direct));
        // force FFT mode on the first copy
        let len = fast_len(n + fft_axis.h);
        let fwd = planner.plan_fft_forward(len);
        let inv = planner.plan_fft_inverse(len);
        let scratch = fwd.get_inplace_scratch_len().max(inv.get_inplace_scratch_len());
        let mut sc = vec![C::new(0.0, 0.0); scratch];
        let hi = fft_axis.h as isize;
        fft_axis.spec = fft_axis
            .taps
            .iter()
            .map(|t| {
                let mut buf = vec![C::new(0.0, 0.0); len];
                for (i, &v) in t.iter().enumerate() {
                    buf[(i as isize - hi).rem_euclid(len as isize) as usize] = v / len as f64;
                }
                fwd.process_with_scratch(&mut buf, &mut sc);
                buf
            })
            .collect();
        fft_axis.mode = Mode::Fft { len, fwd, inv, scratch };
        let input: Vec<C> = (0..n)
            .map(|i| C::new(((i * 37) % 11) as f64 - 5.0, ((i * 13) % 7) as f64))
            .collect();
        for k in [K_G0, K_G0_IG1, K_G1, K_G2] {
            let mut results = Vec::new();
            for a in [&fft_axis, &direct] {
                let mut spec = vec![C::new(0.0, 0.0); a.buf_len()];
                let mut out = vec![C::new(0.0, 0.0); a.buf_len()];
                let mut scr = vec![C::new(0.0, 0.0); a.scratch_len()];
                spec[..n].copy_from_slice(&input);
                a.forward(&mut spec, &mut scr);
                a.apply(k, &spec, &mut out, &mut scr);
                results.push(out[..n].to_vec());
            }
            for (a, b) in results[0].iter().zip(&results[1]) {
                assert!((a - b).norm() < 1e-11, "kernel {k}: {a} vs {b}");
            }
        }
    }

    /// The complete-map fast path (separable weight moments, factorised 3x3 solution, slot layout) equals the
    /// general weighted regression with all weights 1 to rounding, edges included, for both row parities; the
    /// 37 x 203 grid has 113 interior columns (paired slots, an odd one left over, blocks that start
    /// mid-pair) and a last row block of 5 rows; the high-pass variant is z minus the same reference.
    #[test]
    fn complete_map_fast_path_matches_general_regression() {
        for &(ny, nx) in &[(61usize, 80usize), (64, 57), (37, 203), (203, 37)] {
            let z = Array2::from_shape_fn((ny, nx), |(i, j)| {
                ((i * 31 + j * 17) % 23) as f64 * 1e-7 + (i as f64 * 0.3).sin() * 2e-7 + j as f64 * 1e-8
            });
            let map = HeightMap::new(z, 1e-6, 1.3e-6).unwrap();
            let (ax, ay) = axes(&map, 60e-6, "test").unwrap();
            assert!(matches!(ax.mode, Mode::Fft { .. }) && matches!(ay.mode, Mode::Fft { .. }));
            let fast = regression(&map, None, RegressionOrder::One, &ax, &ay);
            let ones = vec![1.0; ny * nx];
            let general = regression(&map, Some(&ones), RegressionOrder::One, &ax, &ay);
            for (a, b) in fast.iter().zip(general.iter()) {
                // heights ~1e-6 m: rounding of FFT convolutions and Cramer's rule, ~1e-15 relative
                assert!((a - b).abs() < 1e-17, "{a} vs {b}");
            }
            let hp = plane_regression_complete(&map, &ax, &ay, true);
            for ((h, g), zz) in hp.iter().zip(general.iter()).zip(map.heights().iter()) {
                // the same rounding as above
                assert!((h - (zz - g)).abs() < 1e-17, "{h} vs {}", zz - g);
            }
        }
    }

    #[test]
    fn fast_len_is_smooth() {
        assert_eq!(fast_len(2649), 2700);
        assert_eq!(fast_len(1024), 1024);
        assert_eq!(fast_len(7), 8);
    }
}
