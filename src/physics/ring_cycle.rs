//! One compression ring over an engine cycle: quasi-static radial equilibrium (film + asperity load = gas
//! load behind the ring + elastic tension) solved with the film in one bordered Newton system per crank
//! step (BDF2 squeeze by default, implicit Euler selectable), slider-crank kinematics (thesis 3.1 with pin offset), liner temperature
//! along the stroke, and the oil the ring leaves on the liner fed back as its supply on the return stroke.
//!
//! Frame and signs: the ring face coordinate x runs from the ring's top edge (combustion side, left edge of
//! the film solver) to its bottom edge. In the ring frame the liner moves with U_l = -V (V = piston speed,
//! positive downward), so on the downstroke oil enters at the bottom edge and on the upstroke at the top
//! edge (inflow edge switching with the sign of the sliding speed). Per-width quantities (N/m, m²/s) are
//! multiplied by the bore circumference pi D for whole-ring values.
//!
//! [`RingFilm::step`] is the per-ring, per-crank-step entry for a ring pack: conditions include a face tilt
//! (ring twist, [`RingConditions::tilt`]) and an extra radial load ([`RingConditions::extra_load`]); the
//! outputs give the hydrodynamic and the asperity load with their centres (twist moment). The crown (the
//! cell with the smallest gap, tilt included) separates cavities open to the gas above from those open to
//! the gas below. Each transient step starts from a linear extrapolation of offset, p and theta; a step that
//! does not converge is retried in halved implicit-Euler sub-steps before the error is returned. For
//! contact curves that are costly to evaluate (the exact Greenwood–Tripp integrals) wrap them in
//! [`crate::physics::contact::CachedContact`] (6x faster cycles, ~1e-11 relative table error).
use crate::physics::kinematics::SliderCrank;
use crate::physics::lubricant::{FilmTemperature, LinerTemperature, Lubricant, PressureViscosity};
use crate::physics::reynolds::{
    FilmInput, FilmOutputs, FilmSolver, GapProfile, ReynoldsError, ReynoldsParams, Supply, TimeScheme,
};
use crate::physics::{ContactCurve, FlowFactors};

/// Gas pressures around the ring as functions of crank angle phi (rad, 0 = firing TDC), absolute Pa.
pub trait GasPressures: Send + Sync {
    /// Pressure above the ring (combustion chamber for the top ring).
    fn above(&self, phi: f64) -> f64;
    /// Pressure below the ring (second land).
    fn below(&self, phi: f64) -> f64;
    /// Pressure behind the ring in its groove; default: the pressure above (top ring).
    fn behind(&self, phi: f64) -> f64 {
        self.above(phi)
    }
}

/// A simple fired cylinder until the gas network lands: polytropic compression/expansion of the trapped
/// charge from `p_bdc` with exponent `gamma` on the compression and expansion strokes (the exhaust and
/// intake strokes held at `p_bdc`), times a Gaussian combustion factor `1 + boost exp(-((phi -
/// phi_peak)/width)²)`; second land at `land_fraction` of the cylinder gauge pressure above `p_crankcase`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimpleFiredCylinder {
    /// Kinematics (for the volume).
    pub crank: SliderCrank,
    /// Compression ratio.
    pub compression_ratio: f64,
    /// Pressure at BDC, Pa.
    pub p_bdc: f64,
    /// Polytropic exponent.
    pub gamma: f64,
    /// Combustion pressure factor above motored at the peak.
    pub boost: f64,
    /// Crank angle of the combustion peak, rad.
    pub phi_peak: f64,
    /// Width of the combustion bump, rad.
    pub width: f64,
    /// Second-land gauge pressure as a fraction of the cylinder gauge pressure.
    pub land_fraction: f64,
    /// Crankcase pressure, Pa.
    pub p_crankcase: f64,
}

impl SimpleFiredCylinder {
    /// The default engine of physics.md (CR 17.5, 3.2 bar at BDC, gamma 1.33), peak near 200 bar at ~10 deg
    /// ATDC, second land at 25 % of the cylinder gauge pressure.
    pub fn default_engine(crank: SliderCrank) -> Self {
        SimpleFiredCylinder {
            crank,
            compression_ratio: 17.5,
            p_bdc: 3.2e5,
            gamma: 1.33,
            boost: 0.62,
            phi_peak: 12f64.to_radians(),
            width: 25f64.to_radians(),
            land_fraction: 0.25,
            p_crankcase: 1.0e5,
        }
    }

    /// Cylinder pressure at phi (rad), Pa.
    pub fn cylinder(&self, phi: f64) -> f64 {
        let s = self.crank.stroke();
        let clearance = s / (self.compression_ratio - 1.0);
        let v = clearance + self.crank.position(phi);
        // wrap to [-2pi, 2pi) around firing TDC (fires once per 720 deg)
        let w = (phi + 2.0 * std::f64::consts::PI).rem_euclid(4.0 * std::f64::consts::PI) - 2.0 * std::f64::consts::PI;
        // gas exchange: exhaust and intake strokes (|w| > pi) at the BDC pressure, continuous at both BDCs
        if w.abs() > std::f64::consts::PI {
            return self.p_bdc;
        }
        let p = self.p_bdc * ((clearance + s) / v).powf(self.gamma);
        p * (1.0 + self.boost * (-((w - self.phi_peak) / self.width).powi(2)).exp())
    }
}

