//! The calibration's objectives as the thesis writes them (chapter 3.3): E1 the relative RMS blow-by misfit
//! over load points (3.2), E2 the 2nd-land pressure misfit as an RMS over the trace (3.4a) or the peak
//! difference (3.4b), and the friction trace's RMS. Each is divided by its channel's noise, so that every
//! objective is ≈ 1 when the model misses by the noise alone, and the optimiser minimises their sum of
//! squares: the residual vector of [`residuals`] has that sum.
use super::evaluate::{BenchCase, Simulated};

/// One of the calibration objectives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// E1 (thesis 3.2, ζ = 1): relative RMS of the blow-by over load points.
    Blowby,
    /// E2 (thesis 3.4a): RMS of the 2nd-land pressure over the trace.
    SecondLandRms,
    /// E2 (thesis 3.4b): difference of the 2nd-land peak pressures.
    SecondLandPeak,
    /// RMS of the friction trace.
    Friction,
}

impl Objective {
    /// Every objective, in the tables' order.
    pub const ALL: [Objective; 4] = [
        Objective::Blowby,
        Objective::SecondLandRms,
        Objective::SecondLandPeak,
        Objective::Friction,
    ];

    /// The name on the command line and in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Blowby => "e1_blowby",
            Objective::SecondLandRms => "e2_p2ndland_rms",
            Objective::SecondLandPeak => "e2_p2ndland_peak",
            Objective::Friction => "friction_rms",
        }
    }

    /// Parse a name (also the short `e1`, `e2a`, `e2b`, `friction`).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim() {
            "e1" | "e1_blowby" | "blowby" => Some(Objective::Blowby),
            "e2a" | "e2_p2ndland_rms" | "p2ndland" => Some(Objective::SecondLandRms),
            "e2b" | "e2_p2ndland_peak" => Some(Objective::SecondLandPeak),
            "friction" | "friction_rms" => Some(Objective::Friction),
            _ => None,
        }
    }

    /// The unit of the objective's per-load-point value in the tables.
    pub fn unit(self) -> &'static str {
        match self {
            Objective::Blowby => "1",
            Objective::SecondLandRms | Objective::SecondLandPeak => "bar",
            Objective::Friction => "N",
        }
    }

    /// Whether the objective needs the film (friction) rather than the gas network alone.
    pub fn needs_film(self) -> bool {
        matches!(self, Objective::Friction)
    }
}

/// The noise σ of each channel the objectives divide by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Blow-by, relative.
    pub blowby_rel: f64,
    /// 2nd-land pressure, Pa.
    pub second_land: f64,
    /// Friction force, N.
    pub friction: f64,
}

/// One objective's misfit at one load point, in the objective's unit (`Objective::unit`): blow-by the relative
/// error (sim/meas − 1), the traces the RMS (or peak difference, sim − meas) in bar or N; `None` when the load
/// point has no measurement for it.
pub fn misfit(objective: Objective, case: &BenchCase, sim: &Simulated) -> Option<f64> {
    match objective {
        Objective::Blowby => case.blowby.map(|b| sim.blowby / b - 1.0),
        Objective::SecondLandRms => case
            .second_land
            .as_ref()
            .map(|t| rms(&sim.second_land, &t.values) / 1e5),
        Objective::SecondLandPeak => case
            .second_land
            .as_ref()
            .map(|t| (peak(&sim.second_land) - peak(&t.values)) / 1e5),
        Objective::Friction => case.friction.as_ref().map(|t| rms(&sim.friction, &t.values)),
    }
}

/// The objective over all load points, in its unit: E1 the RMS of the relative errors (thesis 3.2), E2 and
/// friction the RMS over every sample of every load point (3.4a) or of the peak differences (3.4b).
pub fn overall(objective: Objective, cases: &[BenchCase], sims: &[Simulated]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (c, s) in cases.iter().zip(sims) {
        match sample_residuals(objective, c, s) {
            Some(r) => {
                n += r.len();
                sum += r.map(|v| v * v).sum::<f64>();
            }
            None => {
                if let Some(m) = misfit(objective, c, s) {
                    sum += m * m;
                    n += 1;
                }
            }
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Sample by sample, simulated − measured in the objective's unit, for the objectives that compare whole
/// traces (E2 3.4a and friction); `None` for the others or when the load point has no such trace.
fn sample_residuals<'a>(
    objective: Objective,
    case: &'a BenchCase,
    sim: &'a Simulated,
) -> Option<impl ExactSizeIterator<Item = f64> + 'a> {
    // the trace's SI unit per objective unit (Pa per bar, N per N)
    let (simulated, measured, unit) = match objective {
        Objective::SecondLandRms => (&sim.second_land, case.second_land.as_ref()?, 1e5),
        Objective::Friction => (&sim.friction, case.friction.as_ref()?, 1.0),
        Objective::Blowby | Objective::SecondLandPeak => return None,
    };
    Some(simulated.iter().zip(&measured.values).map(move |(a, b)| (a - b) / unit))
}

/// The objective's noise level in its unit.
pub fn noise_level(objective: Objective, noise: &Noise) -> f64 {
    match objective {
        Objective::Blowby => noise.blowby_rel,
        Objective::SecondLandRms | Objective::SecondLandPeak => noise.second_land / 1e5,
        Objective::Friction => noise.friction,
    }
}

/// The weighted residuals of all chosen objectives: each objective's residuals divided by its noise and by
/// √(its number of residuals), so that their sum of squares is Σ (E_c / σ_c)². Also returns, per residual,
/// the index of its objective in `objectives` (the uncertainty's per-channel variance).
pub fn residuals(
    objectives: &[Objective],
    cases: &[BenchCase],
    sims: &[Simulated],
    noise: &Noise,
) -> (Vec<f64>, Vec<usize>) {
    let (mut r, mut owner) = (Vec::new(), Vec::new());
    for (k, &o) in objectives.iter().enumerate() {
        let sigma = noise_level(o, noise);
        let start = r.len();
        for (c, s) in cases.iter().zip(sims) {
            match sample_residuals(o, c, s) {
                Some(samples) => r.extend(samples.map(|v| v / sigma)),
                None => r.extend(misfit(o, c, s).map(|m| m / sigma)),
            }
        }
        let n = (r.len() - start).max(1) as f64;
        r[start..].iter_mut().for_each(|v| *v /= n.sqrt());
        owner.extend(std::iter::repeat_n(k, r.len() - start));
    }
    (r, owner)
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n).sqrt()
}

fn peak(a: &[f64]) -> f64 {
    a.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}
