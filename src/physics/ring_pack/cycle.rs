//! The cycle loop of a run: the pack set up from the model (or a saved state), cycles of crank steps until
//! the cycle figures are periodic or `max_cycles`, the liner film's extrapolation between cycles, and the
//! last cycle's summary.
use super::liner::{new_liner_wear, LinerExtrapolation};
use super::oil::{LinerEvaporation, OilBooks};
use super::step::{PackRun, RingGas, RingState, RunContext, StepTally, GAS_NETWORK_RINGS};
use super::{PackState, PackTrace, RingPackError, RingPackResult, RingSummary, MAX_LANDS};
use crate::physics::gas::normal_litres_per_minute;
use crate::physics::liner_film::LinerFilm;
use crate::physics::oil_consumption::ThrowOff;
use std::f64::consts::PI;

/// Crank angle a run starts at: mid intake stroke (moving, low gas load), rad.
const PHI0: f64 = -1.5 * PI;

/// Run the pack of `ctx` until periodic (or `max_cycles`).
pub(super) fn run(ctx: RunContext<'_>) -> Result<RingPackResult, RingPackError> {
    let model = ctx.model;
    let n_rings = model.rings.len();
    if n_rings != GAS_NETWORK_RINGS {
        return Err(RingPackError::Model(format!(
            "{n_rings} rings: the gas network (physics::gas::ring_pack) has {GAS_NETWORK_RINGS} rings with their \
             lands and grooves; give {GAS_NETWORK_RINGS} [[ring]] tables in ringpack.toml"
        )));
    }
    if !(model.step > 0.0 && model.step <= 0.05) {
        return Err(RingPackError::Model(format!(
            "crank step {} rad outside (0, 0.05]",
            model.step
        )));
    }
    let n_lands: usize = model.rings.iter().map(|r| r.lands.len()).sum();
    if n_lands > MAX_LANDS || model.rings.iter().any(|r| r.lands.is_empty()) {
        return Err(RingPackError::Model(format!(
            "{n_lands} lands: each ring needs 1 to {} lands, {MAX_LANDS} in all",
            MAX_LANDS - 2
        )));
    }
    if let Some(st) = &model.start {
        if st.axial.len() != n_rings || st.lift.len() != n_rings {
            return Err(RingPackError::Model(format!(
                "the start state has {} rings, the model {n_rings}: continue a run of the same pack",
                st.axial.len()
            )));
        }
    }
    let circ = PI * model.bore;
    let omega = model.crank.omega;
    let steps = (4.0 * PI / model.step).round() as usize;
    let stroke = model.crank.stroke();
    let pack_depth = model.rings.iter().map(|r| r.position + r.height).fold(0.0, f64::max);
    let mut liner = LinerFilm::new(stroke + pack_depth + 1e-3, model.liner_cells, model.initial_liner_film);
    if let Some(st) = &model.start {
        // the exact record when the liner is the same (always in a case), else its cell means
        let (x, h, dz) = &st.liner_exact;
        if !liner.set_segments(x, h, *dz) {
            liner.set_cells(&st.liner_film);
        }
    }
    // One density converts the oil volumes of the books to mass (the top of the liner, where LOC happens).
    let rho_ref = model.lubricant.rho(model.liner_temperature.top, 0.0);
    let evaporation = LinerEvaporation::new(&liner, |s| model.evaporation.flux(ctx.liner_temperature(s)), rho_ref);
    let mut gas = ctx.start_gas(PHI0)?;
    let mut rings = (0..n_rings)
        .map(|i| RingState::new(&ctx, i))
        .collect::<Result<Vec<_>, _>>()?;
    let mut books = OilBooks::default();
    if let Some(st) = &model.start {
        gas.clone_from(&st.gas);
        for (i, ring) in rings.iter_mut().enumerate() {
            ring.resume(
                &st.axial[i],
                st.lift[i],
                st.beads.get(i).map_or(&[][..], |b| b.as_slice()),
            );
            // the land films too where the face cells are the same: a film started afresh holds other oil
            // than the settled one, and the pack's slow memory (the liner oil) takes ~20 cycles to forget it
            ring.resume_films(&st.films[i]);
        }
        (books.top_land, books.land2) = (st.top_land, st.land2);
    }
    // Settle the films at the start.
    {
        let z = model.crank.position(PHI0);
        let p = gas.pressures();
        for (i, ring) in rings.iter_mut().enumerate() {
            ring.start(&ctx, PHI0, z, RingGas::of(&p, i))?;
        }
    }
    let mut pack = PackRun {
        throw_off: ThrowOff::new(model.throw_off_factor, model.gas_geometry.land_clearance[0], model.bore),
        liner_wear: new_liner_wear(model, stroke + pack_depth)?,
        ctx,
        liner,
        evaporation,
        gas,
        rings,
        books,
        tally: StepTally::default(),
        circumference: circ,
        rho_ref,
        z_old: 0.0,
    };

    let mut prev_hmin: Vec<f64> = Vec::new();
    // The cycle figures of the cycles since the last liner-film jump (the periodic-state estimate).
    let mut clean_history: Vec<Vec<f64>> = Vec::new();
    let mut trace: Vec<PackTrace> = Vec::with_capacity(steps);
    let mut periodic = false;
    let mut periodic_change = f64::INFINITY;
    let mut cycles = 0;
    let mut inventory_start = 0.0;
    let mut extrapolation = LinerExtrapolation::default();
    let mut jumped = false;
    let mut jumps = 0usize;
    for cycle in 0..model.max_cycles.max(1) {
        cycles = cycle + 1;
        trace.clear();
        pack.books = OilBooks {
            top_land: pack.books.top_land,
            land2: pack.books.land2,
            ..Default::default()
        };
        for ring in &mut pack.rings {
            ring.new_cycle(&pack.ctx)?;
        }
        pack.liner_wear = new_liner_wear(model, stroke + pack_depth)?;
        inventory_start = pack.inventory();
        pack.tally = StepTally::default();
        pack.z_old = model.crank.position(PHI0);
        for k in 0..steps {
            let phi = PHI0 + (k + 1) as f64 * model.step;
            trace.push(pack.step(phi, cycles)?);
        }
        let whole = pack.liner.length();
        pack.books.evaporated += pack.evaporation.evaporate(&mut pack.liner, 0.0, whole) * circ;
        // Periodicity on the cycle figures the tables report: each ring's friction work and smallest
        // film, and the blow-by (a step-by-step film comparison never settles where rings flutter).
        let hm: Vec<f64> = (0..n_rings)
            .flat_map(|i| {
                [
                    pack.rings[i].work()[0],
                    trace.iter().map(|t| t.rings[i].h_min).fold(f64::INFINITY, f64::min),
                ]
            })
            .chain(std::iter::once(trace.iter().map(|t| t.blow_by).sum::<f64>()))
            .collect();
        clean_history.push(hm.clone());
        if prev_hmin.len() == hm.len() {
            // a ring's smallest film (odd figures before the blow-by) that moved by at most the floor is settled
            periodic_change = hm
                .iter()
                .zip(&prev_hmin)
                .enumerate()
                .map(|(k, (a, b))| {
                    let film = k % 2 == 1 && k < 2 * n_rings;
                    if film && (a - b).abs() <= model.periodic_film_floor {
                        0.0
                    } else {
                        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
                    }
                })
                .fold(0.0, f64::max);
            if periodic_change <= model.periodic_tolerance && !jumped {
                periodic = true;
                break;
            }
        }
        prev_hmin = hm;
        // A jump of the liner film makes the next cycle's change a step, not the drift: judge from the one
        // after. At most two jumps, and only while the drift is well above the tolerance: closer in, the drift
        // is no longer one clean mode and a jump would only restart the approach. A continuation (a run from
        // a settled state) does not jump: its start already holds the slow drift, and its few cycles are
        // the sequence the periodic-state estimate needs unbroken.
        jumped = model.film_extrapolation
            && model.start.is_none()
            && extrapolation.after_cycle(
                &mut pack.liner,
                cycle + 1 < model.max_cycles && jumps < 2 && !(periodic_change <= 4.0 * model.periodic_tolerance),
            );
        jumps += usize::from(jumped);
        if jumped {
            clean_history.clear();
        }
    }
    let period = 4.0 * PI / omega;
    let vd = 0.25 * PI * model.bore * model.bore * stroke;
    let t_sim = period;
    let rings: Vec<RingSummary> = pack
        .rings
        .iter()
        .enumerate()
        .map(|(i, ring)| {
            let [work, asperity_work] = ring.work();
            let (wear_rate, wear_volume_rate) = ring.wear_rates(model.bore);
            RingSummary {
                name: model.rings[i].name.clone(),
                h_min: trace.iter().map(|t| t.rings[i].h_min).fold(f64::INFINITY, f64::min),
                friction_work: work,
                mean_power: work / period,
                fmep: work / vd,
                asperity_share: if work > 0.0 { asperity_work / work } else { 0.0 },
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
    // How far the reported cycle is from the periodic state (its figures: per ring work and smallest film,
    // then the blow-by sum); the last cycle's own figures where no estimate exists.
    let (periodic_distance, friction_work_limit, blow_by_ratio) = if periodic {
        (0.0, work, 1.0)
    } else {
        let floors: Vec<f64> = (0..=2 * n_rings)
            .map(|k| {
                if k % 2 == 1 && k < 2 * n_rings {
                    model.periodic_film_floor
                } else {
                    0.0
                }
            })
            .collect();
        match (super::periodic::estimate(&clean_history, &floors), clean_history.last()) {
            (Some(e), Some(last)) => {
                let w: f64 = (0..n_rings).map(|i| e.limits[2 * i]).sum();
                let bb = e.limits[2 * n_rings] / last[2 * n_rings];
                (e.distance, w, if bb.is_finite() { bb } else { 1.0 })
            }
            _ => (f64::NAN, work, 1.0),
        }
    };
    let inventory_end = pack.inventory();
    let books = pack.books;
    let out_total = books.drained + books.evaporated + books.thrown + books.blown_up;
    let oil_balance = ((inventory_end - inventory_start) - (books.inflow + books.drawn - out_total)).abs()
        / (books.inflow + books.drawn + out_total).max(1e-300);
    let liner_depth = pack.liner_wear.profile(1.0);
    let liner = &pack.liner;
    Ok(RingPackResult {
        rings,
        cycles,
        periodic,
        periodic_change,
        periodic_distance,
        near_periodic: periodic || periodic_distance <= model.periodic_tolerance,
        friction_work_limit,
        blow_by_l_min_limit: normal_litres_per_minute(blow_by, &model.gas) * blow_by_ratio,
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
        liner_wear_volume_rate: pack.liner_wear.volume(1.0, model.bore),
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
            gas: pack.gas.clone(),
            axial: pack.rings.iter().map(|r| r.axial().clone()).collect(),
            lift: pack.rings.iter().map(|r| r.lift()).collect(),
            beads: pack.rings.iter().map(|r| r.beads()).collect(),
            liner_exact: {
                let (x, h) = liner.segments_exact();
                (x, h, liner.dz())
            },
            films: pack.rings.iter().map(|r| r.films().to_vec()).collect(),
            top_land: books.top_land,
            land2: books.land2,
            cycles_run: model.start.as_ref().map_or(0, |s| s.cycles_run) + cycles,
        },
        mean_iterations: pack.tally.iterations as f64 / (n_lands as f64 * steps as f64),
        mean_twist_evaluations: pack.tally.twist_evaluations as f64 / (n_rings as f64 * steps as f64),
        twist_unbalanced_steps: pack.tally.twist_unbalanced,
        trace,
    })
}
