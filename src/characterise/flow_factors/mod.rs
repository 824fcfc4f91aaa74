//! Patir–Cheng flow factors and shear-stress factors: numerical (on the scan) and the published fits.
//!
//! Three implementations of [`FlowFactors`](crate::physics::FlowFactors):
//!
//! * [`compute_flow_factors`] → [`NumericFlowFactors`] → [`FlowFactorTable`]: factors computed on the
//!   measured surface at a set of separations H = h/σ (thesis 2.4–2.5, 2.7–2.8), tabulated and interpolated
//!   monotonically (PCHIP) in H;
//! * [`PatirChengFit`]: the published fits (Patir & Cheng 1978, 1979; table in `physics.md` §3),
//!   interpolated in ln γ between the tabulated Peklenik numbers;
//! * [`gamma_from_scan`]: the Peklenik number γ = λ₀.₅,x / λ₀.₅,y that selects the fit.
//!
//! # Method (numerical route)
//!
//! One rough surface (the scan, heights z from its mean plane, σ = RMS of z) against a smooth one; local
//! gap h_T(x, y) = max(h − z, 0), g = h_T/h. Where g = 0 the surface is in contact and carries no flow.
//! The factors are the effective coefficients of the homogenised Reynolds equation (Bayada & Chambat 1989;
//! Almqvist et al. 2007), which for a periodic cell are exactly Patir–Cheng's definitions (thesis 2.4, 2.5):
//!
//! * pressure cell problem: p = −x + w, ∇·(g³∇p) = 0 ⇒ −∇·(g³∇w) = −∂(g³)/∂x;
//!   φ_x = ⟨g³ (1 − ∂w/∂x)⟩ (thesis 2.4 with a unit mean gradient), φ_fp = ⟨g (1 − ∂w/∂x)⟩ (thesis 2.7);
//! * shear (Couette) cell problem in the frame of the rough surface, the smooth one sliding at −U:
//!   ∇·(h_T³∇p) = −6μU ∂h_T/∂x; with p = 6μU π/h: −∇·(g³∇π) = ∂g/∂x, and
//!   φ_s = −(2/(Uσ))⟨h_T³/(12μ) ∂p/∂x⟩ = −H ⟨g³ ∂π/∂x⟩ (thesis 2.5; positive when the rough surface
//!   moves), φ_fs = −(h/(μU))⟨(h_T/2) ∂p/∂x⟩ = −3⟨g ∂π/∂x⟩ (thesis 2.8, Patir & Cheng 1979), over
//!   the faces with h_T ≥ 0.01σ (the mean diverges logarithmically at contact lines, as φ_f's does);
//! * φ_f = h⟨1/h_T⟩ over the wetted area with Patir & Cheng's (1979) cut-off h_T ≥ 0.01σ (their
//!   ε* = 1/300 of 3σ), normalised by the whole area (thesis 2.8).
//!
//! The same four problems are solved with the drive along y for φ_y, φ_s,y, φ_fs,y, φ_fp,y.
//!
//! **Why homogenisation:** it is Patir–Cheng's procedure without the sub-window averaging (their flow
//! factors are homogenised coefficients of a finite window with pressure-drop ends), it gives the factors
//! from one solve per problem on the whole scan, conserves flux exactly in the discretisation (φ is the
//! flux through every cross-section), and the analytic limits (harmonic/arithmetic means for 1-D
//! roughness) are reproduced exactly by the discrete scheme.
//!
//! **Non-periodic scans** ([`CellBoundary::Mirror`], the default): the scan is extended by mirror images
//! in x and y into a periodic cell twice as long and wide. By symmetry the corrector of the problem driven
//! along x is odd about the mirror planes normal to x and even about those normal to y, so the doubled
//! periodic problem is *exactly* the problem on the scan with w = 0 on the inlet/outlet faces (Patir–Cheng's
//! pressure-drop ends) and no flux through the sides; averages over the doubled cell equal averages over
//! the scan. No extra unknowns, no artificial jump at the seam. [`CellBoundary::Periodic`] is for scans
//! that are periodic (FFT-synthesised surfaces): the plain periodic cell problem.
//!
//! **Discretisation and solver:** finite volumes, one cell per sample, 5-point stencil, harmonic-mean
//! face conductances (zero when either cell is in contact, so percolation is represented exactly on the
//! grid: no spanning wetted cluster ⇒ φ = 0), flexible conjugate gradients preconditioned by a K-cycle of
//! strength-of-connection aggregation multigrid (see `solver.rs`; 13–31 iterations per level from H = 6
//! down to H = 0.5 on a 512² Gaussian scan, where a plain 2×2 aggregation V-cycle needed 350–480 near
//! percolation). Convergence: ‖b − Aw‖₂ ≤ `tolerance` · ‖b‖₂ (default 1e-6: on the 512² benchmark
//! surface, mirror cell, every factor at every level agrees with the solution at 1e-10 to all six printed
//! decimals, |Δφ| < 5·10⁻⁷, while grid refinement still moves them by up to 5·10⁻³ at 256², see
//! `tests/it/flow_factors.rs`); non-convergence within
//! `max_iterations` is [`FlowFactorError::NotConverged`] naming the level. Levels are solved from the
//! largest H down, each warm-started from the previous level's solution; the four problems
//! (pressure/shear × x/y) run as two chains, one per drive direction (pressure and shear share the
//! operator and its multigrid setup), in parallel with rayon alongside the percolation thresholds
//! (warm-starting needs the levels of one chain in sequence, so the parallelism is over problems, not
//! levels).
//!
//! Local gaps below 10⁻² h count as closed (conductance ≤ 10⁻⁶ of nominal; see `G_CLOSED`).
//!
//! Non-measured points are filled with the mean plane (z = 0) when they are at most
//! `max_missing_fraction` of the map; more is an error (fill or crop the scan first).
use ndarray::Array2;
use rayon::prelude::*;