impl GasPressures for SimpleFiredCylinder {
    fn above(&self, phi: f64) -> f64 {
        self.cylinder(phi)
    }
    fn below(&self, phi: f64) -> f64 {
        self.p_crankcase + self.land_fraction * (self.cylinder(phi) - self.p_crankcase).max(0.0)
    }
}

/// The ring and the conditions it runs in.
#[derive(Debug, Clone)]
pub struct RingCycleConfig {
    /// Crank kinematics and speed.
    pub crank: SliderCrank,
    /// Bore D, m.
    pub bore: f64,
    /// Face profile over the ring height (x = 0 at the top edge), m; its minimum should be 0 so that the
    /// offset is the minimum nominal film.
    pub profile: GapProfile,
    /// Tangential tension F_t, N (elastic load per width 2 F_t / D).
    pub tangential_tension: f64,
    /// Lubricant.
    pub lubricant: Lubricant,
    /// Liner temperature along the stroke.
    pub liner_temperature: LinerTemperature,
    /// Ring-face temperature, K (for [`FilmTemperature::MeanOfRingAndLiner`]).
    pub ring_face_temperature: f64,
    /// Which temperature the film's viscosity is taken at; the pressure law is the lubricant's
    /// (Roelands when [`Lubricant::roelands`], zero gauge at 1 atm).
    pub film_temperature: FilmTemperature,
    /// Composite roughness sigma, m.
    pub sigma: f64,
    /// Boundary friction coefficient (thesis 2.27).
    pub boundary_friction: f64,
    /// Supply at the bottom edge on the downstroke (film laid by the rings below).
    pub supply_below: Supply,
    /// Oil film on the liner above the ring before the first cycle, m.
    pub initial_liner_film: f64,
    /// Crank-angle step, rad.
    pub step: f64,
    /// Maximum cycles to reach periodicity.
    pub max_cycles: usize,
    /// Periodicity tolerance: max change of the minimum film between cycles relative to its cycle maximum.
    pub periodic_tol: f64,
    /// Film solver controls.
    pub params: ReynoldsParams,
}

/// Failure of a ring-cycle run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RingCycleError {
    /// The film/equilibrium step failed at this crank angle.
    #[error("ring cycle: step at crank angle {crank_angle_deg:.2} deg failed: {source}")]
    Step {
        /// Crank angle, degrees (0 = firing TDC).
        crank_angle_deg: f64,
        /// The solver error (for non-convergence it carries the residual).
        source: ReynoldsError,
    },
    /// A configuration value is out of range.
    #[error("ring cycle: {what} = {value} is invalid: {fix}")]
    Config {
        /// Name.
        what: &'static str,
        /// Value.
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
}

/// One crank step's results (whole ring unless stated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingStep {
    /// Crank angle, degrees.
    pub crank_angle_deg: f64,
    /// Liner speed in the ring frame U_l = -V, m/s.
    pub liner_speed: f64,
    /// Minimum nominal film, m.
    pub h_min: f64,
    /// Friction force (film + asperity), N, along the liner's relative motion.
    pub friction: f64,
    /// Asperity part of the friction, N.
    pub friction_asperity: f64,
    /// Friction power, W (>= 0).
    pub power: f64,
    /// Film load, N.
    pub load_hydro: f64,
    /// Asperity load, N.
    pub load_asperity: f64,
    /// Flux through the top edge, m³/s, positive downward.
    pub flux_top: f64,
    /// Flux through the bottom edge, m³/s, positive downward.
    pub flux_bottom: f64,
    /// Newton iterations of the step (summed over sub-steps).
    pub iterations: usize,
    /// Implicit-Euler sub-steps the step needed: 1 normally, 2^k after k halvings (see [`RingFilm::step`]).
    pub substeps: usize,
}

/// Results of a ring-cycle run: the last (periodic) cycle.
#[derive(Debug, Clone)]
pub struct RingCycleResult {
    /// Steps of the last cycle.
    pub steps: Vec<RingStep>,
    /// Cycles run.
    pub cycles: usize,
    /// Whether the periodicity tolerance was met.
    pub periodic: bool,
    /// Smallest minimum film over the cycle, m.
    pub h_min: f64,
    /// Friction work per cycle, J.
    pub friction_work: f64,
    /// Mean friction power, W.
    pub mean_power: f64,
    /// Friction mean effective pressure of this ring, Pa (work / displacement).
    pub fmep: f64,
    /// Asperity share of the friction work.
    pub asperity_share: f64,
    /// Net oil through the top edge per cycle, m³, positive upward (toward the combustion chamber).
    pub oil_up_top: f64,
    /// Net oil through the bottom edge per cycle, m³, positive downward.
    pub oil_down_bottom: f64,
    /// Oil offered at the inflow edge that the gap could not take (scraped ahead of the ring) per cycle, m³.
    pub oil_scraped: f64,
    /// Oil content change of the gap over the cycle, m³ (of the scheme's conserved content, see
    /// [`FilmSolver::bdf2_content`]).
    pub content_change: f64,
    /// Mass balance of the cycle: |content change - net inflow| / (sum of |edge fluxes| dt).
    pub mass_balance: f64,
    /// Mean Newton iterations per step.
    pub mean_iterations: f64,
    /// Steps of the last cycle that needed sub-steps (a failed full step, retried in halved steps).
    pub substepped: usize,
}

