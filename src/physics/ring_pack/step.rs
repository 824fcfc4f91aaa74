//! One crank step of the pack: the gas network with the rings' lifts and end gaps, each ring's step in the
//! order its lands meet the liner, the liner wear clock, and oil consumption (evaporation above the crown,
//! throw-off of top-land oil, blow-up of 2nd-land oil, the lands' oil laid back on the liner).
use super::liner::step_reach;
use super::oil::{LinerEvaporation, OilBooks};
use super::section2d::Section2DRing;
use super::{AxialModel, PackTrace, RingPackError, RingPackModel, RingStructure, RingTrace};
use crate::physics::cylinder::CylinderPressure;
use crate::physics::gas::ring_pack::{groove, CRANKCASE, LAND_2, LAND_3, TOP_LAND};
use crate::physics::gas::{RingPackGas, RingPackInputs, RingPackStep};
use crate::physics::liner_film::LinerFilm;
use crate::physics::oil_consumption::{BlowUp, ThrowOff};
use crate::physics::wear::LinerWear;
use crate::physics::{ContactCurve, FlowFactors};

/// Rings of the gas network ([`RingPackGas`]: three rings, three lands, three grooves).
pub(super) const GAS_NETWORK_RINGS: usize = 3;

/// What every step of a run reads: the model, the cylinder, the surface and the time step.
pub(super) struct RunContext<'a> {
    pub model: &'a RingPackModel,
    pub cylinder: &'a dyn CylinderPressure,
    pub flow: &'a dyn FlowFactors,
    pub contact: &'a dyn ContactCurve,
    /// Time step, s.
    pub dt: f64,
}

impl RunContext<'_> {
    /// Liner temperature at liner position `s` (m below the crown at TDC), K: the profile runs along the top
    /// ring's stroke.
    pub fn liner_temperature(&self, s: f64) -> f64 {
        self.model.liner_temperature_at(s)
    }

    /// Liner temperature under the middle of ring `i` at piston position `z`, K.
    pub fn ring_liner_temperature(&self, i: usize, z: f64) -> f64 {
        self.model.ring_liner_temperature(i, z)
    }

    /// Each ring's running end gap at piston position `z`, m.
    pub(super) fn end_gaps(&self, z: f64) -> [f64; GAS_NETWORK_RINGS] {
        self.model.end_gaps(z)
    }

    /// The gas network's inputs at crank angle `phi`.
    pub(super) fn gas_inputs(&self, phi: f64, lift: [f64; GAS_NETWORK_RINGS], gaps: [f64; GAS_NETWORK_RINGS]) -> RingPackInputs {
        gas_inputs(self.model, self.cylinder, phi, lift, gaps)
    }

    /// The gas network at the run's first crank angle `phi0`, all rings on their lower flanks.
    pub fn start_gas(&self, phi0: f64) -> Result<RingPackGas, RingPackError> {
        start_gas(self.model, self.cylinder, phi0)
    }
}

/// The gas network's inputs at crank angle `phi`: the cylinder (or the given inlet temperature), the
/// crankcase, the rings' lifts and end gaps, and the chambers' gas temperatures.
fn gas_inputs(
    model: &RingPackModel,
    cylinder: &dyn CylinderPressure,
    phi: f64,
    lift: [f64; GAS_NETWORK_RINGS],
    gaps: [f64; GAS_NETWORK_RINGS],
) -> RingPackInputs {
    let t = &model.gas_temperatures;
    RingPackInputs {
        p_cylinder: cylinder.pressure(phi),
        t_cylinder: t.inlet.unwrap_or_else(|| cylinder.temperature(phi)),
        p_crankcase: model.crankcase.0,
        t_crankcase: model.crankcase.1,
        lift,
        end_gap: gaps,
        t_land: t.land,
        t_groove: t.groove,
    }
}

