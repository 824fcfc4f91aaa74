//! Deterministic elastic / elastic–perfectly-plastic FFT boundary-element contact on a scan.
//!
//! Problem. A rigid rough surface with heights z(x) (m, measured upward from its mean plane; for two rough
//! surfaces the combined roughness, see [`BemContact::from_pair`]) faces a flat elastic half-space of
//! composite modulus E' (thesis 2.16, 1/E' = (1−ν₁²)/E₁ + (1−ν₂²)/E₂) whose mean plane lies at height d above
//! the rough mean plane. The half-space surface moves away by u = K∗p; the gap is g = d + u − z and the
//! contact conditions are p ≥ 0, g ≥ 0, p·g = 0 (elastic), or 0 ≤ p ≤ H with g ≤ 0 allowed where p = H
//! (elastic–perfectly plastic, H the hardness; the negative gap is the plastic flattening).
//!
//! Discretisation. The field is periodic with the grid; K is the exact half-space response in Fourier
//! space, û(q) = 2 p̂(q)/(E'|q|) (Stanley & Kato 1997), with û(0) = 0: the displacement has zero mean, so
//! d is the separation between the mean plane of the undeformed rough surface and the mean plane of the
//! deformed flat — which, in the elastic case, is also the mean gap (Persson's mean interfacial separation).
//! Convolutions use one pre-planned complex FFT per direction, with two real rows packed into one complex
//! row (a real-to-complex transform at half the cost), and reuse all workspace.
//!
//! Solver. The constrained conjugate gradient of Polonsky & Keer 1999 minimises ½pᵀKp + pᵀ(d − z) over the
//! admissible pressures; for a prescribed mean pressure d is the Lagrange multiplier (the gap is shifted to
//! zero mean over the contact set), for a prescribed mean separation d is fixed. The hardness bound is
//! handled as a second active bound in the same projected CG (Almqvist et al. 2007, Sainsot & Lubrecht
//! 2011): points at p = H leave the CG set and re-enter when their gap turns positive.
//!
//! Convergence. The iteration stops when the KKT residual — the root-mean-square over the grid of g on the
//! free points (0 < p < H), of min(g, 0) where p = 0 and of max(g, 0) where p = H — divided by the rms
//! roughness is below [`BemOptions::tol`] (default 1e-8): the gap complementarity holds to 1e-8 of the
//! roughness.
use super::ContactError;
use crate::surface::HeightMap;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BemOptions {
    /// Relative KKT residual at which a level is converged (see the module doc). Default 1e-8.
    pub tol: f64,
    /// Iteration limit per level. Default 5000.
    pub max_iter: usize,
    /// Hardness H, Pa: the pressure cap of the elastic–perfectly-plastic variant; `None` = elastic.
    pub hardness: Option<f64>,
}

impl Default for BemOptions {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_iter: 5000,
            hardness: None,
        }
    }
}

/// One solved contact level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BemLevel {
    /// Mean separation d, m: mean plane of the deformed flat above the mean plane of the undeformed rough
    /// surface (the `h` of [`ContactCurve`](crate::physics::contact::ContactCurve)).
    pub separation: f64,
    /// Mean (nominal) contact pressure, Pa.
    pub mean_pressure: f64,
    /// Real contact area ratio A_c/A (fraction of grid points with p > 0).
    pub area_ratio: f64,
    /// Fraction of grid points at the hardness (p = H); 0 for the elastic variant.
    pub plastic_ratio: f64,
    /// Mean real gap, m: the mean of max(g, 0) over the nominal area (equals `separation` in the elastic
    /// case up to the residual; smaller when plastic flattening closes gaps).
    pub mean_gap: f64,
    /// Conjugate-gradient iterations used.
    pub iterations: usize,
    /// Final relative KKT residual.
    pub residual: f64,
}

/// Periodic convolution with the half-space kernel via packed real FFTs.
struct Conv {
    nx: usize,
    ny: usize,
    nc: usize,
    row_fwd: Arc<dyn Fft<f64>>,
    row_inv: Arc<dyn Fft<f64>>,
    col_fwd: Arc<dyn Fft<f64>>,
    col_inv: Arc<dyn Fft<f64>>,
    /// ceil(ny/2) packed rows of nx.
    rows: Vec<Complex<f64>>,
    /// One block of the half spectrum's columns ([`COL_BLOCK`] columns of ny).
    cols: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    /// 2/(E'|q|)/(nx ny) on the transposed half spectrum, 0 at q = 0.
    kernel: Vec<f64>,
}

