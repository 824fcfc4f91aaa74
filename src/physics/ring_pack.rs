//! The three-ring pack over engine cycles (thesis ch. 3.1, figure 3.2): per crank step the gas network
//! (2.20–2.21) gives the land and groove pressures, each ring's film with its radial load balance
//! (2.2–2.12, 2.16–2.17) gives film, contact and friction (2.26–2.28), the axial groove dynamics (2.25,
//! 2.29) give ring lift (which opens and closes the flank paths of the gas network), the static twist
//! (2.30–2.31), solved with the ring's film inside the step ([`TwistSearch`]), tilts the face, Archard wear
//! (2.18–2.19) and oil consumption (2.22–2.24) are accumulated, and the film each ring leaves on the liner
//! is the next ring's supply.
//!
//! Optional effects are values composed here, not branches in the solvers: [`AxialModel`] (rigid or
//! groove dynamics), [`TwistModel`] (off or static balance), [`EndGapModel`] (fixed or thermal), the
//! liner temperature profile and the oil-ring supply.
//!
//! Frames: the liner coordinate s runs downward from the piston crown's position at TDC; ring i's top edge
//! is at s = z(phi) + position_i. In each ring's frame the liner moves with U = −V (V piston speed,
//! positive downward), as in [`crate::physics::ring_cycle`].
use crate::physics::cylinder::CylinderPressure;
use crate::physics::gas::ring_pack::{groove, CRANKCASE, LAND_2, LAND_3, TOP_LAND};
use crate::physics::gas::{
    normal_litres_per_minute, EndGapThermal, GasError, GasProperties, RingPackGas, RingPackGeometry, RingPackInputs,
};
use crate::physics::kinematics::SliderCrank;
use crate::physics::liner_film::LinerFilm;
use crate::physics::lubricant::{LinerTemperature, Lubricant};
use crate::physics::oil_consumption::{BlowUp, Evaporation, ThrowOff};
use crate::physics::reynolds::{FilmOutputs, GapProfile, ReynoldsError, ReynoldsParams, Supply};
use crate::physics::ring_cycle::{RingConditions, RingFilm};
use crate::physics::ring_dynamics::{AxialForces, AxialState, RingGeometry, TwistLoads, TwistSearch};
use crate::physics::wear::{ArchardLaw, LinerProfile, LinerWear, RingWear};
use crate::physics::{ContactCurve, FlowFactors};
use std::f64::consts::PI;

/// Axial position of a ring in its groove.
#[derive(Debug, Clone)]
pub enum AxialModel {
    /// The ring stays on its lower flank (no lift; the rigid-ring limit); the state only supplies the
    /// axial forces for the flank reaction.
    Rigid(AxialState),
    /// Groove dynamics with squeeze damping (thesis 2.25, 2.29).
    Groove(AxialState),
}

/// Most lands a pack may have in all (three rings, a few lands each).
pub const MAX_LANDS: usize = 8;

/// Oil layer assumed on each groove flank for the squeeze damping, m (volume per area; the groove oil is
/// not tracked, a film of the order of the liner film is assumed).
pub const GROOVE_OIL_FILM: f64 = 1e-6;

impl AxialModel {
    /// Advance by `dt`: (lift fraction, flank reaction N: > 0 lower flank pushes up, < 0 upper pushes down).
    pub fn step(&mut self, forces: &AxialForces, dt: f64) -> (f64, f64) {
        match self {
            // held on the lower flank: the flank takes whatever the other forces leave
            AxialModel::Rigid(state) => (0.0, -state.external_force(forces)),
            AxialModel::Groove(state) => {
                let s = state.step_detailed(forces, dt);
                // contact plus squeeze film: what holds the ring against a flank for the twist balance
                (s.lift, s.flank_support)
            }
        }
    }
}

/// Ring twist acting on the film.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TwistModel {
    /// No twist: the face stays square to the liner.
    Off,
    /// Static moment balance every step (thesis 2.30–2.31).
    Static,
}

/// How a ring's running end gap is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndGapModel {
    /// A fixed running gap, m.
    Fixed(f64),
    /// Thermal expansion of ring and liner (thesis 3.3).
    Thermal(EndGapThermal),
}

impl EndGapModel {
    /// Running gap, m, at liner and groove temperatures (K).
    pub fn gap(&self, t_liner: f64, t_groove: f64) -> f64 {
        match self {
            EndGapModel::Fixed(g) => *g,
            EndGapModel::Thermal(t) => t.gap(t_liner, t_groove),
        }
    }
}

/// A running land of a ring face: its own film and load balance.
///
/// A two-land oil ring's lands are solved as two films each carrying its share of the tension, with the
/// relief between them at the groove pressure behind the ring (it is vented through the ring's slots):
/// then each land's balance (p_behind − p_relief) w + share · 2F_t/D = film + asperity load is exactly the
/// ring's, and the lands' radial offsets may differ (no rigid-body coupling; the rails of a three-piece
/// ring, or a one-piece ring flexible enough to conform).
#[derive(Debug, Clone)]
pub struct Land {
    /// Top edge of the land below the ring's top edge, m.
    pub offset: f64,
    /// Land profile (x = 0 at the land's top edge; minimum 0).
    pub profile: GapProfile,
    /// Share of the ring's elastic load.
    pub load_share: f64,
}

/// One ring of the pack, resolved to physics values.
#[derive(Debug, Clone)]
pub struct RingModel {
    /// Name for tables (`top`, `second`, `oil`).
    pub name: String,
    /// Top edge below the piston crown, m.
    pub position: f64,
    /// Axial height b of the ring, m.
    pub height: f64,
    /// The running lands of the face (one for compression rings, two for a two-land oil ring).
    pub lands: Vec<Land>,
    /// Elastic load per width from the tangential tension, 2 F_t / D, N/m.
    pub elastic: f64,
    /// Section, mass, groove (dynamics, twist).
    pub geometry: RingGeometry,
    /// Axial model.
    pub axial: AxialModel,
    /// Twist model.
    pub twist: TwistModel,
    /// End-gap model.
    pub end_gap: EndGapModel,
    /// Groove temperature behind the ring, K.
    pub groove_temperature: f64,
    /// Archard law of the ring face.
    pub wear: ArchardLaw,
}

/// The ring pack at one operating point.
#[derive(Debug, Clone)]
pub struct RingPackModel {
    /// Crank kinematics (speed of the load point).
    pub crank: SliderCrank,
    /// Bore, m.
    pub bore: f64,
    /// Rings, top first (three).
    pub rings: Vec<RingModel>,
    /// Gas network geometry.
    pub gas_geometry: RingPackGeometry,
    /// Gas properties.
    pub gas: GasProperties,
    /// Lubricant laws.
    pub lubricant: Lubricant,
    /// Liner temperature along the top ring's stroke.
    pub liner_temperature: LinerTemperature,
    /// Crankcase pressure, Pa, and temperature, K.
    pub crankcase: (f64, f64),
    /// Gravity along the bore axis, m/s², positive toward the crank (9.81 for an upright engine).
    pub gravity: f64,
    /// Supply at the oil ring's bottom edge on the downstroke.
    pub oil_ring_supply: Supply,
    /// Liner film before the first cycle, m.
    pub initial_liner_film: f64,
    /// Evaporation law (2.22).
    pub evaporation: Evaporation,
    /// Throw-off factor f_thrw (2.23).
    pub throw_off_factor: f64,
    /// Blow-up factor f_blw (2.24).
    pub blow_up_factor: f64,
    /// Composite roughness σ, m.
    pub sigma: f64,
    /// Boundary friction coefficient (2.27).
    pub boundary_friction: f64,
    /// Archard law of the liner.
    pub liner_wear: ArchardLaw,
    /// Crank step, rad.
    pub step: f64,
    /// Cells of the liner film record.
    pub liner_cells: usize,
    /// Maximum cycles.
    pub max_cycles: usize,
    /// Periodicity tolerance on the minimum films.
    pub periodic_tolerance: f64,
    /// Accelerate the slow drift of the liner oil film between cycles (see [`LinerExtrapolation`]).
    pub film_extrapolation: bool,
    /// The worn liner the rings run on (wear depth along the liner, added to the gap), or a new liner.
    pub worn_liner: Option<LinerProfile>,
    /// The state to start from (a settling run's [`RingPackResult::end_state`]: its liner film, gas, ring
    /// positions and land oil), or the default start (uniform `initial_liner_film`, gas at the first step's
    /// pressures, rings on their lower flanks).
    pub start: Option<PackState>,
    /// Film solver controls.
    pub params: ReynoldsParams,
}