/// The film of one ring with its load balance: one call per crank step.
#[derive(Debug)]
pub struct RingFilm {
    solver: FilmSolver,
    /// Per-width load from the tension, N/m.
    elastic: f64,
    height: f64,
    /// Offsets of the last two accepted transient steps (predictor), m.
    last_offsets: [f64; 2],
    /// How many of `last_offsets` are valid (0..=2).
    n_last: usize,
    /// p and theta of the previous and the current level, and the predicted iterate (one allocation each).
    p_prev: Vec<f64>,
    th_prev: Vec<f64>,
    p_cur: Vec<f64>,
    th_cur: Vec<f64>,
    /// The ring is radially collapsed (off the liner, see [`RingFilm::step`]).
    collapsed: bool,
    /// Pressure dependence of the film's viscosity ([`RingConditions::mu`] is its zero-gauge value).
    pressure_viscosity: PressureViscosity,
}

/// Largest number of implicit-Euler sub-steps a failed ring step is split into (halving 1 -> 2 -> ... -> 16).
pub const MAX_SUBSTEPS: usize = 16;

/// Minimum film of a collapsed ring (net radial load inward), m: the face is off the liner.
pub const COLLAPSED_GAP: f64 = 10e-6;

/// Conditions of one ring step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingConditions {
    /// Liner speed in the ring frame, m/s (+x = downward along the face).
    pub liner_speed: f64,
    /// Gas above, Pa.
    pub p_above: f64,
    /// Gas below, Pa.
    pub p_below: f64,
    /// Gas behind the ring, Pa.
    pub p_behind: f64,
    /// Viscosity, Pa s.
    pub mu: f64,
    /// Supply film at the top edge (upstroke), m.
    pub supply_top: Supply,
    /// Supply at the bottom edge (downstroke).
    pub supply_bottom: Supply,
    /// Face tilt (ring twist) angle, rad; positive = face rotated so that the bottom edge moves toward the
    /// liner: the gap is h(x) = offset + profile(x) - tilt (x - b/2), b = ring height, x from the top edge.
    pub tilt: f64,
    /// Extra radial load pushing the ring toward the liner, N/m of circumference (e.g. ring inertia or
    /// other radial forces; negative pulls it away): added to the gas and tension load of the balance.
    pub extra_load: f64,
}