impl Conv {
    fn new(nx: usize, ny: usize, lx: f64, ly: f64, e: f64) -> Self {
        let mut planner = FftPlanner::<f64>::new();
        let row_fwd = planner.plan_fft_forward(nx);
        let row_inv = planner.plan_fft_inverse(nx);
        let col_fwd = planner.plan_fft_forward(ny);
        let col_inv = planner.plan_fft_inverse(ny);
        let nc = nx / 2 + 1;
        let pairs = ny.div_ceil(2);
        let scratch_len = [&row_fwd, &row_inv, &col_fwd, &col_inv]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0);
        let norm = 1.0 / (nx * ny) as f64;
        let mut kernel = vec![0.0; nc * ny];
        for k in 0..nc {
            let qx = 2.0 * std::f64::consts::PI * k as f64 / lx;
            for l in 0..ny {
                let ls = if l <= ny / 2 { l as f64 } else { l as f64 - ny as f64 };
                let qy = 2.0 * std::f64::consts::PI * ls / ly;
                let q = (qx * qx + qy * qy).sqrt();
                // Stanley & Kato 1997: û = 2 p̂ /(E' |q|); the q = 0 mode is the free rigid-body shift.
                kernel[k * ny + l] = if q > 0.0 { 2.0 / (e * q) * norm } else { 0.0 };
            }
        }
        Self {
            nx,
            ny,
            nc,
            row_fwd,
            row_inv,
            col_fwd,
            col_inv,
            rows: vec![Complex::new(0.0, 0.0); pairs * nx],
            cols: vec![Complex::new(0.0, 0.0); COL_BLOCK.min(nc) * ny],
            scratch: vec![Complex::new(0.0, 0.0); scratch_len],
            kernel,
        }
    }

    /// Displacement at a point from unit pressure on that point's cell, m/Pa: (1/N) Σ_q K̂(q).
    fn self_compliance(&self) -> f64 {
        let mut s = 0.0;
        for k in 0..self.nc {
            // columns 0 < k < nx/2 stand for ±k
            let w = if k == 0 || 2 * k == self.nx { 1.0 } else { 2.0 };
            s += w * self.kernel[k * self.ny..(k + 1) * self.ny].iter().sum::<f64>();
        }
        s
    }

    /// dst = K ∗ src (row-major ny × nx real fields).
    ///
    /// Memory traffic, not arithmetic, bounds this on grids past the L2 cache, so each field is streamed
    /// as few times as possible: a pair of real rows is packed and transformed while it is in cache; the
    /// column transforms, the kernel product and the inverse column transforms run on blocks of
    /// [`COL_BLOCK`] columns gathered from and scattered back to the row spectra in place; the inverse row
    /// transform is unpacked into `dst` straight away.
    fn apply(&mut self, src: &[f64], dst: &mut [f64]) {
        let (nx, ny, nc) = (self.nx, self.ny, self.nc);
        let pairs = ny.div_ceil(2);
        for j in 0..pairs {
            let r0 = &src[2 * j * nx..(2 * j + 1) * nx];
            let row = &mut self.rows[j * nx..(j + 1) * nx];
            if 2 * j + 1 < ny {
                let r1 = &src[(2 * j + 1) * nx..(2 * j + 2) * nx];
                for ((x, &a), &b) in row.iter_mut().zip(r0).zip(r1) {
                    *x = Complex::new(a, b);
                }
            } else {
                for (x, &a) in row.iter_mut().zip(r0) {
                    *x = Complex::new(a, 0.0);
                }
            }
            self.row_fwd.process_with_scratch(row, &mut self.scratch);
        }
        for k0 in (0..nc).step_by(COL_BLOCK) {
            let k1 = (k0 + COL_BLOCK).min(nc);
            let cols = &mut self.cols[..(k1 - k0) * ny];
            // Unpack the two real rows' spectra, A_k = (X_k + X̄_{−k})/2 and B_k = (X_k − X̄_{−k})/(2i), as
            // columns.
            for j in 0..pairs {
                let row = &self.rows[j * nx..(j + 1) * nx];
                for k in k0..k1 {
                    let xk = row[k];
                    let xm = row[(nx - k) % nx].conj();
                    let col = &mut cols[(k - k0) * ny..(k - k0 + 1) * ny];
                    col[2 * j] = (xk + xm) * 0.5;
                    if 2 * j + 1 < ny {
                        let d = xk - xm;
                        col[2 * j + 1] = Complex::new(0.5 * d.im, -0.5 * d.re);
                    }
                }
            }
            self.col_fwd.process_with_scratch(cols, &mut self.scratch);
            for (c, &kv) in cols.iter_mut().zip(&self.kernel[k0 * ny..k1 * ny]) {
                *c *= kv;
            }
            self.col_inv.process_with_scratch(cols, &mut self.scratch);
            // Repack X_k = A_k + i B_k, and X_{nx−k} from Ā_k, B̄_k (real rows).
            for j in 0..pairs {
                let row = &mut self.rows[j * nx..(j + 1) * nx];
                for k in k0..k1 {
                    let col = &cols[(k - k0) * ny..(k - k0 + 1) * ny];
                    let a = col[2 * j];
                    let b = if 2 * j + 1 < ny {
                        col[2 * j + 1]
                    } else {
                        Complex::new(0.0, 0.0)
                    };
                    row[k] = Complex::new(a.re - b.im, a.im + b.re);
                    let km = (nx - k) % nx;
                    if km != k {
                        row[km] = Complex::new(a.re + b.im, b.re - a.im);
                    }
                }
            }
        }
        for j in 0..pairs {
            let row = &mut self.rows[j * nx..(j + 1) * nx];
            self.row_inv.process_with_scratch(row, &mut self.scratch);
            let d0 = &mut dst[2 * j * nx..(2 * j + 1) * nx];
            for (d, x) in d0.iter_mut().zip(row.iter()) {
                *d = x.re;
            }
            if 2 * j + 1 < ny {
                let d1 = &mut dst[(2 * j + 1) * nx..(2 * j + 2) * nx];
                for (d, x) in d1.iter_mut().zip(row.iter()) {
                    *d = x.im;
                }
            }
        }
    }
}