/// The slow state of a ring pack between cycles (at the cycle's start angle): what a continuation needs to
/// pick up where a run ended, also at other numerics (the liner film is kept as cell means, the ring films
/// are not kept: they settle within a cycle).
#[derive(Debug, Clone)]
pub struct PackState {
    /// Liner oil film, m, in equal cells over the record's length.
    liner_film: Vec<f64>,
    /// The gas network (chamber masses and temperatures).
    gas: RingPackGas,
    /// Each ring's axial state and lift fraction.
    axial: Vec<AxialModel>,
    lift: [f64; 3],
    /// Oil on the top land and the 2nd land, m³.
    top_land: f64,
    land2: f64,
    /// Cycles run to reach this state, over all the runs that led to it.
    cycles_run: usize,
}

impl PackState {
    /// The liner oil film, m, in equal cells over the record's length.
    pub fn liner_film(&self) -> &[f64] {
        &self.liner_film
    }

    /// Cycles run to reach this state, over all the runs that led to it.
    pub fn cycles_run(&self) -> usize {
        self.cycles_run
    }
}

/// Acceleration of the liner film's approach to its periodic state.
///
/// The oil on the liner is the pack's slow memory: the film where only the top ring runs drains or fills
/// by a small fraction of itself per cycle, so the cycle figures creep for tens of cycles while everything
/// else is periodic after two. Sampled once per cycle on the record's cells, that drift is treated as one
/// geometric mode, v_k = v* + r^k e; from three cycles its ratio r = <Δ_k, Δ_{k−1}> / |Δ_{k−1}|² gives the
/// limit v* ≈ v_k + r/(1 − r) Δ_k (Aitken's Δ² process on the dominant mode, vector form). The jump is
/// applied between cycles only, so each cycle's own oil balance still closes; the next cycles relax any
/// error of the estimate, and periodicity is judged on cycles run after the last jump.
///
/// What it cannot do (measured on the default engine at 0.25°, 60 face cells, 4000 liner cells): the drift
/// is not one mode but a cascade. The liner the top ring alone sweeps near TDC drains into the reservoir at
/// the top ring's reversal (its TDC footprint, 2–4 µm of film), which loses ~4 % per cycle to throw-off
/// (thrown / reservoir oil, from the books) but is fed from below while the zones there drain (ratios
/// 0.8–0.95): at LP1 and LP6 the reservoir holds as much oil or more after 8 cycles as after 1, and drains
/// only then, over ~100 cycles. The cell ratio of cycles 5–8 is 0.8–0.89 while the factor that would reach
/// the limit along the last change is 15–26; reduced-rank and minimal-polynomial extrapolation of cycles
/// 1–8 leave 90–100 % of the reservoir's excess (per-1-mm ratios ~70 % of the zone's), and larger factors
/// overshoot at full load (r in [0.5, 0.95] with the factor up to 19 put the top ring 10 % above its
/// periodic work at LP4). So the two jumps stay small: they take the fast part of the drift; at the default
/// numerics with first-order upwind transport the 8-cycle pack power was 0.5–1.9 % short of the periodic
/// one at LP2–5, 7, 8 and 4.0–4.6 % at LP1 and LP6, never beyond it. With MUSCL transport the drift runs over
/// ~100 cycles and 8 cycles fall 8–10 % short: the pipeline's settling cycles (`settle_cycles`, run at
/// coarse numerics before the case) cover that drift instead.
#[derive(Debug, Clone, Default)]
struct LinerExtrapolation {
    samples: Vec<Vec<f64>>,
}

impl LinerExtrapolation {
    /// Record the film at the end of a cycle (every cycle, so the three samples are consecutive) and, if
    /// `allow`, move it to the estimated limit; returns whether it was moved.
    fn after_cycle(&mut self, liner: &mut LinerFilm, allow: bool) -> bool {
        let (dz, cells) = (liner.dz(), (liner.length() / liner.dz()).round() as usize);
        let v: Vec<f64> = (0..cells)
            .map(|c| liner.read(c as f64 * dz, (c + 1) as f64 * dz))
            .collect();
        self.samples.push(v);
        if self.samples.len() < 3 {
            return false;
        }
        let [a, b, c] = [&self.samples[0], &self.samples[1], &self.samples[2]];
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..c.len() {
            let (d0, d1) = (b[k] - a[k], c[k] - b[k]);
            num += d1 * d0;
            den += d0 * d0;
        }
        let r = if den > 0.0 { num / den } else { 0.0 };
        // Only a clean slow mode is extrapolated (a fast or oscillating drift settles by itself); the factor
        // r/(1 − r) is capped at 10 (r ≤ 10/11).
        let moved = allow && (0.2..=10.0 / 11.0).contains(&r);
        if moved {
            let f = r / (1.0 - r);
            let limit: Vec<f64> = c
                .iter()
                .zip(b)
                .map(|(&now, &before)| now + f * (now - before))
                .collect();
            liner.set_cells(&limit);
            self.samples.clear();
        } else {
            self.samples.remove(0);
        }
        moved
    }
}

/// A failed ring-pack run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RingPackError {
    /// A ring's film step did not converge.
    #[error("ring pack: {ring} ring at crank angle {crank_angle_deg:.2} deg (cycle {cycle}): {source}")]
    Film {
        /// Ring name.
        ring: String,
        /// Crank angle, deg.
        crank_angle_deg: f64,
        /// Cycle, 1-based.
        cycle: usize,
        /// Cause.
        source: ReynoldsError,
    },
    /// The gas network failed.
    #[error("ring pack: gas network at crank angle {crank_angle_deg:.2} deg: {source}")]
    Gas {
        /// Crank angle, deg.
        crank_angle_deg: f64,
        /// Cause.
        source: GasError,
    },
    /// A model value is invalid.
    #[error("ring pack: {0}")]
    Model(String),
}

/// Per-step values of one ring.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RingTrace {
    /// Minimum film, m.
    pub h_min: f64,
    /// Friction force on the ring along the liner motion (+ downward), N.
    pub friction: f64,
    /// Friction power, W (>= 0).
    pub power: f64,
    /// Hydrodynamic load, N.
    pub load_hydro: f64,
    /// Asperity load, N.
    pub load_asperity: f64,
    /// Lift fraction in the groove (0 lower flank, 1 upper flank).
    pub lift: f64,
    /// Twist angle, rad.
    pub twist: f64,
    /// Gas above, below, behind, Pa.
    pub p_above: f64,
    /// Gas below, Pa.
    pub p_below: f64,
    /// Gas behind, Pa.
    pub p_behind: f64,
    /// Newton iterations of the film step.
    pub iterations: usize,
}

/// Per-step values of the pack.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PackTrace {
    /// Crank angle, deg (0 = firing TDC).
    pub crank_angle_deg: f64,
    /// Piston speed, m/s (+ downward).
    pub piston_speed: f64,
    /// Cylinder pressure, Pa.
    pub p_cylinder: f64,
    /// Top land, 2nd land, 3rd land pressures, Pa.
    pub p_lands: [f64; 3],
    /// Blow-by mass flow into the crankcase, kg/s.
    pub blow_by: f64,
    /// Blow-back into the combustion chamber, kg/s.
    pub blow_back: f64,
    /// Per ring.
    pub rings: Vec<RingTrace>,
}

