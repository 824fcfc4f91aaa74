//! Finite-volume discretisation and the Fischer–Burmeister–Newton–Schur iteration.
//!
//! Grid: `n` cells of width dx = L/n, centres x_i = (i + 1/2) dx; faces j = 0..=n at x_j = j dx. Boundary
//! pressures act on faces 0 and n (half a cell from the first/last centre). Gap discontinuities (steps,
//! pockets) are allowed at faces: each face keeps its left and right limits and the face flux is the exact
//! flux through two half cells in series.
use crate::physics::lubricant::PressureViscosity;
use crate::physics::{ContactCurve, FlowFactors};

/// Newton iterations a [`Transport::Muscl`] step gets before its limiter is frozen, and the frozen
/// attempt gets before the step is solved with the upwind transport (a converging transient step takes
/// 2–6, up to ~15 at a reversal: 10 froze 10x as many steps).
const MUSCL_MAX_ITER: usize = 20;

/// Smallest H = h/sigma at which the Couette shear factor (phi_f + phi_fs)/H of thesis 2.26 is evaluated
/// (the Patir–Cheng fits hold for H > ~1/2; below, the factor is held, finite where h/sigma -> 0).
const SHEAR_H_MIN: f64 = 0.5;

/// Cavitation model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cavitation {
    /// JFO / Elrod–Adams mass-conserving cavitation (thesis 2.9–2.12): p >= p_cav, theta in [0, 1],
    /// (p - p_cav)(1 - theta) = 0.
    #[default]
    Jfo,
    /// Half-Sommerfeld: full-film Reynolds with theta = 1, negative gauge pressures set to zero afterwards.
    /// Not mass conserving; for comparison only.
    HalfSommerfeld,
    /// Swift–Stieber (Reynolds cut-off): p >= p_cav with the full-film residual >= 0 where p = p_cav
    /// (a linear complementarity problem, theta = 1). Not mass conserving at reformation; for comparison.
    SwiftStieber,
}

/// Time discretisation of the squeeze term d(theta h_T)/dt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeScheme {
    /// Implicit Euler (first order): (c^{n+1} - c^n)/dt. Per step, content change = dt x net inflow.
    #[default]
    ImplicitEuler,
    /// BDF2 (second order, constant dt): (3 c^{n+1} - 4 c^n + c^{n-1})/(2 dt); the first step after a steady
    /// solve or a reset is implicit Euler. The conserved quantity is 3/2 c^n - 1/2 c^{n-1} plus a
    /// bookkeeping offset set by implicit-Euler steps in the march ([`FilmSolver::bdf2_content`]).
    Bdf2,
}

/// Couette transport of the fill fraction theta through interior faces (JFO only; the full-film models
/// and every face of a full film are unaffected: there the Couette flux is the face coefficient A_j).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Transport {
    /// First-order upwind: the face flux is A_j theta of the upstream cell. The net oil a partly filled
    /// film carries is first order in the cell width.
    #[default]
    Upwind,
    /// MUSCL: the upstream cell's linear reconstruction of theta with the van Leer limiter (van Leer 1974;
    /// TVD, Sweby 1984), theta_f = theta_U + H(theta_U - theta_UU, theta_D - theta_U) / 2 with H the
    /// harmonic mean of same-signed slopes (else 0): second order where theta is smooth, first order at
    /// extrema, fronts and the faces next to the edges. theta is reconstructed (not theta h_T) because the
    /// face coefficient A_j already carries the gap: a full upstream cell (theta = 1, a maximum) gives
    /// exactly A_j. The Jacobian is exact; it couples a cell to the second cell upstream, so the Newton
    /// system is banded (2, 2) with the load border, solved by band elimination with partial pivoting.
    /// The shear takes theta at a cell centre as the mean of its two faces' reconstructed fills.
    ///
    /// Transient steps only: a steady solve uses [`Transport::Upwind`] (with no time term the limiter's
    /// switches at a steady reformation front made Newton cycle: the pocketed slider of the steady tests
    /// stalled at 1.7e-2 on 16000 cells). A transient step whose Newton has not converged in 20 iterations
    /// (cycling between the limiter's branches at a moving front) is finished from its last iterate with
    /// the limiter values phi of that iterate frozen, a smooth problem ([`ReynoldsInfo::limiter_frozen`]:
    /// its reconstruction is still bounded by theta_U and theta_D, so a full cell still passes A_j); if
    /// that fails too, the step is solved again from its start with the upwind transport
    /// ([`ReynoldsInfo::upwind_fallback`]). Both keep the step conservative. The reciprocating loaded
    /// barrel ring of the tests (400 steps): 2 / 1 / 9 / 48 frozen steps at 60 / 120 / 240 / 480 cells, no
    /// fallback.
    ///
    /// Measured (refine_ring_pack): the top ring alone moves 0.0495 / 0.0450 / 0.0431 / 0.0421 mm³ of oil up
    /// per cycle at 60 / 120 / 240 / 480 cells (upwind 0.103 / 0.072 / 0.057 / 0.049): the error at 60 cells
    /// is ~7x smaller, but it still halves per doubling: what is left is first order at the fronts
    /// (reformation and rupture sit at cell centres) and extrema (second-order edge faces moved it < 2 %).
    Muscl,
}

/// Oil supply at an edge when that edge is the inflow edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Supply {
    /// As much oil as the gap takes (theta = 1 enters).
    Flooded,
    /// A film of this thickness (m, >= 0) carried on the moving surface: it supplies the flux 2|u_m| h_s
    /// (all of it enters if the gap can take it, the rest is scraped off and reported).
    Film(f64),
}

/// Iteration controls of the FBNS solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReynoldsParams {
    /// Convergence tolerance on the scaled residual, max-norm: each cell's mass residual divided by the
    /// largest of the fluxes that meet in it (Poiseuille and Couette parts of its two face fluxes, its
    /// content change; floors: 1e-6 of the step's throughput and the round-off of the content difference),
    /// the step's oil balance (sum of the mass residuals) divided by its throughput (edge fluxes, content
    /// change), the FB residuals (dimensionless) and the load residual divided by the load. Swift–Stieber
    /// divides the mass residuals by the largest flux of the problem instead.
    pub tol: f64,
    /// Maximum Newton iterations per solve.
    pub max_iter: usize,
    /// Cavitation model.
    pub cavitation: Cavitation,
    /// Time discretisation of the squeeze term.
    pub scheme: TimeScheme,
    /// Couette transport of the partly filled film ([`Transport`]).
    pub transport: Transport,
    /// What the mass residuals are measured against ([`ResidualScale`]).
    pub residual_scale: ResidualScale,
}

/// What a cell's mass residual is divided by in the convergence test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ResidualScale {
    /// The fluxes that meet in the cell, and the step's balance against its throughput: the same relative
    /// accuracy at a 10 um edge and a 20 nm crown (see [`ReynoldsParams::tol`]).
    #[default]
    PerCell,
    /// The largest flux of the problem, one scale for the face: loose where the film is thin (a crown under
    /// a firing pulse errs by ~1e5 x tol of its throughput), but it accepts a step whose Newton stalls in a
    /// few cells of negligible flux. For coarse stages whose own accuracy is far below that (the settling
    /// cycles of a case), never for reported results.
    Global,
}

impl Default for ReynoldsParams {
    fn default() -> Self {
        ReynoldsParams {
            tol: 1e-10,
            max_iter: 60,
            cavitation: Cavitation::Jfo,
            scheme: TimeScheme::ImplicitEuler,
            transport: Transport::Upwind,
            residual_scale: ResidualScale::PerCell,
        }
    }
}

/// What a successful solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReynoldsInfo {
    /// Newton iterations used.
    pub iterations: usize,
    /// Final scaled residual (max-norm, see [`ReynoldsParams::tol`]).
    pub residual: f64,
    /// A [`Transport::Muscl`] step that did not converge and was solved with [`Transport::Upwind`]
    /// (`iterations` includes the failed attempt).
    pub upwind_fallback: bool,
    /// A [`Transport::Muscl`] step whose Newton cycled and was finished with the limiter values of its last
    /// iterate frozen (`iterations` includes the first attempt).
    pub limiter_frozen: bool,
}

/// Failure of the film solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReynoldsError {
    /// A scalar input is out of range.
    #[error("film solver: {what} = {value} is invalid: {fix}")]
    InvalidInput {
        /// The input's name.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
    /// The gap profile has a non-finite value or a non-positive gap where there is no roughness.
    #[error("film solver: gap profile value {value} at x = {x} m is invalid: {fix}")]
    InvalidProfile {
        /// Position, m.
        x: f64,
        /// The value.
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
    /// Newton did not reach the tolerance.
    #[error("film solver did not converge in {iterations} iterations (scaled residual {residual:.3e}); reduce the time step or raise max_iter")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Scaled residual reached.
        residual: f64,
    },
    /// A zero pivot in the tridiagonal (banded with [`Transport::Muscl`]) Newton system (e.g. a steady
    /// problem with no sliding speed).
    #[error("film solver: singular Newton system at cell {cell} (steady problem with zero sliding speed?)")]
    Singular {
        /// Cell index.
        cell: usize,
    },
}

/// Gap profile on the finite-volume grid: values at cell centres and one-sided limits at faces, metres.
#[derive(Debug, PartialEq)]
pub struct GapProfile {
    length: f64,
    cell: Vec<f64>,
    face_l: Vec<f64>,
    face_r: Vec<f64>,
}

impl GapProfile {
    /// Sample `f(x)` (m) on `n` cells over [0, length]: centres at (i+1/2)dx, face limits at x ∓ 1e-12 L so
    /// a step exactly on a face is seen from both sides (for smooth f the offset changes nothing visible).
    ///
    /// # Errors
    /// [`ReynoldsError::InvalidInput`] for n < 2 or a non-positive length; [`ReynoldsError::InvalidProfile`]
    /// for a non-finite sample.
    pub fn from_fn(n: usize, length: f64, f: impl Fn(f64) -> f64) -> Result<Self, ReynoldsError> {
        if n < 2 {
            return Err(ReynoldsError::InvalidInput {
                what: "cells",
                value: n as f64,
                fix: "need at least 2 cells",
            });
        }
        if !(length.is_finite() && length > 0.0) {
            return Err(ReynoldsError::InvalidInput {
                what: "width",
                value: length,
                fix: "face width must be > 0 m",
            });
        }
        let dx = length / n as f64;
        let eps = 1e-12 * length;
        let cell: Vec<f64> = (0..n).map(|i| f((i as f64 + 0.5) * dx)).collect();
        let mut face_l: Vec<f64> = (0..=n).map(|j| f((j as f64 * dx - eps).max(0.0))).collect();
        let mut face_r: Vec<f64> = (0..=n).map(|j| f((j as f64 * dx + eps).min(length))).collect();
        // A continuous profile differs across the 2e-12 L sampling gap only by rounding-level amounts
        // (slope x 2e-12 L): treat it as continuous (one face coefficient instead of two half cells in
        // series). Real steps are many orders larger than this 1e-9 relative threshold.
        for (a, b) in face_l.iter_mut().zip(face_r.iter_mut()) {
            if (*a - *b).abs() <= 1e-9 * a.abs().max(b.abs()) {
                let m = 0.5 * (*a + *b);
                *a = m;
                *b = m;
            }
        }
        let p = GapProfile {
            length,
            cell,
            face_l,
            face_r,
        };
        p.check()?;
        Ok(p)
    }

    /// Piecewise-linear profile through measured samples `(x_k, z_k)` (m, x strictly increasing, spanning
    /// the face), resampled on `n` cells over [x_0, x_last].
    ///
    /// # Errors
    /// As [`GapProfile::from_fn`], plus non-increasing x or fewer than 2 samples.
    pub fn from_samples(n: usize, samples: &[(f64, f64)]) -> Result<Self, ReynoldsError> {
        if samples.len() < 2 {
            return Err(ReynoldsError::InvalidInput {
                what: "profile samples",
                value: samples.len() as f64,
                fix: "need at least 2 (x, z) samples",
            });
        }
        for (k, w) in samples.windows(2).enumerate() {
            if !(w[1].0 > w[0].0) {
                return Err(ReynoldsError::InvalidProfile {
                    x: w[1].0,
                    value: w[1].0,
                    fix: if k == 0 {
                        "x must be finite and increasing"
                    } else {
                        "x must be increasing"
                    },
                });
            }
        }
        for &(x, z) in samples {
            if !(x.is_finite() && z.is_finite()) {
                return Err(ReynoldsError::InvalidProfile {
                    x,
                    value: z,
                    fix: "profile heights must be finite (no NaN)",
                });
            }
        }
        let x0 = samples[0].0;
        let len = samples[samples.len() - 1].0 - x0;
        let interp = |x: f64| {
            let xa = x + x0;
            let k = samples.partition_point(|s| s.0 <= xa).clamp(1, samples.len() - 1);
            let (a, b) = (samples[k - 1], samples[k]);
            a.1 + (b.1 - a.1) * (xa - a.0) / (b.0 - a.0)
        };
        GapProfile::from_fn(n, len, interp)
    }

    fn check(&self) -> Result<(), ReynoldsError> {
        let dx = self.length / self.cell.len() as f64;
        for (i, &v) in self.cell.iter().enumerate() {
            if !v.is_finite() {
                return Err(ReynoldsError::InvalidProfile {
                    x: (i as f64 + 0.5) * dx,
                    value: v,
                    fix: "profile heights must be finite (no NaN)",
                });
            }
        }
        for (j, (&a, &b)) in self.face_l.iter().zip(&self.face_r).enumerate() {
            if !(a.is_finite() && b.is_finite()) {
                return Err(ReynoldsError::InvalidProfile {
                    x: j as f64 * dx,
                    value: if a.is_finite() { b } else { a },
                    fix: "profile heights must be finite (no NaN)",
                });
            }
        }
        Ok(())
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cell.len()
    }

    /// Face width L, m.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Profile at the cell centres, m.
    pub fn at_cells(&self) -> &[f64] {
        &self.cell
    }