/// Columns of the half spectrum transformed together: 8 columns of 512 are 64 KiB, inside the L2 cache.
const COL_BLOCK: usize = 8;

/// Independent partial sums per grid pass, so the compiler can keep them in SIMD lanes.
const LANES: usize = 4;

/// Run `body(i, lane)` over 0..n in blocks of [`LANES`] (the remainder on lane 0).
#[inline(always)]
fn for_lanes(n: usize, mut body: impl FnMut(usize, usize)) {
    let full = n / LANES * LANES;
    for b in (0..full).step_by(LANES) {
        for l in 0..LANES {
            body(b + l, l);
        }
    }
    for i in full..n {
        body(i, 0);
    }
}

/// CG pass 1: p ← s p, and u ← s(u − τ r) when `DEFERRED` (the update of the last step, skipped after an
/// exact convolution), then g = u − z + d_ref. Returns (number of free points, Σ_free g, Σ_free g²) over the
/// free set 0 < p < H.
#[allow(clippy::too_many_arguments)]
fn pass_gap<const DEFERRED: bool>(
    p: &mut [f64],
    u: &mut [f64],
    z: &[f64],
    r: &[f64],
    g: &mut [f64],
    scale: f64,
    tau: f64,
    d_ref: f64,
    cap: f64,
) -> (f64, f64, f64) {
    let n = p.len();
    let (u, z, g) = (&mut u[..n], &z[..n], &mut g[..n]);
    let r = if DEFERRED { &r[..n] } else { &r[..0] };
    let (mut nf, mut s1, mut s2) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    for_lanes(n, |i, l| {
        let pv = p[i] * scale;
        p[i] = pv;
        let uv = if DEFERRED { scale * (u[i] - tau * r[i]) } else { u[i] };
        u[i] = uv;
        let gv = uv - z[i] + d_ref;
        g[i] = gv;
        let m = if pv > 0.0 && pv < cap { 1.0 } else { 0.0 };
        nf[l] += m;
        s1[l] += m * gv;
        s2[l] += m * gv * gv;
    });
    (nf.iter().sum(), s1.iter().sum(), s2.iter().sum())
}

/// Σ_free (g + δ)², exactly (the fallback when the shifted-moment formula would cancel).
fn free_square_sum(g: &[f64], p: &[f64], delta: f64, cap: f64) -> f64 {
    let n = g.len();
    let p = &p[..n];
    let mut acc = [0.0; LANES];
    for_lanes(n, |i, l| {
        let gv = g[i] + delta;
        acc[l] += if p[i] > 0.0 && p[i] < cap { gv * gv } else { 0.0 };
    });
    acc.iter().sum()
}

/// CG pass 2 with the gap g + δ: the conjugate direction t ← [free]·(g + δ + β t) and the squared KKT
/// violations on the bounds (g + δ < 0 where p = 0, > 0 where p = H). Returns (Σ (g + δ) t, Σ t, Σ violation²).
fn pass_direction(t: &mut [f64], g: &[f64], p: &[f64], delta: f64, beta: f64, cap: f64) -> (f64, f64, f64) {
    let n = t.len();
    let (g, p) = (&g[..n], &p[..n]);
    let (mut gt, mut ts, mut rb) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    for_lanes(n, |i, l| {
        let (gv, pv) = (g[i] + delta, p[i]);
        let free = pv > 0.0 && pv < cap;
        let tv = if free { gv + beta * t[i] } else { 0.0 };
        t[i] = tv;
        gt[l] += gv * tv;
        ts[l] += tv;
        let bound = (pv <= 0.0 && gv < 0.0) || (pv >= cap && gv > 0.0);
        rb[l] += if bound { gv * gv } else { 0.0 };
    });
    (gt.iter().sum(), ts.iter().sum(), rb.iter().sum())
}

