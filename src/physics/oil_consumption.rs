//! Lube-oil consumption (thesis 2.4, equations 2.22–2.24): evaporation of the liner film exposed to the
//! combustion gas, throw-off of oil accumulated on the top land, blow-up through the top-ring gap.
//!
//! Each mechanism is a small value type with the empirical constants the thesis (after EXCITE and
//! Hubert & Hans) leaves to calibration; the ring-pack simulator feeds them per crank step and sums the
//! mass. Rates are kg/s for the whole bore.

/// Universal gas constant, J/(mol K).
const R_UNIVERSAL: f64 = 8.314_462_618;

/// Evaporation of an oil film into the combustion gas, thesis 2.22: m'' = k_c / (R_f T_f) (p_s - p_inf).
///
/// `p_s` is the oil's saturation vapour pressure at the film temperature (Clausius–Clapeyron from a
/// reference point), `p_inf` the oil-vapour partial pressure in the bulk gas, taken as zero (the burned and
/// fresh charge carry no oil vapour), `R_f = R / M` the gas constant of the vapour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaporation {
    /// Mass-transfer coefficient k_c, m/s (Chilton–Colburn from the gas-side heat-transfer coefficient:
    /// k_c ≈ h / (ρ c_p) for Le ≈ 1; 0.005–0.05 m/s for diesel combustion gas).
    pub mass_transfer: f64,
    /// Molar mass of the evaporating fraction, kg/mol.
    pub molar_mass: f64,
    /// Saturation vapour pressure at `reference_temperature`, Pa.
    pub reference_pressure: f64,
    /// Reference temperature, K.
    pub reference_temperature: f64,
    /// Molar enthalpy of vaporisation, J/mol.
    pub enthalpy: f64,
}

impl Evaporation {
    /// A heavy mineral base oil (15W-40 class): M = 0.40 kg/mol, p_s = 10 Pa at 200 °C, ΔH_v = 100 kJ/mol
    /// (the C25–C30 alkanes that dominate the volatile end of SAE 40 base stocks), k_c = 0.02 m/s.
    pub fn base_oil() -> Self {
        Evaporation {
            mass_transfer: 0.02,
            molar_mass: 0.40,
            reference_pressure: 10.0,
            reference_temperature: 473.15,
            enthalpy: 1.0e5,
        }
    }

    /// Saturation vapour pressure at `t` (K), Pa (Clausius–Clapeyron).
    pub fn saturation_pressure(&self, t: f64) -> f64 {
        self.reference_pressure * (-(self.enthalpy / R_UNIVERSAL) * (1.0 / t - 1.0 / self.reference_temperature)).exp()
    }

    /// Evaporated mass per unit film area and time at film temperature `t` (K), kg/(m² s) (thesis 2.22).
    pub fn flux(&self, t: f64) -> f64 {
        let r_f = R_UNIVERSAL / self.molar_mass;
        self.mass_transfer / (r_f * t) * self.saturation_pressure(t)
    }
}

/// Throw-off of the oil accumulated between the top land and the liner, thesis 2.23:
/// m = f_thrw ρ Δu Δr π D, limited to the accumulated mass over the step.
///
/// Δu, the mean velocity of the oil relative to the piston, is built up while the piston's acceleration
/// points toward the crank (near TDC: the oil is not held and moves toward the combustion chamber in the
/// piston frame) and reset when it turns; this is the layer-velocity picture of the thesis with one layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrowOff {
    /// Empirical scaling factor f_thrw.
    pub factor: f64,
    /// Top land to liner clearance Δr, m.
    pub land_clearance: f64,
    /// Bore D, m.
    pub bore: f64,
    accumulated: f64,
    relative_speed: f64,
}

impl ThrowOff {
    /// Throw-off with the scaling factor, top-land clearance (m) and bore (m); nothing accumulated.
    pub fn new(factor: f64, land_clearance: f64, bore: f64) -> Self {
        ThrowOff {
            factor,
            land_clearance,
            bore,
            accumulated: 0.0,
            relative_speed: 0.0,
        }
    }

    /// Oil currently accumulated on the top land, kg.
    pub fn accumulated(&self) -> f64 {
        self.accumulated
    }

    /// Take all the accumulated oil away (it leaves the top land another way, e.g. back onto the liner),
    /// returning its mass, kg.
    pub fn take_all(&mut self) -> f64 {
        std::mem::take(&mut self.accumulated)
    }

