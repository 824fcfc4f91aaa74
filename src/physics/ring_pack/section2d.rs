//! The 2D ring ([`super::RingStructure::Section2D`]) over a run: its lands' films at its one station
//! (the whole circumference), its axial state in the groove and its twist, stepped with the film inside
//! the twist balance.
use super::liner::worn_slope;
use super::oil::{scrape_sink, take_supply, InletBead, OilBooks};
use super::step::{CrankStep, RingGas, RunContext, StepTally};
use super::{AxialModel, Land, RingPackError, RingTrace, TwistModel, GROOVE_OIL_FILM};
use crate::physics::liner_film::LinerFilm;
use crate::physics::reynolds::{FilmOutputs, Supply};
use crate::physics::ring_cycle::{RingConditions, RingFilm};
use crate::physics::ring_dynamics::{AxialForces, TwistLoads, TwistSearch};
use crate::physics::wear::{LinerWear, RingWear};

/// Conditions before a land's first step.
const NO_CONDITIONS: RingConditions = RingConditions {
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

/// A 2D ring over a run.
#[derive(Debug, Clone)]
pub(super) struct Section2DRing {
    /// Index of the ring in the pack (0 = top).
    index: usize,
    /// Whether it is the pack's lowest ring (its lowest land meets the crankcase splash).
    lowest: bool,
    /// Arc of the circumference its one station stands for (π D), m: film quantities per unit
    /// circumference times this are the ring's.
    arc: f64,
    /// Each land's film, top land first.
    films: Vec<RingFilm>,
    /// The films at the start of a step, restored before each further trial of the twist search.
    film_start: Vec<RingFilm>,
    /// The last trial's films: the Newton start of the next trial.
    film_trial: Vec<RingFilm>,
    /// Oil an outer inflow edge was offered but its gap did not take, m³ per unit circumference, per land
    /// [top edge, bottom edge]: the meniscus ahead of the edge (`InletBead`).
    beads: Vec<[InletBead; 2]>,
    /// Each land's conditions of the step.
    conds: Vec<RingConditions>,
    /// Each land's accepted film outputs of the step, with their conditions.
    solved: Vec<(FilmOutputs, RingConditions)>,
    /// Axial state in the groove.
    axial: AxialModel,
    /// Lift fraction of the last step (the gas network's flank areas).
    lift: f64,
    /// Twist of the last step, rad.
    tilt: f64,
    /// Slope of the twist residual from the last solve: the first step of the next search.
    twist_slope: f64,
    /// Archard wear of each land over the current cycle.
    wear: Vec<RingWear>,
    /// Friction work and its asperity part over the current cycle, J.
    work: [f64; 2],
    /// Asperity pressure per face cell (scratch).
    contact_p: Vec<f64>,
    /// The films were taken from a saved state (no start settling).
    films_resumed: bool,
}

impl Section2DRing {
    /// Ring `index` of the pack with its films at their start (not yet settled: [`Self::start`]).
    pub(super) fn new(ctx: &RunContext, index: usize, arc: f64) -> Self {
        let model = ctx.model;
        let ring = &model.rings[index];
        let films: Vec<RingFilm> = ring
            .lands
            .iter()
            .map(|l| {
                RingFilm::new(
                    l.profile.clone(),
                    l.load_share * ring.elastic,
                    4.0 * model.sigma.max(0.5e-6),
                )
            })
            .collect();
        let n = films.len();
        Section2DRing {
            index,
            lowest: index + 1 == model.rings.len(),
            arc,
            film_start: films.clone(),
            film_trial: films.clone(),
            films,
            beads: vec![[InletBead::default(); 2]; n],
            conds: vec![NO_CONDITIONS; n],
            solved: vec![(FilmOutputs::default(), NO_CONDITIONS); n],
            axial: ring.axial.clone(),
            lift: 0.0,
            tilt: 0.0,
            twist_slope: 1.0,
            wear: Vec::new(),
            work: [0.0; 2],
            contact_p: Vec::new(),
            films_resumed: false,
        }
    }

    /// Continue from a saved axial state and lift: the ring keeps its model (rigid or in its groove),
    /// started from the state it had.
    pub(super) fn resume(&mut self, axial: &AxialModel, lift: f64, beads: &[[f64; 2]]) {
        if std::mem::discriminant(&self.axial) == std::mem::discriminant(axial) {
            self.axial.clone_from(axial);
        }
        self.lift = lift;
        if beads.len() == self.beads.len() {
            for (b, v) in self.beads.iter_mut().zip(beads) {
                b[0] = InletBead::holding(v[0]);
                b[1] = InletBead::holding(v[1]);
            }
        }
    }

    fn lands(&self, ctx: &RunContext<'_>) -> usize {
        ctx.model.rings[self.index].lands.len()
    }

    /// Liner positions of land `l`'s top and bottom edges at piston position `z`.
    fn edges(ctx: &RunContext, index: usize, l: usize, z: f64) -> (f64, f64) {
        let ring = &ctx.model.rings[index];
        let land: &Land = &ring.lands[l];
        let top = z + ring.position + land.offset;
        (top, top + land.profile.length())
    }

    /// Gas above, below and behind land `l`: the ring's lands see the relief (at the groove pressure)
    /// between them.
    fn land_gas(gas: RingGas, l: usize, n: usize) -> (f64, f64, f64) {
        let first = l == 0;
        let last = l + 1 == n;
        (
            if first { gas.above } else { gas.behind },
            if last { gas.below } else { gas.behind },
            gas.behind,
        )
    }

    /// Settle the films at the start of the run (crank angle `phi0`, piston at `z`), with the gas `gas`.
    pub(super) fn start(&mut self, ctx: &RunContext, phi0: f64, z: f64, gas: RingGas) -> Result<(), RingPackError> {
        let model = ctx.model;
        let n = self.films.len();
        if self.films_resumed {
            return Ok(());
        }
        for (l, film) in self.films.iter_mut().enumerate() {
            let (pa, pb, pbh) = Self::land_gas(gas, l, n);
            let c = RingConditions {
                liner_speed: -model.crank.velocity(phi0),
                p_above: pa,
                p_below: pb,
                p_behind: pbh,
                mu: model.lubricant.mu(ctx.ring_liner_temperature(self.index, z), 0.0) * model.film_viscosity_factor,
                supply_top: Supply::Film(model.initial_liner_film),
                supply_bottom: if self.lowest && l + 1 == n {
                    model.oil_ring_supply
                } else {
                    Supply::Film(model.initial_liner_film)
                },
                tilt: 0.0,
                extra_load: 0.0,
            };
            film.start(&c, ctx.dt, model.sigma, ctx.flow, ctx.contact, &model.params)
                .map_err(|e| RingPackError::Film {
                    ring: model.rings[self.index].name.clone(),
                    crank_angle_deg: phi0.to_degrees(),
                    cycle: 0,
                    source: e,
                })?;
        }
        Ok(())
    }

    /// Start a cycle: fresh wear records and work sums.
    pub(super) fn new_cycle(&mut self, ctx: &RunContext) -> Result<(), RingPackError> {
        let ring = &ctx.model.rings[self.index];
        self.work = [0.0; 2];
        self.wear = ring
            .lands
            .iter()
            .map(|l| {
                RingWear::new(
                    ring.wear,
                    l.profile.cells(),
                    l.profile.length() / l.profile.cells() as f64,
                )
            })
            .collect::<Result<_, _>>()
            .map_err(|e| RingPackError::Model(e.to_string()))?;
        Ok(())
    }

    /// One crank step of the ring: its lands take their supply off the liner, the films are solved at the
    /// twist that balances the section (thesis 2.30) with the axial step (2.25, 2.29) inside, the lands lay
    /// their outflow behind, the oil books, the wear and the ring's trace are updated.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step(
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
        let model = ctx.model;
        let (i, arc, dt, down, v) = (self.index, self.arc, ctx.dt, s.down, s.v);
        let ring = &model.rings[i];
        let n = self.lands(ctx);
        let mut rt = RingTrace {
            h_min: f64::INFINITY,
            ..RingTrace::default()
        };
        let pass = |k: usize| if down { n - 1 - k } else { k };
        let mu = model.lubricant.mu(ctx.ring_liner_temperature(i, s.z), 0.0) * model.film_viscosity_factor;
        // Inflow edge reads (and takes) the liner film it sweeps (`take_supply`, over `step_reach`); the
        // lowest land's downstroke inflow is the crankcase supply. (A land's outflow is laid on the liner
        // after the ring is solved: it is where the ring has just been, away from any land's inflow edge
        // within one step.)
        let u_dt = v.abs() * dt;
        for k in 0..n {
            let l = pass(k);
            let (pa, pb, pbh) = Self::land_gas(gas, l, n);
            let (top_from, bot_from) = Self::edges(ctx, i, l, s.z_from);
            let (top_to, bot_to) = Self::edges(ctx, i, l, s.z_to);
            let (top, bot) = Self::edges(ctx, i, l, s.z);
            // The bead of the edge that has turned into the outflow edge stayed behind at the reversal: it
            // goes where the edge scraped it to.
            let (e_in, e_out) = if down { (1, 0) } else { (0, 1) };
            let left = self.beads[l][e_out].take();
            books.scrape(scrape_sink(i, !down, l == 0, l + 1 == n), left * arc);
            let bead = &mut self.beads[l][e_in];
            let (supply_top, supply_bottom) = if down {
                let supply = if self.lowest && l + 1 == n {
                    // Below the oil ring the liner is wetted by the crankcase splash: what the ring laid
                    // there on the upstroke runs back to the sump ahead of it (without this it stayed on
                    // the liner, a film growing every cycle that no ring reads).
                    books.drained += liner.take(bot_from, bot_to) * arc;
                    model.oil_ring_supply
                } else {
                    take_supply(liner, bot_from, bot_to, u_dt, bead)
                };
                (Supply::Film(0.0), supply)
            } else {
                (take_supply(liner, top_to, top_from, u_dt, bead), Supply::Film(0.0))
            };
            self.conds[l] = RingConditions {
                liner_speed: -v,
                p_above: pa,
                p_below: pb,
                p_behind: pbh,
                mu,
                supply_top,
                supply_bottom,
                // the ring's twist is added below; rotation about the ring's centre: the land's constant
                // part goes into its offset
                tilt: -worn_slope(model.worn_liner.as_ref(), top, bot - top),
                extra_load: 0.0,
            };
        }
        // The ring at a trial twist: its lands' films, then its axial step with their friction, then the
        // twist the loads give (thesis 2.30). The twist is solved with the film, inside the step (the film's
        // moment changes far faster with the twist than the section's, so a twist lagged by a step would
        // flip between the flank and the film every step).
        let (pa, pb, pbh) = (gas.above, gas.below, gas.behind);
        let twisting = ring.twist != TwistModel::Off;
        if twisting {
            for l in 0..n {
                self.film_start[l].clone_from(&self.films[l]);
            }
        }
        let axial_start = self.axial.clone();
        // the axial forces but the friction are the same for every trial
        let mut forces = AxialForces {
            p_above: pa,
            p_below: pb,
            p_behind: pbh,
            piston_acceleration: s.accel,
            friction: 0.0,
            gravity: model.gravity,
            mu_oil: model.lubricant.mu(ring.groove_temperature, 0.0),
            oil_film: GROOVE_OIL_FILM,
            extra: 0.0,
        };
        let bound = ring.geometry.max_twist();
        let mut search = TwistSearch::new(self.twist_slope, bound);
        let mut xi = match ring.twist {
            TwistModel::Off => 0.0,
            // (the last step's: extrapolating it jumps off the flat flank-held twist)
            TwistModel::Static => self.tilt,
        };
        // whether the last trial's film was solved, and whether `film_trial` holds a solved trial
        let (mut last_ok, mut have_guess) = (false, false);
        let new_lift = loop {
            // a further trial: from the step's start again, its Newton started from a solved trial's film
            let retrial = twisting && search.evaluations() > 0;
            if retrial {
                for l in 0..n {
                    if last_ok {
                        std::mem::swap(&mut self.film_trial[l], &mut self.films[l]);
                    }
                    self.films[l].clone_from(&self.film_start[l]);
                }
                have_guess |= last_ok;
                self.axial.clone_from(&axial_start);
            }
            let mut friction = 0.0;
            let (mut w, mut m) = (0.0, 0.0);
            let mut failure = None;
            for k in 0..n {
                let l = pass(k);
                let c = RingConditions {
                    tilt: self.conds[l].tilt + xi,
                    ..self.conds[l]
                };
                let (sigma, bf, params) = (model.sigma, model.boundary_friction, &model.params);
                let solved_film = if retrial && have_guess {
                    self.films[l].step_near(&c, dt, sigma, bf, ctx.flow, ctx.contact, params, &self.film_trial[l])
                } else {
                    self.films[l].step(&c, Some(dt), sigma, bf, ctx.flow, ctx.contact, params)
                };
                let (o, it) = match solved_film {
                    Ok(r) => r,
                    Err(e) => {
                        failure = Some(e);
                        break;
                    }
                };
                tally.iterations += it;
                rt.iterations += it;
                friction += o.friction * arc;
                // face load and its moment about the ring's top edge over the ring's lands: film and
                // asperity loads each at their own centre
                let off = ring.lands[l].offset;
                let moment = |load: f64, centre: f64| if load != 0.0 { load * (off + centre) } else { 0.0 };
                w += o.load_hydro + o.load_asperity;
                m += moment(o.load_hydro, o.load_centre) + moment(o.load_asperity, o.asperity_centre);
                self.solved[l] = (o, c);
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
                            crank_angle_deg: s.phi.to_degrees(),
                            cycle,
                            source: e,
                        })
                    }
                }
            }
            // Axial dynamics: friction on the ring, positive upward, is -friction (+x = downward).
            forces.friction = -friction;
            let (new_lift, reaction) = self.axial.step(&forces, dt);
            if ring.twist == TwistModel::Off {
                break new_lift;
            }
            let balance = ring.geometry.twist(&TwistLoads {
                p_above: pa - pb,
                p_below: 0.0,
                p_behind: pbh - pb,
                face_load: w * arc,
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
        self.twist_slope = search.slope();
        tally.twist_evaluations += search.evaluations().max(1);
        tally.twist_unbalanced += usize::from(twisting && !search.balanced());
        self.lift = new_lift;
        self.tilt = xi;
        // The accepted films: outflow on the liner, oil books, wear, the ring's trace.
        for k in 0..n {
            let l = pass(k);
            let (o, c) = self.solved[l];
            let (top_from, bot_from) = Self::edges(ctx, i, l, s.z_from);
            let (top_to, bot_to) = Self::edges(ctx, i, l, s.z_to);
            // Outflow edge lays what left the gap this step on the liner it uncovers (by volume: the film
            // is outflow dt / swept length; a sliver at a reversal is merged by the liner record).
            let (out, a, b) = if down {
                (-o.flux_left, top_from, top_to)
            } else {
                (o.flux_right, bot_to, bot_from)
            };
            liner.add(a, b, out.max(0.0) * dt);
            // Gas pressure can push oil into the gap at the trailing edge: it comes from the oil standing
            // on the piston land behind the ring.
            books.drawn += (-out).max(0.0) * arc * dt;
            // Oil bookkeeping (m³ per whole bore): what an edge land scrapes goes to the land of the piston
            // on that side; what an inner edge scrapes goes to the relief and drains.
            let scraped = o.scraped * arc * dt;
            let outer_inflow = if down { l + 1 == n } else { l == 0 };
            if self.lowest && l + 1 == n && down {
                // from the crankcase splash; a negative flux is oil pushed back down to the sump. The
                // splash the gap does not take never entered the pack: it is not scraped oil (booking it
                // as drained had the pack lose ~3e-4 of its inflow per cycle in the books).
                let q = -o.flux_right * arc * dt;
                books.inflow += q.max(0.0);
                books.drained += (-q).max(0.0);
            } else if outer_inflow {
                // what the gap did not take stays ahead of the edge (offered again next step)
                self.beads[l][usize::from(down)].settle(o.scraped * dt);
            } else {
                // an inner edge's scrapings run into the relief between the lands and drain
                books.drained += scraped;
            }
            // Wear: asperity pressure per face cell at the solved gap.
            let land = &ring.lands[l];
            let prof = land.profile.at_cells();
            let dx = land.profile.length() / prof.len() as f64;
            let xc = 0.5 * land.profile.length();
            let off = self.films[l].solver().offset();
            self.contact_p.clear();
            self.contact_p.extend(
                prof.iter()
                    .enumerate()
                    .map(|(j, &h)| ctx.contact.pressure(off + h - c.tilt * ((j as f64 + 0.5) * dx - xc))),
            );
            self.wear[l].deposit(v.abs() * dt, &self.contact_p, model.boundary_friction, dt);
            liner_wear.deposit(top_from, top_to, dx, &self.contact_p, model.boundary_friction);
            rt.h_min = rt.h_min.min(o.h_min);
            rt.friction += o.friction * arc;
            rt.power += o.power * arc;
            rt.load_hydro += o.load_hydro * arc;
            rt.load_asperity += o.load_asperity * arc;
            self.work[0] += o.power * arc * dt;
            self.work[1] += o.friction_asperity * (-v) * arc * dt;
        }
        rt.lift = self.lift;
        rt.twist = self.tilt;
        rt.p_above = pa;
        rt.p_below = pb;
        rt.p_behind = pbh;
        Ok(rt)
    }

    pub(super) fn lift(&self) -> f64 {
        self.lift
    }

    pub(super) fn axial(&self) -> &AxialModel {
        &self.axial
    }

    /// Oil the ring's inlet beads hold, m³ per unit circumference, land by land [top edge, bottom edge].
    pub(super) fn bead_volumes(&self) -> impl Iterator<Item = f64> + '_ {
        self.beads.iter().flatten().map(|b| b.volume)
    }

    /// Start from saved land films of the same cells (skips the start settling).
    pub(super) fn resume_films(&mut self, films: &[RingFilm]) {
        if films.len() == self.films.len()
            && films
                .iter()
                .zip(&self.films)
                .all(|(a, b)| a.solver().cells() == b.solver().cells())
        {
            self.films = films.to_vec();
            self.films_resumed = true;
        }
    }

    /// The land films.
    pub(super) fn films(&self) -> &[RingFilm] {
        &self.films
    }

    /// Each land's inlet beads [top edge, bottom edge], m³ per unit circumference (the run's end state).
    pub(super) fn beads(&self) -> Vec<[f64; 2]> {
        self.beads.iter().map(|b| [b[0].volume, b[1].volume]).collect()
    }

    /// Oil in the ring's films, m³ per unit circumference, land by land.
    pub(super) fn film_volumes(&self) -> impl Iterator<Item = f64> + '_ {
        self.films.iter().map(|f| f.solver().bdf2_content())
    }

    /// Friction work of the cycle and its asperity part, J.
    pub(super) fn work(&self) -> [f64; 2] {
        self.work
    }

    /// Largest face wear rate (m/s) and worn face volume rate (m³/s) over the ring's lands: the depth after
    /// 1 s of running.
    pub(super) fn wear_rates(&self, bore: f64) -> (f64, f64) {
        let rate = self.wear.iter().flat_map(|w| w.depth(1.0)).fold(0.0, f64::max);
        let volume: f64 = self.wear.iter().map(|w| w.volume(1.0, bore)).sum();
        (rate, volume)
    }
}