use crate::surface::HeightMap;

mod fit;
mod gamma;
mod solver;
mod table;

pub use fit::{patir_cheng_phi_f, PatirChengFit};
pub use gamma::{autocorrelation_lengths, gamma_from_scan};
pub use table::{FlowFactorTable, Pchip};

use solver::{CellProblem, Dir, Gap, Kind};

/// A flow-factor computation could not be carried out.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FlowFactorError {
    /// The height map is unusable (too small, too many missing points, no roughness).
    #[error("flow factors: {0}")]
    BadSurface(String),
    /// A configuration value is outside its domain.
    #[error("flow factors: {what}: {detail}")]
    BadArgument {
        /// the parameter
        what: &'static str,
        /// what is wrong and what is allowed
        detail: String,
    },
    /// The conjugate-gradient solve did not reach the tolerance.
    #[error(
        "flow factors: the {problem} cell problem at H = h/σ = {h_over_sigma} did not converge in \
         {iterations} iterations (relative residual {residual:.3e}, tolerance {tolerance:.1e}); raise \
         max_iterations or the tolerance"
    )]
    NotConverged {
        /// which problem ("pressure x", "shear y", …)
        problem: &'static str,
        /// the level
        h_over_sigma: f64,
        /// iterations done
        iterations: usize,
        /// final ‖r‖/‖b‖
        residual: f64,
        /// requested tolerance
        tolerance: f64,
    },
}

/// How the finite scan is made into a cell for the homogenisation problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CellBoundary {
    /// Mirror-extended scan (exact equivalent: Patir–Cheng pressure-drop ends w = 0 on the faces normal to
    /// the drive, no flux through the others). For measured, non-periodic scans.
    #[default]
    Mirror,
    /// The scan is one period of a periodic surface (FFT-synthesised surfaces).
    Periodic,
}

/// Settings of [`compute_flow_factors`].
#[derive(Debug, Clone, PartialEq)]
pub struct FlowFactorConfig {
    /// Nominal separations H = h/σ at which to compute the factors (dimensionless, > 0, any order).
    pub h_over_sigma: Vec<f64>,
    /// Cell boundary treatment.
    pub boundary: CellBoundary,
    /// σ in metres; `None` = the RMS of the scan's heights about their mean. Needed for a smooth scan.
    pub sigma: Option<f64>,
    /// Relative residual ‖b − Aw‖₂/‖b‖₂ at which PCG stops.
    pub tolerance: f64,
    /// PCG iteration limit per solve.
    pub max_iterations: usize,
    /// Largest fraction of non-measured points accepted (they are set to the mean plane).
    pub max_missing_fraction: f64,
}