    /// One step of `dt` (s): `added` kg of oil arrive on the top land (pushed up by the top ring), the
    /// piston acceleration is `accel` (m/s², positive toward the crank); returns the mass thrown off, kg.
    pub fn step(&mut self, added: f64, accel: f64, rho: f64, dt: f64) -> f64 {
        self.accumulated += added.max(0.0);
        if accel > 0.0 {
            self.relative_speed += accel * dt;
        } else {
            self.relative_speed = 0.0;
        }
        let rate = self.factor * rho * self.relative_speed * self.land_clearance * std::f64::consts::PI * self.bore;
        // 2.23: the rate, or all that is accumulated if the step would take more.
        let thrown = (rate * dt).min(self.accumulated);
        self.accumulated -= thrown;
        thrown
    }
}

/// Blow-up of oil through the top-ring gap while the 2nd land is above the cylinder pressure, thesis 2.24:
/// m = f_blw ρ a² / (8 π b η) max(p_land - p_cyl, 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlowUp {
    /// Empirical scaling factor f_blw.
    pub factor: f64,
    /// Top-ring gap area a, m².
    pub gap_area: f64,
    /// Running-face width b of the ring, m.
    pub face_width: f64,
}

impl BlowUp {
    /// Mass rate, kg/s, for oil density `rho` (kg/m³), viscosity `mu` (Pa s), 2nd-land pressure and
    /// cylinder pressure (Pa).
    pub fn rate(&self, rho: f64, mu: f64, p_land: f64, p_cyl: f64) -> f64 {
        self.factor * rho * self.gap_area * self.gap_area / (8.0 * std::f64::consts::PI * self.face_width * mu)
            * (p_land - p_cyl).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaporation_follows_clausius_clapeyron_and_2_22() {
        let e = Evaporation::base_oil();
        assert!((e.saturation_pressure(473.15) - 10.0).abs() < 1e-12);
        // ln(p2/p1) = -ΔH/R (1/T2 - 1/T1): 100 kJ/mol between 450 and 500 K.
        let ratio = e.saturation_pressure(500.0) / e.saturation_pressure(450.0);
        let expect = (1.0e5f64 / 8.314_462_618 * (1.0 / 450.0 - 1.0 / 500.0)).exp();
        assert!((ratio / expect - 1.0).abs() < 1e-12);
        // 2.22 by hand at 200 °C: 0.02 / (8.3145/0.4 * 473.15) * 10 = 2.0335e-5 kg/(m² s).
        let f = e.flux(473.15);
        assert!((f - 0.02 * 10.0 * 0.4 / (8.314_462_618 * 473.15)).abs() < 1e-18);
        assert!((f - 2.0335e-5).abs() < 1e-8, "{f}");
    }

    #[test]
    fn throw_off_limited_by_accumulated_oil() {
        let mut t = ThrowOff::new(1.0, 0.4e-3, 0.13);
        // Nothing accumulated: nothing thrown, whatever the acceleration.
        assert_eq!(t.step(0.0, 5000.0, 850.0, 1e-5), 0.0);
        // With acceleration a over n steps the relative speed is a n dt; the step rate is
        // f ρ Δu Δr π D, unless the accumulated mass is smaller.
        let mut t = ThrowOff::new(0.01, 0.4e-3, 0.13);
        let dt = 1e-5;
        let m0 = 1e-3;
        t.step(m0, 0.0, 850.0, dt);
        let got = t.step(0.0, 4000.0, 850.0, dt);
        let expect = 0.01 * 850.0 * (4000.0 * dt) * 0.4e-3 * std::f64::consts::PI * 0.13 * dt;
        assert!((got - expect).abs() < 1e-20 && got > 0.0);
        let mut small = ThrowOff::new(1e6, 0.4e-3, 0.13);
        small.step(1e-12, 0.0, 850.0, dt);
        assert_eq!(small.step(0.0, 4000.0, 850.0, dt), 1e-12);
        assert_eq!(small.accumulated(), 0.0);
        // Acceleration away from the crank resets the relative speed: nothing thrown next step.
        t.step(0.0, -100.0, 850.0, dt);
        assert_eq!(t.step(0.0, 0.0, 850.0, dt), 0.0);
    }

    #[test]
    fn blow_up_only_when_land_above_cylinder() {
        let b = BlowUp {
            factor: 1.0,
            gap_area: 0.5e-3 * 1e-3,
            face_width: 3.9e-3,
        };
        assert_eq!(b.rate(850.0, 0.01, 1e5, 2e5), 0.0);
        let r1 = b.rate(850.0, 0.01, 3e5, 2e5);
        let r2 = b.rate(850.0, 0.01, 4e5, 2e5);
        assert!((r2 / r1 - 2.0).abs() < 1e-12, "linear in the pressure difference");
        let expect = 850.0 * (0.5e-6f64).powi(2) / (8.0 * std::f64::consts::PI * 3.9e-3 * 0.01) * 1e5;
        assert!((r1 - expect).abs() < 1e-24);
    }
}