/// CG pass 3: returns (Σ_free r, Σ r t); t vanishes off the free set.
fn pass_products(r: &[f64], t: &[f64], p: &[f64], cap: f64) -> (f64, f64) {
    let n = r.len();
    let (t, p) = (&t[..n], &p[..n]);
    let (mut rs, mut rt) = ([0.0; LANES], [0.0; LANES]);
    for_lanes(n, |i, l| {
        rs[l] += if p[i] > 0.0 && p[i] < cap { r[i] } else { 0.0 };
        rt[l] += r[i] * t[i];
    });
    (rs.iter().sum(), rt.iter().sum())
}

/// CG pass 4: p ← clamp(p − τ t, 0, H), then re-activation of violated bounds (Polonsky & Keer step 7) with
/// the gap g + δ: a point at p = 0 with a negative gap gets p = −τ g, one at p = H with a positive gap gets
/// H − τ g. Off the free set t = 0 and p already lies in [0, H], so the projected step leaves it unchanged.
/// Returns (Σ p, any point re-activated, any step clamped).
fn pass_step(p: &mut [f64], t: &[f64], g: &[f64], delta: f64, tau: f64, cap: f64) -> (f64, bool, bool) {
    let n = p.len();
    let (t, g) = (&t[..n], &g[..n]);
    let mut ps = [0.0; LANES];
    let (mut reactivated, mut clamped) = (false, false);
    for_lanes(n, |i, l| {
        let q = p[i] - tau * t[i];
        let mut pv = q.clamp(0.0, cap);
        clamped |= pv != q;
        let gv = g[i] + delta;
        let open = pv <= 0.0 && gv < 0.0;
        let release = pv >= cap && gv > 0.0;
        if open {
            pv = (-tau * gv).min(cap);
        } else if release {
            pv = (cap - tau * gv).max(0.0);
        }
        reactivated |= open | release;
        p[i] = pv;
        ps[l] += pv;
    });
    (ps.iter().sum(), reactivated, clamped)
}

/// What a level prescribes.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// mean pressure, Pa
    Pressure(f64),
    /// mean separation, m
    Separation(f64),
}

/// FFT boundary-element contact of one (combined) rough surface against an elastic (or elastic–perfectly
/// plastic) half-space. Holds the FFT plans, the workspace and the current pressure field, so successive
/// levels warm-start from the previous one.
pub struct BemContact {
    nx: usize,
    ny: usize,
    /// rough heights, mean removed, m
    z: Vec<f64>,
    z_rms: f64,
    e: f64,
    opts: BemOptions,
    conv: Conv,
    kdiag: f64,
    p: Vec<f64>,
    u: Vec<f64>,
    g: Vec<f64>,
    t: Vec<f64>,
    r: Vec<f64>,
    /// d of the last solved level
    last_d: f64,
}

impl std::fmt::Debug for BemContact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BemContact")
            .field("nx", &self.nx)
            .field("ny", &self.ny)
            .field("e_composite", &self.e)
            .field("options", &self.opts)
            .finish()
    }
}