/// The gas network at crank angle `phi0`, all rings on their lower flanks.
pub(super) fn start_gas(
    model: &RingPackModel,
    cylinder: &dyn CylinderPressure,
    phi0: f64,
) -> Result<RingPackGas, RingPackError> {
    if model.rings.len() != GAS_NETWORK_RINGS {
        return Err(RingPackError::Model(format!(
            "{} rings: the gas network has {GAS_NETWORK_RINGS}",
            model.rings.len()
        )));
    }
    let inputs = gas_inputs(
        model,
        cylinder,
        phi0,
        [0.0; GAS_NETWORK_RINGS],
        model.end_gaps(model.crank.position(phi0)),
    );
    RingPackGas::new(model.gas_geometry.clone(), model.gas, &inputs).map_err(|e| gas_error(phi0, e))
}

pub(super) fn gas_error(phi: f64, source: crate::physics::gas::GasError) -> RingPackError {
    RingPackError::Gas {
        crank_angle_deg: phi.to_degrees(),
        source,
    }
}

/// The piston's motion at the end of a crank step and the liner its rings' edges sweep.
#[derive(Debug, Clone, Copy)]
pub(super) struct CrankStep {
    /// Crank angle at the step's end, rad.
    pub phi: f64,
    /// Piston position (down from TDC), m.
    pub z: f64,
    /// Piston speed, m/s (+ downward).
    pub v: f64,
    /// Piston acceleration, m/s².
    pub accel: f64,
    /// Whether the piston moves down.
    pub down: bool,
    /// Piston positions bounding the liner the edges sweep in the step (`step_reach`), m.
    pub z_from: f64,
    /// End of that interval, m.
    pub z_to: f64,
}

/// Gas pressures around a ring, Pa: the land above, the land below, the groove behind.
#[derive(Debug, Clone, Copy)]
pub(super) struct RingGas {
    pub above: f64,
    pub below: f64,
    pub behind: f64,
}

impl RingGas {
    /// Around ring `i` from the network's chamber pressures.
    pub fn of(p: &[f64; 8], i: usize) -> Self {
        let above = [TOP_LAND, LAND_2, LAND_3][i];
        let below = [LAND_2, LAND_3, CRANKCASE][i];
        RingGas {
            above: p[above],
            below: p[below],
            behind: p[groove(i)],
        }
    }
}

/// Counters of a cycle's ring steps.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct StepTally {
    /// Newton iterations of all film steps.
    pub iterations: usize,
    /// Film solves per ring step, summed (1 without twist).
    pub twist_evaluations: usize,
    /// Ring steps whose twist search ended without balancing the face moment.
    pub twist_unbalanced: usize,
}

/// A ring over a run, by its structure ([`RingStructure`]).
#[derive(Debug, Clone)]
pub(super) enum RingState {
    /// The 2D ring: one station for the whole circumference.
    Section2D(Section2DRing),
}

impl RingState {
    /// Ring `index` of the model, its films not yet settled.
    pub fn new(ctx: &RunContext, index: usize) -> Result<Self, RingPackError> {
        let ring = &ctx.model.rings[index];
        match &ring.structure {
            RingStructure::Section2D { .. } => match ring.structure.stations().as_slice() {
                [station] => Ok(RingState::Section2D(Section2DRing::new(ctx, index, station.arc_length))),
                s => Err(RingPackError::Model(format!(
                    "{} ring: a 2D section has one station, not {}",
                    ring.name,
                    s.len()
                ))),
            },
        }
    }

    /// Continue from a saved axial state and lift.
    pub fn resume(&mut self, axial: &AxialModel, lift: f64, beads: &[[f64; 2]]) {
        match self {
            RingState::Section2D(r) => r.resume(axial, lift, beads),
        }
    }

    /// Start from saved land films (same cells) instead of settling them at the start.
    pub fn resume_films(&mut self, films: &[crate::physics::ring_cycle::RingFilm]) {
        match self {
            RingState::Section2D(r) => r.resume_films(films),
        }
    }

    /// The land films.
    pub fn films(&self) -> &[crate::physics::ring_cycle::RingFilm] {
        match self {
            RingState::Section2D(r) => r.films(),
        }
    }

    /// Each land's inlet beads [top edge, bottom edge], m³ per unit circumference.
    pub fn beads(&self) -> Vec<[f64; 2]> {
        match self {
            RingState::Section2D(r) => r.beads(),
        }
    }

