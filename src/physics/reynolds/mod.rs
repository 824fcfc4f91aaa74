//! Averaged Reynolds film solver on a ring face (1D along the liner axis) with mass-conserving cavitation.
//!
//! * [`GapProfile`]: the gap shape on a finite-volume grid; the gap is `h = offset + profile`.
//! * [`FilmSolver`]: unknowns p >= p_cav and fill fraction theta in [0, 1] per cell, solved by
//!   Fischer–Burmeister–Newton–Schur (Woloszynski, Podsiadlo & Stachowiak, Tribol. Lett. 2015); optionally the
//!   offset is a further unknown fixed by a load balance (ring radial equilibrium).
//! * [`FilmInput`] (one time step's data), [`ReynoldsParams`] / [`ReynoldsInfo`] / [`ReynoldsError`],
//!   [`FilmOutputs`] (load, centre, minimum film, friction, edge fluxes, film left behind).
//!
//! Equation (thesis 2.9 in flux form, 1D): d(theta h_T)/dt + dq/dx = 0 with
//! q = -phi_x h³/(12 mu) dp/dx + theta (u_m h_T + phi_s sigma u_s/2), complementarity
//! (p - p_cav) (1 - theta) = 0 (JFO / Elrod–Adams, thesis 2.10–2.12). Conventions: x runs from the left
//! edge (index 0) to the right edge; u_m is the mean surface speed (u_m = U/2 with one surface moving at
//! U), u_s the sliding speed of the moving surface relative to the other; fluxes are volumes per unit
//! width and time (m²/s), positive toward +x.
mod solver;

pub use solver::{
    Cavitation, FilmInput, FilmOutputs, FilmSolver, GapProfile, ResidualScale, ReynoldsError, ReynoldsInfo,
    ReynoldsParams, Supply, TimeScheme, Transport,
};