/// Per-ring cycle results.
#[derive(Debug, Clone, PartialEq)]
pub struct RingSummary {
    /// Name.
    pub name: String,
    /// Smallest minimum film over the cycle, m.
    pub h_min: f64,
    /// Friction work per cycle, J.
    pub friction_work: f64,
    /// Mean friction power, W.
    pub mean_power: f64,
    /// FMEP, Pa.
    pub fmep: f64,
    /// Asperity share of the friction work.
    pub asperity_share: f64,
    /// Largest face wear rate, m/s (Archard, thesis 2.19).
    pub wear_rate: f64,
    /// Worn face volume rate, m³/s.
    pub wear_volume_rate: f64,
    /// Largest lift fraction over the cycle.
    pub max_lift: f64,
}

/// Results of a ring-pack run: the last (periodic) cycle.
#[derive(Debug, Clone)]
pub struct RingPackResult {
    /// Steps of the last cycle.
    pub trace: Vec<PackTrace>,
    /// Per ring.
    pub rings: Vec<RingSummary>,
    /// Cycles run.
    pub cycles: usize,
    /// Whether the periodicity tolerance was met.
    pub periodic: bool,
    /// Largest relative change between the last two cycles of a ring's friction work or smallest film, or
    /// of the blow-by.
    pub periodic_change: f64,
    /// Ring-pack FMEP, Pa.
    pub fmep: f64,
    /// Ring-pack mean friction power, W.
    pub mean_power: f64,
    /// Mean blow-by, kg/s.
    pub blow_by: f64,
    /// Mean blow-by at normal conditions, l/min.
    pub blow_by_l_min: f64,
    /// Mean blow-back, kg/s.
    pub blow_back: f64,
    /// Peak and RMS 2nd-land pressure, Pa.
    pub p2_peak: f64,
    /// RMS 2nd-land pressure, Pa.
    pub p2_rms: f64,
    /// Peak cylinder pressure, Pa.
    pub p_cyl_peak: f64,
    /// Evaporation, throw-off, blow-up, kg/s.
    pub oil_evaporation: f64,
    /// Throw-off, kg/s.
    pub oil_throw_off: f64,
    /// Blow-up, kg/s.
    pub oil_blow_up: f64,
    /// Largest liner wear rate along the stroke, m/s.
    pub liner_wear_rate: f64,
    /// Liner worn volume rate, m³/s.
    pub liner_wear_volume_rate: f64,
    /// Liner wear depth per second of running along the liner (thesis 2.19 with t_acc = 1 s), m/s: scaled by
    /// a running time it is the worn liner of [`RingPackModel::worn_liner`].
    pub liner_wear_profile: LinerProfile,
    /// Cycle period, s (two crank revolutions).
    pub period: f64,
    /// Oil mass balance of the last cycle: |Δ inventory − (in − out)| / (in + out).
    pub oil_balance: f64,
    /// Oil entering the pack from the crankcase per cycle, kg.
    pub oil_in: f64,
    /// Oil returned to the crankcase per cycle (scraped into the oil ring's relief and drains, pushed back
    /// down at the oil ring's lower edge, run off the liner below the oil ring), kg.
    pub oil_returned: f64,
    /// The pack's state at the end of the last cycle (the start of a continuation: [`RingPackModel::start`]).
    pub end_state: PackState,
    /// Mean Newton iterations per ring step.
    pub mean_iterations: f64,
    /// Film solves per ring step of the last cycle (1 without twist; the twist search's trials with it).
    pub mean_twist_evaluations: f64,
    /// Ring steps of the last cycle whose twist search ended on its best trial without balancing the face
    /// moment (trials used up, or the film failed on the twisted face beyond it).
    pub twist_unbalanced_steps: usize,
}

/// Oil inventories of the pack, m³ (per whole bore).
#[derive(Debug, Clone, Copy, Default)]
struct OilBooks {
    inflow: f64,
    drawn: f64,
    drained: f64,
    evaporated: f64,
    thrown: f64,
    blown_up: f64,
    top_land: f64,
    land2: f64,
}