impl FlowFactorConfig {
    /// `n` levels evenly spaced from `lo` to `hi` (H = h/σ), other settings default.
    pub fn linspace(lo: f64, hi: f64, n: usize) -> Self {
        let h = if n <= 1 {
            vec![lo]
        } else {
            (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
        };
        Self {
            h_over_sigma: h,
            ..Self::default()
        }
    }
}

impl Default for FlowFactorConfig {
    /// 15 levels H = 0.5 … 6, mirror cell, σ from the scan, tolerance 1e-6 (see the module doc for why
    /// that is enough), 500 iterations, 5 % missing.
    fn default() -> Self {
        Self {
            h_over_sigma: (0..15).map(|i| 0.5 + 5.5 * i as f64 / 14.0).collect(),
            boundary: CellBoundary::Mirror,
            sigma: None,
            tolerance: 1e-6,
            max_iterations: 500,
            max_missing_fraction: 0.05,
        }
    }
}

/// The factors at one separation (all dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowFactorLevel {
    /// H = h/σ.
    pub h_over_sigma: f64,
    /// Pressure flow factor along x (sliding direction), thesis 2.4.
    pub phi_x: f64,
    /// Pressure flow factor along y, thesis 2.4.
    pub phi_y: f64,
    /// Shear flow factor for sliding along x, thesis 2.5 (positive when the rough surface moves).
    pub phi_s_x: f64,
    /// Shear flow factor for sliding along y.
    pub phi_s_y: f64,
    /// Shear-stress factor φ_f = h⟨1/h_T⟩ (wetted, h_T ≥ 0.01σ), thesis 2.8.
    pub phi_f: f64,
    /// Shear-stress factor φ_fs for sliding along x, thesis 2.8.
    pub phi_fs_x: f64,
    /// φ_fs for sliding along y.
    pub phi_fs_y: f64,
    /// Shear-stress factor φ_fp for a pressure gradient along x, thesis 2.7.
    pub phi_fp_x: f64,
    /// φ_fp along y.
    pub phi_fp_y: f64,
    /// Fraction of the area in contact (h_T = 0).
    pub contact_ratio: f64,
    /// Mean local gap ⟨h_T⟩/h (the h_T of the averaged Reynolds equation, thesis 2.2–2.3, over h).
    pub mean_gap: f64,
    /// PCG iterations of the four solves: pressure x, shear x, pressure y, shear y.
    pub iterations: [usize; 4],
}

/// Flow factors computed on one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct NumericFlowFactors {
    /// σ used, m.
    pub sigma: f64,
    /// The cell boundary treatment used.
    pub boundary: CellBoundary,
    /// One entry per level, ascending in H.
    pub levels: Vec<FlowFactorLevel>,
    /// H below which no wetted cluster connects the x = 0 and x = L faces (φ_x = 0 exactly there).
    pub percolation_x: f64,
    /// The same along y.
    pub percolation_y: f64,
}

/// Heights about the mean plane over σ (ζ = z/σ), with missing points at 0; and σ.
fn normalised_heights(map: &HeightMap, cfg: &FlowFactorConfig) -> Result<(Vec<f64>, f64), FlowFactorError> {
    let (ny, nx) = (map.ny(), map.nx());
    if nx < 4 || ny < 4 {
        return Err(FlowFactorError::BadSurface(format!(
            "the map is {nx} × {ny} points; at least 4 × 4 are needed"
        )));
    }
    let n = nx * ny;
    let nv = map.n_valid();
    let missing = (n - nv) as f64 / n as f64;
    if missing > cfg.max_missing_fraction {
        return Err(FlowFactorError::BadSurface(format!(
            "{:.1} % of the points are not measured (limit {:.1} %): fill or crop the scan first",
            100.0 * missing,
            100.0 * cfg.max_missing_fraction
        )));
    }
    let vals = map.valid_heights();
    let mean = vals.iter().sum::<f64>() / nv as f64;
    let rms = (vals.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / nv as f64).sqrt();
    let sigma = match cfg.sigma {
        Some(s) if s.is_finite() && s > 0.0 => s,
        Some(s) => {
            return Err(FlowFactorError::BadArgument {
                what: "sigma",
                detail: format!("{s} m: must be positive and finite"),
            })
        }
        None if rms > 0.0 => rms,
        None => {
            return Err(FlowFactorError::BadSurface(
                "the heights are constant (σ = 0): H = h/σ is undefined; give sigma in the config".into(),
            ))
        }
    };
    let zeta = map
        .heights()
        .iter()
        .map(|&z| if z.is_finite() { (z - mean) / sigma } else { 0.0 })
        .collect();
    Ok((zeta, sigma))
}