    /// Smallest profile value (cells and face limits), m.
    pub fn min(&self) -> f64 {
        self.cell
            .iter()
            .chain(&self.face_l)
            .chain(&self.face_r)
            .fold(f64::INFINITY, |m, &v| m.min(v))
    }
}

/// One solve's data (all SI). The gap is `h(x) = offset + profile(x) - tilt (x - L/2)` at the new time level
/// (offset and tilt are solver state, [`FilmSolver::set_offset`], [`FilmSolver::set_tilt`]).
#[derive(Clone, Copy)]
pub struct FilmInput<'a> {
    /// Dynamic viscosity over the face, Pa s (> 0).
    pub mu: f64,
    /// Mean surface speed u_m (Couette transport), m/s; its sign selects the inflow edge.
    pub u_mean: f64,
    /// Sliding speed u_s of the moving surface relative to the other (shear, phi_s term, friction), m/s.
    pub u_slide: f64,
    /// Composite RMS roughness sigma, m (>= 0); 0 means smooth: h_T = h and the flow factors are
    /// evaluated at H = infinity.
    pub sigma: f64,
    /// Pressure on the left edge, Pa (>= p_cav).
    pub p_left: f64,
    /// Pressure on the right edge, Pa (>= p_cav).
    pub p_right: f64,
    /// Cavitation pressure, Pa (of cells `cav_split..n`; the reference of the load).
    pub p_cav: f64,
    /// Cells `0..cav_split` cavitate at `p_cav_left` instead: a cavity there is open to the left edge's gas
    /// (ring face above its crown). 0: one cavitation pressure everywhere.
    pub cav_split: usize,
    /// Cavitation pressure of cells `0..cav_split`, Pa.
    pub p_cav_left: f64,
    /// Supply at the left edge (used when u_m > 0).
    pub supply_left: Supply,
    /// Supply at the right edge (used when u_m < 0).
    pub supply_right: Supply,
    /// Time step, s (implicit Euler for the squeeze term); `None` solves the steady problem.
    pub dt: Option<f64>,
    /// Flow and shear-stress factors (thesis 2.4–2.8).
    pub flow: &'a dyn FlowFactors,
    /// Asperity contact curve (thesis 2.16–2.17), pressure vs nominal gap h.
    pub contact: &'a dyn ContactCurve,
    /// Boundary friction coefficient mu_b of the asperity shear tau_a = mu_b p_a (thesis 2.27).
    pub boundary_friction: f64,
    /// If set, the offset is an unknown and the film + asperity load (N/m, force per unit width, relative
    /// to p_cav) must equal this value (ring radial equilibrium).
    pub load: Option<f64>,
    /// Pressure dependence of the viscosity: `mu` is the viscosity at zero gauge pressure, each face's
    /// Poiseuille conductance and each cell's shear take mu f(p) at their pressure (absolute, Pa).
    pub pressure_viscosity: PressureViscosity,
}

/// Results of a converged solve (per unit width of the face).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FilmOutputs {
    /// Hydrodynamic load int (p - p_cav) dx, N/m (relative to the cavitation pressure of the right part).
    pub load_hydro: f64,
    /// Centre of the hydrodynamic load from the left edge, m: its moment over the load, NaN if the load is
    /// zero (outside the face when the load relative to p_cav is small or negative).
    pub load_centre: f64,
    /// Asperity load int p_a dx, N/m.
    pub load_asperity: f64,
    /// Centre of the asperity load from the left edge, m (NaN if the asperity load is zero); with
    /// `load_centre` it gives the moment of the face forces about any axis (ring twist).
    pub asperity_centre: f64,
    /// Smallest nominal gap, m.
    pub h_min: f64,
    /// Largest pressure, Pa (absolute, i.e. including p_cav).
    pub p_max: f64,
    /// Friction force on the moving surface, opposing u_s, N/m: int (tau_h + tau_a) dx (thesis 2.26–2.28).
    pub friction: f64,
    /// Part of `friction` from the asperities, N/m.
    pub friction_asperity: f64,
    /// Friction power friction * |u_s|, W/m.
    pub power: f64,
    /// Flux through the left edge, m²/s, positive toward +x.
    pub flux_left: f64,
    /// Flux through the right edge, m²/s, positive toward +x.
    pub flux_right: f64,
    /// Film thickness left on the moving surface behind the outflow edge, m: outflow / (2|u_m|).
    pub film_left_behind: f64,
    /// Supplied oil (a `Supply::Film` at the inflow edge) that did not enter the gap, m²/s: it stays ahead
    /// of the edge (scraped); 0 for a flooded edge.
    pub scraped: f64,
    /// Oil content int theta h_T dx, m².
    pub content: f64,
    /// Fraction of cells with theta < 1 (cavitated).
    pub cavitated_fraction: f64,
}

/// Reused buffers: sized once at construction, no allocation in a solve.
#[derive(Debug)]
struct Workspace {
    g: Vec<f64>,    // face conductance G_j, m²/(Pa s)
    a: Vec<f64>,    // face Couette coefficient A_j, m²/s
    dg: Vec<f64>,   // dG_j/d offset
    da: Vec<f64>,   // dA_j/d offset
    c: Vec<f64>,    // cell content capacity h_T dx, m²
    dc: Vec<f64>,   // dc/d offset
    hc: Vec<f64>,   // nominal gap at cells
    pc: Vec<f64>,   // asperity pressure at cells
    dpc: Vec<f64>,  // its slope
    flux: Vec<f64>, // face fluxes
    res: Vec<f64>,  // mass residuals (m²/s)
    fb: Vec<f64>,   // FB residuals
    ca: Vec<f64>,   // Schur particular solution (scaled p)
    ct: Vec<f64>,   // Schur particular solution (theta)
    sa: Vec<f64>,   // Schur direction (scaled p)
    st: Vec<f64>,   // Schur direction (theta)
    lo: Vec<f64>,
    di: Vec<f64>,
    up: Vec<f64>,
    rhs: Vec<f64>,
    col: Vec<f64>,
    cp: Vec<f64>,
    cq: Vec<f64>,
    dp: Vec<f64>,
    dth: Vec<f64>,
    p_save: Vec<f64>,
    th_save: Vec<f64>,
    cbar: Vec<f64>,       // effective old content of the time scheme
    wt: Vec<f64>,         // Poiseuille weight of each face: 1, or the upwind fill fraction at the cavity split
    split_dl: f64,        // d(split-face flux)/d(theta left of it)
    split_dr: f64,        // d(split-face flux)/d(theta right of it)
    inflow_limited: bool, // the supply film limits the inflow edge's flux (see `FilmSolver::inflow`)
    p_start: Vec<f64>,
    th_start: Vec<f64>,
    tf: Vec<f64>,        // MUSCL: reconstructed fill at each face (the Couette flux is a[j] tf[j])
    kf: Vec<[f64; 4]>,   // MUSCL: d tf[j] / d theta of cells j-2, j-1, j, j+1
    band: Vec<[f64; 5]>, // MUSCL: Newton rows over columns i-2..=i+2
    ub: Vec<[f64; 5]>,   // MUSCL: the band elimination's U rows over columns k..=k+4
    phi: Vec<f64>,       // MUSCL: limiter value phi of each face, (tf - theta_U) = phi (theta_U - theta_UU) / 2
    fmag: Vec<f64>,      // larger magnitude of the Poiseuille and the Couette part of each face flux, m²/s
    fround: Vec<f64>,    // the magnitude its round-off scales with (G (|p_a| + |p_b|) + |Couette|), m²/s
    rsc: Vec<f64>,       // 1 / the flux scale of each cell's mass residual (see `FilmSolver::residual`)
    vf: Vec<f64>,        // pressure-viscosity: mu_0/mu at each face's mean pressure
    dvf: Vec<f64>,       // its slope d(mu_0/mu)/dp, 1/Pa
    gv: Vec<f64>,        // Newton: d(face Poiseuille flux)/d(p downstream - p upstream) factor G_j
    gd: Vec<f64>,        // Newton: the viscosity part D_j of the face flux slopes (see `newton_direction`)
}

impl Workspace {
    fn new(n: usize) -> Self {
        let v = |k: usize| vec![0.0; k];
        Workspace {
            g: v(n + 1),
            a: v(n + 1),
            dg: v(n + 1),
            da: v(n + 1),
            c: v(n),
            dc: v(n),
            hc: v(n),
            pc: v(n),
            dpc: v(n),
            flux: v(n + 1),
            res: v(n),
            fb: v(n),
            ca: v(n),
            ct: v(n),
            sa: v(n),
            st: v(n),
            lo: v(n),
            di: v(n),
            up: v(n),
            rhs: v(n),
            col: v(n),
            cp: v(n),
            cq: v(n),
            dp: v(n),
            dth: v(n),
            p_save: v(n),
            th_save: v(n),
            cbar: v(n),
            wt: vec![1.0; n + 1],
            split_dl: 0.0,
            split_dr: 0.0,
            inflow_limited: false,
            p_start: v(n),
            th_start: v(n),
            tf: v(n + 1),
            kf: vec![[0.0; 4]; n + 1],
            band: vec![[0.0; 5]; n],
            ub: vec![[0.0; 5]; n],
            phi: v(n + 1),
            fmag: v(n + 1),
            fround: v(n + 1),
            rsc: vec![1.0; n],
            vf: vec![1.0; n + 1],
            dvf: v(n + 1),
            gv: v(n + 1),
            gd: v(n + 1),
        }
    }
}

use crate::special::erfc;

/// The face of two half cells in series when one or both conduct no Poiseuille flux (g = phi_x h^3/12 = 0,
/// percolation): the limit of the series formulas of `coefficients` (g = 1/(r_l + r_r), r = half/g;
/// a = (a_l r_l + a_r r_r) g) as g_l or g_r -> 0, written as g = g_l g_r/(g_l + g_r) and
/// a = (a_l g_r + a_r g_l)/(g_l + g_r), which stay finite there. Returns (g, dg, a, da).
fn closed_series(half: f64, l: (f64, f64, f64, f64), r: (f64, f64, f64, f64)) -> (f64, f64, f64, f64) {
    let ((gl, al, dgl, dal), (gr, ar, dgr, dar)) = (l, r);
    let s = gl + gr;
    if !(s > 0.0) {
        return (0.0, 0.0, 0.5 * (al + ar), 0.5 * (dal + dar));
    }
    let inv = 1.0 / s;
    // 1/(half/g_l + half/g_r) and its derivative, as in the open case
    let g = gl * gr * inv / half;
    let dg = (dgl * gr * gr + dgr * gl * gl) * inv * inv / half;
    let num = al * gr + ar * gl;
    let a = num * inv;
    let da = (dal * gr + al * dgr + dar * gl + ar * dgl) * inv - num * (dgl + dgr) * inv * inv;
    (g, dg, a, da)
}

/// Solve the tridiagonal system (lo, di, up) for two right-hand sides in place (`y` and `z` become the
/// solutions) by a twisted ("burn at both ends") factorisation, elimination from both ends meeting at the
/// middle row: the same arithmetic as the Thomas algorithm per row, but
/// two independent recurrences, so the division latency of the serial chain is paid over n/2 rows only.
/// `cp`, `cq`: scratch of length n. A zero or non-finite pivot is [`ReynoldsError::Singular`].
fn twisted_solve(
    lo: &[f64],
    di: &[f64],
    up: &[f64],
    y: &mut [f64],
    z: &mut [f64],
    cp: &mut [f64],
    cq: &mut [f64],
) -> Result<(), ReynoldsError> {
    let n = di.len();
    let ok = |m: f64| m.abs() > 1e-300 && m.is_finite();
    // rows 0..k from the top, rows k+1..n from the bottom, row k last
    let k = n / 2;
    let (mut ya, mut za, mut ca) = (0.0, 0.0, 0.0); // top recurrence: previous row's y, z, cp
    let (mut yb, mut zb, mut cb) = (0.0, 0.0, 0.0); // bottom recurrence: next row's y, z, cq
    for t in 0..k {
        // top: row t
        let i = t;
        let m = di[i] - lo[i] * ca;
        if !ok(m) {
            return Err(ReynoldsError::Singular { cell: i });
        }
        let inv = 1.0 / m;
        ca = up[i] * inv;
        cp[i] = ca;
        ya = (y[i] - lo[i] * ya) * inv;
        za = (z[i] - lo[i] * za) * inv;
        y[i] = ya;
        z[i] = za;
        // bottom: row n-1-t (only rows above k)
        let j = n - 1 - t;
        if j > k {
            let m = di[j] - up[j] * cb;
            if !ok(m) {
                return Err(ReynoldsError::Singular { cell: j });
            }
            let inv = 1.0 / m;
            cb = lo[j] * inv;
            cq[j] = cb;
            yb = (y[j] - up[j] * yb) * inv;
            zb = (z[j] - up[j] * zb) * inv;
            y[j] = yb;
            z[j] = zb;
        }
    }
    // middle row k: x_{k-1} = y_{k-1} - cp_{k-1} x_k, x_{k+1} = y_{k+1} - cq_{k+1} x_k
    let (l, u) = (if k > 0 { lo[k] } else { 0.0 }, if k + 1 < n { up[k] } else { 0.0 });
    let m = di[k] - l * ca - u * cb;
    if !ok(m) {
        return Err(ReynoldsError::Singular { cell: k });
    }
    let inv = 1.0 / m;
    y[k] = (y[k] - l * ya - u * yb) * inv;
    z[k] = (z[k] - l * za - u * zb) * inv;
    // back substitution outward from the middle, both halves together
    for t in 1..=k.max(n - 1 - k) {
        if t <= k {
            let i = k - t;
            y[i] -= cp[i] * y[i + 1];
            z[i] -= cp[i] * z[i + 1];
        }
        if k + t < n {
            let j = k + t;
            y[j] -= cq[j] * y[j - 1];
            z[j] -= cq[j] * z[j - 1];
        }
    }
    Ok(())
}