/// Run the pack until periodic (or `max_cycles`).
///
/// # Errors
/// [`RingPackError`] naming the ring and crank angle of a failed film step, or the gas network's error.
pub fn run_ring_pack(
    model: &RingPackModel,
    cylinder: &dyn CylinderPressure,
    flow: &dyn FlowFactors,
    contact: &dyn ContactCurve,
) -> Result<RingPackResult, RingPackError> {
    let n_rings = model.rings.len();
    if n_rings != 3 {
        return Err(RingPackError::Model(format!(
            "the gas network has three rings, the model {n_rings}"
        )));
    }
    if !(model.step > 0.0 && model.step <= 0.05) {
        return Err(RingPackError::Model(format!(
            "crank step {} rad outside (0, 0.05]",
            model.step
        )));
    }
    let circ = PI * model.bore;
    let omega = model.crank.omega;
    let dt = model.step / omega;
    let steps = (4.0 * PI / model.step).round() as usize;
    let phi0 = -1.5 * PI; // mid intake stroke: moving, low gas load
    let stroke = model.crank.stroke();
    let pack_depth = model.rings.iter().map(|r| r.position + r.height).fold(0.0, f64::max);
    let mut liner = LinerFilm::new(stroke + pack_depth + 1e-3, model.liner_cells, model.initial_liner_film);
    if let Some(st) = &model.start {
        liner.set_cells(&st.liner_film);
    }
    let s_top_tdc = model.rings[0].position;
    let liner_t = |s: f64| model.liner_temperature.at(s - s_top_tdc);
    // Evaporation flux per liner cell (its temperature does not change within a run).
    let evap_cells = (liner.length() / liner.dz()).round() as usize;
    let evap_flux: Vec<f64> = (0..evap_cells)
        .map(|k| model.evaporation.flux(liner_t((k as f64 + 0.5) * liner.dz())))
        .collect();
    // Exposure time (s) of each liner cell above the crown not yet evaporated, weighted by the cell's
    // exposed fraction; `evaporate` takes the oil off cells [lo, hi] (2.22 flux × exposure / ρ, m² per
    // circumference, never below zero film) and returns the volume removed.
    let mut exposure = vec![0.0f64; evap_cells];
    // One density converts the oil volumes of the books to mass (the top of the liner, where LOC happens).
    let rho_ref = model.lubricant.rho(model.liner_temperature.top, 0.0);
    let evaporate = |liner: &mut LinerFilm, exposure: &mut [f64], lo: f64, hi: f64| -> f64 {
        let dz = liner.dz();
        let k0 = (lo / dz).floor().max(0.0) as usize;
        let k1 = ((hi / dz).ceil() as usize).min(exposure.len());
        let mut removed = 0.0;
        for k in k0..k1 {
            if exposure[k] > 0.0 {
                let want = evap_flux[k] * exposure[k] / rho_ref * dz;
                removed += liner.remove(k as f64 * dz, (k + 1) as f64 * dz, want);
                exposure[k] = 0.0;
            }
        }
        removed
    };
    let t_liner_ring = |i: usize, z: f64| liner_t(z + model.rings[i].position + 0.5 * model.rings[i].height);
    // Every land of every ring, with the ring it belongs to, in pack order (top to bottom).
    let lands: Vec<(usize, &Land)> = model
        .rings
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.lands.iter().map(move |l| (i, l)))
        .collect();
    let n_lands = lands.len();
    if n_lands > MAX_LANDS || model.rings.iter().any(|r| r.lands.is_empty()) {
        return Err(RingPackError::Model(format!(
            "{n_lands} lands: each ring needs 1 to {} lands, {MAX_LANDS} in all",
            MAX_LANDS - 2
        )));
    }

    let p_cc = model.crankcase.0;
    let t_grooves: [f64; 3] = std::array::from_fn(|i| model.rings[i].groove_temperature);
    let gas_inputs = |phi: f64, lift: [f64; 3], gaps: [f64; 3]| RingPackInputs {
        p_cylinder: cylinder.pressure(phi),
        t_cylinder: cylinder.temperature(phi),
        p_crankcase: p_cc,
        t_crankcase: model.crankcase.1,
        lift,
        end_gap: gaps,
        // land gas at the temperature of the groove below it (the piston's temperature there)
        t_land: t_grooves,
        t_groove: t_grooves,
    };
    let gaps_at = |z: f64| -> [f64; 3] {
        let mut g = [0.0; 3];
        for (i, r) in model.rings.iter().enumerate() {
            g[i] = r.end_gap.gap(t_liner_ring(i, z), r.groove_temperature);
        }
        g
    };
    let gas_err = |phi: f64| {
        move |e| RingPackError::Gas {
            crank_angle_deg: phi.to_degrees(),
            source: e,
        }
    };
    let mut gas = RingPackGas::new(
        model.gas_geometry.clone(),
        model.gas,
        &gas_inputs(phi0, [0.0; 3], gaps_at(model.crank.position(phi0))),
    )
    .map_err(gas_err(phi0))?;

    // Oil an outer inflow edge was offered but its gap did not take, m³ per unit circumference, per land
    // [top edge, bottom edge]: the meniscus ahead of the edge (`InletBead`).
    let mut beads = vec![[InletBead::default(); 2]; n_lands];
    let mut films: Vec<RingFilm> = lands
        .iter()
        .map(|(i, l)| {
            RingFilm::new(
                l.profile.clone(),
                l.load_share * model.rings[*i].elastic,
                4.0 * model.sigma.max(0.5e-6),
            )
        })
        .collect();
    // The films at the start of a step, restored before each further trial of the twist search.
    let mut film_start = films.clone();
    // The last trial's films: the Newton start of the next trial.
    let mut film_trial = films.clone();
    let mut axial: Vec<AxialModel> = model.rings.iter().map(|r| r.axial.clone()).collect();
    let mut lift = [0.0f64; 3];
    if let Some(st) = &model.start {
        gas.clone_from(&st.gas);
        // a ring keeps its model (rigid or in its groove), started from the state it had
        for (a, b) in axial.iter_mut().zip(&st.axial) {
            if std::mem::discriminant(a) == std::mem::discriminant(b) {
                a.clone_from(b);
            }
        }
        lift = st.lift;
    }
    let mut tilt = [0.0f64; 3];
    // Each ring's slope of the twist residual from its last solve: the first step of the next search.
    let mut twist_slope = [1.0f64; 3];
    // Each ring's lands: f0..f1 of `lands`.
    let ring_lands: Vec<(usize, usize)> = (0..n_rings)
        .map(|i| {
            let f0 = lands.iter().position(|(r, _)| *r == i).unwrap_or(0);
            (f0, f0 + model.rings[i].lands.len())
        })
        .collect();
    // Each land's conditions and accepted film outputs of the step (filled ring by ring).
    let no_conditions = RingConditions {
        liner_speed: 0.0,
        p_above: 0.0,
        p_below: 0.0,
        p_behind: 0.0,
        mu: 0.0,
        supply_top: Supply::Film(0.0),
        supply_bottom: Supply::Film(0.0),
        tilt: 0.0,
        extra_load: 0.0,
    };
    let mut conds = vec![no_conditions; n_lands];
    let mut solved = vec![(FilmOutputs::default(), no_conditions); n_lands];

    // Gas pressures around ring i from the network's chamber pressures.
    let around = |p: &[f64; 8], i: usize| -> (f64, f64, f64) {
        let above = [TOP_LAND, LAND_2, LAND_3][i];
        let below = [LAND_2, LAND_3, CRANKCASE][i];
        (p[above], p[below], p[groove(i)])
    };
    // Liner positions of land f's top and bottom edges at piston position z.
    let edges = |f: usize, z: f64| {
        let (i, l) = lands[f];
        let top = z + model.rings[i].position + l.offset;
        (top, top + l.profile.length())
    };
    // Gas above and below land f: the ring's lands see the relief (at the groove pressure) between them.
    let land_gas = |p: &[f64; 8], f: usize| -> (f64, f64, f64) {
        let (i, _) = lands[f];
        let (pa, pb, pbh) = around(p, i);
        let first = f == 0 || lands[f - 1].0 != i;
        let last = f + 1 == n_lands || lands[f + 1].0 != i;
        (if first { pa } else { pbh }, if last { pb } else { pbh }, pbh)
    };
    let is_first = |f: usize| f == 0 || lands[f - 1].0 != lands[f].0;
    let is_last = |f: usize| f + 1 == n_lands || lands[f + 1].0 != lands[f].0;

    // Settle the films at the start.
    {
        let z = model.crank.position(phi0);
        let p = gas.pressures();
        for (f, film) in films.iter_mut().enumerate() {
            let i = lands[f].0;
            let (pa, pb, pbh) = land_gas(&p, f);
            let c = RingConditions {
                liner_speed: -model.crank.velocity(phi0),
                p_above: pa,
                p_below: pb,
                p_behind: pbh,
                mu: model.lubricant.mu(t_liner_ring(i, z), 0.0),
                supply_top: Supply::Film(model.initial_liner_film),
                supply_bottom: if f + 1 == n_lands {
                    model.oil_ring_supply
                } else {
                    Supply::Film(model.initial_liner_film)
                },
                tilt: 0.0,
                extra_load: 0.0,
            };
            film.start(&c, dt, model.sigma, flow, contact, &model.params)
                .map_err(|e| RingPackError::Film {
                    ring: model.rings[i].name.clone(),
                    crank_angle_deg: phi0.to_degrees(),
                    cycle: 0,
                    source: e,
                })?;
        }
    }

    let mut prev_hmin: Vec<f64> = Vec::new();
    let mut trace: Vec<PackTrace> = Vec::with_capacity(steps);
    let mut periodic = false;
    let mut periodic_change = f64::INFINITY;
    let mut cycles = 0;
    let mut throw_off = ThrowOff::new(model.throw_off_factor, model.gas_geometry.land_clearance[0], model.bore);
    let mut books = OilBooks::default();
    if let Some(st) = &model.start {
        (books.top_land, books.land2) = (st.top_land, st.land2);
    }
    let mut summary_work = [[0.0f64; 2]; 3];
    let mut ring_wear: Vec<RingWear> = Vec::new();
    let mut liner_wear = new_liner_wear(model, stroke + pack_depth)?;
    let mut inventory_start = 0.0;
    let mut iterations = 0usize;
    let mut twist_evaluations = 0usize;
    let mut twist_unbalanced = 0usize;
    let mut contact_p: Vec<f64> = Vec::new();
    let mut extrapolation = LinerExtrapolation::default();
    let mut jumped = false;
    let mut jumps = 0usize;
    for cycle in 0..model.max_cycles.max(1) {
        cycles = cycle + 1;
        trace.clear();
        summary_work = [[0.0; 2]; 3];
        books = OilBooks {
            top_land: books.top_land,
            land2: books.land2,
            ..Default::default()
        };
        ring_wear = lands
            .iter()
            .map(|(i, l)| {
                RingWear::new(
                    model.rings[*i].wear,
                    l.profile.cells(),
                    l.profile.length() / l.profile.cells() as f64,
                )
            })
            .collect::<Result<_, _>>()
            .map_err(|e| RingPackError::Model(e.to_string()))?;
        liner_wear = new_liner_wear(model, stroke + pack_depth)?;
        inventory_start = inventory(&liner, &films, &beads, &books, circ);
        iterations = 0;
        twist_evaluations = 0;
        twist_unbalanced = 0;
        let mut z_old = model.crank.position(phi0);
        for k in 0..steps {
            let phi = phi0 + (k + 1) as f64 * model.step;
            let z = model.crank.position(phi);
            let v = model.crank.velocity(phi);
            let accel = model.crank.acceleration(phi);
            let gaps = gaps_at(z);
            let gstep = gas.step(dt, &gas_inputs(phi, lift, gaps)).map_err(gas_err(phi))?;
            let p = gstep.pressures;
            let down = v > 0.0;
            // the liner the edges sweep in this step, centred on its end (`step_reach`)
            let (z_from, z_to) = step_reach(&model.crank, phi, model.step, down);
            let mut rt = [RingTrace {
                h_min: f64::INFINITY,
                ..RingTrace::default()
            }; 3];
            // Rings in the order they pass a liner point: the lowest first on the downstroke.
            for step_r in 0..n_rings {
                let i = if down { n_rings - 1 - step_r } else { step_r };
                let ring = &model.rings[i];
                let (f0, f1) = ring_lands[i];
                let pass = |k: usize| if down { f1 - 1 - k } else { f0 + k };
                let mu = model.lubricant.mu(t_liner_ring(i, z), 0.0);
                // Inflow edge reads (and takes) the liner film it sweeps (`take_supply`, over `step_reach`);
                // the lowest land's downstroke inflow is the crankcase supply. (A land's outflow is laid on the
                // liner after the ring is solved: it is where the ring has just been, away from any land's
                // inflow edge within one step.)
                let u_dt = v.abs() * dt;
                for k in 0..f1 - f0 {
                    let f = pass(k);
                    let (pa, pb, pbh) = land_gas(&p, f);
                    let (top_from, bot_from) = edges(f, z_from);
                    let (top_to, bot_to) = edges(f, z_to);
                    let (top, bot) = edges(f, z);
                    // The bead of the edge that has turned into the outflow edge stayed behind at the reversal:
                    // it goes where the edge scraped it to.
                    let (e_in, e_out) = if down { (1, 0) } else { (0, 1) };
                    let left = beads[f][e_out].take();
                    books.scrape(scrape_sink(i, !down, is_first(f), is_last(f)), left * circ);
                    let bead = &mut beads[f][e_in];
                    let (supply_top, supply_bottom) = if down {
                        let s = if f + 1 == n_lands {
                            // Below the oil ring the liner is wetted by the crankcase splash: what the ring
                            // laid there on the upstroke runs back to the sump ahead of it (without this it
                            // stayed on the liner, a film growing every cycle that no ring reads).
                            books.drained += liner.take(bot_from, bot_to) * circ;
                            model.oil_ring_supply
                        } else {
                            take_supply(&mut liner, bot_from, bot_to, u_dt, bead)
                        };
                        (Supply::Film(0.0), s)
                    } else {
                        (take_supply(&mut liner, top_to, top_from, u_dt, bead), Supply::Film(0.0))
                    };
                    conds[f] = RingConditions {
                        liner_speed: -v,
                        p_above: pa,
                        p_below: pb,
                        p_behind: pbh,
                        mu,
                        supply_top,
                        supply_bottom,
                        // the ring's twist is added below; rotation about the ring's centre: the land's
                        // constant part goes into its offset
                        tilt: -worn_slope(model.worn_liner.as_ref(), top, bot - top),
                        extra_load: 0.0,
                    };
                }
                // The ring at a trial twist: its lands' films, then its axial step with their friction, then
                // the twist the loads give (thesis 2.30). The twist is solved with the film, inside the step
                // (the film's moment changes far faster with the twist than the section's, so a twist lagged
                // by a step would flip between the flank and the film every step).
                let (pa, pb, pbh) = around(&p, i);
                let twisting = ring.twist != TwistModel::Off;
                if twisting {
                    for f in f0..f1 {
                        film_start[f].clone_from(&films[f]);
                    }
                }
                let axial_start = axial[i].clone();
                // the axial forces but the friction are the same for every trial
                let mut forces = AxialForces {
                    p_above: pa,
                    p_below: pb,
                    p_behind: pbh,
                    piston_acceleration: accel,
                    friction: 0.0,
                    gravity: model.gravity,
                    mu_oil: model.lubricant.mu(ring.groove_temperature, 0.0),
                    oil_film: GROOVE_OIL_FILM,
                    extra: 0.0,
                };
                let bound = ring.geometry.max_twist();
                let mut search = TwistSearch::new(twist_slope[i], bound);
                let mut xi = match ring.twist {
                    TwistModel::Off => 0.0,
                    // (the last step's: extrapolating it jumps off the flat flank-held twist)
                    TwistModel::Static => tilt[i],
                };
                // whether the last trial's film was solved, and whether `film_trial` holds a solved trial
                let (mut last_ok, mut have_guess) = (false, false);
                let new_lift = loop {
                    // a further trial: from the step's start again, its Newton started from a solved trial's film
                    let retrial = twisting && search.evaluations() > 0;
                    if retrial {
                        for f in f0..f1 {
                            if last_ok {
                                std::mem::swap(&mut film_trial[f], &mut films[f]);
                            }
                            films[f].clone_from(&film_start[f]);
                        }
                        have_guess |= last_ok;
                        axial[i].clone_from(&axial_start);
                    }
                    let mut friction = 0.0;
                    let (mut w, mut m) = (0.0, 0.0);
                    let mut failure = None;
                    for k in 0..f1 - f0 {
                        let f = pass(k);
                        let c = RingConditions {
                            tilt: conds[f].tilt + xi,
                            ..conds[f]
                        };
                        let (sigma, bf, params) = (model.sigma, model.boundary_friction, &model.params);
                        let solved_film = if retrial && have_guess {
                            films[f].step_near(&c, dt, sigma, bf, flow, contact, params, &film_trial[f])
                        } else {
                            films[f].step(&c, Some(dt), sigma, bf, flow, contact, params)
                        };
                        let (o, it) = match solved_film {
                            Ok(r) => r,
                            Err(e) => {
                                failure = Some(e);
                                break;
                            }
                        };
                        iterations += it;
                        rt[i].iterations += it;
                        friction += o.friction * circ;
                        // face load and its moment about the ring's top edge over the ring's lands: film and
                        // asperity loads each at their own centre
                        let off = lands[f].1.offset;
                        let moment = |load: f64, centre: f64| if load != 0.0 { load * (off + centre) } else { 0.0 };
                        w += o.load_hydro + o.load_asperity;
                        m += moment(o.load_hydro, o.load_centre) + moment(o.load_asperity, o.asperity_centre);
                        solved[f] = (o, c);
                    }
                    last_ok = failure.is_none();
                    if let Some(e) = failure {
                        // a twisted face the film cannot carry: the search backs off toward a solved twist
                        match twisting.then(|| search.failed(xi)).flatten() {
                            Some(x) => {
                                xi = x;
                                continue;
                            }
                            None => {
                                return Err(RingPackError::Film {
                                    ring: ring.name.clone(),
                                    crank_angle_deg: phi.to_degrees(),
                                    cycle: cycles,
                                    source: e,
                                })
                            }
                        }
                    }
                    // Axial dynamics: friction on the ring, positive upward, is -friction (+x = downward).
                    forces.friction = -friction;
                    let (new_lift, reaction) = axial[i].step(&forces, dt);
                    if ring.twist == TwistModel::Off {
                        break new_lift;
                    }
                    let balance = ring.geometry.twist(&TwistLoads {
                        p_above: pa - pb,
                        p_below: 0.0,
                        p_behind: pbh - pb,
                        face_load: w * circ,
                        face_load_centre: if w != 0.0 { m / w } else { 0.5 * ring.height },
                        friction: -friction,
                        flank_reaction: reaction,
                        extra_moment: 0.0,
                    });
                    match search.next(xi, xi - balance.angle) {
                        Some(x) => xi = x,
                        None => break new_lift,
                    }
                };
                twist_slope[i] = search.slope();
                twist_evaluations += search.evaluations().max(1);
                twist_unbalanced += usize::from(twisting && !search.balanced());
                lift[i] = new_lift;
                tilt[i] = xi;
                // The accepted films: outflow on the liner, oil books, wear, the ring's trace.
                for k in 0..f1 - f0 {
                    let f = pass(k);
                    let (o, c) = solved[f];
                    let (top_from, bot_from) = edges(f, z_from);
                    let (top_to, bot_to) = edges(f, z_to);
                    // Outflow edge lays what left the gap this step on the liner it uncovers (by volume: the
                    // film is outflow dt / swept length; a sliver at a reversal is merged by the liner record).
                    let (out, a, b) = if down {
                        (-o.flux_left, top_from, top_to)
                    } else {
                        (o.flux_right, bot_to, bot_from)
                    };
                    liner.add(a, b, out.max(0.0) * dt);
                    // Gas pressure can push oil into the gap at the trailing edge: it comes from the oil
                    // standing on the piston land behind the ring.
                    books.drawn += (-out).max(0.0) * circ * dt;
                    // Oil bookkeeping (m³ per whole bore): what an edge land scrapes goes to the land of the
                    // piston on that side; what an inner edge scrapes goes to the relief and drains.
                    let scraped = o.scraped * circ * dt;
                    let outer_inflow = if down { is_last(f) } else { is_first(f) };
                    if f + 1 == n_lands && down {
                        // from the crankcase splash; a negative flux is oil pushed back down to the sump. The
                        // splash the gap does not take never entered the pack: it is not scraped oil (booking
                        // it as drained had the pack lose ~3e-4 of its inflow per cycle in the books).
                        let q = -o.flux_right * circ * dt;
                        books.inflow += q.max(0.0);
                        books.drained += (-q).max(0.0);
                    } else if outer_inflow {
                        // what the gap did not take stays ahead of the edge (offered again next step)
                        beads[f][usize::from(down)].settle(o.scraped * dt);
                    } else {
                        // an inner edge's scrapings run into the relief between the lands and drain
                        books.drained += scraped;
                    }
                    // Wear: asperity pressure per face cell at the solved gap.
                    let l = lands[f].1;
                    let prof = l.profile.at_cells();
                    let dx = l.profile.length() / prof.len() as f64;
                    let xc = 0.5 * l.profile.length();
                    let off = films[f].solver().offset();
                    contact_p.clear();
                    contact_p.extend(
                        prof.iter()
                            .enumerate()
                            .map(|(j, &h)| contact.pressure(off + h - c.tilt * ((j as f64 + 0.5) * dx - xc))),
                    );
                    ring_wear[f].deposit(v.abs() * dt, &contact_p, model.boundary_friction, dt);
                    liner_wear.deposit(top_from, top_to, dx, &contact_p, model.boundary_friction);
                    let r = &mut rt[i];
                    r.h_min = r.h_min.min(o.h_min);
                    r.friction += o.friction * circ;
                    r.power += o.power * circ;
                    r.load_hydro += o.load_hydro * circ;
                    r.load_asperity += o.load_asperity * circ;
                    summary_work[i][0] += o.power * circ * dt;
                    summary_work[i][1] += o.friction_asperity * (-v) * circ * dt;
                }
                let r = &mut rt[i];
                r.lift = lift[i];
                r.twist = tilt[i];
                r.p_above = pa;
                r.p_below = pb;
                r.p_behind = pbh;
            }
            liner_wear.advance(dt);
            // Oil consumption: evaporation from the liner above the crown (exposed to the combustion gas),
            // booked as exposure time per liner cell and taken off when the crown covers the cell again (or at
            // the end of the cycle): nothing else touches the liner above the crown, so this removes what a
            // removal every step would, at the cost of the cells covered instead of every exposed cell.
            let rho_top = rho_ref;
            let (a, b) = (s_top_tdc, z);
            if b > a {
                let dz = liner.dz();
                let k0 = (a / dz).floor() as usize;
                let k1 = ((b / dz).ceil() as usize).min(exposure.len());
                for (k, e) in exposure.iter_mut().enumerate().take(k1).skip(k0) {
                    let lo = (k as f64 * dz).max(a);
                    let hi = ((k + 1) as f64 * dz).min(b);
                    *e += dt * (hi - lo).max(0.0) / dz;
                }
            }
            if z < z_old {
                books.evaporated += evaporate(&mut liner, &mut exposure, z, z_old) * circ;
            }
            // Throw-off of the oil the top ring pushed onto the top land (2.23).
            let thrown = throw_off.step(books.top_land * rho_top - throw_off.accumulated(), accel, rho_top, dt);
            books.top_land = throw_off.accumulated() / rho_top;
            books.thrown += thrown / rho_top;
            // Blow-up through the top-ring gap while the 2nd land is above the cylinder (2.24), of the oil
            // standing on the 2nd land.
            let blow = BlowUp {
                factor: model.blow_up_factor,
                gap_area: gaps[0] * model.gas_geometry.end_gap_height[0],
                face_width: model.rings[0].height,
            };
            let mu_top = model.lubricant.mu(t_liner_ring(0, z), 0.0);
            let up = (blow.rate(rho_top, mu_top, p[LAND_2], p[0]) * dt / rho_top).min(books.land2);
            books.land2 -= up;
            books.blown_up += up;
            // What stays on a piston land rides with the piston and is laid back on the liner by the
            // top ring's trailing edge: the top land's oil on the downstroke, the 2nd land's on the upstroke
            // (the return path that lets the pack reach a periodic oil state).
            let (t_old, b_old) = edges(0, z_from);
            let (t_new, b_new) = edges(0, z_to);
            if down {
                let m = throw_off.take_all() / rho_top;
                liner.add(t_old, t_new, m / circ);
                books.top_land = 0.0;
            } else {
                liner.add(b_new, b_old, books.land2 / circ);
                books.land2 = 0.0;
            }
            trace.push(PackTrace {
                crank_angle_deg: phi.to_degrees(),
                piston_speed: v,
                p_cylinder: p[0],
                p_lands: [p[TOP_LAND], p[LAND_2], p[LAND_3]],
                blow_by: gstep.blow_by,
                blow_back: gstep.blow_back,
                rings: rt.to_vec(),
            });
            z_old = z;
        }
        let whole = liner.length();
        books.evaporated += evaporate(&mut liner, &mut exposure, 0.0, whole) * circ;
        // Periodicity on the cycle figures the tables report: each ring's friction work and smallest
        // film, and the blow-by (a step-by-step film comparison never settles where rings flutter).
        let hm: Vec<f64> = (0..3)
            .flat_map(|i| {
                [
                    summary_work[i][0],
                    trace.iter().map(|t| t.rings[i].h_min).fold(f64::INFINITY, f64::min),
                ]
            })
            .chain(std::iter::once(trace.iter().map(|t| t.blow_by).sum::<f64>()))
            .collect();
        if prev_hmin.len() == hm.len() {
            periodic_change = hm
                .iter()
                .zip(&prev_hmin)
                .map(|(a, b)| (a - b).abs() / a.abs().max(b.abs()).max(1e-300))
                .fold(0.0, f64::max);
            if periodic_change <= model.periodic_tolerance && !jumped {
                periodic = true;
                break;
            }
        }
        prev_hmin = hm;
        // A jump of the liner film makes the next cycle's change a step, not the drift: judge from the one
        // after. At most two jumps, and only while the drift is well above the tolerance: closer in, the drift
        // is no longer one clean mode and a jump would only restart the approach.
        jumped = model.film_extrapolation
            && extrapolation.after_cycle(
                &mut liner,
                cycle + 1 < model.max_cycles && jumps < 2 && !(periodic_change <= 4.0 * model.periodic_tolerance),
            );
        jumps += usize::from(jumped);
    }
    let period = 4.0 * PI / omega;
    let vd = 0.25 * PI * model.bore * model.bore * stroke;
    let t_sim = period;
    let rings: Vec<RingSummary> = (0..3)
        .map(|i| {
            // depth after 1 s of running = rate, m/s; over the ring's lands
            let mine: Vec<&RingWear> = (0..n_lands)
                .filter(|&f| lands[f].0 == i)
                .map(|f| &ring_wear[f])
                .collect();
            let wear_rate = mine.iter().flat_map(|w| w.depth(1.0)).fold(0.0, f64::max);
            let wear_volume_rate: f64 = mine.iter().map(|w| w.volume(1.0, model.bore)).sum();
            RingSummary {
                name: model.rings[i].name.clone(),
                h_min: trace.iter().map(|t| t.rings[i].h_min).fold(f64::INFINITY, f64::min),
                friction_work: summary_work[i][0],
                mean_power: summary_work[i][0] / period,
                fmep: summary_work[i][0] / vd,
                asperity_share: if summary_work[i][0] > 0.0 {
                    summary_work[i][1] / summary_work[i][0]
                } else {
                    0.0
                },
                wear_rate,
                wear_volume_rate,
                max_lift: trace.iter().map(|t| t.rings[i].lift).fold(0.0, f64::max),
            }
        })
        .collect();
    let work: f64 = rings.iter().map(|r| r.friction_work).sum();
    let n = trace.len().max(1) as f64;
    let blow_by = trace.iter().map(|t| t.blow_by).sum::<f64>() / n;
    let blow_back = trace.iter().map(|t| t.blow_back).sum::<f64>() / n;
    let p2_peak = trace.iter().map(|t| t.p_lands[1]).fold(0.0, f64::max);
    let p2_rms = (trace.iter().map(|t| t.p_lands[1].powi(2)).sum::<f64>() / n).sqrt();
    let p_cyl_peak = trace.iter().map(|t| t.p_cylinder).fold(0.0, f64::max);
    let inventory_end = inventory(&liner, &films, &beads, &books, circ);
    let out_total = books.drained + books.evaporated + books.thrown + books.blown_up;
    let oil_balance = ((inventory_end - inventory_start) - (books.inflow + books.drawn - out_total)).abs()
        / (books.inflow + books.drawn + out_total).max(1e-300);
    let liner_depth = liner_wear.profile(1.0);
    Ok(RingPackResult {
        rings,
        cycles,
        periodic,
        periodic_change,
        fmep: work / vd,
        mean_power: work / period,
        blow_by,
        blow_by_l_min: normal_litres_per_minute(blow_by, &model.gas),
        blow_back,
        p2_peak,
        p2_rms,
        p_cyl_peak,
        oil_evaporation: books.evaporated * rho_ref / t_sim,
        oil_throw_off: books.thrown * rho_ref / t_sim,
        oil_blow_up: books.blown_up * rho_ref / t_sim,
        liner_wear_rate: liner_depth.depth.iter().cloned().fold(0.0, f64::max),
        liner_wear_profile: liner_depth,
        period,
        liner_wear_volume_rate: liner_wear.volume(1.0, model.bore),
        oil_balance,
        oil_in: books.inflow * rho_ref,
        oil_returned: books.drained * rho_ref,
        end_state: PackState {
            liner_film: {
                let dz = liner.length() / model.liner_cells as f64;
                (0..model.liner_cells)
                    .map(|c| liner.read(c as f64 * dz, (c + 1) as f64 * dz))
                    .collect()
            },
            gas,
            axial,
            lift,
            top_land: books.top_land,
            land2: books.land2,
            cycles_run: model.start.as_ref().map_or(0, |s| s.cycles_run) + cycles,
        },
        mean_iterations: iterations as f64 / (n_lands as f64 * steps as f64),
        mean_twist_evaluations: twist_evaluations as f64 / (n_rings as f64 * steps as f64),
        twist_unbalanced_steps: twist_unbalanced,
        trace,
    })
}