    /// Settle the films at the run's start.
    pub fn start(&mut self, ctx: &RunContext, phi0: f64, z: f64, gas: RingGas) -> Result<(), RingPackError> {
        match self {
            RingState::Section2D(r) => r.start(ctx, phi0, z, gas),
        }
    }

    /// Start a cycle (wear records, work sums).
    pub fn new_cycle(&mut self, ctx: &RunContext) -> Result<(), RingPackError> {
        match self {
            RingState::Section2D(r) => r.new_cycle(ctx),
        }
    }

    /// The ring's lift fraction for the gas network's flank areas.
    pub fn lift(&self) -> f64 {
        match self {
            RingState::Section2D(r) => r.lift(),
        }
    }

    /// The ring's axial state.
    pub fn axial(&self) -> &AxialModel {
        match self {
            RingState::Section2D(r) => r.axial(),
        }
    }

    /// Oil held in inlet beads, m³ per unit circumference, one value per bead.
    pub fn bead_volumes(&self) -> Box<dyn Iterator<Item = f64> + '_> {
        match self {
            RingState::Section2D(r) => Box::new(r.bead_volumes()),
        }
    }

    /// Oil in the films, m³ per unit circumference, one value per film.
    pub fn film_volumes(&self) -> Box<dyn Iterator<Item = f64> + '_> {
        match self {
            RingState::Section2D(r) => Box::new(r.film_volumes()),
        }
    }

    /// Friction work of the cycle and its asperity part, J.
    pub fn work(&self) -> [f64; 2] {
        match self {
            RingState::Section2D(r) => r.work(),
        }
    }

    /// Largest face wear rate (m/s) and worn face volume rate (m³/s).
    pub fn wear_rates(&self, bore: f64) -> (f64, f64) {
        match self {
            RingState::Section2D(r) => r.wear_rates(bore),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        ctx: &RunContext,
        s: &CrankStep,
        gas: RingGas,
        cycle: usize,
        liner: &mut LinerFilm,
        books: &mut OilBooks,
        liner_wear: &mut LinerWear,
        tally: &mut StepTally,
    ) -> Result<RingTrace, RingPackError> {
        match self {
            RingState::Section2D(r) => r.step(ctx, s, gas, cycle, liner, books, liner_wear, tally),
        }
    }
}

/// The state a run carries from step to step.
pub(super) struct PackRun<'a> {
    pub ctx: RunContext<'a>,
    /// The liner's oil film, m, per unit circumference of the bore.
    pub liner: LinerFilm,
    pub evaporation: LinerEvaporation,
    pub gas: RingPackGas,
    pub rings: Vec<RingState>,
    pub books: OilBooks,
    pub throw_off: ThrowOff,
    pub liner_wear: LinerWear,
    pub tally: StepTally,
    /// The bore's circumference π D, m: the liner record's volumes per unit circumference times this are
    /// the bore's.
    pub circumference: f64,
    /// Oil density of the books' volume-to-mass conversion, kg/m³.
    pub rho_ref: f64,
    /// Piston position at the end of the last step, m.
    pub z_old: f64,
}