/// Van Leer-limited MUSCL face value of the fill fraction from the upstream cell U, the one before it (UU)
/// and the downstream cell D: theta_U + H(d1, d2) / 2 with the harmonic mean H = 2 d1 d2 / (d1 + d2) of the
/// slopes d1 = theta_U - theta_UU, d2 = theta_D - theta_U where they have the same sign, else 0 (van Leer
/// 1974; TVD, Sweby 1984), and its slopes (d/d theta_U, d/d theta_UU, d/d theta_D). The value lies between
/// theta_UU and theta_D; an extremum (e.g. a full cell, theta_U = 1 >= its neighbours) gives theta_U
/// exactly. Van Leer rather than minmod: minmod switches between its two slopes where they are equal, i.e.
/// wherever theta is linear, and Newton walked along such a cavity one cell per iteration (stalled at
/// 1.5e-11 on 128000 cells); the harmonic mean is smooth there, its only kinks are at extrema and fronts.
#[inline(always)]
fn muscl_face(tu: f64, tuu: f64, td: f64) -> (f64, f64, f64, f64) {
    let d1 = tu - tuu;
    let d2 = td - tu;
    if d1 * d2 <= 0.0 {
        return (tu, 1.0, 0.0, 0.0);
    }
    let inv = 1.0 / (d1 + d2);
    let hm = 2.0 * d1 * d2 * inv;
    // dH/dd1 = 2 d2² / (d1 + d2)², dH/dd2 = 2 d1² / (d1 + d2)²
    let (h1, h2) = (2.0 * d2 * d2 * inv * inv, 2.0 * d1 * d1 * inv * inv);
    (tu + 0.5 * hm, 1.0 + 0.5 * (h1 - h2), -0.5 * h1, 0.5 * h2)
}

/// [`muscl_face`] with the limiter frozen: theta_U + phi (theta_U - theta_UU) / 2 for a given limiter
/// value phi (of an earlier iterate), kept between theta_U and theta_D (so a full upstream cell still gives
/// theta_U), with its slopes (d/d theta_U, d/d theta_UU, d/d theta_D). Linear where the bound is not met.
#[inline(always)]
fn frozen_face(tu: f64, tuu: f64, td: f64, phi: f64) -> (f64, f64, f64, f64) {
    let f = tu + 0.5 * phi * (tu - tuu);
    let (lo, hi) = if tu <= td { (tu, td) } else { (td, tu) };
    if f < lo || f > hi {
        // the bound met is theta_U or theta_D
        let b = if f < lo { lo } else { hi };
        if b == tu {
            (tu, 1.0, 0.0, 0.0)
        } else {
            (td, 0.0, 0.0, 1.0)
        }
    } else {
        (f, 1.0 + 0.5 * phi, -0.5 * phi, 0.0)
    }
}

/// Solve the banded system with two sub- and two super-diagonals, row i stored as `b[i][m]` = entry
/// (i, i - 2 + m) (entries outside the matrix must be 0), for two right-hand sides in place, by Gaussian
/// elimination with partial pivoting (LAPACK dgbsv's scheme: a pivot row from the three candidates of each
/// column, U rows over columns k..=k+4). Pivoting matters: a limited reconstruction on its downstream branch
/// is a central difference, whose rows have a small diagonal. `u`: scratch of length n. A zero or
/// non-finite pivot is [`ReynoldsError::Singular`].
fn banded_solve(b: &[[f64; 5]], y: &mut [f64], z: &mut [f64], u: &mut [[f64; 5]]) -> Result<(), ReynoldsError> {
    let n = b.len();
    // the three active rows, windows over columns k..=k+4, with their right-hand sides
    let mut w = [([0.0f64; 5], 0.0f64, 0.0f64); 3];
    for (r, slot) in w.iter_mut().enumerate() {
        if r < n {
            // row r covers columns r-2..=r+2; relative to column 0 that is a shift by r - 2
            for m in 0..5 {
                let c = r as isize - 2 + m as isize;
                if c >= 0 {
                    slot.0[c as usize] = b[r][m];
                }
            }
            slot.1 = y[r];
            slot.2 = z[r];
        }
    }
    for k in 0..n {
        let mut p = 0;
        for r in 1..3 {
            if w[r].0[0].abs() > w[p].0[0].abs() {
                p = r;
            }
        }
        w.swap(0, p);
        let piv = w[0].0[0];
        if !(piv.abs() > 1e-300 && piv.is_finite()) {
            return Err(ReynoldsError::Singular { cell: k });
        }
        let inv = 1.0 / piv;
        let top = w[0];
        for slot in w.iter_mut().skip(1) {
            let l = slot.0[0] * inv;
            if l != 0.0 {
                for m in 1..5 {
                    slot.0[m] -= l * top.0[m];
                }
                slot.1 -= l * top.1;
                slot.2 -= l * top.2;
            }
        }
        u[k] = top.0;
        y[k] = top.1;
        z[k] = top.2;
        // next column: shift the two remaining windows, bring in row k+3 (columns k+1..=k+5)
        let sh = |a: [f64; 5]| [a[1], a[2], a[3], a[4], 0.0];
        w[0] = (sh(w[1].0), w[1].1, w[1].2);
        w[1] = (sh(w[2].0), w[2].1, w[2].2);
        w[2] = if k + 3 < n {
            (b[k + 3], y[k + 3], z[k + 3])
        } else {
            ([0.0; 5], 0.0, 0.0)
        };
    }
    for k in (0..n).rev() {
        let (mut sy, mut sz) = (y[k], z[k]);
        for m in 1..5 {
            if k + m < n {
                sy -= u[k][m] * y[k + m];
                sz -= u[k][m] * z[k + m];
            }
        }
        let inv = 1.0 / u[k][0];
        y[k] = sy * inv;
        z[k] = sz * inv;
    }
    Ok(())
}

/// Exact mean true gap for Gaussian roughness, h_T/sigma = H Phi(H) + phi(H) (Patir & Cheng 1978), and
/// Phi(H) = d(h_T)/dh, from the erfc fit.
fn mean_gap_exact(hh: f64) -> (f64, f64) {
    let cdf = 0.5 * erfc(-hh * std::f64::consts::FRAC_1_SQRT_2);
    let pdf = (-0.5 * hh * hh).exp() / (2.0 * std::f64::consts::PI).sqrt();
    (hh * cdf + pdf, cdf)
}

/// Table of h_T/sigma and its slope on H in [-8, 8], step 1/64, for cubic Hermite interpolation (error
/// < 1e-9 sigma; the slope used in Newton is the interpolant's own, so the Jacobian stays consistent).
struct GapTable {
    /// Per interval k the cubic's coefficients in t in [0, 1]: y = ((c3 t + c2) t + c1) t + c0.
    coef: Vec<[f64; 4]>,
}

const GAP_H0: f64 = -8.0;
const GAP_PER_UNIT: f64 = 64.0;

fn gap_table() -> &'static GapTable {
    static T: std::sync::OnceLock<GapTable> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let m = (16.0 * GAP_PER_UNIT) as usize;
        let nodes: Vec<(f64, f64)> = (0..=m)
            .map(|k| mean_gap_exact(GAP_H0 + k as f64 / GAP_PER_UNIT))
            .collect();
        let d = 1.0 / GAP_PER_UNIT;
        // cubic Hermite through (y0, m0), (y1, m1) in power form (slopes per unit t)
        let coef = nodes
            .windows(2)
            .map(|w| {
                let (y0, y1, m0, m1) = (w[0].0, w[1].0, w[0].1 * d, w[1].1 * d);
                [y0, m0, 3.0 * (y1 - y0) - 2.0 * m0 - m1, 2.0 * (y0 - y1) + m0 + m1]
            })
            .collect();
        GapTable { coef }
    })
}

/// Mean true gap h_T = E[(h - delta)_+] for Gaussian roughness delta ~ N(0, sigma²) and its slope dh_T/dh:
/// h_T = sigma (H Phi(H) + phi(H)), dh_T/dh = Phi(H), H = h/sigma (Patir & Cheng 1978). sigma = 0: h.
#[inline]
fn mean_gap(h: f64, sigma: f64) -> (f64, f64) {
    if sigma <= 0.0 {
        return (h, 1.0);
    }
    mean_gap_at(gap_table(), h, h / sigma, sigma)
}

/// [`mean_gap`] at H = h/sigma (sigma > 0) with the table already fetched (the Newton loop's form).
#[inline(always)]
fn mean_gap_at(tab: &GapTable, h: f64, hh: f64, sigma: f64) -> (f64, f64) {
    if hh >= 8.0 {
        return (h, 1.0);
    }
    let s = ((hh - GAP_H0) * GAP_PER_UNIT).max(0.0);
    let k = (s as usize).min(tab.coef.len() - 1);
    let t = s - k as f64;
    let [c0, c1, c2, c3] = tab.coef[k];
    let y = ((c3 * t + c2) * t + c1) * t + c0;
    let dy = ((3.0 * c3 * t + 2.0 * c2) * t + c1) * GAP_PER_UNIT;
    (sigma * y.max(0.0), dy)
}

/// What the face coefficients of one solve share: roughness, its inverse, 1/(12 mu), speeds, the table.
struct SideCtx<'t, 'a> {
    tab: &'t GapTable,
    sigma: f64,
    inv_sigma: f64,
    k_mu: f64,
    u_mean: f64,
    u_slide: f64,
    flow: &'a dyn FlowFactors,
}

impl<'t, 'a> SideCtx<'t, 'a> {
    fn new(inp: &FilmInput<'a>) -> Self {
        SideCtx {
            tab: gap_table(),
            sigma: inp.sigma,
            inv_sigma: if inp.sigma > 0.0 { 1.0 / inp.sigma } else { 0.0 },
            k_mu: 1.0 / (12.0 * inp.mu),
            u_mean: inp.u_mean,
            u_slide: inp.u_slide,
            flow: inp.flow,
        }
    }

    /// Per-side face coefficients: conductance g = phi_x h_T³/(12 mu), Couette a = u_m h_T + phi_s sigma
    /// u_s/2, and their slopes with respect to h (flow-factor slopes neglected: exact for smooth surfaces).
    #[inline(always)]
    fn side(&self, h: f64) -> (f64, f64, f64, f64) {
        let (ht, dht, phx, phs) = if self.sigma > 0.0 {
            let hh = h * self.inv_sigma;
            let (ht, dht) = mean_gap_at(self.tab, h, hh, self.sigma);
            (ht, dht, self.flow.phi_x(hh), self.flow.phi_s(hh))
        } else {
            (h, 1.0, self.flow.phi_x(f64::INFINITY), 0.0)
        };
        let k = phx * self.k_mu;
        let g = k * ht * ht * ht;
        let dg = 3.0 * k * ht * ht * dht;
        let a = self.u_mean * ht + 0.5 * phs * self.sigma * self.u_slide;
        let da = self.u_mean * dht;
        (g, a, dg, da)
    }
}

/// The film solver for one ring face: state (p, theta, offset) plus the workspace. See the module doc.
#[derive(Debug)]
pub struct FilmSolver {
    profile: GapProfile,
    n: usize,
    dx: f64,
    offset: f64,
    tilt: f64,
    offset_start: f64,
    p: Vec<f64>,     // gauge pressure p - p_cav
    theta: Vec<f64>, // fill fraction
    content_old: Vec<f64>,
    content_old2: Vec<f64>,
    // Bookkeeping offset D of the conserved content Q = sum(3/2 c^n - 1/2 c^{n-1}) + D, m²: BDF2 steps keep
    // D (they conserve the bracket), an implicit-Euler step inside a march (first step, sub-steps) moves it
    // so that its Q change is its content change c^{n+1} - c^n = dt x net inflow as well
    q_offset: f64,
    // complementarity function of the Newton iteration: Fischer–Burmeister (false) or min (the gap
    // continuation's inner solves)
    min_mode: bool,
    history: bool,
    p_scale: f64,
    f_scale: f64,
    w_scale: f64,
    // 4 eps / tol: a cell's residual at the round-off of its content difference counts as converged
    round_off: f64,
    // (offset, sigma, contact curve address) at which the cell arrays (c, dc, pc, dpc) were filled: they
    // depend on nothing else, so a new step at an unchanged offset skips them
    cell_key: Option<(f64, f64, f64, usize)>,
    // the key at which ws.dpc (contact slopes) was filled: only a Newton direction needs it, so it is
    // evaluated lazily (a converged step's last residual evaluation skips it)
    slope_key: Option<(f64, f64, f64, usize)>,
    // (tilt, smallest gap without the offset, crown cell): geometry that only changes with the tilt
    geom: (f64, f64, usize),
    // a gap at which the contact pressure was found negligible (see `coefficients`); checked against the
    // curve and threshold of every solve, so it never outlives the curve it was found for
    pc_cut: f64,
    // the last solve used the MUSCL transport ([`Transport::Muscl`] with JFO)
    muscl: bool,
    // the solve's [`ResidualScale::Global`]
    global_scale: bool,
    // MUSCL with the limiter values frozen at those of an earlier iterate (`frozen_face`)
    frozen: bool,
    ws: Workspace,
}