/// Slope (dimensionless, + = the worn depth grows downward) of the worn liner under a land whose top edge is
/// at liner position `top` (m) and which is `len` long: the least-squares line through the wear depth at
/// eight points across the land.
///
/// The film solver's gap is offset + profile(x) − tilt (x − len/2), so a worn liner enters as its depth's
/// line across the land: the mean goes into the offset the load balance finds, the slope s into the tilt
/// (tilt − s). Curvature of the wear under one land (a ridge narrower than the face) is left out.
fn worn_slope(worn: Option<&LinerProfile>, top: f64, len: f64) -> f64 {
    let Some(w) = worn else { return 0.0 };
    const K: usize = 8;
    let centre = top + 0.5 * len;
    // points in mirrored pairs ±x about the centre: Σ x (y(x) − y(−x)) / (2 Σ x²) is the least-squares
    // slope, exactly 0 on a constant depth
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for k in 0..K / 2 {
        let x = (K / 2 - k) as f64 - 0.5;
        let x = x / K as f64 * len;
        sxy += x * (w.extra_gap(centre + x) - w.extra_gap(centre - x));
        sxx += 2.0 * x * x;
    }
    sxy / sxx
}

/// Piston positions bounding the liner the rings' edges sweep in the step ending at crank angle `phi`, in
/// the direction of travel: from the half step before its end to the half step after, cut at a dead centre
/// (0 at TDC, the stroke at BDC). The intervals of consecutive steps tile the stroke, so oil is taken and laid
/// by volume as before, but centred on the step's end, where the film solver's step is evaluated (BDF2 at
/// t_n+1): the swept interval of the step itself is centred half a step earlier, a lag that is first order
/// in the step.
fn step_reach(crank: &SliderCrank, phi: f64, step: f64, down: bool) -> (f64, f64) {
    let (before, after) = (phi - 0.5 * step, phi + 0.5 * step);
    let moving = |v: f64| if down { v > 0.0 } else { v < 0.0 };
    let (start_dc, end_dc) = if down {
        (0.0, crank.stroke())
    } else {
        (crank.stroke(), 0.0)
    };
    let from = if moving(crank.velocity(before)) {
        crank.position(before)
    } else {
        start_dc
    };
    let to = if moving(crank.velocity(after)) {
        crank.position(after)
    } else {
        end_dc
    };
    (from, to)
}