/// Local gaps below this fraction of h are closed: their conductance (≤ 1e-6 of the nominal) carries no
/// measurable flow, and keeping them makes the system so ill-conditioned that CG stagnates (seen at 512²,
/// H = 0.5 with 1e-3: residual floor 1e-8 to 1e-7).
const G_CLOSED: f64 = 1e-2;

fn gap_at(zeta: &[f64], h: f64, map: &HeightMap, periodic: bool) -> Gap {
    // h_T/h = max(1 − z/(Hσ), 0)
    let g = zeta
        .iter()
        .map(|&z| (1.0 - z / h).max(0.0))
        .map(|g| if g < G_CLOSED { 0.0 } else { g })
        .collect();
    Gap::new(g, map.nx(), map.ny(), map.dx(), map.dy(), periodic)
}

/// Compute the pressure, shear and shear-stress flow factors of `map` at the separations of `cfg`.
///
/// Heights in metres (the scan as the rough surface, the counter-face smooth); x = columns = sliding
/// direction. See the module documentation for the equations (thesis 2.4–2.5, 2.7–2.8).
///
/// # Errors
/// [`FlowFactorError::BadSurface`] (fewer than 4 × 4 points, too many missing, constant heights without
/// `sigma`), [`FlowFactorError::BadArgument`] (levels not positive and finite, tolerance outside (0, 1)),
/// [`FlowFactorError::NotConverged`].
pub fn compute_flow_factors(map: &HeightMap, cfg: &FlowFactorConfig) -> Result<NumericFlowFactors, FlowFactorError> {
    if cfg.h_over_sigma.is_empty() || cfg.h_over_sigma.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
        return Err(FlowFactorError::BadArgument {
            what: "h_over_sigma",
            detail: format!(
                "{:?}: give at least one level, all positive and finite",
                cfg.h_over_sigma
            ),
        });
    }
    if !(cfg.tolerance > 0.0 && cfg.tolerance < 1.0) {
        return Err(FlowFactorError::BadArgument {
            what: "tolerance",
            detail: format!("{}: must be in (0, 1)", cfg.tolerance),
        });
    }
    let (zeta, sigma) = normalised_heights(map, cfg)?;
    let periodic = cfg.boundary == CellBoundary::Periodic;
    let mut hs = cfg.h_over_sigma.clone();
    hs.sort_by(|a, b| b.total_cmp(a));
    hs.dedup();
    let n = map.nx() * map.ny();
    let tasks = [(Dir::X, ["pressure x", "shear x"]), (Dir::Y, ["pressure y", "shear y"])];
    // Each chain: one drive direction, levels from the largest H down; the pressure and the shear
    // problem share the operator (one gap and one multigrid setup per level) and are each warm-started
    // from their previous level. The percolation thresholds are computed alongside.
    type Chain = Result<Vec<[([f64; 4], usize); 2]>, FlowFactorError>;
    let chain_of = |&(dir, names): &(Dir, [&'static str; 2])| -> Chain {
        let mut u = [vec![0.0; n], vec![0.0; n]];
        let mut b = vec![0.0; n];
        let mut out = Vec::with_capacity(hs.len());
        for &h in &hs {
            let gap = gap_at(&zeta, h, map, periodic);
            let mut prob = CellProblem::new(&gap, dir);
            let mut lev = [([0.0; 4], 0); 2];
            for (k, kind) in [Kind::Pressure, Kind::Shear].into_iter().enumerate() {
                solver::rhs(&gap, dir, kind, &mut b);
                prob.prepare_guess(&mut u[k]);
                let it = prob
                    .solve(&b, &mut u[k], cfg.tolerance, cfg.max_iterations)
                    .map_err(|residual| FlowFactorError::NotConverged {
                        problem: names[k],
                        h_over_sigma: h,
                        iterations: cfg.max_iterations,
                        residual,
                        tolerance: cfg.tolerance,
                    })?;
                lev[k] = (solver::face_means(&gap, dir, &u[k], 0.01 / h), it);
            }
            out.push(lev);
        }
        Ok(out)
    };
    let (chains, (percolation_x, percolation_y)) = rayon::join(
        || tasks.par_iter().map(chain_of).collect::<Vec<_>>(),
        || {
            rayon::join(
                || percolation_threshold_of(&zeta, map, periodic, Dir::X),
                || percolation_threshold_of(&zeta, map, periodic, Dir::Y),
            )
        },
    );
    let mut res = Vec::with_capacity(2);
    for c in chains {
        res.push(c?);
    }
    let mut levels = Vec::with_capacity(hs.len());
    for (l, &h) in hs.iter().enumerate() {
        let [(px, ix), (sx, jx)] = res[0][l];
        let [(py, iy), (sy, jy)] = res[1][l];
        // φ_f cut-off h_T ≥ 0.01σ (Patir & Cheng 1979, ε* = 1/300 of 3σ): g ≥ 0.01/H
        let cut = 0.01 / h;
        let (mut inv, mut contact, mut mean) = (0.0, 0usize, 0.0);
        for &z in &zeta {
            let g = (1.0 - z / h).max(0.0);
            mean += g;
            if g <= 0.0 {
                contact += 1;
            }
            if g >= cut {
                inv += 1.0 / g;
            }
        }
        let nf = n as f64;
        levels.push(FlowFactorLevel {
            h_over_sigma: h,
            phi_x: px[0],
            phi_fp_x: px[1],
            phi_s_x: -h * sx[2],
            phi_fs_x: -3.0 * sx[3],
            phi_y: py[0],
            phi_fp_y: py[1],
            phi_s_y: -h * sy[2],
            phi_fs_y: -3.0 * sy[3],
            phi_f: inv / nf,
            contact_ratio: contact as f64 / nf,
            mean_gap: mean / nf,
            iterations: [ix, jx, iy, jy],
        });
    }
    levels.reverse();
    Ok(NumericFlowFactors {
        sigma,
        boundary: cfg.boundary,
        levels,
        percolation_x,
        percolation_y,
    })
}

