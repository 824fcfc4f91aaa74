//! The ring pack over engine cycles (thesis ch. 3.1, figure 3.2): per crank step the gas network
//! (2.20–2.21) gives the land and groove pressures, each ring's film with its radial load balance
//! (2.2–2.12, 2.16–2.17) gives film, contact and friction (2.26–2.28), the axial groove dynamics (2.25,
//! 2.29) give ring lift (which opens and closes the flank paths of the gas network), the static twist
//! (2.30–2.31), solved with the ring's film inside the step (`TwistSearch`), tilts the face, Archard wear
//! (2.18–2.19) and oil consumption (2.22–2.24) are accumulated, and the film each ring leaves on the liner
//! is the next ring's supply.
//!
//! Layers: [`run_ring_pack`] sets up the run and loops over cycles (`cycle`); a cycle is crank steps
//! (`step`: gas network, rings in the order they meet the liner, oil consumption); a ring's step belongs to
//! its structure ([`RingStructure`]: the 2D section, `section2d`, today), which owns the ring's films,
//! axial state and twist and weights its station's film quantities by the station's arc. The liner
//! (`liner`) and the oil outside the films (`oil`) are the pack's.
//!
//! Optional effects are values composed here, not branches in the solvers: [`AxialModel`] (rigid or
//! groove dynamics), [`TwistModel`] (off or static balance), [`EndGapModel`] (fixed or thermal), the
//! liner temperature profile and the oil-ring supply.
//!
//! Frames: the liner coordinate s runs downward from the piston crown's position at TDC; ring i's top edge
//! is at s = z(phi) + position_i. In each ring's frame the liner moves with U = −V (V piston speed,
//! positive downward), as in [`crate::physics::ring_cycle`].
mod cycle;
mod gas_only;
mod liner;
mod oil;
pub mod periodic;
mod section2d;
mod step;
mod structure;

pub use gas_only::{periodic_linear, run_gas_only, GasCycle};
use step::GAS_NETWORK_RINGS;

pub use structure::{RingStructure, Station};

use crate::physics::cylinder::CylinderPressure;
use crate::physics::gas::{EndGapThermal, GasError, GasProperties, RingPackGas, RingPackGeometry};
use crate::physics::kinematics::SliderCrank;
#[cfg(test)]
use crate::physics::liner_film::LinerFilm;
use crate::physics::lubricant::{LinerTemperature, Lubricant};
use crate::physics::oil_consumption::Evaporation;
use crate::physics::reynolds::{GapProfile, ReynoldsError, ReynoldsParams, Supply};
use crate::physics::ring_dynamics::{AxialForces, AxialState, RingGeometry};
use crate::physics::wear::{ArchardLaw, LinerProfile};
use crate::physics::{ContactCurve, FlowFactors};
#[cfg(test)]
use liner::{step_reach, worn_slope, LinerExtrapolation};
#[cfg(test)]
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
    /// Thermal expansion of ring and liner (thesis 3.3), the ring at the liner temperature under it: the
    /// gap breathes with the crank angle.
    Thermal(EndGapThermal),
    /// Thermal expansion with one liner temperature for the whole cycle (`ring_temperature =
    /// "cycle_constant"`): the liner temperature averaged over the ring's stroke, so the gap is constant.
    ThermalCycleConstant {
        /// The thermal law.
        law: EndGapThermal,
        /// The liner temperature averaged over the ring's stroke, K.
        liner_temperature: f64,
    },
}

impl EndGapModel {
    /// Running gap, m, at liner and groove temperatures (K) (the cycle-constant gap ignores `t_liner`).
    pub fn gap(&self, t_liner: f64, t_groove: f64) -> f64 {
        match self {
            EndGapModel::Fixed(g) => *g,
            EndGapModel::Thermal(t) => t.gap(t_liner, t_groove),
            EndGapModel::ThermalCycleConstant { law, liner_temperature } => law.gap(*liner_temperature, t_groove),
        }
    }

    /// The gap before clamping at 0, m (negative: the ends would overlap; thesis 3.3 requires > 0).
    pub fn gap_unclamped(&self, t_liner: f64, t_groove: f64) -> f64 {
        match self {
            EndGapModel::Fixed(g) => *g,
            EndGapModel::Thermal(t) => t.gap_unclamped(t_liner, t_groove),
            EndGapModel::ThermalCycleConstant { law, liner_temperature } => {
                law.gap_unclamped(*liner_temperature, t_groove)
            }
        }
    }
}

/// Gas temperatures of the pack's chambers (thesis 2.3: isothermal chambers), K.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackGasTemperatures {
    /// Gas temperature of each land chamber (top, 2nd, 3rd), K.
    pub land: [f64; 3],
    /// Gas temperature of each groove chamber (behind ring 1, 2, 3), K.
    pub groove: [f64; 3],
    /// Temperature of the gas entering the pack from the cylinder, K, or `None`: the cylinder model's gas
    /// temperature at each crank angle.
    pub inlet: Option<f64>,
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
    /// How the ring is resolved around the circumference (the 2D section: one station of length π D).
    pub structure: RingStructure,
}