impl RingFilm {
    /// Implicit-Euler steps with dt growing by 4 from 1 us up to `dt_max` (s) at fixed conditions; a step
    /// that does not converge is undone and the growth factor reduced (4 -> 2 -> 1.41 -> 1.19) before the
    /// error is returned.
    fn ramp(&mut self, inp: &FilmInput, dt_max: f64, params: &ReynoldsParams) -> Result<(), ReynoldsError> {
        let ie = ReynoldsParams {
            scheme: TimeScheme::ImplicitEuler,
            ..*params
        };
        let mut growth = 4.0f64;
        let mut done = 0.0f64; // last converged pseudo-time step
        let mut d = 1e-6f64.min(dt_max);
        loop {
            match self.solver.solve(&FilmInput { dt: Some(d), ..*inp }, &ie) {
                Ok(_) => {
                    if d >= dt_max {
                        return Ok(());
                    }
                    done = d;
                    d = (growth * d).min(dt_max);
                }
                Err(e @ ReynoldsError::NotConverged { .. }) => {
                    self.solver.restore_start();
                    growth = growth.sqrt();
                    if growth < 1.1 || done == 0.0 {
                        return Err(e);
                    }
                    d = (growth * done).min(dt_max);
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Start a march: from the initial guess, implicit-Euler steps growing to `dt` (s) at the conditions
    /// `c` (the first cycle of a run washes out what is left of the start).
    ///
    /// # Errors
    /// The film solver's error.
    pub fn start(
        &mut self,
        c: &RingConditions,
        dt: f64,
        sigma: f64,
        flow: &dyn FlowFactors,
        contact: &dyn ContactCurve,
        params: &ReynoldsParams,
    ) -> Result<(), ReynoldsError> {
        self.solver.set_tilt(c.tilt);
        let inp = self.input(c, Some(dt), sigma, 0.0, flow, contact);
        // full film with the mean true gap of the rough face as the initial content
        self.solver.set_uniform_state(1.0, sigma);
        self.n_last = 0;
        self.ramp(&inp, dt, params)
    }

    fn input<'a>(
        &self,
        c: &RingConditions,
        dt: Option<f64>,
        sigma: f64,
        boundary_friction: f64,
        flow: &'a dyn FlowFactors,
        contact: &'a dyn ContactCurve,
    ) -> FilmInput<'a> {
        // A cavity above the crown is open to the gas above, one below it to the gas below; the groove
        // gas and the tension push the ring out.
        let p_cav = c.p_below;
        let w = (c.p_behind - p_cav) * self.height + self.elastic + c.extra_load;
        FilmInput {
            mu: c.mu,
            u_mean: 0.5 * c.liner_speed,
            u_slide: c.liner_speed,
            sigma,
            p_left: c.p_above,
            p_right: c.p_below,
            p_cav,
            // at least the first cell cavitates to the gas above, so a gas above below the gas below
            // (reverse blow-by) stays a valid edge pressure whatever the crown
            cav_split: self.solver.crown_cell().max(1),
            p_cav_left: c.p_above,
            supply_left: c.supply_top,
            supply_right: c.supply_bottom,
            dt,
            flow,
            contact,
            boundary_friction,
            load: Some(w),
            pressure_viscosity: self.pressure_viscosity,
        }
    }

    /// A ring film with the face `profile`, elastic load per width `elastic` (N/m), initial minimum film
    /// `h0` (m).
    pub fn new(profile: GapProfile, elastic: f64, h0: f64) -> Self {
        let height = profile.length();
        let n = profile.cells();
        RingFilm {
            solver: FilmSolver::new(profile, h0),
            elastic,
            height,
            last_offsets: [h0; 2],
            n_last: 0,
            p_prev: vec![0.0; n],
            th_prev: vec![1.0; n],
            p_cur: vec![0.0; n],
            th_cur: vec![1.0; n],
            collapsed: false,
            pressure_viscosity: PressureViscosity::Isoviscous,
        }
    }

    /// Set the pressure dependence of the film's viscosity for the next steps (default isoviscous):
    /// [`RingConditions::mu`] is then the viscosity at zero gauge pressure (see
    /// [`crate::physics::lubricant::Lubricant::film_viscosity`]).
    pub fn set_pressure_viscosity(&mut self, law: PressureViscosity) {
        self.pressure_viscosity = law;
    }

    /// The film solver (state, pressures).
    pub fn solver(&self) -> &FilmSolver {
        &self.solver
    }

    /// Solve one step (`dt` = None: the steady, quasi-static solution) and return the per-width outputs and
    /// the Newton iterations.
    ///
    /// Transient steps start from a linear extrapolation of the last two offsets (predictor). A transient
    /// step that does not converge is undone and retried as 2, 4, ... [`MAX_SUBSTEPS`] implicit-Euler
    /// sub-steps of dt/m at the step's conditions (smaller steps move the ring less per solve); the edge
    /// fluxes, film left behind and scraped oil returned are then the averages over the sub-steps, so
    /// content change = dt x mean net inflow holds exactly, and the next BDF2 step sees the constant-step
    /// history. Only if the finest split fails too is the error returned (with its residual).
    ///
    /// # Errors
    /// The film solver's error.
    pub fn step(
        &mut self,
        c: &RingConditions,
        dt: Option<f64>,
        sigma: f64,
        boundary_friction: f64,
        flow: &dyn FlowFactors,
        contact: &dyn ContactCurve,
        params: &ReynoldsParams,
    ) -> Result<(FilmOutputs, usize), ReynoldsError> {
        self.step_counted(c, dt, sigma, boundary_friction, flow, contact, params)
            .map(|(o, it, _)| (o, it))
    }

    /// As [`RingFilm::step`], also returning the number of sub-steps used (1 when the full step converged).
    ///
    /// # Errors
    /// The film solver's error.
    #[allow(clippy::too_many_arguments)]
    pub fn step_counted(
        &mut self,
        c: &RingConditions,
        dt: Option<f64>,
        sigma: f64,
        boundary_friction: f64,
        flow: &dyn FlowFactors,
        contact: &dyn ContactCurve,
        params: &ReynoldsParams,
    ) -> Result<(FilmOutputs, usize, usize), ReynoldsError> {
        self.step_inner(c, dt, sigma, boundary_friction, flow, contact, params, None)
    }

    /// As [`RingFilm::step`] (transient), with the Newton iteration started from `guess`'s solution instead
    /// of the extrapolation of the last steps: for a repeat of the same step at slightly different
    /// conditions (the twist search's next trial, started from the last trial's film).
    ///
    /// # Errors
    /// The film solver's error.
    #[allow(clippy::too_many_arguments)]
    pub fn step_near(
        &mut self,
        c: &RingConditions,
        dt: f64,
        sigma: f64,
        boundary_friction: f64,
        flow: &dyn FlowFactors,
        contact: &dyn ContactCurve,
        params: &ReynoldsParams,
        guess: &RingFilm,
    ) -> Result<(FilmOutputs, usize), ReynoldsError> {
        self.step_inner(
            c,
            Some(dt),
            sigma,
            boundary_friction,
            flow,
            contact,
            params,
            Some(guess),
        )
        .map(|(o, it, _)| (o, it))
    }

    #[allow(clippy::too_many_arguments)]
    fn step_inner(
        &mut self,
        c: &RingConditions,
        dt: Option<f64>,
        sigma: f64,
        boundary_friction: f64,
        flow: &dyn FlowFactors,
        contact: &dyn ContactCurve,
        params: &ReynoldsParams,
        guess: Option<&RingFilm>,
    ) -> Result<(FilmOutputs, usize, usize), ReynoldsError> {
        self.solver.set_tilt(c.tilt);
        let inp = self.input(c, dt, sigma, boundary_friction, flow, contact);
        let Some(dt_full) = dt else {
            // Steady start: pseudo-time continuation (implicit Euler with growing steps) from the initial
            // guess (full film), so the load balance never has to jump far in one Newton solve.
            // If the march itself fails (a flat face against a stiff contact curve: the film has no wedge to
            // carry the jump of the start), start again from the full film and solve the steady problem
            // directly (FilmSolver::solve retries a stalled Newton as an active-set Newton).
            let off_init = self.solver.offset();
            self.solver.set_uniform_state(1.0, sigma);
            if self.ramp(&inp, 1.0, params).is_err() {
                self.solver.set_offset(off_init);
                self.solver.set_uniform_state(1.0, sigma);
            }
            let info = self.solver.solve(&inp, params)?;
            self.n_last = 0;
            return Ok((self.solver.outputs(&inp), info.iterations, 1));
        };
        // Radial collapse: the ring leaves the liner when what pushes it out (groove gas and tension, w) is
        // no more than what the face film carries with the face off the liner, which is then mostly the gas
        // pressure drop across the face: w <= 0 (gas below above the groove gas), or the gas above the face
        // at a ring held on its upper flank (groove open to the land below) outweighing the groove gas and
        // the tension (Tian 2002, second-ring collapse at low load). The face is held at an open gap with no
        // load balance until the load at that gap no longer holds the ring off.
        let w = inp.load.unwrap_or(0.0);
        if w <= 0.0 || self.collapsed {
            if let Some((out, iters)) = self.open_gap(&inp, w, params)? {
                return Ok((out, iters, 1));
            }
            self.collapsed = false;
        }
        // Predictor: the offset moves smoothly with crank angle, so extrapolate the last two steps.
        let off0 = self.solver.offset();
        self.p_cur.copy_from_slice(self.solver.pressure());
        self.th_cur.copy_from_slice(self.solver.theta());
        if let Some(g) = guess.filter(|g| !g.collapsed && g.solver.cells() == self.solver.cells()) {
            self.solver.set_offset(g.solver.offset());
            self.solver.set_state(g.solver.pressure(), g.solver.theta());
        } else if self.n_last == 2 && PREDICT {
            let guess = 2.0 * self.last_offsets[1] - self.last_offsets[0];
            // never predict more than halving the film (the Newton step limits do the rest)
            self.solver.set_offset(guess.max(0.5 * off0));
            if PREDICT_STATE {
                // p and theta likewise (p_prev becomes the guess; set_state clamps to p >= 0, 0 <= theta <= 1)
                for i in 0..self.p_cur.len() {
                    self.p_prev[i] = 2.0 * self.p_cur[i] - self.p_prev[i];
                    self.th_prev[i] = 2.0 * self.th_cur[i] - self.th_prev[i];
                }
                self.solver.set_state(&self.p_prev, &self.th_prev);
            }
        }
        let first = self.solver.solve(&inp, params);
        // the level just left becomes the previous one
        std::mem::swap(&mut self.p_prev, &mut self.p_cur);
        std::mem::swap(&mut self.th_prev, &mut self.th_cur);
        let (out, iters, subs) = match first {
            Ok(info) => (self.solver.outputs(&inp), info.iterations, 1),
            Err(err @ (ReynoldsError::NotConverged { .. } | ReynoldsError::Singular { .. })) => {
                self.solver.restore_start();
                self.solver.set_offset(off0);
                self.solver.set_state(&self.p_prev, &self.th_prev);
                match self.substeps(&inp, dt_full, params) {
                    Ok(r) => r,
                    // No balance at any gap: the ring collapses if the open face holds it off the liner.
                    Err(_) => match self.open_gap(&inp, w, params) {
                        Ok(Some((out, iters))) => return Ok((out, iters, 1)),
                        _ => return Err(err),
                    },
                }
            }
            Err(e) => return Err(e),
        };
        let off = self.solver.offset();
        if self.n_last == 0 {
            self.last_offsets = [off, off];
            self.n_last = 1;
        } else {
            self.last_offsets = [self.last_offsets[1], off];
            self.n_last = 2;
        }
        Ok((out, iters, subs))
    }

    /// The collapsed ring: the film at an open gap of at least [`COLLAPSED_GAP`] without a load balance.
    /// Returns its outputs and marks the ring collapsed (the offset predictor restarts when it returns) if it
    /// stays off the liner there (w <= 0, or the face load at the open gap is at least w); else restores
    /// the state and returns None.
    fn open_gap(
        &mut self,
        inp: &FilmInput,
        w: f64,
        params: &ReynoldsParams,
    ) -> Result<Option<(FilmOutputs, usize)>, ReynoldsError> {
        // a rare path: the copy is allowed to allocate
        let start = self.solver.clone();
        self.solver.set_offset(self.solver.offset().max(COLLAPSED_GAP));
        let open = FilmInput { load: None, ..*inp };
        match self.solver.solve(&open, params) {
            Ok(info) => {
                let out = self.solver.outputs(&open);
                if w <= 0.0 || out.load_hydro + out.load_asperity >= w {
                    self.collapsed = true;
                    self.n_last = 0;
                    Ok(Some((out, info.iterations)))
                } else {
                    self.solver.clone_from(&start);
                    Ok(None)
                }
            }
            Err(e) => {
                self.solver.clone_from(&start);
                Err(e)
            }
        }
    }

    /// The sub-step retry of [`RingFilm::step`]: m = 2, 4, ... implicit-Euler steps of dt/m from the state
    /// at the start of the step.
    fn substeps(
        &mut self,
        inp: &FilmInput,
        dt: f64,
        params: &ReynoldsParams,
    ) -> Result<(FilmOutputs, usize, usize), ReynoldsError> {
        let ie = ReynoldsParams {
            scheme: TimeScheme::ImplicitEuler,
            ..*params
        };
        // The state at the start of the step (a rare path: the copy is allowed to allocate).
        let start = self.solver.clone();
        let mut m = 2;
        let mut last_err = None;
        while m <= MAX_SUBSTEPS {
            let sub = FilmInput {
                dt: Some(dt / m as f64),
                ..*inp
            };
            let mut iters = 0;
            let mut mean = FilmOutputs::default();
            let mut ok = true;
            for k in 0..m {
                match self.solver.solve(&sub, &ie) {
                    Ok(info) => {
                        iters += info.iterations;
                        let o = self.solver.outputs(&sub);
                        let w = 1.0 / m as f64;
                        mean.flux_left += w * o.flux_left;
                        mean.flux_right += w * o.flux_right;
                        mean.film_left_behind += w * o.film_left_behind;
                        mean.scraped += w * o.scraped;
                        if k + 1 == m {
                            mean = FilmOutputs {
                                flux_left: mean.flux_left,
                                flux_right: mean.flux_right,
                                film_left_behind: mean.film_left_behind,
                                scraped: mean.scraped,
                                ..o
                            };
                        }
                    }
                    Err(e) => {
                        last_err = Some(e);
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                // the next BDF2 step needs c^{n-1} = the content at the start of this step (the conserved
                // content is kept: the sub-steps changed it by exactly dt x mean net inflow)
                self.solver.set_previous_contents(start.cell_contents());
                self.solver.set_history(true);
                return Ok((mean, iters, m));
            }
            // undo the partial sequence: back to the state at the start of the step
            self.solver.clone_from(&start);
            m *= 2;
        }
        Err(last_err.unwrap_or(ReynoldsError::NotConverged {
            iterations: 0,
            residual: f64::NAN,
        }))
    }
}

/// Absolute pressure of zero gauge for the pressure-viscosity law, Pa.
const ATMOSPHERE: f64 = 101_325.0;

/// Use the offset predictor in [`RingFilm::step`].
const PREDICT: bool = true;
/// Extrapolate p and theta too.
const PREDICT_STATE: bool = true;

/// Run one ring over engine cycles until periodic (or `max_cycles`), returning the last cycle.
///
/// # Errors
/// [`RingCycleError::Config`] for bad settings; [`RingCycleError::Step`] naming the crank angle when a step
/// fails (non-convergence carries the residual).
pub fn run_ring_cycle(
    cfg: &RingCycleConfig,
    gas: &dyn GasPressures,
    flow: &dyn FlowFactors,
    contact: &dyn ContactCurve,
) -> Result<RingCycleResult, RingCycleError> {
    let bad = |what, value, fix| Err(RingCycleError::Config { what, value, fix });
    if !(cfg.bore.is_finite() && cfg.bore > 0.0) {
        return bad("bore", cfg.bore, "must be > 0 m");
    }
    if !(cfg.step > 0.0 && cfg.step <= 0.1) {
        return bad("step", cfg.step, "crank step must be in (0, 0.1] rad");
    }
    if !(cfg.tangential_tension.is_finite() && cfg.tangential_tension >= 0.0) {
        return bad("tangential_tension", cfg.tangential_tension, "must be >= 0 N");
    }
    cfg.lubricant.validate().map_err(|_| RingCycleError::Config {
        what: "lubricant",
        value: cfg.lubricant.vogel_a,
        fix: "see Lubricant::validate",
    })?;
    let circ = std::f64::consts::PI * cfg.bore;
    let omega = cfg.crank.omega;
    let dt = cfg.step / omega;
    let steps = (4.0 * std::f64::consts::PI / cfg.step).round() as usize;
    let phi0 = -1.5 * std::f64::consts::PI; // mid intake stroke: moving, low gas load
    let stroke = cfg.crank.stroke();
    // Liner film record above the ring, indexed by the top-edge position below TDC.
    // Films are deposited and read by overlap-weighted averages over the interval the edge sweeps in a
    // step, so the record does not depend on where the step boundaries fall (conservative remap).
    let nrec = 2000usize;
    let dz = stroke / nrec as f64;
    let mut record = vec![cfg.initial_liner_film; nrec];
    let mut acc = vec![0.0; nrec];
    let mut wsum = vec![0.0; nrec];
    let overlap = |a: f64, b: f64, k: usize| ((b.min((k + 1) as f64 * dz)) - a.max(k as f64 * dz)).max(0.0);
    let cells_of = |a: f64, b: f64| {
        let ka = ((a / dz).floor().max(0.0) as usize).min(nrec - 1);
        let kb = ((b / dz).floor().max(0.0) as usize).min(nrec - 1);
        ka..=kb
    };
    let elastic = 2.0 * cfg.tangential_tension / cfg.bore;
    let mut ring = RingFilm::new(cfg.profile.clone(), elastic, 4.0 * cfg.sigma.max(0.5e-6));
    let conditions = |phi: f64, record: &[f64], z_old: f64| {
        let v = cfg.crank.velocity(phi);
        let z = cfg.crank.position(phi);
        let t = cfg
            .film_temperature
            .at(cfg.ring_face_temperature, cfg.liner_temperature.at(z));
        let p_above = gas.above(phi);
        let (mu, law) = cfg.lubricant.film_viscosity(t, ATMOSPHERE);
        // upstroke: the top edge sweeps [z, z_old]; read the film laid there on the downstroke
        let (a, b) = (z.min(z_old), z.max(z_old));
        let supply = if b - a > 0.0 {
            let (mut num, mut den) = (0.0, 0.0);
            for k in cells_of(a, b) {
                let w = overlap(a, b, k);
                num += w * record[k];
                den += w;
            }
            if den > 0.0 {
                num / den
            } else {
                record[cells_of(a, a).start().to_owned()]
            }
        } else {
            record[*cells_of(a, a).start()]
        };
        (
            RingConditions {
                liner_speed: -v,
                p_above,
                p_below: gas.below(phi),
                p_behind: gas.behind(phi),
                mu,
                supply_top: Supply::Film(supply),
                supply_bottom: cfg.supply_below,
                tilt: 0.0,
                extra_load: 0.0,
            },
            law,
        )
    };
    // start: settle at the first crank angle with growing implicit-Euler steps
    let (c0, law0) = conditions(phi0, &record, cfg.crank.position(phi0));
    ring.set_pressure_viscosity(law0);
    ring.start(&c0, dt, cfg.sigma, flow, contact, &cfg.params)
        .map_err(|e| RingCycleError::Step {
            crank_angle_deg: phi0.to_degrees(),
            source: e,
        })?;
    let mut prev_hmin: Vec<f64> = Vec::new();
    let mut out = Vec::with_capacity(steps);
    let mut periodic = false;
    let mut cycles = 0;
    let (mut content_change, mut net_in, mut abs_flux) = (0.0, 0.0, 0.0);
    let (mut oil_up, mut oil_down, mut work, mut work_asp, mut iters) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut scraped = 0.0;
    let mut substepped = 0usize;
    for cycle in 0..cfg.max_cycles.max(1) {
        cycles = cycle + 1;
        out.clear();
        let c_start = ring.solver().bdf2_content();
        net_in = 0.0;
        abs_flux = 0.0;
        oil_up = 0.0;
        oil_down = 0.0;
        scraped = 0.0;
        work = 0.0;
        work_asp = 0.0;
        iters = 0;
        substepped = 0;
        let mut z_old = cfg.crank.position(phi0);
        let mut was_down = false;
        for k in 0..steps {
            let phi = phi0 + (k + 1) as f64 * cfg.step;
            let (c, law) = conditions(phi, &record, z_old);
            ring.set_pressure_viscosity(law);
            let (o, it, subs) = ring
                .step_counted(
                    &c,
                    Some(dt),
                    cfg.sigma,
                    cfg.boundary_friction,
                    flow,
                    contact,
                    &cfg.params,
                )
                .map_err(|e| RingCycleError::Step {
                    crank_angle_deg: phi.to_degrees(),
                    source: e,
                })?;
            let z = cfg.crank.position(phi);
            let down = c.liner_speed < 0.0;
            if down {
                if !was_down {
                    // a new downstroke overwrites the record cell by cell as it sweeps
                    wsum.iter_mut().for_each(|w| *w = 0.0);
                    acc.iter_mut().for_each(|w| *w = 0.0);
                }
                // the top edge is the trailing edge and lays its film on (z_old, z]
                let (a, b) = (z_old.min(z), z_old.max(z));
                for kk in cells_of(a, b) {
                    let w = overlap(a, b, kk);
                    if w > 0.0 {
                        acc[kk] += w * o.film_left_behind;
                        wsum[kk] += w;
                        record[kk] = acc[kk] / wsum[kk];
                    }
                }
            }
            was_down = down;
            z_old = z;
            net_in += dt * (o.flux_left - o.flux_right);
            abs_flux += dt * (o.flux_left.abs() + o.flux_right.abs());
            oil_up -= dt * o.flux_left * circ;
            oil_down += dt * o.flux_right * circ;
            scraped += dt * o.scraped * circ;
            let power = o.power * circ;
            work += power * dt;
            work_asp += o.friction_asperity * c.liner_speed * circ * dt;
            iters += it;
            if subs > 1 {
                substepped += 1;
            }
            out.push(RingStep {
                crank_angle_deg: phi.to_degrees(),
                liner_speed: c.liner_speed,
                h_min: o.h_min,
                friction: o.friction * circ,
                friction_asperity: o.friction_asperity * circ,
                power,
                load_hydro: o.load_hydro * circ,
                load_asperity: o.load_asperity * circ,
                flux_top: o.flux_left * circ,
                flux_bottom: o.flux_right * circ,
                iterations: it,
                substeps: subs,
            });
        }
        content_change = ring.solver().bdf2_content() - c_start;
        let hm: Vec<f64> = out.iter().map(|s| s.h_min).collect();
        if prev_hmin.len() == hm.len() {
            let scale = hm.iter().cloned().fold(0.0, f64::max);
            let diff = hm
                .iter()
                .zip(&prev_hmin)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if diff <= cfg.periodic_tol * scale {
                periodic = true;
                break;
            }
        }
        prev_hmin = hm;
    }
    let h_min = out.iter().map(|s| s.h_min).fold(f64::INFINITY, f64::min);
    let period = 4.0 * std::f64::consts::PI / omega;
    let vd = 0.25 * std::f64::consts::PI * cfg.bore * cfg.bore * stroke;
    Ok(RingCycleResult {
        cycles,
        periodic,
        h_min,
        friction_work: work,
        mean_power: work / period,
        fmep: work / vd,
        asperity_share: if work > 0.0 { work_asp / work } else { 0.0 },
        oil_up_top: oil_up,
        oil_down_bottom: oil_down,
        oil_scraped: scraped,
        content_change: content_change * circ,
        mass_balance: (content_change - net_in).abs() / abs_flux.max(1e-300),
        mean_iterations: iters as f64 / steps as f64,
        substepped,
        steps: out,
    })
}

impl RingCycleConfig {
    /// The default engine's top ring (physics.md §1): bore 130 mm, stroke 160 mm, conrod 255 mm, no pin
    /// offset, 1600 rpm; ring height 3.9 mm with an asymmetric barrel face (8 um drop at the top edge,
    /// apex 0.3 mm below the face centre), tangential tension 30 N; 15W-40, liner 180 °C at the top
    /// reversal to 110 °C at the bottom, the film at the liner temperature (ring face 200 °C, used with
    /// [`FilmTemperature::MeanOfRingAndLiner`]) with Roelands' pressure law; sigma 0.4 um, boundary
    /// friction 0.1; the rings below leave 1 um.
    ///
    /// # Panics
    /// Never for these constants (the crank geometry and profile are valid).
    pub fn default_top_ring(cells: usize, step_deg: f64) -> Self {
        let crank = SliderCrank::new(0.08, 0.255, 0.0, 1600.0 * std::f64::consts::PI / 30.0).expect("valid crank");
        let b = 3.9e-3;
        let apex = 0.5 * b + 0.3e-3;
        let crown = 8e-6 / (apex * apex);
        let profile = GapProfile::from_fn(cells, b, |x| crown * (x - apex).powi(2)).expect("valid profile");
        RingCycleConfig {
            crank,
            bore: 0.13,
            profile,
            tangential_tension: 30.0,
            lubricant: Lubricant::sae_15w40(),
            liner_temperature: LinerTemperature {
                top: 453.15,
                bottom: 383.15,
                stroke: crank.stroke(),
            },
            ring_face_temperature: 473.15,
            film_temperature: FilmTemperature::Liner,
            sigma: 0.4e-6,
            boundary_friction: 0.1,
            supply_below: Supply::Film(1e-6),
            initial_liner_film: 1e-6,
            step: step_deg.to_radians(),
            max_cycles: 8,
            periodic_tol: 1e-3,
            params: ReynoldsParams {
                tol: 1e-9,
                max_iter: 60,
                scheme: TimeScheme::Bdf2,
                ..Default::default()
            },
        }
    }
}

crate::physics::clone_by_fields!(RingFilm {
    solver,
    elastic,
    height,
    last_offsets,
    n_last,
    p_prev,
    th_prev,
    p_cur,
    th_cur,
    collapsed,
    pressure_viscosity
});