fn percolation_threshold_of(zeta: &[f64], map: &HeightMap, periodic: bool, dir: Dir) -> f64 {
    let spans = |t: f64| {
        let g = zeta.iter().map(|&z| if z < t { 1.0 } else { 0.0 }).collect();
        Gap::new(g, map.nx(), map.ny(), map.dx(), map.dy(), periodic).spans(dir)
    };
    let lo0 = zeta.iter().copied().fold(f64::INFINITY, f64::min);
    let hi0 = zeta.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 1e-9;
    let (mut lo, mut hi) = (lo0, hi0);
    // invariant: spans(hi), !spans(lo)
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if spans(mid) {
            hi = mid
        } else {
            lo = mid
        }
    }
    hi
}

/// Percolation thresholds (H_x, H_y): the separations h/σ below which no wetted cluster connects the two
/// faces of the scan normal to x (resp. y), i.e. below which φ_x (φ_y) is exactly 0 on this grid. May be
/// negative (mean plane below the threshold). With [`CellBoundary::Periodic`] the criterion is a cluster
/// winding around the period.
///
/// # Errors
/// As [`compute_flow_factors`] for the surface checks.
pub fn percolation_thresholds(map: &HeightMap, cfg: &FlowFactorConfig) -> Result<(f64, f64), FlowFactorError> {
    let (zeta, _) = normalised_heights(map, cfg)?;
    let periodic = cfg.boundary == CellBoundary::Periodic;
    Ok((
        percolation_threshold_of(&zeta, map, periodic, Dir::X),
        percolation_threshold_of(&zeta, map, periodic, Dir::Y),
    ))
}