impl FilmSolver {
    /// A solver for `profile` with gap offset `offset` (m); starts full (theta = 1) at zero gauge pressure.
    pub fn new(profile: GapProfile, offset: f64) -> Self {
        let n = profile.cells();
        let dx = profile.length() / n as f64;
        let mut s = FilmSolver {
            profile,
            n,
            dx,
            offset,
            tilt: 0.0,
            offset_start: offset,
            p: vec![0.0; n],
            theta: vec![1.0; n],
            content_old: vec![0.0; n],
            content_old2: vec![0.0; n],
            q_offset: 0.0,
            min_mode: false,
            history: false,
            p_scale: 1.0,
            f_scale: 1.0,
            w_scale: 1.0,
            round_off: 0.0,
            cell_key: None,
            slope_key: None,
            geom: (f64::NAN, 0.0, 0),
            pc_cut: f64::INFINITY,
            muscl: false,
            global_scale: false,
            frozen: false,
            ws: Workspace::new(n),
        };
        s.update_geometry();
        for i in 0..n {
            // a closed smooth gap holds no oil (rough gaps: set_uniform_state with the roughness)
            s.content_old[i] = (s.offset + s.profile.cell[i]).max(0.0) * dx;
        }
        s.content_old2.copy_from_slice(&s.content_old);
        s
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.n
    }
    /// Cell width, m.
    pub fn dx(&self) -> f64 {
        self.dx
    }
    /// Cell-centre position of cell i, m.
    pub fn x(&self, i: usize) -> f64 {
        (i as f64 + 0.5) * self.dx
    }
    /// Gap offset (h = offset + profile), m.
    pub fn offset(&self) -> f64 {
        self.offset
    }
    /// Set the gap offset, m (the next solve uses it; with a load it is the initial guess).
    pub fn set_offset(&mut self, offset: f64) {
        self.offset = offset;
    }
    /// Face tilt (twist) angle, rad: the gap is h(x) = offset + profile(x) - tilt (x - L/2), so a positive tilt
    /// narrows the gap at the right edge (x = L) and widens it at the left edge.
    pub fn tilt(&self) -> f64 {
        self.tilt
    }
    /// Set the face tilt angle, rad (see [`FilmSolver::tilt`]); the next solve uses it. The change of the gap
    /// between steps enters the squeeze term, so the mass balance still closes.
    pub fn set_tilt(&mut self, tilt: f64) {
        if tilt.to_bits() != self.tilt.to_bits() {
            self.tilt = tilt;
            self.update_geometry();
        }
    }
    /// Refresh the cached smallest relative gap and crown cell for the current tilt.
    fn update_geometry(&mut self) {
        let m = self.rel_min_scan();
        let crown = (0..self.n).fold(0, |k, i| if self.rel_cell(i) < self.rel_cell(k) { i } else { k });
        self.geom = (self.tilt, m, crown);
    }
    /// Gap at cell centre i without the offset, m: profile + tilt term.
    #[inline]
    fn rel_cell(&self, i: usize) -> f64 {
        self.profile.cell[i] - self.tilt * ((i as f64 + 0.5) * self.dx - 0.5 * self.profile.length)
    }
    /// Left and right limits of the gap at face j without the offset, m.
    #[inline]
    fn rel_face(&self, j: usize) -> (f64, f64) {
        let t = -self.tilt * (j as f64 * self.dx - 0.5 * self.profile.length);
        (self.profile.face_l[j] + t, self.profile.face_r[j] + t)
    }
    /// The crown: the first cell with the smallest gap (profile + tilt term). A ring's cavities above it are
    /// open to the gas above, those below it to the gas below ([`FilmInput::cav_split`]).
    pub fn crown_cell(&self) -> usize {
        self.geom.2
    }
    /// Smallest gap without the offset (cells and face limits), m (cached per tilt).
    #[inline]
    fn rel_min(&self) -> f64 {
        self.geom.1
    }
    fn rel_min_scan(&self) -> f64 {
        if self.tilt == 0.0 {
            return self.profile.min();
        }
        let mut m = f64::INFINITY;
        for i in 0..self.n {
            m = m.min(self.rel_cell(i));
        }
        for j in 0..=self.n {
            let (a, b) = self.rel_face(j);
            m = m.min(a).min(b);
        }
        m
    }
    /// Undo a failed solve: p, theta and offset return to their values at the start of the last call to
    /// [`FilmSolver::solve`] (the old content is only advanced by a successful solve, so it needs no undo).
    pub fn restore_start(&mut self) {
        self.p.copy_from_slice(&self.ws.p_start);
        self.theta.copy_from_slice(&self.ws.th_start);
        self.offset = self.offset_start;
    }
    /// Set the iterate p (gauge, Pa, clamped to >= 0) and theta (clamped to [0, 1]) per cell, e.g. a
    /// predictor before a solve; slices of another length are ignored. The old content is not touched.
    pub fn set_state(&mut self, p: &[f64], theta: &[f64]) {
        if p.len() == self.n && theta.len() == self.n {
            for i in 0..self.n {
                self.p[i] = p[i].max(0.0);
                self.theta[i] = theta[i].clamp(0.0, 1.0);
            }
        }
    }
    /// Cell contents theta h_T dx of the last converged time level, m² per cell.
    pub fn cell_contents(&self) -> &[f64] {
        &self.content_old
    }
    /// Replace the contents of the time level before the last one (the BDF2 history c^{n-1}), m² per cell;
    /// used after a step was split into sub-steps so the next BDF2 step sees the constant-step history.
    /// The conserved content ([`FilmSolver::bdf2_content`]) is kept: only the history changes. Slices of
    /// another length are ignored.
    pub fn set_previous_contents(&mut self, c: &[f64]) {
        if c.len() == self.n {
            let q = self.bdf2_content();
            self.content_old2.copy_from_slice(c);
            self.q_offset += q - self.bdf2_content();
        }
    }
    /// Whether the next transient solve may use BDF2 (a previous time level exists); `false` makes the next
    /// step implicit Euler.
    pub fn set_history(&mut self, history: bool) {
        self.history = history;
    }
    /// Gauge pressure p - p_cav per cell, Pa.
    pub fn pressure(&self) -> &[f64] {
        &self.p
    }
    /// Fill fraction theta per cell.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }
    /// The gap profile.
    pub fn profile(&self) -> &GapProfile {
        &self.profile
    }

    /// Set the fill fraction everywhere and the old content to match (initial condition of a transient).
    pub fn set_uniform_state(&mut self, theta: f64, sigma: f64) {
        for i in 0..self.n {
            self.theta[i] = theta;
            self.p[i] = 0.0;
            self.content_old[i] = theta * mean_gap(self.offset + self.rel_cell(i), sigma).0 * self.dx;
        }
        self.content_old2.copy_from_slice(&self.content_old);
        self.q_offset = 0.0;
        self.history = false;
    }

    /// Set the fill fraction per cell (clamped to [0, 1]), zero gauge pressure, and the old content to match
    /// (a non-uniform initial condition of a transient; `sigma`: roughness, m, as in the solves). A slice of
    /// another length is ignored.
    pub fn set_fill(&mut self, theta: &[f64], sigma: f64) {
        if theta.len() != self.n {
            return;
        }
        for (i, &t) in theta.iter().enumerate() {
            let t = t.clamp(0.0, 1.0);
            self.theta[i] = t;
            self.p[i] = 0.0;
            self.content_old[i] = t * mean_gap(self.offset + self.rel_cell(i), sigma).0 * self.dx;
        }
        self.content_old2.copy_from_slice(&self.content_old);
        self.q_offset = 0.0;
        self.history = false;
    }

    /// Warm start from another solver on the same face (coarse-to-fine): linear interpolation of p and theta
    /// between cell centres; copies the offset.
    pub fn warm_start_from(&mut self, other: &FilmSolver) {
        let m = other.n;
        for i in 0..self.n {
            let s = self.x(i) / other.dx - 0.5;
            let k = (s.floor().max(0.0) as usize).min(m - 2);
            let w = (s - k as f64).clamp(0.0, 1.0);
            self.p[i] = (1.0 - w) * other.p[k] + w * other.p[k + 1];
            self.theta[i] = (1.0 - w) * other.theta[k] + w * other.theta[k + 1];
        }
        self.offset = other.offset;
        self.set_tilt(other.tilt);
    }