fn new_liner_wear(model: &RingPackModel, length: f64) -> Result<LinerWear, RingPackError> {
    let bins = 400;
    LinerWear::new(model.liner_wear, 0.0, length / bins as f64, bins).map_err(|e| RingPackError::Model(e.to_string()))
}

/// The supply film an inflow edge sweeping [a, b] in a step takes off the liner, as the film solver's
/// `Supply::Film`: the solver turns a supply film into the flux |U| h with the step-end speed U, so the film
/// passed is the volume taken over |U| dt (`u_dt`), and the volume entering the gap is then exactly the
/// volume taken off the liner, also across a reversal and where [a, b] runs off the liner. A step that ends
/// at rest (u_dt = 0: a reversal on a step boundary) takes nothing: the film could not enter, so it stays on
/// the liner (taking it lost the reversal zones' film four times a cycle, ~2e-4 of the oil moved).
///
/// The edge's bead (oil it was offered before and did not take) is offered with the film swept, so that the
/// oil entering over a stroke does not depend on how the steps split a patch of liner film thicker than the
/// gap takes (a ring's reversal deposit): with the excess scraped at once, the longer step that averaged
/// the patch let in more oil (min(mean supply, intake) >= mean(min(supply, intake))). Measured: the bead
/// took the 3-cycle crank-step sensitivity of the rated point from 0.71 % to 0.64 %; the rest of the
/// step's first-order error was the lag `step_reach` removes.
fn take_supply(liner: &mut LinerFilm, a: f64, b: f64, u_dt: f64, bead: &mut InletBead) -> Supply {
    if !(u_dt > 0.0) {
        return Supply::Film(0.0);
    }
    Supply::Film((liner.take(a, b) + bead.offer()) / u_dt)
}

