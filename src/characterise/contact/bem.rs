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
    /// Half spectrum, transposed: nc columns of ny.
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
            cols: vec![Complex::new(0.0, 0.0); nc * ny],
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
    fn apply(&mut self, src: &[f64], dst: &mut [f64]) {
        let (nx, ny, nc) = (self.nx, self.ny, self.nc);
        let pairs = ny.div_ceil(2);
        for j in 0..pairs {
            let r0 = &src[2 * j * nx..(2 * j + 1) * nx];
            let row = &mut self.rows[j * nx..(j + 1) * nx];
            if 2 * j + 1 < ny {
                let r1 = &src[(2 * j + 1) * nx..(2 * j + 2) * nx];
                for c in 0..nx {
                    row[c] = Complex::new(r0[c], r1[c]);
                }
            } else {
                for c in 0..nx {
                    row[c] = Complex::new(r0[c], 0.0);
                }
            }
        }
        self.row_fwd.process_with_scratch(&mut self.rows, &mut self.scratch);
        // Unpack the two real rows' spectra: A_k = (X_k + X̄_{−k})/2, B_k = (X_k − X̄_{−k})/(2i), written
        // transposed; blocks of BLOCK row pairs keep both the reads and the writes in cache.
        const BLOCK: usize = 8;
        for jb in (0..pairs).step_by(BLOCK) {
            let je = (jb + BLOCK).min(pairs);
            for k in 0..nc {
                let km = (nx - k) % nx;
                for j in jb..je {
                    let xk = self.rows[j * nx + k];
                    let xm = self.rows[j * nx + km].conj();
                    self.cols[k * ny + 2 * j] = (xk + xm) * 0.5;
                    if 2 * j + 1 < ny {
                        let d = xk - xm;
                        self.cols[k * ny + 2 * j + 1] = Complex::new(0.5 * d.im, -0.5 * d.re);
                    }
                }
            }
        }
        self.col_fwd.process_with_scratch(&mut self.cols, &mut self.scratch);
        for (c, &k) in self.cols.iter_mut().zip(&self.kernel) {
            *c *= k;
        }
        self.col_inv.process_with_scratch(&mut self.cols, &mut self.scratch);
        // Repack X_k = A_k + i B_k over the full row (A_{nx−k} = Ā_k for real rows).
        for jb in (0..pairs).step_by(BLOCK) {
            let je = (jb + BLOCK).min(pairs);
            for k in 0..nx {
                let (kk, conj) = if k < nc { (k, false) } else { (nx - k, true) };
                for j in jb..je {
                    let mut a = self.cols[kk * ny + 2 * j];
                    let mut b = if 2 * j + 1 < ny {
                        self.cols[kk * ny + 2 * j + 1]
                    } else {
                        Complex::new(0.0, 0.0)
                    };
                    if conj {
                        a = a.conj();
                        b = b.conj();
                    }
                    self.rows[j * nx + k] = Complex::new(a.re - b.im, a.im + b.re);
                }
            }
        }
        self.row_inv.process_with_scratch(&mut self.rows, &mut self.scratch);
        for j in 0..pairs {
            let row = &self.rows[j * nx..(j + 1) * nx];
            let d0 = &mut dst[2 * j * nx..(2 * j + 1) * nx];
            for c in 0..nx {
                d0[c] = row[c].re;
            }
            if 2 * j + 1 < ny {
                let d1 = &mut dst[(2 * j + 1) * nx..(2 * j + 2) * nx];
                for c in 0..nx {
                    d1[c] = row[c].im;
                }
            }
        }
    }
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
    free: Vec<bool>,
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
            free: vec![false; len],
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
    fn run(&mut self, target: Target) -> Result<BemLevel, ContactError> {
        let cap = self.opts.hardness.unwrap_or(f64::INFINITY);
        let len = self.p.len();
        let n = len as f64;
        let mut conjugate = false;
        let mut g_old = 1.0;
        self.t.iter_mut().for_each(|v| *v = 0.0);
        let mut it = 0usize;
        // u = K p is updated in place (u ← s(u − τ K t)) after steps that changed no bound, saving one of the
        // two convolutions per iteration; it is recomputed exactly after any other step and before accepting.
        let mut u_valid = false;
        let mut u_incremental = false;
        loop {
            if !u_valid {
                self.conv.apply(&self.p, &mut self.u);
                u_incremental = false;
            }
            u_valid = false;
            let mut nfree = 0usize;
            let mut gfree = 0.0;
            let mut min_open = f64::INFINITY;
            for i in 0..len {
                let g = self.u[i] - self.z[i];
                self.g[i] = g;
                let f = self.p[i] > 0.0 && self.p[i] < cap;
                self.free[i] = f;
                if f {
                    nfree += 1;
                    gfree += g;
                }
                min_open = min_open.min(g);
            }
            let d = match target {
                Target::Separation(d) => d,
                // Lagrange multiplier of the load constraint: zero mean gap on the contact set.
                Target::Pressure(_) if nfree > 0 => -gfree / nfree as f64,
                Target::Pressure(_) => -min_open,
            };
            let mut res2 = 0.0;
            let mut gg = 0.0;
            for i in 0..len {
                let g = self.g[i] + d;
                self.g[i] = g;
                if self.free[i] {
                    gg += g * g;
                } else if (self.p[i] <= 0.0 && g < 0.0) || (self.p[i] >= cap && g > 0.0) {
                    res2 += g * g;
                }
            }
            let residual = ((res2 + gg) / n).sqrt() / self.z_rms;
            if residual < self.opts.tol {
                if u_incremental {
                    self.conv.apply(&self.p, &mut self.u);
                    u_valid = true;
                    u_incremental = false;
                    continue;
                }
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
            // Conjugate direction on the free set.
            let beta = if conjugate { gg / g_old } else { 0.0 };
            g_old = gg;
            for i in 0..len {
                self.t[i] = if self.free[i] {
                    self.g[i] + beta * self.t[i]
                } else {
                    0.0
                };
            }
            self.conv.apply(&self.t, &mut self.r);
            let mut rbar = 0.0;
            if let Target::Pressure(_) = target {
                if nfree > 0 {
                    for i in 0..len {
                        if self.free[i] {
                            rbar += self.r[i];
                        }
                    }
                    rbar /= nfree as f64;
                    self.r.iter_mut().for_each(|v| *v -= rbar);
                }
            }
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..len {
                if self.free[i] {
                    num += self.g[i] * self.t[i];
                    den += self.r[i] * self.t[i];
                }
            }
            let tau = if den > 0.0 && nfree > 0 {
                num / den
            } else {
                1.0 / self.kdiag
            };
            // Step, projection onto [0, H], and re-activation of violated bounds (PK step 7).
            let mut reactivated = false;
            let mut clamped = false;
            let mut psum = 0.0;
            for i in 0..len {
                let mut p = self.p[i];
                if self.free[i] {
                    let q = p - tau * self.t[i];
                    p = q.clamp(0.0, cap);
                    clamped |= p != q;
                }
                let g = self.g[i];
                if p <= 0.0 && g < 0.0 {
                    p = (-tau * g).min(cap);
                    reactivated = true;
                } else if p >= cap && g > 0.0 {
                    p = (cap - tau * g).max(0.0);
                    reactivated = true;
                }
                self.p[i] = p;
                psum += p;
            }
            conjugate = !reactivated;
            let linear = !reactivated && !clamped;
            match target {
                Target::Pressure(pm) if cap.is_infinite() => {
                    if psum > 0.0 {
                        let s = pm * n / psum;
                        self.p.iter_mut().for_each(|v| *v *= s);
                        if linear {
                            for i in 0..len {
                                self.u[i] = s * (self.u[i] - tau * (self.r[i] + rbar));
                            }
                            u_valid = true;
                            u_incremental = true;
                        }
                    }
                }
                Target::Pressure(pm) => self.rescale(pm, cap),
                Target::Separation(_) => {
                    if linear {
                        for i in 0..len {
                            self.u[i] -= tau * self.r[i];
                        }
                        u_valid = true;
                        u_incremental = true;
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