    fn validate(&self, inp: &FilmInput, params: &ReynoldsParams) -> Result<(), ReynoldsError> {
        let bad = |what, value, fix| Err(ReynoldsError::InvalidInput { what, value, fix });
        if !(inp.mu.is_finite() && inp.mu > 0.0) {
            return bad("viscosity", inp.mu, "must be > 0 Pa s");
        }
        if !inp.u_mean.is_finite() || !inp.u_slide.is_finite() {
            return bad("speed", inp.u_mean, "must be finite");
        }
        if !(inp.sigma.is_finite() && inp.sigma >= 0.0) {
            return bad("sigma", inp.sigma, "roughness must be >= 0 m");
        }
        if inp.cav_split > self.n {
            return bad("cav_split", inp.cav_split as f64, "must be <= the number of cells");
        }
        let pc_first = if inp.cav_split > 0 { inp.p_cav_left } else { inp.p_cav };
        if !(inp.p_cav.is_finite() && pc_first.is_finite() && inp.p_left >= pc_first && inp.p_right >= inp.p_cav) {
            return bad(
                "edge pressure",
                inp.p_left.min(inp.p_right),
                "edge pressures must be finite and >= the cavitation pressure of the adjacent cell",
            );
        }
        if let Some(dt) = inp.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return bad("dt", dt, "time step must be > 0 s");
            }
        }
        if let Some(w) = inp.load {
            if !w.is_finite() {
                return bad("load", w, "must be finite");
            }
            if params.cavitation == Cavitation::SwiftStieber {
                return bad(
                    "load",
                    w,
                    "the load balance is available with Jfo and HalfSommerfeld only",
                );
            }
        }
        for s in [inp.supply_left, inp.supply_right] {
            if let Supply::Film(h) = s {
                if !(h.is_finite() && h >= 0.0) {
                    return bad("supply film", h, "must be >= 0 m");
                }
            }
        }
        if !(params.tol > 0.0) {
            return bad("tol", params.tol, "must be > 0");
        }
        if !self.tilt.is_finite() {
            return bad("tilt", self.tilt, "face tilt angle must be finite (rad)");
        }
        if inp.sigma == 0.0 {
            let hmin = self.offset + self.rel_min();
            if !(hmin > 0.0) {
                return Err(ReynoldsError::InvalidProfile {
                    x: f64::NAN,
                    value: hmin,
                    fix: "smooth surfaces (sigma = 0) need a positive gap everywhere",
                });
            }
        }
        Ok(())
    }

    /// Face and cell coefficients for the current offset.
    fn coefficients(&mut self, inp: &FilmInput) {
        let n = self.n;
        let half = 0.5 * self.dx;
        let (dx, tilt, xc) = (self.dx, self.tilt, 0.5 * self.profile.length);
        let prof = &self.profile;
        let ws = &mut self.ws;
        let ctx = SideCtx::new(inp);
        let (inv_dx, inv_half) = (1.0 / dx, 1.0 / half);
        for j in 0..=n {
            let t = self.offset - tilt * (j as f64 * dx - xc);
            let (hl, hr) = (prof.face_l[j] + t, prof.face_r[j] + t);
            if j == 0 || j == n {
                // Boundary faces: the gap of the single adjacent cell, over half a cell.
                let (g, a, dg, da) = ctx.side(if j == 0 { hr } else { hl });
                ws.g[j] = g * inv_half;
                ws.dg[j] = dg * inv_half;
                ws.a[j] = a;
                ws.da[j] = da;
            } else if hl == hr {
                let (g, a, dg, da) = ctx.side(hl);
                ws.g[j] = g * inv_dx;
                ws.dg[j] = dg * inv_dx;
                ws.a[j] = a;
                ws.da[j] = da;
            } else {
                // Step on the face: two half cells in series, flux continuous (exact for piecewise-constant h).
                let (gl, al, dgl, dal) = ctx.side(hl);
                let (gr, ar, dgr, dar) = ctx.side(hr);
                if !(gl > 0.0 && gr > 0.0) {
                    // A half cell below percolation (phi_x h^3 = 0): the series resistances below are
                    // infinite and their Couette weights inf/inf. The limit of the same formulas: no
                    // Poiseuille flux, Couette flux of the closed half; both closed, their mean.
                    let (g, dg, a, da) = closed_series(half, (gl, al, dgl, dal), (gr, ar, dgr, dar));
                    ws.g[j] = g;
                    ws.dg[j] = dg;
                    ws.a[j] = a;
                    ws.da[j] = da;
                    continue;
                }
                let (rl, rr) = (half / gl, half / gr);
                let (drl, drr) = (-half * dgl / (gl * gl), -half * dgr / (gr * gr));
                let gg = 1.0 / (rl + rr);
                let dgg = -(drl + drr) * gg * gg;
                let num = al * rl + ar * rr;
                ws.g[j] = gg;
                ws.dg[j] = dgg;
                ws.a[j] = num * gg;
                ws.da[j] = (dal * rl + al * drl + dar * rr + ar * drr) * gg + num * dgg;
            }
        }
        let key = (
            self.offset,
            self.tilt,
            inp.sigma,
            if inp.load.is_some() {
                inp.contact as *const dyn ContactCurve as *const () as usize
            } else {
                0
            },
        );
        if self.cell_key == Some(key) {
            return;
        }
        self.cell_key = Some(key);
        // Negligible contact: a contact curve is non-increasing in h (the ContactCurve contract), so once
        // p_c(h) is below 1e-20 of the load's mean pressure at some gap, it is below it at every larger gap:
        // those cells get p_c = 0 without an evaluation (their sum is < 1e-20 of the load).
        let (thr, cut) = match inp.load {
            Some(w) => (Self::negligible_contact(prof.length, w), self.pc_cut),
            None => (0.0, f64::INFINITY),
        };
        let mut new_cut = cut;
        for i in 0..n {
            let h = self.offset + prof.cell[i] - tilt * ((i as f64 + 0.5) * dx - xc);
            let (ht, dht) = if inp.sigma > 0.0 {
                mean_gap_at(ctx.tab, h, h * ctx.inv_sigma, inp.sigma)
            } else {
                (h, 1.0)
            };
            ws.hc[i] = h;
            ws.c[i] = ht * self.dx;
            ws.dc[i] = dht * self.dx;
            if inp.load.is_some() {
                ws.pc[i] = if h >= cut {
                    0.0
                } else {
                    let pc = inp.contact.pressure(h);
                    if pc <= thr && h < new_cut {
                        new_cut = h;
                    }
                    pc
                };
            }
        }
        if inp.load.is_some() {
            self.pc_cut = new_cut;
        }
    }

    /// The contact pressure below which a cell's asperity load is dropped: 1e-20 of the mean load
    /// pressure (at least 1e-20 Pa), Pa.
    #[inline]
    fn negligible_contact(length: f64, w: f64) -> f64 {
        1e-20 * (w.abs() / length).max(1.0)
    }

    /// Contact slopes dp_c/dh at the cells for the current cell arrays (only the Newton direction needs
    /// them; filled once per cell-array key).
    fn contact_slopes(&mut self, inp: &FilmInput) {
        if self.slope_key.is_some() && self.slope_key == self.cell_key {
            return;
        }
        self.slope_key = self.cell_key;
        // all cells, also beyond the negligible-contact gap: a ring off the liner keeps its (tiny) load
        // slope, which is the only offset dependence of the load balance when the film carries nothing
        for i in 0..self.n {
            self.ws.dpc[i] = inp.contact.pressure_slope(self.ws.hc[i]);
        }
    }

    /// Flux through the inflow boundary face (sign of u_m), given the flux `flooded` a flooded edge would
    /// pass (full Couette and the Poiseuille flow of the edge pressure): a supply film carried at 2|u_m|
    /// limits the net inflow, not the Couette part alone. Returns the flux and whether the supply limits
    /// it (then it depends on nothing in the gap). With the limit on the Couette part only, a supply just
    /// below the gap's intake filled the edge cell and pushed oil back out by a pressure that rose from the
    /// edge: the meniscus pinned to the edge half-cell, a first-order error in the film's load.
    #[inline]
    fn inflow(flooded: f64, supply: Supply, u_mean: f64) -> (f64, bool) {
        match supply {
            Supply::Flooded => (flooded, false),
            Supply::Film(hs) => {
                let q = 2.0 * u_mean.abs() * hs;
                if u_mean >= 0.0 {
                    if flooded > q {
                        (q, true)
                    } else {
                        (flooded, false)
                    }
                } else if flooded < -q {
                    (-q, true)
                } else {
                    (flooded, false)
                }
            }
        }
    }

    /// Residuals for the current state; returns the scaled max-norm and the merit (sum of squares).
    fn residual(&mut self, inp: &FilmInput, inv_dt: f64, mode: Cavitation) -> (f64, f64) {
        let n = self.n;
        let pl = inp.p_left - inp.p_cav;
        let pr = inp.p_right - inp.p_cav;
        // pressures below are relative to p_cav; cells before the split carry dpc more
        let dpc = inp.p_cav_left - inp.p_cav;
        let split = inp.cav_split;
        let abs = |p: &[f64], i: usize| if i < split { p[i] + dpc } else { p[i] };
        let fwd = inp.u_mean >= 0.0;
        let ws = &mut self.ws;
        let full = mode != Cavitation::Jfo;
        let muscl = self.muscl && !full;
        let frozen = self.frozen;
        let law = inp.pressure_viscosity;
        let piezo = !law.is_isoviscous();
        for j in 0..=n {
            let pa = if j == 0 { pl } else { abs(&self.p, j - 1) };
            let pb = if j == n { pr } else { abs(&self.p, j) };
            // the face conductance takes the viscosity at the mean of its two pressures (second order)
            let vis = if piezo {
                let (f, df) = law.factor(inp.mu, 0.5 * (pa + pb) + inp.p_cav);
                let iv = 1.0 / f;
                ws.vf[j] = iv;
                ws.dvf[j] = -df * iv * iv;
                iv
            } else {
                1.0
            };
            let couette = if muscl {
                // [`Transport::Muscl`]: the limited reconstruction at interior faces with two upstream
                // cells, first order at the others; the inflow edge carries its face coefficient
                let th = &self.theta;
                let (f, k) = if fwd {
                    if j == 0 {
                        (1.0, [0.0; 4])
                    } else if j >= 2 && j < n {
                        let (f, du, duu, dd) = if frozen {
                            frozen_face(th[j - 1], th[j - 2], th[j], ws.phi[j])
                        } else {
                            let r = muscl_face(th[j - 1], th[j - 2], th[j]);
                            let d1 = th[j - 1] - th[j - 2];
                            ws.phi[j] = if d1 != 0.0 { 2.0 * (r.0 - th[j - 1]) / d1 } else { 0.0 };
                            r
                        };
                        (f, [duu, du, dd, 0.0])
                    } else {
                        (th[j - 1], [0.0, 1.0, 0.0, 0.0])
                    }
                } else if j == n {
                    (1.0, [0.0; 4])
                } else if j >= 1 && j + 1 < n {
                    let (f, du, duu, dd) = if frozen {
                        frozen_face(th[j], th[j + 1], th[j - 1], ws.phi[j])
                    } else {
                        let r = muscl_face(th[j], th[j + 1], th[j - 1]);
                        let d1 = th[j] - th[j + 1];
                        ws.phi[j] = if d1 != 0.0 { 2.0 * (r.0 - th[j]) / d1 } else { 0.0 };
                        r
                    };
                    (f, [0.0, dd, du, duu])
                } else {
                    (th[j], [0.0, 0.0, 1.0, 0.0])
                };
                ws.tf[j] = f;
                ws.kf[j] = k;
                ws.a[j] * f
            } else if fwd {
                if j == 0 {
                    ws.a[0]
                } else {
                    ws.a[j] * if full { 1.0 } else { self.theta[j - 1] }
                }
            } else if j == n {
                ws.a[n]
            } else {
                ws.a[j] * if full { 1.0 } else { self.theta[j] }
            };
            let poiseuille = -ws.g[j] * vis * (pb - pa);
            ws.flux[j] = poiseuille + couette;
            ws.fmag[j] = poiseuille.abs().max(couette.abs());
            // what the face flux's round-off scales with: the pressures themselves (their difference
            // cancels where the film is at rest), the Couette part
            ws.fround[j] = ws.g[j] * vis * (pa.abs() + pb.abs()) + couette.abs();
            ws.wt[j] = 1.0;
        }
        // the inflow edge: a supply film limits the net inflow (the limited flux has no slope)
        let edge = if fwd { 0 } else { n };
        let (q, limited) = Self::inflow(
            ws.flux[edge],
            if fwd { inp.supply_left } else { inp.supply_right },
            inp.u_mean,
        );
        ws.flux[edge] = q;
        if limited {
            ws.fmag[edge] = q.abs();
            ws.fround[edge] = q.abs();
        }
        ws.wt[edge] = if limited { 0.0 } else { 1.0 };
        ws.inflow_limited = limited;
        // At the face between the two cavitation pressures (crown) the gas pressure difference can drive a
        // Poiseuille flow out of a partly filled cell; only its oil fraction theta moves oil (the gas passes:
        // blow-by). Without this weight an emptied cell would have to deliver oil it does not hold and the
        // step has no solution. Elsewhere a cell with theta < 1 sits at the lowest pressure and never
        // drives a flow out, so the weight is 1 there.
        ws.split_dl = 0.0;
        ws.split_dr = 0.0;
        if !full && split > 0 && split < n {
            let j = split;
            let vis = if piezo { ws.vf[j] } else { 1.0 };
            let q = -ws.g[j] * vis * (abs(&self.p, j) - abs(&self.p, j - 1));
            let (w, dl, dr) = if q > 0.0 {
                (self.theta[j - 1], q, 0.0)
            } else {
                (self.theta[j], 0.0, q)
            };
            let couette = ws.flux[j] - q;
            ws.flux[j] += (w - 1.0) * q;
            ws.fmag[j] = (w * q).abs().max(couette.abs());
            ws.wt[j] = w;
            ws.split_dl = dl;
            ws.split_dr = dr;
        }
        let inv_f = 1.0 / self.f_scale;
        // Each cell's mass residual is measured against the fluxes that meet there: the Poiseuille and
        // Couette parts of its two face fluxes and its content change, so the tolerance is the same
        // relative accuracy at a 10 um edge and a 20 nm crown (one scale for the face, the largest flux of
        // the problem, let the crown's balance err by ~1e5 x tol of its throughput under a firing pulse).
        // Floors: 1e-6 of the step's throughput (a cell whose fluxes all vanish at the solution, e.g. an
        // emptied cavity, needs no accuracy relative to nothing) and the residual's own round-off (4 eps x
        // the contents and the face fluxes' pressures, see `fround`), which must count as converged at any
        // tol (a film at rest between plates at 1 bar: face fluxes ~1e-10 of G p).
        // The step's oil balance, sum r_i (the interior fluxes cancel), is held to tol of its throughput
        // too: per-cell scales let it err by tol x (edge Couette flux / throughput) x n, ~1e-8 at tol 1e-10
        // on the fired barrel ring. Its round-off (of the contents and the face fluxes) counts as converged.
        let mut dsum = 0.0;
        for i in 0..n {
            let th = if full { 1.0 } else { self.theta[i] };
            dsum += (th * ws.c[i] - ws.cbar[i]).abs();
        }
        let edges = ws.flux[0].abs() + ws.flux[n].abs();
        let through = if edges > 0.0 { edges } else { dsum * inv_dt };
        let floor = (1e-6 * through).max(1e-300);
        let swift = mode == Cavitation::SwiftStieber;
        let global = swift || self.global_scale;
        let mut norm = 0.0f64;
        let mut merit = 0.0;
        let mut load = 0.0;
        let (mut r_sum, mut round_sum) = (0.0, 0.0);
        for i in 0..n {
            let th = if full { 1.0 } else { self.theta[i] };
            let (cn, cb) = (th * ws.c[i], ws.cbar[i]);
            // thesis 2.9 integrated over cell i (implicit Euler)
            let r = (cn - cb) * inv_dt + ws.flux[i + 1] - ws.flux[i];
            ws.res[i] = r;
            // Swift–Stieber's complementarity takes the residual as an argument: one scale keeps its
            // Jacobian exact
            ws.rsc[i] = if global {
                inv_f
            } else {
                1.0 / ws.fmag[i]
                    .max(ws.fmag[i + 1])
                    .max((cn - cb).abs() * inv_dt)
                    .max(self.round_off * ((cn.abs() + cb.abs()) * inv_dt + ws.fround[i] + ws.fround[i + 1]))
                    .max(floor)
            };
            let c = match mode {
                Cavitation::Jfo => {
                    let a = self.p[i] / self.p_scale;
                    let b = 1.0 - self.theta[i];
                    // a pure state (a > 0 = b or a = 0 < b) is exactly complementary
                    if self.min_mode {
                        // the min function: a piecewise-linear complementarity function, so its Newton
                        // method is an active-set method (finite steps where FB converges only linearly,
                        // at degenerate points p = p_cav with theta = 1)
                        a.min(b)
                    } else if (b == 0.0 && a >= 0.0) || (a == 0.0 && b >= 0.0) {
                        0.0
                    } else {
                        a + b - (a * a + b * b).sqrt()
                    }
                }
                Cavitation::SwiftStieber => {
                    let a = self.p[i] / self.p_scale;
                    let b = r * inv_f;
                    a + b - (a * a + b * b).sqrt()
                }
                Cavitation::HalfSommerfeld => 0.0,
            };
            ws.fb[i] = c;
            let rs = if swift { 0.0 } else { r * ws.rsc[i] };
            r_sum += r;
            round_sum += (cn.abs() + cb.abs()) * inv_dt + ws.fround[i + 1];
            let x = if rs.abs() < c.abs() { c.abs() } else { rs.abs() };
            if x > norm {
                norm = x;
            }
            merit += rs * rs + c * c;
            if inp.load.is_some() {
                load += (abs(&self.p, i) + ws.pc[i]) * self.dx;
            }
        }
        if !global {
            let balance = r_sum.abs() / through.max(self.round_off * round_sum).max(1e-300);
            if balance > norm {
                norm = balance;
            }
        }
        if let Some(w) = inp.load {
            let gr = (load - w) / self.w_scale;
            if gr.abs() > norm {
                norm = gr.abs();
            }
            merit += gr * gr;
        }
        // a NaN anywhere makes the merit NaN: report it as the norm, so it is never taken for convergence
        if !merit.is_finite() {
            norm = f64::NAN;
        }
        (norm, merit)
    }

    /// Solve one step (or the steady problem when `inp.dt` is `None`) from the current state. On success the
    /// state holds the new p, theta (and offset when a load is given) and the old content is advanced, so
    /// repeated calls march in time.
    ///
    /// # Errors
    /// [`ReynoldsError::InvalidInput`] / [`ReynoldsError::InvalidProfile`] for bad data,
    /// [`ReynoldsError::NotConverged`] with the residual reached, [`ReynoldsError::Singular`].
    ///
    /// A steady JFO solve whose Fischer–Burmeister Newton fails is retried from the same start with the
    /// min complementarity function (an active-set Newton: it converges where FB stalls at degenerate
    /// points, p = p_cav with theta = 1, as on a flat face whose film only carries the gas drop; the load
    /// balance, if any, stays in the system). The usual convergence test (FB residual) applies to the
    /// result; the iterations reported include the failed attempt.
    pub fn solve(&mut self, inp: &FilmInput, params: &ReynoldsParams) -> Result<ReynoldsInfo, ReynoldsError> {
        self.validate(inp, params)?;
        self.ws.p_start.copy_from_slice(&self.p);
        self.ws.th_start.copy_from_slice(&self.theta);
        self.offset_start = self.offset;
        self.min_mode = false;
        // MUSCL in transient steps only (see [`Transport::Muscl`])
        self.muscl = params.transport == Transport::Muscl && params.cavitation == Cavitation::Jfo && inp.dt.is_some();
        self.global_scale = params.residual_scale == ResidualScale::Global;
        // the negligible-contact gap holds for this solve only if this curve is below this threshold there
        // (then, the curve being non-increasing, at every larger gap too): one evaluation per solve
        if let Some(w) = inp.load {
            let thr = Self::negligible_contact(self.profile.length, w);
            if self.pc_cut.is_finite() && !(inp.contact.pressure(self.pc_cut) <= thr) {
                self.pc_cut = f64::INFINITY;
                self.cell_key = None;
            }
        }
        if self.muscl {
            // A limited reconstruction's switches (at fronts and extrema) can make Newton cycle; a step that
            // has not converged in MUSCL_MAX_ITER iterations is finished with the limiter frozen, else solved
            // again from its start with the upwind transport (conservative either way: the step's fluxes
            // are those of the scheme it converged with, throughout).
            let first = ReynoldsParams {
                max_iter: params.max_iter.min(MUSCL_MAX_ITER),
                ..*params
            };
            return match self.newton(inp, &first) {
                Err(e @ (ReynoldsError::NotConverged { .. } | ReynoldsError::Singular { .. })) => {
                    let done = match e {
                        ReynoldsError::NotConverged { iterations, .. } => iterations,
                        _ => 0,
                    };
                    // the frozen attempt gets what is left of max_iter (at most MUSCL_MAX_ITER): a step
                    // never takes more than max_iter iterations before the upwind fallback
                    let left = MUSCL_MAX_ITER.min(params.max_iter.saturating_sub(done));
                    if done > 0 && left > 0 {
                        // cycling between the limiter's branches: Newton on the scheme with the limiter
                        // values of the last iterate frozen (a smooth problem) from there
                        self.frozen = true;
                        let r = self.newton(
                            inp,
                            &ReynoldsParams {
                                max_iter: left,
                                ..*params
                            },
                        );
                        self.frozen = false;
                        if let Ok(mut info) = r {
                            info.iterations += done;
                            info.limiter_frozen = true;
                            return Ok(info);
                        }
                    }
                    self.restore_start();
                    self.muscl = false;
                    self.newton(inp, params).map(|mut info| {
                        info.iterations += done;
                        info.upwind_fallback = true;
                        info
                    })
                }
                r => r,
            };
        }
        match self.newton(inp, params) {
            Err(e @ (ReynoldsError::NotConverged { .. } | ReynoldsError::Singular { .. }))
                if inp.dt.is_none() && params.cavitation == Cavitation::Jfo =>
            {
                // rare path: the copies may allocate
                let saved = (self.content_old.clone(), self.content_old2.clone(), self.q_offset);
                self.restore_start();
                let r = self.solve_active_set(inp, params);
                self.min_mode = false;
                r.map(|mut info| {
                    info.iterations += params.max_iter;
                    info
                })
                .map_err(|_| {
                    self.restore_start();
                    self.content_old.copy_from_slice(&saved.0);
                    self.content_old2.copy_from_slice(&saved.1);
                    self.q_offset = saved.2;
                    e
                })
            }
            r => r,
        }
    }

    /// Newton with the min complementarity function (an active-set method) to a quarter of the tolerance,
    /// so that the Fischer–Burmeister residual (|FB| <= (2 + sqrt 2) |min|) meets the tolerance; then the
    /// usual convergence test (a Fischer–Burmeister Newton from there if it is not met).
    fn solve_active_set(&mut self, inp: &FilmInput, params: &ReynoldsParams) -> Result<ReynoldsInfo, ReynoldsError> {
        let inner = ReynoldsParams {
            tol: 0.25 * params.tol,
            ..*params
        };
        self.min_mode = true;
        let first = self.newton(inp, &inner);
        self.min_mode = false;
        let first = first?;
        let info = self.newton(inp, params)?;
        Ok(ReynoldsInfo {
            iterations: first.iterations + info.iterations,
            residual: info.residual,
            upwind_fallback: info.upwind_fallback,
            limiter_frozen: info.limiter_frozen,
        })
    }

    /// The Newton iteration of [`FilmSolver::solve`] from the current state (input already validated).
    fn newton(&mut self, inp: &FilmInput, params: &ReynoldsParams) -> Result<ReynoldsInfo, ReynoldsError> {
        let mode = params.cavitation;
        let n = self.n;
        // BDF2's extrapolated content (4cⁿ − cⁿ⁻¹)/3 is negative in a cell that emptied in the last step;
        // no θ ≥ 0 meets it (the projected Newton stalls), so such a step is taken by implicit Euler.
        let bdf2 = params.scheme == TimeScheme::Bdf2
            && self.history
            && inp.dt.is_some()
            && self
                .content_old
                .iter()
                .zip(&self.content_old2)
                .all(|(&c1, &c0)| 4.0 * c1 >= c0);
        // BDF2 as kc (c - cbar)/dt with kc = 3/2, cbar = (4 c^n - c^{n-1})/3
        let kc = if bdf2 { 1.5 } else { 1.0 };
        let inv_dt = kc * inp.dt.map_or(0.0, |dt| 1.0 / dt);
        if bdf2 {
            // one reciprocal: the divisions by 3 per cell were a measurable part of a step
            let third = 1.0 / 3.0;
            for i in 0..n {
                self.ws.cbar[i] = (4.0 * self.content_old[i] - self.content_old2[i]) * third;
            }
        } else {
            self.ws.cbar.copy_from_slice(&self.content_old);
        }
        let length = self.profile.length();
        if mode != Cavitation::Jfo {
            for t in self.theta.iter_mut() {
                *t = 1.0;
            }
        }
        self.coefficients(inp);
        // Scales: pressure from edges, load and a Couette estimate; the mass residuals are scaled per cell
        // in `residual` (Swift–Stieber's complementarity: by the largest Couette, Poiseuille and squeeze
        // flux of the problem).
        let (mut amax, mut gmax, mut sq) = (0.0f64, 0.0f64, 0.0f64);
        for j in 0..=n {
            amax = amax.max(self.ws.a[j].abs());
            gmax = gmax.max(self.ws.g[j]);
        }
        for i in 0..n {
            sq += (self.ws.c[i] - self.ws.cbar[i]).abs() * inv_dt;
        }
        let rel_min = self.rel_min();
        let hmin = (self.offset + rel_min).max(inp.sigma).max(1e-9);
        let dp_edges = (inp.p_left - inp.p_cav)
            .abs()
            .max((inp.p_right - inp.p_cav).abs())
            .max((inp.p_cav_left - inp.p_cav).abs());
        let p_couette = 6.0 * inp.mu * inp.u_mean.abs() * 2.0 * length / (hmin * hmin);
        let p_squeeze = 12.0 * inp.mu * sq * length / (hmin * hmin * hmin);
        let p_load = inp.load.map_or(0.0, |w| w.abs() / length);
        self.p_scale = dp_edges.max(p_couette).max(p_squeeze).max(p_load).max(1.0);
        // gmax is per dx; the Poiseuille flux scale is g p_scale / L
        self.f_scale = amax.max(gmax * self.dx * self.p_scale / length).max(sq).max(1e-300);
        self.w_scale = inp.load.map_or(1.0, |w| w.abs().max(self.p_scale * length * 1e-3));
        self.round_off = 4.0 * f64::EPSILON / params.tol;

        let (mut norm, mut merit) = self.residual(inp, inv_dt, mode);
        let mut it = 0;
        // `!(<=)`: a NaN residual iterates to max_iter and is reported, never accepted. A transient step
        // takes at least one Newton step: its start is a predictor, and one that happens to meet the
        // tolerance carries a mass error of up to tol x the flux scale in every cell, which is far above the
        // oil actually moving where the scale comes from the largest gap (it was ~1e-4 of the oil a ring
        // pack moves per cycle); one step makes it quadratically small.
        while !(norm <= params.tol) || (it == 0 && inp.dt.is_some()) {
            if it >= params.max_iter {
                return Err(ReynoldsError::NotConverged {
                    iterations: it,
                    residual: norm,
                });
            }
            it += 1;
            let dh = self.newton_direction(inp, inv_dt, mode)?;
            // Projected step with backtracking on the merit function (full steps almost always accepted).
            self.ws.p_save.copy_from_slice(&self.p);
            self.ws.th_save.copy_from_slice(&self.theta);
            let off0 = self.offset;
            let mut lambda = 1.0;
            loop {
                for i in 0..n {
                    let p = self.ws.p_save[i] + lambda * self.ws.dp[i];
                    self.p[i] = if mode == Cavitation::HalfSommerfeld {
                        p
                    } else {
                        p.max(0.0)
                    };
                    if mode == Cavitation::Jfo {
                        self.theta[i] = (self.ws.th_save[i] + lambda * self.ws.dth[i]).clamp(0.0, 1.0);
                    }
                }
                if inp.load.is_some() {
                    let h_old = off0 + rel_min;
                    let mut d = lambda * dh;
                    // keep a smooth gap positive; with roughness limit the move to a few sigma per iteration
                    let lim = if inp.sigma > 0.0 {
                        h_old.abs().max(inp.sigma)
                    } else {
                        0.8 * h_old
                    };
                    d = d.clamp(-lim, 4.0 * lim);
                    self.offset = off0 + d;
                    self.coefficients(inp);
                }
                let (nn, mm) = self.residual(inp, inv_dt, mode);
                if mm <= merit * (1.0 - 1e-4 * lambda) || lambda < 1.0 / 64.0 {
                    norm = nn;
                    merit = mm;
                    break;
                }
                lambda *= 0.5;
            }
        }
        if mode == Cavitation::HalfSommerfeld {
            for p in self.p.iter_mut() {
                *p = p.max(0.0);
            }
        }
        // an implicit-Euler step conserves c itself: Q must change by sum(c^{n+1} - c^n), whatever history
        // the previous steps left (after BDF2 steps Q differs from c; BDF2 history after an IE step)
        let q_before = if !bdf2 && inp.dt.is_some() {
            self.bdf2_content()
        } else {
            0.0
        };
        let mut dc_sum = 0.0;
        self.content_old2.copy_from_slice(&self.content_old);
        for i in 0..n {
            let th = if mode == Cavitation::Jfo { self.theta[i] } else { 1.0 };
            let c_new = th * self.ws.c[i];
            dc_sum += c_new - self.content_old[i];
            self.content_old[i] = c_new;
        }
        if inp.dt.is_none() {
            self.content_old2.copy_from_slice(&self.content_old);
            self.q_offset = 0.0;
        } else if !bdf2 {
            self.q_offset = 0.0;
            self.q_offset = q_before + dc_sum - self.bdf2_content();
        }
        self.history = inp.dt.is_some();
        Ok(ReynoldsInfo {
            iterations: it,
            residual: norm,
            upwind_fallback: false,
            limiter_frozen: false,
        })
    }

    /// Assemble the Schur-reduced tridiagonal Newton system (plus the load border) and solve it by the
    /// Thomas algorithm (with [`Transport::Muscl`]: the (2, 2)-banded system by [`banded_solve`]); fills
    /// ws.dp, ws.dth and returns the offset change. The load border is eliminated the same way for both:
    /// the solve returns the particular solution (rhs) and the offset direction (col).
    fn newton_direction(&mut self, inp: &FilmInput, inv_dt: f64, mode: Cavitation) -> Result<f64, ReynoldsError> {
        let n = self.n;
        let ps = self.p_scale;
        let inv_f = 1.0 / self.f_scale;
        let fwd = inp.u_mean >= 0.0;
        let pl = inp.p_left - inp.p_cav;
        let pr = inp.p_right - inp.p_cav;
        let jfo = mode == Cavitation::Jfo;
        let full = !jfo;
        if inp.load.is_some() {
            self.contact_slopes(inp);
        }
        let dpc = inp.p_cav_left - inp.p_cav;
        let split = inp.cav_split;
        let abs = |p: &[f64], i: usize| if i < split { p[i] + dpc } else { p[i] };
        let ws = &mut self.ws;
        // Per-cell elimination of the FB equation: (dp/ps, dtheta) = (ca, ct) + s (sa, st).
        for i in 0..n {
            if jfo {
                let a = self.p[i] / ps;
                let b = 1.0 - self.theta[i];
                // The two pure states in closed form (no sqrt/division): a full film (theta = 1, p > 0)
                // has gradient (0, -1), a cavity (p = 0, theta < 1) has (1, 0); both have C = 0.
                if self.min_mode {
                    // C = min(a, b): gradient (1, 0) on the p branch, (0, -1) on the theta branch
                    let c = ws.fb[i];
                    if a <= b {
                        ws.ca[i] = -c;
                        ws.ct[i] = 0.0;
                        ws.sa[i] = 0.0;
                        ws.st[i] = 1.0;
                    } else {
                        ws.ca[i] = 0.0;
                        ws.ct[i] = c;
                        ws.sa[i] = 1.0;
                        ws.st[i] = 0.0;
                    }
                    continue;
                }
                if b == 0.0 && a > 0.0 {
                    ws.ca[i] = 0.0;
                    ws.ct[i] = 0.0;
                    ws.sa[i] = 1.0;
                    ws.st[i] = 0.0;
                    continue;
                }
                if a == 0.0 && b > 0.0 {
                    ws.ca[i] = 0.0;
                    ws.ct[i] = 0.0;
                    ws.sa[i] = 0.0;
                    ws.st[i] = 1.0;
                    continue;
                }
                let r = (a * a + b * b).sqrt();
                let (da, db) = if r > 1e-14 {
                    let ir = 1.0 / r;
                    (1.0 - a * ir, 1.0 - b * ir)
                } else {
                    (
                        1.0 - std::f64::consts::FRAC_1_SQRT_2,
                        1.0 - std::f64::consts::FRAC_1_SQRT_2,
                    )
                };
                // dC/d(p/ps) = da, dC/dtheta = -db
                let bt = -db;
                let inv2 = 1.0 / (da * da + bt * bt);
                let inv = inv2.sqrt();
                let c = ws.fb[i];
                ws.ca[i] = -c * da * inv2;
                ws.ct[i] = -c * bt * inv2;
                ws.sa[i] = -bt * inv;
                ws.st[i] = da * inv;
            } else {
                ws.ca[i] = 0.0;
                ws.ct[i] = 0.0;
                ws.sa[i] = 1.0;
                ws.st[i] = 0.0;
            }
        }
        // Face slopes of the Poiseuille flux q_j = -G_j (p_j - p_{j-1}) with G_j = g_j wt_j mu_0/mu(pbar_j):
        // dq_j/dp_{j-1} = G_j - D_j, dq_j/dp_j = -G_j - D_j, D_j = g_j wt_j d(mu_0/mu)/dp (p_j - p_{j-1})/2.
        let piezo = !inp.pressure_viscosity.is_isoviscous();
        for j in 0..=n {
            let gw = ws.g[j] * ws.wt[j];
            if piezo {
                let pa = if j == 0 { pl } else { abs(&self.p, j - 1) };
                let pb = if j == n { pr } else { abs(&self.p, j) };
                ws.gv[j] = gw * ws.vf[j];
                ws.gd[j] = 0.5 * gw * ws.dvf[j] * (pb - pa);
            } else {
                ws.gv[j] = gw;
                ws.gd[j] = 0.0;
            }
        }
        // Rows of the mass equations in the reduced unknowns s, each scaled by its cell's flux scale.
        let load = inp.load.is_some();
        let muscl = self.muscl && jfo;
        if muscl {
            for i in 0..n {
                // [`Transport::Muscl`]: theta Jacobian over cells i-2..=i+2 from the two faces' reconstructions
                let mut t = [0.0f64; 5];
                let (a0, a1) = (ws.a[i], ws.a[i + 1]);
                let (k0, k1) = (ws.kf[i], ws.kf[i + 1]);
                for m in 0..4 {
                    t[m] -= a0 * k0[m];
                    t[m + 1] += a1 * k1[m];
                }
                t[2] += ws.c[i] * inv_dt;
                if split > 0 && split < n {
                    if i + 1 == split {
                        t[2] += ws.split_dl;
                        t[3] += ws.split_dr;
                    } else if i == split {
                        t[1] -= ws.split_dl;
                        t[2] -= ws.split_dr;
                    }
                }
                let (gl, gu, dl, du) = (ws.gv[i], ws.gv[i + 1], ws.gd[i], ws.gd[i + 1]);
                let jp = [0.0, dl - gl, gl + dl + gu - du, -gu - du, 0.0];
                let mut row = [0.0f64; 5];
                let mut rhs = -ws.res[i];
                let inv_r = ws.rsc[i];
                for m in 0..5 {
                    let c = i as isize - 2 + m as isize;
                    if c < 0 || c >= n as isize {
                        continue;
                    }
                    let c = c as usize;
                    row[m] = (jp[m] * ps * ws.sa[c] + t[m] * ws.st[c]) * inv_r;
                    rhs -= jp[m] * ps * ws.ca[c] + t[m] * ws.ct[c];
                }
                ws.band[i] = row;
                ws.rhs[i] = rhs * inv_r;
                ws.col[i] = if load {
                    self.theta[i] * ws.dc[i] * inv_dt * inv_r
                } else {
                    0.0
                };
            }
        } else {
            for i in 0..n {
                let th = |k: usize| if full { 1.0 } else { self.theta[k] };
                // pressure Jacobian
                let (gl, gu, dl, du) = (ws.gv[i], ws.gv[i + 1], ws.gd[i], ws.gd[i + 1]);
                let jl = dl - gl;
                let jd = gl + dl + gu - du;
                let ju = -gu - du;
                // theta Jacobian (upwind)
                let (mut tl, mut td, mut tu) = if full {
                    (0.0, 0.0, 0.0)
                } else if fwd {
                    (if i > 0 { -ws.a[i] } else { 0.0 }, ws.c[i] * inv_dt + ws.a[i + 1], 0.0)
                } else {
                    (
                        0.0,
                        ws.c[i] * inv_dt - ws.a[i],
                        if i + 1 < n { ws.a[i + 1] } else { 0.0 },
                    )
                };
                // theta dependence of the weighted split face (see `residual`)
                if !full && split > 0 && split < n {
                    if i + 1 == split {
                        td += ws.split_dl;
                        tu += ws.split_dr;
                    } else if i == split {
                        tl -= ws.split_dl;
                        td -= ws.split_dr;
                    }
                }
                let mut lo = 0.0;
                let mut up = 0.0;
                let mut rhs = -ws.res[i];
                if i > 0 {
                    lo = jl * ps * ws.sa[i - 1] + tl * ws.st[i - 1];
                    rhs -= jl * ps * ws.ca[i - 1] + tl * ws.ct[i - 1];
                }
                if i + 1 < n {
                    up = ju * ps * ws.sa[i + 1] + tu * ws.st[i + 1];
                    rhs -= ju * ps * ws.ca[i + 1] + tu * ws.ct[i + 1];
                }
                let di = jd * ps * ws.sa[i] + td * ws.st[i];
                rhs -= jd * ps * ws.ca[i] + td * ws.ct[i];
                if mode == Cavitation::SwiftStieber {
                    // FB(p/ps, R/F) linearised: da * s_i + db * (J s ps)/F = -C (s = dp/ps)
                    let a = self.p[i] / ps;
                    let b = ws.res[i] * inv_f;
                    let r = (a * a + b * b).sqrt();
                    let (da, db) = if r > 1e-14 {
                        (1.0 - a / r, 1.0 - b / r)
                    } else {
                        (
                            1.0 - std::f64::consts::FRAC_1_SQRT_2,
                            1.0 - std::f64::consts::FRAC_1_SQRT_2,
                        )
                    };
                    ws.lo[i] = db * lo * inv_f;
                    ws.up[i] = db * up * inv_f;
                    ws.di[i] = da + db * di * inv_f;
                    ws.rhs[i] = -ws.fb[i];
                    ws.col[i] = 0.0;
                    continue;
                }
                let inv_r = ws.rsc[i];
                ws.lo[i] = lo * inv_r;
                ws.di[i] = di * inv_r;
                ws.up[i] = up * inv_r;
                ws.rhs[i] = rhs * inv_r;
                if load {
                    // d R_i / d offset: squeeze term and the two face-flux slopes (filled below, once per face)
                    ws.col[i] = th(i) * ws.dc[i] * inv_dt * inv_r;
                } else {
                    ws.col[i] = 0.0;
                }
            }
        }
        if load {
            // d(face flux)/d offset, once per face: Poiseuille part with the face weight and the upwind
            // Couette part (inflow faces through the supply law)
            let th = |k: usize| if full { 1.0 } else { self.theta[k] };
            let mut prev = 0.0;
            for j in 0..=n {
                let pa = if j == 0 { pl } else { abs(&self.p, j - 1) };
                let pb = if j == n { pr } else { abs(&self.p, j) };
                let inflow_edge = if fwd { j == 0 } else { j == n };
                let dcou = if inflow_edge {
                    if ws.inflow_limited {
                        0.0
                    } else {
                        ws.da[j]
                    }
                } else if muscl {
                    ws.da[j] * ws.tf[j]
                } else if fwd {
                    ws.da[j] * th(j - 1)
                } else {
                    ws.da[j] * th(j)
                };
                let vis = if piezo { ws.vf[j] } else { 1.0 };
                let dq = -ws.dg[j] * ws.wt[j] * vis * (pb - pa) + dcou;
                if j > 0 {
                    ws.col[j - 1] += (dq - prev) * ws.rsc[j - 1];
                }
                prev = dq;
            }
        }
        if muscl {
            banded_solve(&ws.band, &mut ws.rhs, &mut ws.col, &mut ws.ub)?;
        } else {
            twisted_solve(&ws.lo, &ws.di, &ws.up, &mut ws.rhs, &mut ws.col, &mut ws.cp, &mut ws.cq)?;
        }
        let mut dh = 0.0;
        if let Some(w) = inp.load {
            // Border: load row  sum dx (p_i + pc_i) - W = 0, linearised in s and the offset.
            let ks = self.dx / self.w_scale;
            let mut g = -w;
            let mut wy = 0.0;
            let mut wz = 0.0;
            let mut d = 0.0;
            let mut rg = 0.0;
            for i in 0..n {
                g += (abs(&self.p, i) + ws.pc[i]) * self.dx;
                let wi = ks * ps * ws.sa[i];
                wy += wi * ws.rhs[i];
                wz += wi * ws.col[i];
                rg -= ks * ps * ws.ca[i];
                d += ks * ws.dpc[i];
            }
            rg -= g / self.w_scale;
            let den = d - wz;
            if !(den.abs() > 1e-300) {
                return Err(ReynoldsError::Singular { cell: n });
            }
            dh = (rg - wy) / den;
        }
        for i in 0..n {
            let s = ws.rhs[i] - ws.col[i] * dh;
            ws.dp[i] = ps * (ws.ca[i] + ws.sa[i] * s);
            ws.dth[i] = ws.ct[i] + ws.st[i] * s;
        }
        Ok(dh)
    }

    /// Outputs of the last converged solve, for the same `inp`.
    pub fn outputs(&self, inp: &FilmInput) -> FilmOutputs {
        let n = self.n;
        let dx = self.dx;
        let ws = &self.ws;
        let mut o = FilmOutputs::default();
        let mut moment = 0.0;
        let mut moment_a = 0.0;
        let hmin;
        let mut cav = 0usize;
        let pl = inp.p_left - inp.p_cav;
        let pr = inp.p_right - inp.p_cav;
        let sgn = if inp.u_slide >= 0.0 { 1.0 } else { -1.0 };
        let dpc = inp.p_cav_left - inp.p_cav;
        let split = inp.cav_split;
        let abs = |i: usize| if i < split { self.p[i] + dpc } else { self.p[i] };
        let reuse_pc = inp.load.is_some()
            && self
                .cell_key
                .is_some_and(|k| k.3 == inp.contact as *const dyn ContactCurve as *const () as usize);
        let inv_dx = 1.0 / dx;
        let inv_sigma = if inp.sigma > 0.0 { 1.0 / inp.sigma } else { 0.0 };
        let mu_u = inp.mu * inp.u_slide;
        let (inv_edge, inv_mid) = (1.0 / (1.5 * dx), 1.0 / (2.0 * dx));
        // The inflow edge is the left one for u_m >= 0 (as in `residual`): its Couette coefficient, the net
        // inflow and the outflow at the other edge (positive into / out of the gap), and its supply.
        let fwd = inp.u_mean >= 0.0;
        let (a_in, inflow, out, supply) = if fwd {
            (ws.a[0], ws.flux[0], ws.flux[n], inp.supply_left)
        } else {
            (ws.a[n], -ws.flux[n], -ws.flux[0], inp.supply_right)
        };
        // fill fraction carried in through the inflow edge
        let first = if fwd { 0 } else { n - 1 };
        let theta_in = if self.theta[first] >= 1.0 || a_in == 0.0 {
            1.0
        } else {
            (inflow / a_in.abs()).clamp(0.0, 1.0)
        };
        for i in 0..n {
            let x = self.x(i);
            let h = self.offset + self.rel_cell(i);
            let pi = abs(i);
            o.load_hydro += pi * dx;
            moment += pi * x * dx;
            o.p_max = o.p_max.max(pi);
            // the cell arrays are those of the last solve (same offset and sigma)
            let pc = if reuse_pc { ws.pc[i] } else { inp.contact.pressure(h) };
            o.load_asperity += pc * dx;
            moment_a += pc * x * dx;
            o.content += self.theta[i] * ws.c[i];
            if self.theta[i] < 1.0 {
                cav += 1;
            }
            // Shear on the moving surface (thesis 2.26), which carries all the roughness (sigma_s = sigma):
            // mu u_s/h (phi_f + phi_fs) + phi_fp (h/2) dp/dx - [(phi_fp h - h_T) dp/dx - 2 mu u_s/h phi_fs]
            // with the signs that make the shear on the two surfaces balance the film's pressure gradient
            // (tau_smooth - tau_moving = -h_T dp/dx), i.e. mu u_s/h (phi_f + phi_fs) + (h_T - phi_fp h/2)
            // dp/dx; the Couette part is carried by the film fraction theta. h is the nominal gap; below
            // H = 1/2 (the fits' validity) the Couette factor (phi_f + phi_fs)/H is held at its value there.
            let ht = ws.c[i] * inv_dx;
            let (couette, phfp) = if inp.sigma > 0.0 {
                let hh = (h * inv_sigma).max(SHEAR_H_MIN);
                let k = (inp.flow.phi_f(hh) + inp.flow.phi_fs(hh)) / hh;
                (k * inv_sigma, inp.flow.phi_fp(h * inv_sigma))
            } else {
                (1.0 / h, 1.0)
            };
            let pa = if i == 0 { pl } else { abs(i - 1) };
            let pb = if i + 1 == n { pr } else { abs(i + 1) };
            let dpdx = (pb - pa) * if i == 0 || i + 1 == n { inv_edge } else { inv_mid };
            // The upwind Couette flux makes theta_i the fill at the cell's downstream face (theta_i A_{i+1/2}
            // is the flux in a cavity), so the centre value the shear needs is the mean of the fills at its
            // two faces: second order in a cavity instead of first.
            let theta_up = match (fwd, i) {
                (true, 0) => theta_in,
                (true, _) => self.theta[i - 1],
                (false, _) if i + 1 == n => theta_in,
                (false, _) => self.theta[i + 1],
            };
            // MUSCL: the mean of the fills reconstructed at the cell's two faces (with theta_i itself the
            // starved barrel ring's friction converged at first order: 129.92 / 129.86 / 129.80 / 129.76 N/m
            // at 60 / 120 / 240 / 480 cells, with the face mean 129.69 / 129.71 / 129.72 / 129.72)
            let theta_c = if self.muscl {
                let (fu, fd) = if fwd {
                    (if i == 0 { theta_in } else { ws.tf[i] }, ws.tf[i + 1])
                } else {
                    (if i + 1 == n { theta_in } else { ws.tf[i + 1] }, ws.tf[i])
                };
                0.5 * (fu + fd)
            } else {
                0.5 * (theta_up + self.theta[i])
            };
            let vis = inp.pressure_viscosity.factor(inp.mu, pi + inp.p_cav).0;
            let tau_h = mu_u * vis * couette * theta_c + (ht - 0.5 * phfp * h) * dpdx;
            // thesis 2.27: asperity shear opposes sliding
            let tau_a = inp.boundary_friction * pc * sgn;
            o.friction += (tau_h + tau_a) * dx;
            o.friction_asperity += tau_a * dx;
        }
        // the smallest gap: cells and face limits (cached per tilt; adding the offset keeps the order)
        hmin = self.offset + self.rel_min();
        o.h_min = hmin;
        o.p_max += inp.p_cav;
        // (the load relative to p_cav may be negative where the gas above is below it: the centre is then
        // the moment's lever all the same, outside the face)
        o.load_centre = if o.load_hydro != 0.0 {
            moment / o.load_hydro
        } else {
            f64::NAN
        };
        o.asperity_centre = if o.load_asperity > 0.0 {
            moment_a / o.load_asperity
        } else {
            f64::NAN
        };
        o.power = o.friction * inp.u_slide;
        o.flux_left = ws.flux[0];
        o.flux_right = ws.flux[n];
        o.cavitated_fraction = cav as f64 / n as f64;
        let um = inp.u_mean.abs();
        if um > 0.0 {
            o.film_left_behind = out.max(0.0) / (2.0 * um);
        }
        // supplied flux that did not enter (gap full, or pushed back by the film pressure at the edge; at
        // rest, the squeeze flow out of the inflow edge)
        o.scraped = match supply {
            Supply::Film(hs) => (2.0 * um * hs - inflow).max(0.0),
            Supply::Flooded => 0.0,
        };
        o
    }

    /// Fluxes through the left and right edges after the last solve, m²/s, positive toward +x (for mass
    /// balances: content change = dt (left - right)).
    pub fn edge_fluxes(&self) -> (f64, f64) {
        (self.ws.flux[0], self.ws.flux[self.n])
    }

    /// Oil content int theta h_T dx after the last solve, m².
    pub fn content(&self) -> f64 {
        self.content_old.iter().sum()
    }

    /// The content the time scheme conserves, m²: Q = sum(3/2 c^n - 1/2 c^{n-1}) + D. Its change over every
    /// successful step is dt x net inflow (to the Newton residual), for BDF2 steps (which conserve the
    /// sum) and for implicit-Euler steps inside a BDF2 march (the first step, the sub-steps of a retried
    /// step), which set the bookkeeping offset D so that Q changes by their content change c^{n+1} - c^n.
    /// Equals [`FilmSolver::content`] after a steady solve, after [`FilmSolver::set_uniform_state`] and
    /// throughout an implicit-Euler-only march from either; in a BDF2 march it differs from the content by
    /// O(dt dc/dt).
    pub fn bdf2_content(&self) -> f64 {
        self.content_old
            .iter()
            .zip(&self.content_old2)
            .map(|(a, b)| 1.5 * a - 0.5 * b)
            .sum::<f64>()
            + self.q_offset
    }
}