/// The meniscus of oil standing ahead of an outer inflow edge, m³ per unit circumference: what the gap was
/// offered and did not take. It rides with the ring and is offered again every step of the stroke; at the
/// reversal it stays behind and goes where the edge scrapes to (the piston land on that side).
#[derive(Debug, Clone, Copy, Default)]
struct InletBead {
    /// Oil held, m³/m.
    volume: f64,
    /// The part of it offered in the current step (taken back by `settle`), m³/m.
    offered: f64,
}

impl InletBead {
    /// Offer the bead to the gap for this step.
    fn offer(&mut self) -> f64 {
        self.offered = self.volume;
        self.volume
    }

    /// After the step: `rejected` is what the gap did not take of all it was offered (bead included).
    fn settle(&mut self, rejected: f64) {
        self.volume += rejected - std::mem::take(&mut self.offered);
    }

    /// Empty the bead.
    fn take(&mut self) -> f64 {
        self.offered = 0.0;
        std::mem::take(&mut self.volume)
    }
}

/// Where the oil an outer edge scrapes goes.
#[derive(Debug, Clone, Copy)]
enum ScrapeSink {
    TopLand,
    Land2,
    Drain,
}

/// The piston land on the scraping side of ring `ring`'s edge (`down`: the bottom edge, scraping on the
/// downstroke): the top ring scrapes up onto the top land and down onto the 2nd land, the 2nd ring up onto
/// the 2nd land; everything else (the 2nd ring down, the oil ring, the relief between lands) drains.
fn scrape_sink(ring: usize, down: bool, first: bool, last: bool) -> ScrapeSink {
    match (ring, down, first, last) {
        (0, false, true, _) => ScrapeSink::TopLand,
        (0, true, _, true) | (1, false, true, _) => ScrapeSink::Land2,
        _ => ScrapeSink::Drain,
    }
}