/// The ring pack at one operating point.
#[derive(Debug, Clone)]
pub struct RingPackModel {
    /// Crank kinematics (speed of the load point).
    pub crank: SliderCrank,
    /// Bore, m.
    pub bore: f64,
    /// Rings, top first (as many as `ringpack.toml` has; the gas network takes three).
    pub rings: Vec<RingModel>,
    /// Gas network geometry.
    pub gas_geometry: RingPackGeometry,
    /// Gas temperatures of the network's chambers and of the gas entering from the cylinder.
    pub gas_temperatures: PackGasTemperatures,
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
    /// Factor on the viscosity of the ring-face films (a stand-in for shear thinning; 1 = the lubricant's
    /// law).
    pub film_viscosity_factor: f64,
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
    /// Periodicity tolerance: largest relative change between cycles of the cycle figures (each ring's
    /// friction work and smallest film, the blow-by).
    pub periodic_tolerance: f64,
    /// A ring's smallest film whose change between cycles is at most this (m) counts as settled whatever
    /// its relative change (a film of a few tens of nm moves by nm with the mesh of the contact table).
    pub periodic_film_floor: f64,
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

impl RingPackModel {
    /// Liner temperature at liner position `s` (m below the crown at TDC), K: the profile runs along the top
    /// ring's stroke.
    pub fn liner_temperature_at(&self, s: f64) -> f64 {
        self.liner_temperature.at(s - self.rings[0].position)
    }

    /// Liner temperature under the middle of ring `i` at piston position `z` (m from TDC), K.
    pub fn ring_liner_temperature(&self, i: usize, z: f64) -> f64 {
        let ring = &self.rings[i];
        self.liner_temperature_at(z + ring.position + 0.5 * ring.height)
    }

    /// Each ring's running end gap at piston position `z` (m from TDC), m: the gas network's input.
    pub fn end_gaps(&self, z: f64) -> [f64; GAS_NETWORK_RINGS] {
        let mut g = [0.0; GAS_NETWORK_RINGS];
        for (i, r) in self.rings.iter().take(GAS_NETWORK_RINGS).enumerate() {
            g[i] = r.end_gap.gap(self.ring_liner_temperature(i, z), r.groove_temperature);
        }
        g
    }

    /// The gas network as a run starts it at crank angle `phi0` (rad), all rings on their lower flanks:
    /// chambers at the crankcase pressure, the model's volumes, temperatures and orifices.
    ///
    /// # Errors
    /// [`RingPackError::Gas`] for a geometry or input the network refuses.
    pub fn gas_network(&self, cylinder: &dyn CylinderPressure, phi0: f64) -> Result<RingPackGas, RingPackError> {
        step::start_gas(self, cylinder, phi0)
    }
}

/// The state of a ring pack between cycles (at the cycle's start angle): what a continuation needs to pick
/// up where a run ended, also at other numerics: the liner film (exact record, and its cell means for a
/// liner of other resolution), gas, axial states, inlet beads and the land films (taken up by a
/// continuation at the same face cells; at other cells the films start afresh, which perturbs the liner
/// oil for ~20 cycles).
#[derive(Debug, Clone)]
pub struct PackState {
    /// Liner oil film, m, in equal cells over the record's length.
    liner_film: Vec<f64>,
    /// The gas network (chamber masses and temperatures).
    gas: RingPackGas,
    /// Each ring's axial state and lift fraction.
    axial: Vec<AxialModel>,
    lift: Vec<f64>,
    /// The exact liner record (breakpoints, films, resolution) for a continuation on the same liner.
    liner_exact: (Vec<f64>, Vec<f64>, f64),
    /// Each ring's land films (a continuation at the same face cells starts from them).
    films: Vec<Vec<crate::physics::ring_cycle::RingFilm>>,
    /// Each ring's inlet beads (the meniscus ahead of each land's top and bottom edge), m³ per unit
    /// circumference, land by land: oil the pack holds between steps, carried like the liner film.
    beads: Vec<Vec<[f64; 2]>>,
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
    /// Pressure of each land above a ring (top land, 2nd land, 3rd land), Pa.
    pub p_lands: Vec<f64>,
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
    /// Estimated relative distance of the reported cycle from the periodic state (the largest over the cycle
    /// figures of [`periodic::estimate`]'s Δ² limits from the last three clean cycles); NaN where it cannot
    /// be estimated (fewer than three clean cycles, or a figure that does not contract). 0 when periodic.
    pub periodic_distance: f64,
    /// Periodic, or `periodic_distance` within the periodicity tolerance.
    pub near_periodic: bool,
    /// Estimated periodic friction work of the pack, J (the Δ² limits of the rings' work; the last cycle's
    /// where no estimate exists).
    pub friction_work_limit: f64,
    /// Estimated periodic mean blow-by at normal conditions, l/min (as `friction_work_limit`).
    pub blow_by_l_min_limit: f64,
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
    cycle::run(step::RunContext {
        model,
        cylinder,
        flow,
        contact,
        dt: model.step / model.crank.omega,
    })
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