impl BemContact {
    /// Set up the contact of the rough surface `map` (heights m, measured upward from the rigid body, mean
    /// removed here) against a flat elastic half-space of composite modulus `e_composite` (Pa, thesis 2.16).
    /// The grid is taken as one period of a periodic surface.
    ///
    /// # Errors
    /// [`ContactError::BadSurface`] if the map has unmeasured points (fill them first), fewer than 2×2
    /// points, or zero roughness; [`ContactError::BadParameter`] for a non-positive E', hardness or tol.
    pub fn new(map: &HeightMap, e_composite: f64, opts: BemOptions) -> Result<Self, ContactError> {
        if !map.is_complete() {
            return Err(ContactError::BadSurface(format!(
                "{} of {} points are not measured; fill them (e.g. surface::level / interpolation) first",
                map.nx() * map.ny() - map.n_valid(),
                map.nx() * map.ny()
            )));
        }
        let (ny, nx) = (map.ny(), map.nx());
        if nx < 2 || ny < 2 {
            return Err(ContactError::BadSurface(format!(
                "grid {nx}×{ny} is too small (needs at least 2×2)"
            )));
        }
        if !(e_composite.is_finite() && e_composite > 0.0) {
            return Err(ContactError::BadParameter {
                what: "E' (Pa)",
                value: e_composite,
                detail: "must be positive and finite",
            });
        }
        if let Some(h) = opts.hardness {
            if !(h.is_finite() && h > 0.0) {
                return Err(ContactError::BadParameter {
                    what: "hardness (Pa)",
                    value: h,
                    detail: "must be positive and finite",
                });
            }
        }
        if !(opts.tol.is_finite() && opts.tol > 0.0) {
            return Err(ContactError::BadParameter {
                what: "tol",
                value: opts.tol,
                detail: "must be positive",
            });
        }
        let mut z: Vec<f64> = map.heights().iter().copied().collect();
        let n = z.len() as f64;
        let mean = z.iter().sum::<f64>() / n;
        z.iter_mut().for_each(|v| *v -= mean);
        let z_rms = (z.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        if !(z_rms > 0.0) {
            return Err(ContactError::BadSurface(
                "the surface is perfectly flat (zero rms roughness)".into(),
            ));
        }
        let conv = Conv::new(nx, ny, nx as f64 * map.dx(), ny as f64 * map.dy(), e_composite);
        let kdiag = conv.self_compliance();
        let len = nx * ny;
        Ok(Self {
            nx,
            ny,
            z,
            z_rms,
            e: e_composite,
            opts,
            conv,
            kdiag,
            p: vec![0.0; len],
            u: vec![0.0; len],
            g: vec![0.0; len],
            t: vec![0.0; len],
            r: vec![0.0; len],
            last_d: f64::NAN,
        })
    }

    /// Contact of two rough surfaces: `lower` and `upper` are the surface heights (m) of the two bodies in
    /// one global upward coordinate, each about its own mean plane. Only the gap d + upper − lower matters
    /// (composite modulus), so this is the single rough surface z = lower − upper against a flat. A scan s
    /// measured outward from the upper body (the usual way of measuring it) has upper = −s (mirrored in y
    /// if the body was turned over about the x axis): then z = lower + s, the usual combined roughness.
    ///
    /// # Errors
    /// As [`BemContact::new`], plus [`ContactError::BadSurface`] if the two grids differ in shape or spacing.
    pub fn from_pair(
        lower: &HeightMap,
        upper: &HeightMap,
        e_composite: f64,
        opts: BemOptions,
    ) -> Result<Self, ContactError> {
        if lower.heights().dim() != upper.heights().dim()
            || (lower.dx() - upper.dx()).abs() > 1e-9 * lower.dx()
            || (lower.dy() - upper.dy()).abs() > 1e-9 * lower.dy()
        {
            return Err(ContactError::BadSurface(format!(
                "the two surfaces differ in grid: {:?} at {} × {} m vs {:?} at {} × {} m (resample one)",
                lower.heights().dim(),
                lower.dx(),
                lower.dy(),
                upper.heights().dim(),
                upper.dx(),
                upper.dy()
            )));
        }
        let combined = lower.heights() - upper.heights();
        let map = lower.map_heights(combined);
        Self::new(&map, e_composite, opts)
    }

    /// Root-mean-square of the (mean-removed) rough heights, m.
    pub fn z_rms(&self) -> f64 {
        self.z_rms
    }

    /// Highest point of the mean-removed rough surface, m: the separation of first contact.
    pub fn z_max(&self) -> f64 {
        self.z.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// Grid shape (ny, nx).
    pub fn shape(&self) -> (usize, usize) {
        (self.ny, self.nx)
    }

    /// Pressure field of the last solved level, Pa, row-major (ny, nx).
    pub fn pressure(&self) -> &[f64] {
        &self.p
    }

    /// Elastic surface displacement of the last solved level (zero mean), m, row-major (ny, nx).
    pub fn displacement(&self) -> &[f64] {
        &self.u
    }

    /// Gap g = d + u − z of the last solved level, m, row-major (ny, nx) (negative where plastic).
    pub fn gap(&self) -> &[f64] {
        &self.g
    }

    /// Clear the warm start (next level starts from scratch).
    pub fn reset(&mut self) {
        self.p.iter_mut().for_each(|v| *v = 0.0);
        self.last_d = f64::NAN;
    }

    /// Solve for a prescribed mean pressure `p_mean` (Pa, > 0; below the hardness if plastic), warm-started
    /// from the previous level.
    ///
    /// # Errors
    /// [`ContactError::BadParameter`], [`ContactError::NotConverged`].
    pub fn solve_pressure(&mut self, p_mean: f64) -> Result<BemLevel, ContactError> {
        if !(p_mean.is_finite() && p_mean > 0.0) {
            return Err(ContactError::BadParameter {
                what: "mean pressure (Pa)",
                value: p_mean,
                detail: "must be positive and finite",
            });
        }
        if let Some(h) = self.opts.hardness {
            if p_mean >= h {
                return Err(ContactError::BadParameter {
                    what: "mean pressure (Pa)",
                    value: p_mean,
                    detail: "must be below the hardness (full plastic contact carries at most H)",
                });
            }
        }
        if self.opts.hardness.is_some() {
            return self.solve_pressure_plastic(p_mean);
        }
        let s: f64 = self.p.iter().sum::<f64>() / self.p.len() as f64;
        if s > 0.0 {
            let f = p_mean / s;
            self.p.iter_mut().for_each(|v| *v *= f);
        } else {
            self.p.iter_mut().for_each(|v| *v = p_mean);
        }
        self.run(Target::Pressure(p_mean))
    }

    /// Prescribed mean pressure with the hardness cap: the load is monotone in the separation, so solve
    /// separation-controlled levels and find d by the Illinois (modified regula falsi) method, each solve
    /// warm-started from the last; stops at |p̄ − target| ≤ 1e-9 target.
    fn solve_pressure_plastic(&mut self, p_mean: f64) -> Result<BemLevel, ContactError> {
        // At d = z_max there is no contact (p̄ = 0); go down in steps of z_rms until p̄ exceeds the target.
        let (mut a, mut fa) = (self.z_max(), -p_mean);
        let mut b = self.z.iter().copied().fold(f64::INFINITY, f64::min);
        let mut lev = self.solve_separation_any(b)?;
        let mut fb = lev.mean_pressure - p_mean;
        let mut k = 0;
        while fb < 0.0 {
            b -= self.z_rms;
            lev = self.solve_separation_any(b)?;
            fb = lev.mean_pressure - p_mean;
            k += 1;
            if k > 200 {
                return Err(ContactError::NotConverged {
                    level: p_mean,
                    residual: fb / p_mean,
                    tol: 1e-9,
                    iterations: k,
                });
            }
        }
        let mut side = 0i32;
        for _ in 0..200 {
            if fb.abs() <= 1e-9 * p_mean {
                return Ok(lev);
            }
            let c = (a * fb - b * fa) / (fb - fa);
            lev = self.solve_separation_any(c)?;
            let fc = lev.mean_pressure - p_mean;
            if fc.abs() <= 1e-9 * p_mean || (a - b).abs() < 1e-15 * self.z_rms {
                return Ok(lev);
            }
            if (fc > 0.0) == (fb > 0.0) {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = b;
                fa = fb;
                b = c;
                fb = fc;
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
        }
        Err(ContactError::NotConverged {
            level: p_mean,
            residual: fb / p_mean,
            tol: 1e-9,
            iterations: 200,
        })
    }

    /// Solve for a prescribed mean separation `d` (m; elastic: d > 0, since with the zero-mean displacement
    /// convention full contact is reached only as p → ∞ at d → 0; plastic: any d), warm-started from the
    /// previous level.
    ///
    /// # Errors
    /// [`ContactError::BadParameter`], [`ContactError::NotConverged`].
    pub fn solve_separation(&mut self, d: f64) -> Result<BemLevel, ContactError> {
        if !(d.is_finite() && (d > 0.0 || self.opts.hardness.is_some())) {
            return Err(ContactError::BadParameter {
                what: "mean separation (m)",
                value: d,
                detail: "must be positive and finite (zero-mean elastic displacement: d → 0 is full contact)",
            });
        }
        self.solve_separation_any(d)
    }

    /// Separation-controlled solve without the d > 0 check (valid for the capped variant at any d).
    fn solve_separation_any(&mut self, d: f64) -> Result<BemLevel, ContactError> {
        if !self.p.iter().any(|&v| v > 0.0) {
            // Cold start: each cell alone, p = interference / self-compliance.
            let inv = 1.0 / self.kdiag;
            let cap = self.opts.hardness.unwrap_or(f64::INFINITY);
            for (p, &z) in self.p.iter_mut().zip(&self.z) {
                *p = ((z - d) * inv).clamp(0.0, cap);
            }
        }
        self.run(Target::Separation(d))
    }

    /// A contact curve at the given separations (m, each > 0), solved from the largest to the smallest
    /// (increasing load), each level warm-started from the previous one. Returned in the order given.
    ///
    /// # Errors
    /// As [`BemContact::solve_separation`].
    pub fn curve_at_separations(&mut self, separations: &[f64]) -> Result<Vec<BemLevel>, ContactError> {
        let mut order: Vec<usize> = (0..separations.len()).collect();
        order.sort_by(|&a, &b| separations[b].total_cmp(&separations[a]));
        let mut out = vec![None; separations.len()];
        for i in order {
            out[i] = Some(self.solve_separation(separations[i])?);
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// A contact curve at the given mean pressures (Pa), solved from the smallest to the largest, each level
    /// warm-started from the previous one. Returned in the order given.
    ///
    /// # Errors
    /// As [`BemContact::solve_pressure`].
    pub fn curve_at_pressures(&mut self, pressures: &[f64]) -> Result<Vec<BemLevel>, ContactError> {
        let mut order: Vec<usize> = (0..pressures.len()).collect();
        order.sort_by(|&a, &b| pressures[a].total_cmp(&pressures[b]));
        let mut out = vec![None; pressures.len()];
        for i in order {
            out[i] = Some(self.solve_pressure(pressures[i])?);
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// Scale the free pressures so that the mean is `p_mean`, respecting the cap.
    fn rescale(&mut self, p_mean: f64, cap: f64) {
        let n = self.p.len() as f64;
        for _ in 0..50 {
            let (mut capped, mut free_sum) = (0.0, 0.0);
            for &v in &self.p {
                if v >= cap {
                    capped += cap;
                } else {
                    free_sum += v;
                }
            }
            if free_sum <= 0.0 {
                return;
            }
            let f = (p_mean * n - capped) / free_sum;
            if (f - 1.0).abs() < 1e-15 {
                return;
            }
            let mut hit = false;
            for v in self.p.iter_mut() {
                if *v < cap {
                    *v *= f;
                    if *v >= cap {
                        *v = cap;
                        hit = true;
                    }
                }
            }
            if !hit {
                return;
            }
        }
    }

    /// The constrained conjugate gradient (Polonsky & Keer 1999) with an optional upper bound.
    ///
    /// The loop is bound by memory traffic, so an iteration streams the fields four times besides its one
    /// convolution: (1) the gap, fused with the deferred update of the last step, (2) the direction and
    /// residual, (3) the inner products with K t, (4) the projected step. The gap is stored shifted by the
    /// last d (d_ref), so the new multiplier is a small correction δ applied on the fly, and Σ_free(g + δ)²
    /// follows from the shifted moments without a pass of its own.
    fn run(&mut self, target: Target) -> Result<BemLevel, ContactError> {
        let cap = self.opts.hardness.unwrap_or(f64::INFINITY);
        let n = self.p.len() as f64;
        let mut conjugate = false;
        let mut g_old = 1.0;
        self.t.iter_mut().for_each(|v| *v = 0.0);
        let mut it = 0usize;
        // The last step's update of p ← s p (load rescaling) is deferred to the next gap pass, and so is
        // u ← s(u − τ K t) after a step that changed no bound: that saves the second convolution of the
        // iteration. u is recomputed exactly (K p) after any other step and before a level is accepted.
        let mut scale = 1.0;
        let mut step_u: Option<f64> = None;
        let mut d_ref = match target {
            Target::Separation(d) => d,
            Target::Pressure(_) if self.last_d.is_finite() => self.last_d,
            Target::Pressure(_) => 0.0,
        };
        loop {
            let u_incremental = step_u.is_some();
            let (nfree, s1, s2) = match step_u.take() {
                Some(tau) => pass_gap::<true>(
                    &mut self.p,
                    &mut self.u,
                    &self.z,
                    &self.r,
                    &mut self.g,
                    scale,
                    tau,
                    d_ref,
                    cap,
                ),
                None => {
                    if scale != 1.0 {
                        self.p.iter_mut().for_each(|v| *v *= scale);
                    }
                    self.conv.apply(&self.p, &mut self.u);
                    pass_gap::<false>(
                        &mut self.p,
                        &mut self.u,
                        &self.z,
                        &self.r,
                        &mut self.g,
                        1.0,
                        0.0,
                        d_ref,
                        cap,
                    )
                }
            };
            scale = 1.0;
            let delta = match target {
                Target::Separation(_) => 0.0,
                // Lagrange multiplier of the load constraint: zero mean gap on the contact set.
                Target::Pressure(_) if nfree > 0.0 => -s1 / nfree,
                Target::Pressure(_) => -self.g.iter().copied().fold(f64::INFINITY, f64::min),
            };
            // Σ_free (g + δ)² = S₂ + 2δS₁ + n_free δ²; recomputed exactly where that would lose more than
            // six digits to cancellation.
            let mut gg = (s2 + 2.0 * delta * s1 + nfree * delta * delta).max(0.0);
            if gg < 1e-6 * s2 {
                gg = free_square_sum(&self.g, &self.p, delta, cap);
            }
            let beta = if conjugate { gg / g_old } else { 0.0 };
            let (num, tsum, res2) = pass_direction(&mut self.t, &self.g, &self.p, delta, beta, cap);
            let d = d_ref + delta;
            let residual = ((res2 + gg) / n).sqrt() / self.z_rms;
            if residual < self.opts.tol {
                if u_incremental {
                    // Accept only on the exact u = K p; the direction just built is discarded.
                    conjugate = false;
                    d_ref = d;
                    continue;
                }
                self.g.iter_mut().for_each(|v| *v += delta);
                self.last_d = d;
                return Ok(self.level(d, cap, it, residual));
            }
            if it >= self.opts.max_iter {
                return Err(ContactError::NotConverged {
                    level: match target {
                        Target::Pressure(p) | Target::Separation(p) => p,
                    },
                    residual,
                    tol: self.opts.tol,
                    iterations: it,
                });
            }
            it += 1;
            g_old = gg;
            self.conv.apply(&self.t, &mut self.r);
            // For a prescribed load the direction is K t minus its mean over the free set (the multiplier's
            // share), so the curvature is Σ r t − r̄ Σ t.
            let (rsum, rt) = pass_products(&self.r, &self.t, &self.p, cap);
            let rbar = match target {
                Target::Pressure(_) if nfree > 0.0 => rsum / nfree,
                _ => 0.0,
            };
            let den = rt - rbar * tsum;
            let tau = if den > 0.0 && nfree > 0.0 {
                num / den
            } else {
                1.0 / self.kdiag
            };
            let (psum, reactivated, clamped) = pass_step(&mut self.p, &self.t, &self.g, delta, tau, cap);
            d_ref = d;
            conjugate = !reactivated;
            let linear = !reactivated && !clamped;
            match target {
                Target::Pressure(pm) if cap.is_infinite() => {
                    if psum > 0.0 {
                        scale = pm * n / psum;
                        if linear {
                            step_u = Some(tau);
                        }
                    }
                }
                Target::Pressure(pm) => self.rescale(pm, cap),
                Target::Separation(_) => {
                    if linear {
                        step_u = Some(tau);
                    }
                }
            }
        }
    }

    fn level(&self, d: f64, cap: f64, iterations: usize, residual: f64) -> BemLevel {
        let n = self.p.len() as f64;
        let (mut ps, mut ac, mut pl, mut gap) = (0.0, 0usize, 0usize, 0.0);
        for i in 0..self.p.len() {
            let p = self.p[i];
            ps += p;
            if p > 0.0 {
                ac += 1;
            }
            if p >= cap {
                pl += 1;
            }
            gap += self.g[i].max(0.0);
        }
        BemLevel {
            separation: d,
            mean_pressure: ps / n,
            area_ratio: ac as f64 / n,
            plastic_ratio: pl as f64 / n,
            mean_gap: gap / n,
            iterations,
            residual,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The packed, blocked FFT convolution equals the direct sum u_i = Σ_j K(x_i − x_j) p_j with the kernel
    /// taken by an O(N²) inverse DFT of the same K̂(q), on odd and even shapes and on more columns than one
    /// block, so every packing and unpacking branch is exercised.
    #[test]
    fn convolution_matches_the_direct_periodic_sum() {
        use std::f64::consts::PI;
        for &(ny, nx) in &[(5usize, 7usize), (6, 4), (9, 20), (10, 33), (3, 2)] {
            let (lx, ly, e) = (nx as f64 * 1e-6, ny as f64 * 1.3e-6, 2e11);
            let mut conv = Conv::new(nx, ny, lx, ly, e);
            let src: Vec<f64> = (0..nx * ny).map(|i| ((i * 7919) % 97) as f64 - 48.0).collect();
            let mut dst = vec![0.0; nx * ny];
            conv.apply(&src, &mut dst);
            // Spatial kernel k(m, l) = (1/N) Σ_q K̂(q) e^{i q·x}, K̂ = 2/(E'|q|), K̂(0) = 0 (Stanley & Kato 1997).
            let n = (nx * ny) as f64;
            let mut kern = vec![0.0; nx * ny];
            for l in 0..ny {
                for m in 0..nx {
                    let mut acc = 0.0;
                    for b in 0..ny {
                        for a in 0..nx {
                            let fa = if a <= nx / 2 { a as f64 } else { a as f64 - nx as f64 };
                            let fb = if b <= ny / 2 { b as f64 } else { b as f64 - ny as f64 };
                            let (qx, qy) = (2.0 * PI * fa / lx, 2.0 * PI * fb / ly);
                            let q = (qx * qx + qy * qy).sqrt();
                            if q > 0.0 {
                                let ph = 2.0 * PI * (a as f64 * m as f64 / nx as f64 + b as f64 * l as f64 / ny as f64);
                                acc += 2.0 / (e * q) * ph.cos();
                            }
                        }
                    }
                    kern[l * nx + m] = acc / n;
                }
            }
            let mut worst = 0.0f64;
            let scale = dst.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for i in 0..ny {
                for j in 0..nx {
                    let mut u = 0.0;
                    for k in 0..ny {
                        for l in 0..nx {
                            u += kern[((i + ny - k) % ny) * nx + (j + nx - l) % nx] * src[k * nx + l];
                        }
                    }
                    worst = worst.max((u - dst[i * nx + j]).abs() / scale);
                }
            }
            // Round-off of an N-point FFT against an O(N²) sum: ~1e-15 relative.
            assert!(worst < 1e-12, "{ny}×{nx}: worst relative difference {worst:e}");
        }
    }
}