crate::physics::clone_by_fields!(Workspace {
    g,
    a,
    dg,
    da,
    c,
    dc,
    hc,
    pc,
    dpc,
    flux,
    res,
    fb,
    ca,
    ct,
    sa,
    st,
    lo,
    di,
    up,
    rhs,
    col,
    cp,
    cq,
    dp,
    dth,
    p_save,
    th_save,
    cbar,
    wt,
    split_dl,
    split_dr,
    inflow_limited,
    p_start,
    th_start,
    tf,
    kf,
    band,
    ub,
    phi,
    fmag,
    fround,
    rsc,
    vf,
    dvf,
    gv,
    gd
});
crate::physics::clone_by_fields!(FilmSolver {
    profile,
    n,
    dx,
    offset,
    tilt,
    offset_start,
    p,
    theta,
    content_old,
    content_old2,
    q_offset,
    min_mode,
    history,
    p_scale,
    f_scale,
    w_scale,
    round_off,
    cell_key,
    slope_key,
    geom,
    pc_cut,
    muscl,
    global_scale,
    frozen,
    ws
});
crate::physics::clone_by_fields!(GapProfile {
    length,
    cell,
    face_l,
    face_r
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twisted_solve_satisfies_the_system() {
        // diagonally dominant tridiagonal systems of several sizes (odd, even, the 2-row minimum): the
        // residual |A x - b| of both right-hand sides must be round-off (1e-13 of |b|)
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for n in [2usize, 3, 4, 7, 200, 201] {
            let mut r = || rng.random_range(-1.0..1.0f64);
            let lo: Vec<f64> = (0..n).map(|i| if i > 0 { r() } else { 0.0 }).collect();
            let up: Vec<f64> = (0..n).map(|i| if i + 1 < n { r() } else { 0.0 }).collect();
            let di: Vec<f64> = (0..n).map(|i| 2.5 + lo[i].abs() + up[i].abs() + r()).collect();
            let b1: Vec<f64> = (0..n).map(|_| r()).collect();
            let b2: Vec<f64> = (0..n).map(|_| 1e3 * r()).collect();
            let (mut y, mut z) = (b1.clone(), b2.clone());
            let (mut cp, mut cq) = (vec![0.0; n], vec![0.0; n]);
            twisted_solve(&lo, &di, &up, &mut y, &mut z, &mut cp, &mut cq).unwrap();
            for (x, b) in [(&y, &b1), (&z, &b2)] {
                let bmax = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    let mut ax = di[i] * x[i];
                    if i > 0 {
                        ax += lo[i] * x[i - 1];
                    }
                    if i + 1 < n {
                        ax += up[i] * x[i + 1];
                    }
                    assert!((ax - b[i]).abs() < 1e-13 * bmax, "n = {n}, row {i}");
                }
            }
        }
        // a zero pivot is an error, not a NaN
        let (mut y, mut z) = (vec![1.0, 1.0], vec![1.0, 1.0]);
        let (mut cp, mut cq) = (vec![0.0; 2], vec![0.0; 2]);
        assert!(twisted_solve(&[0.0, 1.0], &[0.0, 1.0], &[1.0, 0.0], &mut y, &mut z, &mut cp, &mut cq).is_err());
    }

    #[test]
    fn banded_solve_satisfies_the_system() {
        // random (2, 2)-banded systems, also ones whose diagonal is small (a central-difference row: only a
        // pivoting elimination is stable): the residual |A x - b| of both right-hand sides is round-off
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (n, diag) in [(3usize, 3.0), (5, 3.0), (6, 0.01), (200, 3.0), (201, 0.01), (480, 0.0)] {
            let mut r = || rng.random_range(-1.0..1.0f64);
            let b: Vec<[f64; 5]> = (0..n)
                .map(|i| {
                    let mut row = [0.0; 5];
                    for (m, v) in row.iter_mut().enumerate() {
                        let c = i as isize - 2 + m as isize;
                        if c >= 0 && c < n as isize {
                            *v = if m == 2 { diag + 0.1 * r() } else { r() };
                        }
                    }
                    row
                })
                .collect();
            let b1: Vec<f64> = (0..n).map(|_| r()).collect();
            let b2: Vec<f64> = (0..n).map(|_| 1e3 * r()).collect();
            let (mut y, mut z) = (b1.clone(), b2.clone());
            let mut u = vec![[0.0; 5]; n];
            banded_solve(&b, &mut y, &mut z, &mut u).unwrap();
            for (x, rhs) in [(&y, &b1), (&z, &b2)] {
                let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let bmax = rhs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    let mut ax = 0.0;
                    for m in 0..5 {
                        let c = i as isize - 2 + m as isize;
                        if c >= 0 && c < n as isize {
                            ax += b[i][m] * x[c as usize];
                        }
                    }
                    // backward-stable elimination: residual ~ eps |A| |x| (1e-11 allows growth and 5 terms)
                    assert!((ax - rhs[i]).abs() < 1e-11 * xmax.max(bmax), "n = {n}, row {i}");
                }
            }
        }
        // a singular matrix is an error, not a NaN
        let b = vec![[0.0; 5]; 3];
        let (mut y, mut z) = (vec![1.0; 3], vec![1.0; 3]);
        let mut u = vec![[0.0; 5]; 3];
        assert!(banded_solve(&b, &mut y, &mut z, &mut u).is_err());
    }

    #[test]
    fn muscl_face_is_tvd_and_its_slopes_are_its_derivatives() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        // a full upstream cell (theta_U = 1 >= its neighbours) passes exactly its face coefficient
        assert_eq!(muscl_face(1.0, 0.4, 0.7), (1.0, 1.0, 0.0, 0.0));
        assert_eq!(muscl_face(1.0, 1.0, 1.0).0, 1.0);
        // linear data are reconstructed exactly (second order): U + (U - UU)/2
        assert!((muscl_face(0.5, 0.4, 0.6).0 - 0.55).abs() < 1e-15);
        for _ in 0..1000 {
            let tu = rng.random_range(0.0..1.0f64);
            let tuu = rng.random_range(0.0..1.0f64);
            let td = rng.random_range(0.0..1.0f64);
            let (f, du, duu, dd) = muscl_face(tu, tuu, td);
            // TVD: between the upstream and downstream values
            assert!(
                f >= tu.min(td) - 1e-15 && f <= tu.max(td) + 1e-15,
                "{tu} {tuu} {td}: {f}"
            );
            // slopes against central differences (away from the kinks at d1 d2 = 0)
            let e = 1e-7;
            if (tu - tuu).abs() > 1e-3 && (td - tu).abs() > 1e-3 && (tu - tuu) * (td - tu) > 0.0 {
                let g = |a: f64, b: f64, c: f64| muscl_face(a, b, c).0;
                let nu = (g(tu + e, tuu, td) - g(tu - e, tuu, td)) / (2.0 * e);
                let nuu = (g(tu, tuu + e, td) - g(tu, tuu - e, td)) / (2.0 * e);
                let nd = (g(tu, tuu, td + e) - g(tu, tuu, td - e)) / (2.0 * e);
                // difference error ~ e^2 f''' + rounding 1e-16 / e: 1e-4 absolute for slopes d >= 1e-3
                assert!((nu - du).abs() < 1e-4 && (nuu - duu).abs() < 1e-4 && (nd - dd).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn closed_series_face_is_the_limit_of_the_open_one() {
        // the open face's series formulas (coefficients): g = 1/(half/gl + half/gr), a = (al rl + ar rr) g
        let open = |half: f64, gl: f64, al: f64, gr: f64, ar: f64| {
            let (rl, rr) = (half / gl, half / gr);
            let g = 1.0 / (rl + rr);
            (g, (al * rl + ar * rr) * g)
        };
        let half = 0.5e-5;
        let (al, ar) = (3.0e-7, 5.0e-7);
        for &gr in &[1e-12, 3e-15] {
            // the open formulas approach the closed one as gl -> 0 (finite), and are NaN at gl = 0
            let (g_near, a_near) = open(half, 1e-40 * gr, al, gr, ar);
            let (g, _, a, _) = closed_series(half, (0.0, al, 0.0, 0.0), (gr, ar, 0.0, 0.0));
            assert!(open(half, 0.0, al, gr, ar).1.is_nan());
            assert_eq!(g, 0.0);
            assert!(g_near < 1e-35 * gr / half, "g {g_near}");
            assert!(
                (a - al).abs() < 1e-12 * al && (a_near - al).abs() < 1e-12 * al,
                "a {a} {a_near}"
            );
            // with both open, the closed form equals the open formulas (same function, other arithmetic)
            let (g2, _, a2, _) = closed_series(half, (0.4 * gr, al, 0.0, 0.0), (gr, ar, 0.0, 0.0));
            let (g2o, a2o) = open(half, 0.4 * gr, al, gr, ar);
            assert!((g2 - g2o).abs() < 1e-14 * g2o && (a2 - a2o).abs() < 1e-14 * a2o.abs());
        }
        // derivative of g and a by central differences along a path g_l(h), g_r(h), a(h) through g_l = 0+
        let path = |h: f64| {
            let gl = 2e-13 * h * h;
            let gr = 1e-12 * (1.0 + h);
            (
                gl,
                1e-7 * (1.0 + h),
                4e-13 * h,
                1e-7,
                gr,
                5e-7 * (1.0 + 2.0 * h),
                1e-12,
                1e-6,
            )
        };
        let h = 0.3;
        let eval = |h: f64| {
            let (gl, al, dgl, dal, gr, ar, dgr, dar) = path(h);
            closed_series(half, (gl, al, dgl, dal), (gr, ar, dgr, dar))
        };
        let (_, dg, _, da) = eval(h);
        let e = 1e-6;
        let (gp, _, ap, _) = eval(h + e);
        let (gm, _, am, _) = eval(h - e);
        assert!(((gp - gm) / (2.0 * e) - dg).abs() < 1e-6 * dg.abs(), "dg");
        assert!(((ap - am) / (2.0 * e) - da).abs() < 1e-6 * da.abs(), "da");
        // both closed: no Poiseuille flux, the mean Couette flux
        assert_eq!(
            closed_series(half, (0.0, al, 0.0, 1.0), (0.0, ar, 0.0, 3.0)),
            (0.0, 0.0, 0.5 * (al + ar), 2.0)
        );
    }

    #[test]
    fn mean_gap_table_matches_closed_form() {
        for k in 0..1000 {
            let hh = -6.0 + 14.0 * k as f64 / 1000.0 + 0.0013;
            let (a, b) = mean_gap(hh * 1e-6, 1e-6);
            let (ea, eb) = mean_gap_exact(hh);
            // Hermite interpolation error (1/64)^4 / 384 ~ 1.5e-10 in h_T/sigma; the slope ~1e-7
            assert!((a * 1e6 - ea).abs() < 1e-9, "{hh}");
            assert!((b - eb).abs() < 2e-6, "{hh}: {b} vs {eb}");
        }
        // the large-H limit joins h_T = h
        assert!((mean_gap_exact(8.0).0 - 8.0).abs() < 1e-12);
        // erfc fit against known values: erfc(0.5) = 0.4795001222, erfc(-1) = 1.8427007929
        assert!((erfc(0.5) - 0.479_500_122_2).abs() < 1e-7);
        assert!((erfc(-1.0) - 1.842_700_792_9).abs() < 1e-7);
    }
}
