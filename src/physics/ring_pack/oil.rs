//! The pack's oil outside the ring films: the books of where oil went (m³ per whole bore), the meniscus
//! ahead of an inflow edge, where scraped oil goes, the supply an edge takes off the liner, and the
//! evaporation from the liner above the crown (thesis 2.22).
use crate::physics::liner_film::LinerFilm;
use crate::physics::reynolds::Supply;

/// Oil inventories of the pack, m³ (per whole bore).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct OilBooks {
    pub inflow: f64,
    pub drawn: f64,
    pub drained: f64,
    pub evaporated: f64,
    pub thrown: f64,
    pub blown_up: f64,
    pub top_land: f64,
    pub land2: f64,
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
pub(super) fn take_supply(liner: &mut LinerFilm, a: f64, b: f64, u_dt: f64, bead: &mut InletBead) -> Supply {
    if !(u_dt > 0.0) {
        return Supply::Film(0.0);
    }
    Supply::Film((liner.take(a, b) + bead.offer()) / u_dt)
}

/// The meniscus of oil standing ahead of an outer inflow edge, m³ per unit circumference: what the gap was
/// offered and did not take. It rides with the ring and is offered again every step of the stroke; at the
/// reversal it stays behind and goes where the edge scrapes to (the piston land on that side).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct InletBead {
    /// Oil held, m³/m.
    pub(super) volume: f64,
    /// The part of it offered in the current step (taken back by `settle`), m³/m.
    offered: f64,
}

impl InletBead {
    /// A bead holding `volume`, m³/m (a run continued from a saved state).
    pub(super) fn holding(volume: f64) -> Self {
        InletBead { volume, offered: 0.0 }
    }

    /// Offer the bead to the gap for this step.
    pub(super) fn offer(&mut self) -> f64 {
        self.offered = self.volume;
        self.volume
    }

    /// After the step: `rejected` is what the gap did not take of all it was offered (bead included).
    pub(super) fn settle(&mut self, rejected: f64) {
        self.volume += rejected - std::mem::take(&mut self.offered);
    }

    /// Empty the bead.
    pub(super) fn take(&mut self) -> f64 {
        self.offered = 0.0;
        std::mem::take(&mut self.volume)
    }
}

/// Where the oil an outer edge scrapes goes.
#[derive(Debug, Clone, Copy)]
pub(super) enum ScrapeSink {
    TopLand,
    Land2,
    Drain,
}

/// The piston land on the scraping side of ring `ring`'s edge (`down`: the bottom edge, scraping on the
/// downstroke): the top ring scrapes up onto the top land and down onto the 2nd land, the 2nd ring up onto
/// the 2nd land; everything else (the 2nd ring down, the oil ring, the relief between lands) drains.
pub(super) fn scrape_sink(ring: usize, down: bool, first: bool, last: bool) -> ScrapeSink {
    match (ring, down, first, last) {
        (0, false, true, _) => ScrapeSink::TopLand,
        (0, true, _, true) | (1, false, true, _) => ScrapeSink::Land2,
        _ => ScrapeSink::Drain,
    }
}

impl OilBooks {
    /// Book scraped oil, m³ per whole bore.
    pub(super) fn scrape(&mut self, sink: ScrapeSink, volume: f64) {
        match sink {
            ScrapeSink::TopLand => self.top_land += volume,
            ScrapeSink::Land2 => self.land2 += volume,
            ScrapeSink::Drain => self.drained += volume,
        }
    }
}

/// Evaporation from the liner above the crown (thesis 2.22), booked as exposure time per liner cell and
/// taken off when the crown covers the cell again (or at the end of the cycle): nothing else touches the
/// liner above the crown, so this removes what a removal every step would, at the cost of the cells
/// covered instead of every exposed cell.
#[derive(Debug, Clone)]
pub(super) struct LinerEvaporation {
    /// Evaporation flux per liner cell, kg/(m² s) (its temperature does not change within a run).
    flux: Vec<f64>,
    /// Exposure time (s) of each liner cell above the crown not yet evaporated, weighted by the cell's
    /// exposed fraction.
    exposure: Vec<f64>,
    /// The density that converts the books' oil volumes to mass, kg/m³.
    rho: f64,
}

impl LinerEvaporation {
    /// For `liner`, with the evaporation flux `flux_at(s)` (kg/(m² s)) at liner position s; `rho` converts
    /// volume to mass.
    pub(super) fn new(liner: &LinerFilm, flux_at: impl Fn(f64) -> f64, rho: f64) -> Self {
        let cells = (liner.length() / liner.dz()).round() as usize;
        LinerEvaporation {
            flux: (0..cells).map(|k| flux_at((k as f64 + 0.5) * liner.dz())).collect(),
            exposure: vec![0.0f64; cells],
            rho,
        }
    }

    /// Expose the liner between `a` and `b` (m, a < b) for `dt`.
    pub(super) fn expose(&mut self, dz: f64, a: f64, b: f64, dt: f64) {
        if b > a {
            let k0 = (a / dz).floor() as usize;
            let k1 = ((b / dz).ceil() as usize).min(self.exposure.len());
            for (k, e) in self.exposure.iter_mut().enumerate().take(k1).skip(k0) {
                let lo = (k as f64 * dz).max(a);
                let hi = ((k + 1) as f64 * dz).min(b);
                *e += dt * (hi - lo).max(0.0) / dz;
            }
        }
    }

    /// Take the oil off cells [lo, hi] (2.22 flux × exposure / ρ, m² per circumference, never below zero
    /// film) and return the volume removed, m² (per unit circumference).
    pub(super) fn evaporate(&mut self, liner: &mut LinerFilm, lo: f64, hi: f64) -> f64 {
        let dz = liner.dz();
        let k0 = (lo / dz).floor().max(0.0) as usize;
        let k1 = ((hi / dz).ceil() as usize).min(self.exposure.len());
        let mut removed = 0.0;
        for k in k0..k1 {
            if self.exposure[k] > 0.0 {
                let want = self.flux[k] * self.exposure[k] / self.rho * dz;
                removed += liner.remove(k as f64 * dz, (k + 1) as f64 * dz, want);
                self.exposure[k] = 0.0;
            }
        }
        removed
    }
}
