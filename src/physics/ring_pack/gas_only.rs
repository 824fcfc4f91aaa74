//! The pack's gas network alone, every ring seated on its lower flank and no film: the fast model of the
//! gas channels (2nd-land pressure, blow-by) that `topo calibrate` evaluates many times. It is the pack's own
//! network with the pack's own inputs ([`RunContext::gas_inputs`]: end gaps from the thermal law at the
//! piston position, the land and groove gas temperatures), so with rigid rings (`ring_lift = false`, as the
//! rings of a twin-dev baseline) it gives the full pack's gas traces up to the film's effect on the gas,
//! which is none: the seated rings' flank areas do not depend on the film.
use super::step::{RunContext, GAS_NETWORK_RINGS};
use super::{RingPackError, RingPackModel};
use crate::physics::contact::NoContact;
use crate::physics::cylinder::CylinderPressure;
use crate::physics::flow_factors::Smooth;
use crate::physics::gas::ring_pack::{LAND_2, TOP_LAND};
use crate::physics::gas::RingPackGas;
use std::f64::consts::PI;

/// Crank angle the gas run starts at: the middle of the intake stroke (as the pack's run), rad.
const PHI0: f64 = -1.5 * PI;

/// The last cycle of a gas-only run.
#[derive(Debug, Clone)]
pub struct GasCycle {
    /// Crank angle of each step's end, rad, on (−2π + step, 2π] after the start at −1.5π (unwrapped: the
    /// cycle runs from −1.5π to 2.5π; [`GasCycle::second_land_at`] wraps).
    pub crank_angle: Vec<f64>,
    /// 2nd-land pressure at each step's end, Pa abs.
    pub second_land: Vec<f64>,
    /// Top-land pressure at each step's end, Pa abs.
    pub top_land: Vec<f64>,
    /// Cycle-mean blow-by (net mass flow into the crankcase), kg/s.
    pub blow_by: f64,
    /// Cycles run.
    pub cycles: usize,
    /// The last cycle's periodicity defect: the largest relative change over the cycle of any chamber's
    /// pressure (end against start of the cycle) and of the cycle-mean blow-by against the cycle before.
    pub change: f64,
    /// The network at the end of the last cycle (a warm start for a nearby model, see [`run_gas_only`]).
    pub end: RingPackGas,
}

impl GasCycle {
    /// The 2nd-land pressure at crank angle `phi` (rad, any period: wrapped onto the cycle), Pa: linear
    /// between the step ends (the trace is periodic).
    pub fn second_land_at(&self, phi: f64) -> f64 {
        periodic_linear(&self.crank_angle, &self.second_land, phi)
    }
}

/// Linear interpolation of a periodic sampled function on uniform `x` (rad, one full 4π cycle, e.g. a
/// run's step ends) at `phi` (any period: wrapped onto the cycle).
pub fn periodic_linear(x: &[f64], y: &[f64], phi: f64) -> f64 {
    let n = x.len();
    let h = (x[n - 1] - x[0]) / (n - 1) as f64;
    let u = (phi - x[0]).rem_euclid(4.0 * PI) / h;
    let i = u.floor() as usize % n;
    let f = u - u.floor();
    let j = (i + 1) % n;
    y[i] * (1.0 - f) + y[j] * f
}

/// Run the gas network of `model` driven by `cylinder` for at most `max_cycles` cycles at the model's crank
/// step, until a cycle ends where it started: every chamber's pressure within `tolerance` (relative) of its
/// value at the cycle's start and the cycle-mean blow-by within `tolerance` of the cycle before (with a
/// `start` state, the first cycle's blow-by is not compared). Every ring stays on its lower flank. `start`,
/// a network at the cycle's start crank angle (e.g. [`GasCycle::end`] of a run with nearby parameters), is
/// taken over instead of the crankcase-filled default (the model's geometry and inputs still apply).
///
/// # Errors
/// [`RingPackError::Model`] for a step outside (0, 0.05] rad or a pack other than the gas network's three
/// rings; [`RingPackError::Gas`] when the network fails at a crank angle.
pub fn run_gas_only(
    model: &RingPackModel,
    cylinder: &dyn CylinderPressure,
    start: Option<&RingPackGas>,
    max_cycles: usize,
    tolerance: f64,
) -> Result<GasCycle, RingPackError> {
    if model.rings.len() != GAS_NETWORK_RINGS {
        return Err(RingPackError::Model(format!(
            "{} rings: the gas network has {GAS_NETWORK_RINGS}",
            model.rings.len()
        )));
    }
    if !(model.step > 0.0 && model.step <= 0.05) {
        return Err(RingPackError::Model(format!(
            "crank step {} rad outside (0, 0.05]",
            model.step
        )));
    }
    let ctx = RunContext {
        model,
        cylinder,
        flow: &Smooth,
        contact: &NoContact,
        dt: model.step / model.crank.omega,
    };
    let steps = (4.0 * PI / model.step).round() as usize;
    let h = 4.0 * PI / steps as f64;
    let mut gas = ctx.start_gas(PHI0)?;
    if let Some(s) = start {
        gas.take_state(s);
    }
    let seated = [0.0; GAS_NETWORK_RINGS];
    let mut out = GasCycle {
        crank_angle: (1..=steps).map(|k| PHI0 + k as f64 * h).collect(),
        second_land: vec![0.0; steps],
        top_land: vec![0.0; steps],
        blow_by: 0.0,
        cycles: 0,
        change: f64::INFINITY,
        end: gas.clone(),
    };
    let mut last_blow_by = f64::NAN;
    for cycle in 1..=max_cycles.max(1) {
        let p_start = gas.pressures();
        let mut sum = 0.0;
        for k in 0..steps {
            let phi = out.crank_angle[k];
            let z = model.crank.position(phi);
            let step = gas
                .step(ctx.dt, &ctx.gas_inputs(phi, seated, ctx.end_gaps(z)))
                .map_err(|e| super::step::gas_error(phi, e))?;
            out.second_land[k] = step.pressures[LAND_2];
            out.top_land[k] = step.pressures[TOP_LAND];
            sum += step.blow_by;
        }
        let blow_by = sum / steps as f64;
        let p_end = gas.pressures();
        let state_change = p_start
            .iter()
            .zip(&p_end)
            .map(|(a, b)| ((b - a) / b).abs())
            .fold(0.0, f64::max);
        let blow_by_change = if cycle == 1 && start.is_some() {
            0.0
        } else {
            ((blow_by - last_blow_by) / blow_by).abs()
        };
        out.change = if blow_by_change.is_nan() {
            f64::INFINITY
        } else {
            state_change.max(blow_by_change)
        };
        last_blow_by = blow_by;
        out.blow_by = blow_by;
        out.cycles = cycle;
        if out.change < tolerance {
            break;
        }
    }
    out.end = gas;
    Ok(out)
}