impl OilBooks {
    /// Book scraped oil, m³ per whole bore.
    fn scrape(&mut self, sink: ScrapeSink, volume: f64) {
        match sink {
            ScrapeSink::TopLand => self.top_land += volume,
            ScrapeSink::Land2 => self.land2 += volume,
            ScrapeSink::Drain => self.drained += volume,
        }
    }
}

/// Oil held by the pack, m³: liner record, ring films, inlet beads, top land and 2nd land inventories.
fn inventory(liner: &LinerFilm, films: &[RingFilm], beads: &[[InletBead; 2]], books: &OilBooks, circ: f64) -> f64 {
    let held = beads.iter().flatten().map(|b| b.volume).sum::<f64>();
    (liner.volume(0.0, liner.length()) + held + films.iter().map(|f| f.solver().bdf2_content()).sum::<f64>()) * circ
        + books.top_land
        + books.land2
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steps' liner intervals tile each stroke: every interval starts where the last one of its stroke
    /// ended, the first at the dead centre the stroke starts from, and a stroke's intervals add up to the
    /// stroke (the oil taken and laid over a stroke is then all of its film); each is centred on its step's
    /// end to the step's order (the end's position lies inside it, at the mean of its ends to O(step²)).
    #[test]
    fn step_reach_tiles_each_stroke_centred_on_the_step_end() {
        // a pin offset, so that the dead centres do not fall on step boundaries
        let crank = SliderCrank::new(0.08, 0.255, 0.6e-3, 167.0).unwrap();
        let step = 0.25f64.to_radians();
        let stroke = crank.stroke();
        let (mut swept, mut last_to, mut last_down) = (0.0, f64::NAN, None);
        let mut strokes = Vec::new();
        for k in 0..(4.0 * PI / step) as usize {
            let phi = -1.5 * PI + (k + 1) as f64 * step;
            let down = crank.velocity(phi) > 0.0;
            let (from, to) = step_reach(&crank, phi, step, down);
            if last_down != Some(down) {
                // (the run starts mid-stroke)
                if last_down.is_some() {
                    strokes.push(swept);
                    // the first interval of a stroke starts at its dead centre or, where that fell in the
                    // previous step's second half, half a step after it
                    let dc = if down { 0.0 } else { stroke };
                    assert!((from - dc).abs() < 1e-4 * stroke, "stroke start {from} vs {dc}");
                }
                swept = 0.0;
            } else {
                assert!(
                    (from - last_to).abs() < 1e-12,
                    "intervals of one stroke must join: {from} vs {last_to}"
                );
            }
            let z = crank.position(phi);
            assert!((z - from) * (to - z) >= 0.0, "the step's end lies in its interval");
            assert!(
                (0.5 * (from + to) - z).abs() <= 1e-5 * stroke,
                "centred on the step's end"
            );
            swept += (to - from).abs();
            (last_to, last_down) = (to, Some(down));
        }
        assert!(strokes.len() >= 3);
        for s in &strokes[1..] {
            assert!(
                (s - stroke).abs() < 1e-4 * stroke,
                "a stroke's intervals add up to {s}, stroke {stroke}"
            );
        }
    }

    /// The worn liner's line under a land: a linear wear depth (exact under the profile's linear
    /// interpolation) gives its slope, a constant depth none, and a quadratic one its derivative at the
    /// land centre (the least-squares line through points symmetric about the centre) up to the bins'
    /// interpolation error.
    #[test]
    fn worn_slope_is_the_wear_depth_line_under_the_land() {
        let bins = 400;
        let ds = 0.2e-3;
        let make = |f: &dyn Fn(f64) -> f64| LinerProfile {
            s0: 0.0,
            ds,
            depth: (0..bins).map(|k| f((k as f64 + 0.5) * ds)).collect(),
        };
        let (top, len) = (30e-3, 3.9e-3);
        let linear = make(&|s| 2e-6 + 1.5e-4 * s);
        assert!((worn_slope(Some(&linear), top, len) - 1.5e-4).abs() < 1e-12);
        let flat = make(&|_| 5e-6);
        assert!(worn_slope(Some(&flat), top, len).abs() < 1e-15);
        assert_eq!(worn_slope(None, top, len), 0.0);
        let c = 0.8;
        let quad = make(&|s| c * (s - 20e-3).powi(2));
        let centre = top + 0.5 * len;
        let expect = 2.0 * c * (centre - 20e-3);
        let got = worn_slope(Some(&quad), top, len);
        // linear interpolation of c s² between centres ds apart: slope error below c ds
        assert!((got - expect).abs() < c * ds, "{got:e} vs {expect:e}");
    }

    /// On a drift that is exactly one geometric mode, v_k = v* + r^k e (with r inside the accepted range),
    /// three cycles give v* to round-off; a drift with r outside it (an alternating one, a fast one that
    /// settles by itself, one too slow for the capped factor) is left alone.
    #[test]
    fn liner_extrapolation_recovers_the_limit_of_a_geometric_drift() {
        let (cells, len) = (50usize, 0.1);
        let dz = len / cells as f64;
        let limit = |k: usize| 0.4e-6 + 0.3e-6 * (k as f64 / cells as f64);
        let error = |k: usize| 0.5e-6 * (1.0 + (k as f64 * 0.7).sin());
        // 0.95: a drift that slow is left alone (its factor r/(1 - r) = 19 would exceed the cap of 10)
        for &(r, expect_move) in &[(0.8, true), (0.5, true), (-0.6, false), (0.95, false), (0.1, false)] {
            let mut liner = LinerFilm::new(len, cells, 0.0);
            let mut ex = LinerExtrapolation::default();
            let mut moved = false;
            for cycle in 0..3 {
                let film: Vec<f64> = (0..cells).map(|k| limit(k) + f64::powi(r, cycle) * error(k)).collect();
                liner.set_cells(&film);
                moved = ex.after_cycle(&mut liner, true);
            }
            assert_eq!(moved, expect_move, "r = {r}");
            if expect_move {
                for k in 0..cells {
                    let h = liner.read(k as f64 * dz, (k + 1) as f64 * dz);
                    // three samples of an exact mode: the estimate is exact up to round-off
                    assert!(
                        (h - limit(k)).abs() < 1e-15,
                        "r = {r}, cell {k}: {h:e} vs {:e}",
                        limit(k)
                    );
                }
            }
        }
    }
}
