//! The liner under the pack: the acceleration of its oil film's slow drift between cycles, the worn
//! liner's line under a land, the liner a step's edges sweep, and the liner wear record.
use super::{RingPackError, RingPackModel};
use crate::physics::kinematics::SliderCrank;
use crate::physics::liner_film::LinerFilm;
use crate::physics::wear::{LinerProfile, LinerWear};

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
pub(super) struct LinerExtrapolation {
    samples: Vec<Vec<f64>>,
}

impl LinerExtrapolation {
    /// Record the film at the end of a cycle (every cycle, so the three samples are consecutive) and, if
    /// `allow`, move it to the estimated limit; returns whether it was moved.
    pub(super) fn after_cycle(&mut self, liner: &mut LinerFilm, allow: bool) -> bool {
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

/// Slope (dimensionless, + = the worn depth grows downward) of the worn liner under a land whose top edge is
/// at liner position `top` (m) and which is `len` long: the least-squares line through the wear depth at
/// eight points across the land.
///
/// The film solver's gap is offset + profile(x) − tilt (x − len/2), so a worn liner enters as its depth's
/// line across the land: the mean goes into the offset the load balance finds, the slope s into the tilt
/// (tilt − s). Curvature of the wear under one land (a ridge narrower than the face) is left out.
pub(super) fn worn_slope(worn: Option<&LinerProfile>, top: f64, len: f64) -> f64 {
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
pub(super) fn step_reach(crank: &SliderCrank, phi: f64, step: f64, down: bool) -> (f64, f64) {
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

pub(super) fn new_liner_wear(model: &RingPackModel, length: f64) -> Result<LinerWear, RingPackError> {
    let bins = 400;
    LinerWear::new(model.liner_wear, 0.0, length / bins as f64, bins).map_err(|e| RingPackError::Model(e.to_string()))
}
