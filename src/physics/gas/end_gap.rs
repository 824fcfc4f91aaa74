//! End-gap thermal law: the ring's end gap in the running engine from the cold gap and the thermal
//! expansion of the ring against the liner (thesis 3.3, the ring-temperature calibration lever z).
//!
//! Gap at temperature (exact linear expansion of both circumferences):
//! g = π D (1 + α_l (T_l − T_0)) − (π D − g_0)(1 + α_r (T_r − T_0)),
//! with D the bore, g_0 the gap measured in the bore at the reference temperature T_0, T_l the liner and T_r
//! the ring temperature. A ring hotter than the liner (or with the larger α) closes its gap.
//!
//! Ring temperature (thesis 3.3 and 4.1): the baseline model takes the mean of liner and groove temperatures
//! ([`RingTemperatureLaw::Blend`] with w = 1/2); the calibrated model sets T_ring = z T_groove
//! ([`RingTemperatureLaw::GrooveMultiplier`]) with the constraint T_liner <= T_ring <= T_groove (3.3).
//! The thesis does not state the temperature scale of z; we apply it in °C (T_ring[°C] = z T_groove[°C]),
//! where the constraint band is z ∈ [T_liner/T_groove, 1] in °C (e.g. 0.6–1 for 120/200 °C) instead of a
//! narrow 0.83–1 in kelvin.
use std::f64::consts::PI;

/// How the ring temperature follows the liner and groove temperatures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RingTemperatureLaw {
    /// T_ring = T_liner + w (T_groove − T_liner); w = 1/2 is the thesis' baseline (mean of the two).
    Blend {
        /// Weight of the groove temperature, 0..=1.
        w: f64,
    },
    /// T_ring [°C] = z × T_groove [°C] (thesis 3.3's calibration multiplier z).
    GrooveMultiplier {
        /// The multiplier z (thesis 3.3), typically T_liner/T_groove <= z <= 1 in °C.
        z: f64,
    },
}

/// The end-gap thermal law for one ring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndGapThermal {
    /// End gap measured with the ring in the bore at `t_ref`, m.
    pub cold_gap: f64,
    /// Bore diameter, m.
    pub bore: f64,
    /// Linear thermal expansion coefficient of the ring, 1/K.
    pub alpha_ring: f64,
    /// Linear thermal expansion coefficient of the liner, 1/K.
    pub alpha_liner: f64,
    /// Reference (assembly) temperature of `cold_gap`, K.
    pub t_ref: f64,
    /// Ring-temperature law.
    pub law: RingTemperatureLaw,
}

impl Default for EndGapThermal {
    /// Top ring of physics.md's engine: bore 130 mm, cold gap 0.5 mm (physics.md: 0.5–0.65 mm), at 20 °C;
    /// ring and liner of cast iron, α = 11e-6 1/K (grey/ductile iron handbook value, 10–12e-6), thesis
    /// baseline ring temperature (mean of liner and groove).
    fn default() -> Self {
        EndGapThermal {
            cold_gap: 0.5e-3,
            bore: 0.130,
            alpha_ring: 11e-6,
            alpha_liner: 11e-6,
            t_ref: 293.15,
            law: RingTemperatureLaw::Blend { w: 0.5 },
        }
    }
}

impl EndGapThermal {
    /// Ring temperature, K, from the liner and groove temperatures, K (thesis 3.3; module doc).
    pub fn ring_temperature(&self, t_liner: f64, t_groove: f64) -> f64 {
        match self.law {
            RingTemperatureLaw::Blend { w } => t_liner + w * (t_groove - t_liner),
            RingTemperatureLaw::GrooveMultiplier { z } => {
                const C0: f64 = 273.15;
                z * (t_groove - C0) + C0
            }
        }
    }

    /// Running end gap, m, possibly negative (a negative value means the ring ends would overlap: the gap
    /// has closed, which thesis 3.3 forbids as a calibration constraint).
    pub fn gap_unclamped(&self, t_liner: f64, t_groove: f64) -> f64 {
        let t_ring = self.ring_temperature(t_liner, t_groove);
        let c = PI * self.bore;
        c * (1.0 + self.alpha_liner * (t_liner - self.t_ref))
            - (c - self.cold_gap) * (1.0 + self.alpha_ring * (t_ring - self.t_ref))
    }

    /// Running end gap, m, clamped at 0 (butted ring ends).
    pub fn gap(&self, t_liner: f64, t_groove: f64) -> f64 {
        self.gap_unclamped(t_liner, t_groove).max(0.0)
    }

    /// Whether the gap stays open (> 0) at these temperatures (thesis 3.3 constraint g_ring > 0).
    pub fn is_open(&self, t_liner: f64, t_groove: f64) -> bool {
        self.gap_unclamped(t_liner, t_groove) > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_law() {
        let g = EndGapThermal::default();
        // At the reference temperature the gap is the cold gap.
        assert!((g.gap(293.15, 293.15) - 0.5e-3).abs() < 1e-15);
        // Equal α, ring 40 K hotter than the liner (groove 80 K hotter, mean law): to first order the gap
        // shrinks by π D α ΔT = π·0.13·11e-6·40 = 0.1797 mm, plus g_0 α ΔT_r terms (~1e-9 m).
        let (tl, tg) = (400.0, 480.0);
        let expect = 0.5e-3 - PI * 0.13 * 11e-6 * 40.0 + 0.5e-3 * 11e-6 * (440.0 - 293.15);
        assert!((g.gap(tl, tg) - expect).abs() < 1e-12, "{} vs {expect}", g.gap(tl, tg));
        // z multiplier in °C: z = 1 puts the ring at the groove temperature, gap smaller than the mean law.
        let gz = EndGapThermal {
            law: RingTemperatureLaw::GrooveMultiplier { z: 1.0 },
            ..g
        };
        assert!((gz.ring_temperature(tl, tg) - tg).abs() < 1e-12);
        assert!(gz.gap(tl, tg) < g.gap(tl, tg));
        // A hot ring in a cold liner butts: clamped at 0, reported closed.
        assert!(!gz.is_open(300.0, 700.0) && gz.gap(300.0, 700.0) == 0.0);
    }
}