impl PackRun<'_> {
    /// Each ring's lift, as the gas network takes it.
    pub fn lifts(&self) -> [f64; GAS_NETWORK_RINGS] {
        std::array::from_fn(|i| self.rings[i].lift())
    }

    /// Oil held by the pack, m³: liner record, inlet beads, ring films, top land and 2nd land inventories.
    pub fn inventory(&self) -> f64 {
        let held = self.rings.iter().flat_map(|r| r.bead_volumes()).sum::<f64>();
        let films = self.rings.iter().flat_map(|r| r.film_volumes()).sum::<f64>();
        (self.liner.volume(0.0, self.liner.length()) + held + films) * self.circumference
            + self.books.top_land
            + self.books.land2
    }

    /// The crank step ending at crank angle `phi` of cycle `cycle` (1-based).
    pub fn step(&mut self, phi: f64, cycle: usize) -> Result<PackTrace, RingPackError> {
        let ctx = &self.ctx;
        let model = ctx.model;
        let (dt, circ) = (ctx.dt, self.circumference);
        let z = model.crank.position(phi);
        let v = model.crank.velocity(phi);
        let accel = model.crank.acceleration(phi);
        let gaps = ctx.end_gaps(z);
        let gstep: RingPackStep = self
            .gas
            .step(dt, &ctx.gas_inputs(phi, self.lifts(), gaps))
            .map_err(|e| gas_error(phi, e))?;
        let p = gstep.pressures;
        let down = v > 0.0;
        // the liner the edges sweep in this step, centred on its end (`step_reach`)
        let (z_from, z_to) = step_reach(&model.crank, phi, model.step, down);
        let s = CrankStep {
            phi,
            z,
            v,
            accel,
            down,
            z_from,
            z_to,
        };
        let n_rings = self.rings.len();
        let mut rt = vec![RingTrace::default(); n_rings];
        // Rings in the order they pass a liner point: the lowest first on the downstroke.
        for step_r in 0..n_rings {
            let i = if down { n_rings - 1 - step_r } else { step_r };
            rt[i] = self.rings[i].step(
                ctx,
                &s,
                RingGas::of(&p, i),
                cycle,
                &mut self.liner,
                &mut self.books,
                &mut self.liner_wear,
                &mut self.tally,
            )?;
        }
        self.liner_wear.advance(dt);
        // Oil consumption: evaporation from the liner above the crown (exposed to the combustion gas).
        let rho_top = self.rho_ref;
        let s_top_tdc = model.rings[0].position;
        self.evaporation.expose(self.liner.dz(), s_top_tdc, z, dt);
        if z < self.z_old {
            self.books.evaporated += self.evaporation.evaporate(&mut self.liner, z, self.z_old) * circ;
        }
        // Throw-off of the oil the top ring pushed onto the top land (2.23).
        let thrown = self.throw_off.step(
            self.books.top_land * rho_top - self.throw_off.accumulated(),
            accel,
            rho_top,
            dt,
        );
        self.books.top_land = self.throw_off.accumulated() / rho_top;
        self.books.thrown += thrown / rho_top;
        // Blow-up through the top-ring gap while the 2nd land is above the cylinder (2.24), of the oil
        // standing on the 2nd land.
        let blow = BlowUp {
            factor: model.blow_up_factor,
            gap_area: gaps[0] * model.gas_geometry.end_gap_height[0],
            face_width: model.rings[0].height,
        };
        let mu_top = model.lubricant.mu(ctx.ring_liner_temperature(0, z), 0.0);
        let up = (blow.rate(rho_top, mu_top, p[LAND_2], p[0]) * dt / rho_top).min(self.books.land2);
        self.books.land2 -= up;
        self.books.blown_up += up;
        // What stays on a piston land rides with the piston and is laid back on the liner by the top
        // ring's trailing edge (its top land's top edge on the downstroke, its bottom edge on the upstroke):
        // the top land's oil on the downstroke, the 2nd land's on the upstroke (the return path that lets
        // the pack reach a periodic oil state).
        let top_ring = &model.rings[0];
        let edges = |z: f64| {
            let land = &top_ring.lands[0];
            let top = z + top_ring.position + land.offset;
            (top, top + land.profile.length())
        };
        let (t_old, b_old) = edges(z_from);
        let (t_new, b_new) = edges(z_to);
        if down {
            let m = self.throw_off.take_all() / rho_top;
            self.liner.add(t_old, t_new, m / circ);
            self.books.top_land = 0.0;
        } else {
            self.liner.add(b_new, b_old, self.books.land2 / circ);
            self.books.land2 = 0.0;
        }
        self.z_old = z;
        Ok(PackTrace {
            crank_angle_deg: phi.to_degrees(),
            piston_speed: v,
            p_cylinder: p[0],
            p_lands: vec![p[TOP_LAND], p[LAND_2], p[LAND_3]],
            blow_by: gstep.blow_by,
            blow_back: gstep.blow_back,
            rings: rt,
        })
    }
}