/// A height map from a function of (x, y) in metres sampled at cell centres — a convenience for building
/// analytic test surfaces (`f` returns metres).
pub fn sample_surface(nx: usize, ny: usize, dx: f64, dy: f64, f: impl Fn(f64, f64) -> f64) -> HeightMap {
    let a = Array2::from_shape_fn((ny, nx), |(i, j)| f((j as f64 + 0.5) * dx, (i as f64 + 0.5) * dy));
    HeightMap::new(a, dx.abs().max(f64::MIN_POSITIVE), dy.abs().max(f64::MIN_POSITIVE))
        .unwrap_or_else(|_| unreachable!("spacing forced positive"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rough(nx: usize, ny: usize) -> HeightMap {
        // a deterministic non-symmetric bumpy surface (sum of incommensurate waves)
        sample_surface(nx, ny, 1e-6, 1.3e-6, |x, y| {
            let (x, y) = (x * 1e6, y * 1e6);
            1e-6 * ((0.37 * x + 0.11 * y).sin() + 0.6 * (0.23 * x - 0.41 * y + 1.0).cos() + 0.4 * (0.9 * y).sin())
        })
    }

    /// A periodic cell tiled 2 × 2 is the same periodic medium: identical factors (homogenisation is
    /// exact on the period, so the cell size must not matter).
    #[test]
    fn periodic_factors_do_not_change_when_the_cell_is_tiled() {
        let base = rough(24, 20);
        let h = base.heights();
        let tiled = HeightMap::new(
            Array2::from_shape_fn((40, 48), |(i, j)| h[[i % 20, j % 24]]),
            base.dx(),
            base.dy(),
        )
        .unwrap();
        let c = FlowFactorConfig {
            h_over_sigma: vec![0.3, 1.0, 2.0],
            boundary: CellBoundary::Periodic,
            tolerance: 1e-11,
            ..FlowFactorConfig::default()
        };
        let a = compute_flow_factors(&base, &c).unwrap();
        let b = compute_flow_factors(&tiled, &c).unwrap();
        for (la, lb) in a.levels.iter().zip(&b.levels) {
            for (p, q) in [
                (la.phi_x, lb.phi_x),
                (la.phi_y, lb.phi_y),
                (la.phi_s_x, lb.phi_s_x),
                (la.phi_s_y, lb.phi_s_y),
                (la.phi_fs_x, lb.phi_fs_x),
                (la.phi_fp_x, lb.phi_fp_x),
            ] {
                // 1e-8: both solved to 1e-11 relative residual
                assert!(
                    (p - q).abs() < 1e-8 * p.abs().max(1.0),
                    "H = {}: {p} vs {q}",
                    la.h_over_sigma
                );
            }
        }
        // the same winding criterion; 1e-9: bisection resolution (σ is recomputed on the tiled map)
        assert!((a.percolation_x - b.percolation_x).abs() < 1e-9);
    }

    /// Flux conservation of the discrete pressure problem: the flux through every column of faces is the
    /// same (divergence-free to solver tolerance), which is what makes φ_x the mean over all faces.
    #[test]
    fn pressure_flux_is_the_same_through_every_section() {
        let map = rough(40, 30);
        for periodic in [false, true] {
            let (zeta, _) = normalised_heights(&map, &FlowFactorConfig::default()).unwrap();
            let gap = gap_at(&zeta, 1.0, &map, periodic);
            let mut p = CellProblem::new(&gap, Dir::X);
            let mut b = vec![0.0; 1200];
            solver::rhs(&gap, Dir::X, Kind::Pressure, &mut b);
            let mut u = vec![0.0; 1200];
            p.solve(&b, &mut u, 1e-12, 500).unwrap();
            let nx = 40;
            let mut fluxes = vec![];
            for j in 0..nx - 1 {
                let mut q = 0.0;
                for i in 0..30 {
                    let c = i * nx + j;
                    if gap.kx[c] > 0.0 {
                        q += gap.kx[c] * (1.0 - (u[c + 1] - u[c]) / map.dx());
                    }
                }
                fluxes.push(q);
            }
            let max = fluxes.iter().copied().fold(f64::MIN, f64::max);
            let min = fluxes.iter().copied().fold(f64::MAX, f64::min);
            assert!(max > 0.0);
            // 1e-8: the solve is at 1e-12 relative residual
            assert!((max - min) / max < 1e-8, "periodic {periodic}: {min} … {max}");
        }
    }
}
