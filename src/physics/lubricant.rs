//! Lubricant laws: Vogel viscosity with Roelands pressure correction (thesis 2.13–2.14), density with thermal
//! expansion (thesis 2.15) and the Dowson–Higginson pressure law, and a liner temperature profile.
//!
//! Temperatures are kelvin at the interface (SI); the Vogel constants are quoted, as usual, for T in °C and
//! converted inside.

/// Error for a lubricant with non-physical constants.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum LubricantError {
    /// A constant is non-finite or out of its physical range.
    #[error("lubricant: {what} = {value} is invalid: {fix}")]
    BadConstant {
        /// Name of the constant.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
}

fn check(what: &'static str, value: f64, ok: bool, fix: &'static str) -> Result<(), LubricantError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(LubricantError::BadConstant { what, value, fix })
    }
}

/// A lubricant: viscosity mu(T, p) in Pa s and density rho(T, p) in kg/m³; T in kelvin, p in Pa (gauge
/// above ambient for the pressure laws).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lubricant {
    /// Vogel prefactor a, Pa s (thesis 2.13: mu = a exp(b / (T + c)), T in °C).
    pub vogel_a: f64,
    /// Vogel b, °C.
    pub vogel_b: f64,
    /// Vogel c, °C.
    pub vogel_c: f64,
    /// Roelands exponent constant D_z (thesis 2.14b); `z(T) = D_z + C_z log10(1 + T/135)`, T in °C.
    pub roelands_dz: f64,
    /// Roelands exponent temperature slope C_z (thesis 2.14b).
    pub roelands_cz: f64,
    /// Whether the Roelands pressure factor is applied (off: mu depends on T only).
    pub roelands: bool,
    /// Density at 15 °C, kg/m³ (thesis 2.15).
    pub rho15: f64,
    /// Thermal expansion coefficient eps_0, 1/K (thesis 2.15).
    pub expansion: f64,
}

impl Lubricant {
    /// SAE 15W-40 as in physics.md: Vogel mu = 7.341e-5 exp(1080.9/(T+111.67)) Pa s (T in °C); Roelands
    /// z = 0.6 (a typical mineral-oil value, C_z = 0); rho15 = 875 kg/m³, eps_0 = 6.5e-4 1/K (typical
    /// engine-oil values).
    pub fn sae_15w40() -> Self {
        Lubricant {
            vogel_a: 7.341e-5,
            vogel_b: 1080.9,
            vogel_c: 111.67,
            roelands_dz: 0.6,
            roelands_cz: 0.0,
            roelands: true,
            rho15: 875.0,
            expansion: 6.5e-4,
        }
    }

    /// Check the constants: a > 0, T + c > 0 over the working range is the caller's business, rho15 > 0,
    /// 0 <= eps_0 < 0.01, z > 0.
    ///
    /// # Errors
    /// [`LubricantError::BadConstant`] naming the constant (e.g. a negative viscosity prefactor).
    pub fn validate(&self) -> Result<(), LubricantError> {
        check(
            "vogel_a",
            self.vogel_a,
            self.vogel_a > 0.0,
            "the Vogel prefactor is a viscosity in Pa s, > 0",
        )?;
        check("vogel_b", self.vogel_b, true, "finite")?;
        check("vogel_c", self.vogel_c, true, "finite")?;
        check(
            "roelands_dz",
            self.roelands_dz,
            self.roelands_dz > 0.0,
            "Roelands z is positive (0.4–0.8)",
        )?;
        check("roelands_cz", self.roelands_cz, true, "finite")?;
        check("rho15", self.rho15, self.rho15 > 0.0, "density in kg/m³, > 0")?;
        check(
            "expansion",
            self.expansion,
            (0.0..0.01).contains(&self.expansion),
            "1/K, in [0, 0.01)",
        )?;
        Ok(())
    }

    /// Vogel viscosity at temperature `t` (K), Pa s: a exp(b/(T_C + c)) (thesis 2.13, first factor).
    pub fn mu_vogel(&self, t: f64) -> f64 {
        let tc = t - 273.15;
        self.vogel_a * (self.vogel_b / (tc + self.vogel_c)).exp()
    }

    /// Roelands exponent z(T) = D_z + C_z log10(1 + T_C/135) (thesis 2.14b).
    pub fn roelands_z(&self, t: f64) -> f64 {
        self.roelands_dz + self.roelands_cz * (1.0 + (t - 273.15) / 135.0).log10()
    }

    /// Viscosity mu(T, p), Pa s (thesis 2.13–2.14a): Vogel times exp(alpha_R p) with
    /// alpha_R p = (ln mu_0 + 9.67)((1 + 5.1e-9 p)^z - 1), mu_0 in Pa s (Roelands 1966). Negative gauge
    /// pressures are treated as 0.
    pub fn mu(&self, t: f64, p: f64) -> f64 {
        let mu0 = self.mu_vogel(t);
        if !self.roelands || p <= 0.0 {
            return mu0;
        }
        let z = self.roelands_z(t);
        // thesis 2.14a
        let arg = (mu0.ln() + 9.67) * ((1.0 + 5.1e-9 * p).powf(z) - 1.0);
        mu0 * arg.exp()
    }

    /// Density rho(T, p), kg/m³: thermal expansion rho15 (1 - eps_0 (T_C - 15)) (thesis 2.15) times the
    /// Dowson–Higginson pressure factor 1 + 0.6e-9 p / (1 + 1.7e-9 p) (p in Pa, gauge, >= 0).
    pub fn rho(&self, t: f64, p: f64) -> f64 {
        let p = p.max(0.0);
        self.rho15 * (1.0 - self.expansion * (t - 273.15 - 15.0)) * (1.0 + 0.6e-9 * p / (1.0 + 1.7e-9 * p))
    }
}

/// Pressure dependence of the viscosity in the film, mu(p) = mu_0 f(p - p_ref) with mu_0 the viscosity
/// at the film temperature and zero gauge pressure; gauge pressures below 0 count as 0 (f = 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PressureViscosity {
    /// mu = mu_0 at every pressure.
    #[default]
    Isoviscous,
    /// Barus: f = exp(alpha (p - p_ref)), alpha in 1/Pa, p_ref in Pa (absolute).
    Barus {
        /// Pressure-viscosity coefficient, 1/Pa.
        alpha: f64,
        /// Absolute pressure of zero gauge, Pa.
        p_ref: f64,
    },
    /// Roelands (thesis 2.14a): f = exp((ln mu_0 + 9.67)((1 + 5.1e-9 (p - p_ref))^z - 1)), mu_0 in Pa s.
    Roelands {
        /// Roelands exponent z at the film temperature (thesis 2.14b).
        z: f64,
        /// Absolute pressure of zero gauge, Pa.
        p_ref: f64,
    },
}

impl PressureViscosity {
    /// The factor f = mu/mu_0 and its slope df/dp (1/Pa) at absolute pressure `p` (Pa) for the
    /// zero-gauge viscosity `mu0` (Pa s).
    #[inline]
    pub fn factor(&self, mu0: f64, p: f64) -> (f64, f64) {
        match *self {
            PressureViscosity::Isoviscous => (1.0, 0.0),
            PressureViscosity::Barus { alpha, p_ref } => {
                let g = p - p_ref;
                if g <= 0.0 {
                    (1.0, 0.0)
                } else {
                    let f = (alpha * g).exp();
                    (f, alpha * f)
                }
            }
            PressureViscosity::Roelands { z, p_ref } => {
                let g = p - p_ref;
                if g <= 0.0 {
                    (1.0, 0.0)
                } else {
                    // thesis 2.14a
                    let a = mu0.ln() + 9.67;
                    let b = 1.0 + 5.1e-9 * g;
                    let bz = b.powf(z);
                    let f = (a * (bz - 1.0)).exp();
                    (f, f * a * z * 5.1e-9 * bz / b)
                }
            }
        }
    }

    /// Whether the viscosity depends on pressure.
    pub fn is_isoviscous(&self) -> bool {
        matches!(self, PressureViscosity::Isoviscous)
    }
}

/// Which temperature the film's viscosity is taken at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FilmTemperature {
    /// The mean of the ring-face and the liner temperature (the film between them; issue 14 §5).
    #[default]
    MeanOfRingAndLiner,
    /// The liner temperature (the film is thin and the liner the larger heat sink).
    Liner,
}

impl FilmTemperature {
    /// The film temperature, K, from the ring-face and liner temperatures (K).
    pub fn at(&self, ring_face: f64, liner: f64) -> f64 {
        match self {
            FilmTemperature::MeanOfRingAndLiner => 0.5 * (ring_face + liner),
            FilmTemperature::Liner => liner,
        }
    }
}

impl Lubricant {
    /// The film's viscosity law at temperature `t` (K): its zero-gauge viscosity mu_0 (Pa s, Vogel) and
    /// the pressure law (Roelands with z(t) when [`Lubricant::roelands`], else isoviscous) with zero gauge
    /// at `p_ref` (Pa absolute). mu_0 f(p - p_ref) equals [`Lubricant::mu`] at gauge p - p_ref.
    pub fn film_viscosity(&self, t: f64, p_ref: f64) -> (f64, PressureViscosity) {
        let law = if self.roelands {
            PressureViscosity::Roelands {
                z: self.roelands_z(t),
                p_ref,
            }
        } else {
            PressureViscosity::Isoviscous
        };
        (self.mu_vogel(t), law)
    }
}

/// Liner temperature along the stroke, linear between the top ring's TDC position and its BDC position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinerTemperature {
    /// Temperature at the ring's TDC position, K.
    pub top: f64,
    /// Temperature at the ring's BDC position, K.
    pub bottom: f64,
    /// Stroke, m (distance between the two positions).
    pub stroke: f64,
}

impl LinerTemperature {
    /// Temperature (K) at distance `z` (m) below the TDC position, clamped to [0, stroke].
    pub fn at(&self, z: f64) -> f64 {
        let f = if self.stroke > 0.0 {
            (z / self.stroke).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.top + (self.bottom - self.top) * f
    }

    /// Mean temperature (K) over the positions `z` in `[from, to]` (m below the TDC position, from < to),
    /// each position weighted equally: the exact integral of [`LinerTemperature::at`] (linear inside
    /// [0, stroke], constant outside) over the interval, divided by its length.
    pub fn mean_over(&self, from: f64, to: f64) -> f64 {
        if !(to > from) || self.stroke <= 0.0 {
            return self.at(from);
        }
        let s = self.stroke;
        // ∫ at(z) dz: the constant parts beyond the ends plus the trapezoid over [0, stroke] ∩ [from, to]
        let (a, b) = (from.clamp(0.0, s), to.clamp(0.0, s));
        let inside = 0.5 * (self.at(a) + self.at(b)) * (b - a);
        let before = self.top * (to.min(0.0) - from).max(0.0);
        let after = self.bottom * (to - from.max(s)).max(0.0);
        (before + inside + after) / (to - from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vogel_15w40_values() {
        let l = Lubricant::sae_15w40();
        // Hand evaluation of physics.md's law: 7.341e-5 exp(1080.9/211.67) = 0.012121 Pa s at 100 °C.
        let mu100 = l.mu_vogel(373.15);
        assert!((mu100 - 7.341e-5 * (1080.9f64 / 211.67).exp()).abs() < 1e-15);
        assert!((mu100 - 0.012121).abs() < 2e-6, "{mu100}");
        // Viscosity falls with temperature and rises with pressure.
        assert!(l.mu_vogel(423.15) < mu100);
        assert!(l.mu(373.15, 1e8) > mu100);
        // Roelands at 100 MPa, z = 0.6: (ln 0.012121 + 9.67)(1.51^0.6 - 1) by hand = 5.2609 * 0.28... .
        let z = 0.6f64;
        let expect = mu100 * ((mu100.ln() + 9.67) * (1.51f64.powf(z) - 1.0)).exp();
        assert!((l.mu(373.15, 1e8) / expect - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pressure_laws_match_the_lubricant_and_their_slopes() {
        let l = Lubricant::sae_15w40();
        let t = 393.15;
        let (mu0, law) = l.film_viscosity(t, 1e5);
        for g in [0.0, 1e6, 3e7, 2e8] {
            let (f, df) = law.factor(mu0, 1e5 + g);
            assert!((mu0 * f / l.mu(t, g) - 1.0).abs() < 1e-13, "{g}");
            // slope against a central difference (relative step 1e-6: error ~1e-11)
            if g > 0.0 {
                let e = 1e-6 * g;
                let fd = (law.factor(mu0, 1e5 + g + e).0 - law.factor(mu0, 1e5 + g - e).0) / (2.0 * e);
                assert!((df / fd - 1.0).abs() < 1e-7, "{g}: {df} vs {fd}");
            }
        }
        let barus = PressureViscosity::Barus {
            alpha: 2e-8,
            p_ref: 0.0,
        };
        let (f, df) = barus.factor(1.0, 5e7);
        assert!((f - 1f64.exp()).abs() < 1e-14 && (df - 2e-8 * f).abs() < 1e-22);
        assert_eq!(barus.factor(1.0, -1e5), (1.0, 0.0));
        assert_eq!(FilmTemperature::default().at(400.0, 380.0), 390.0);
        assert_eq!(FilmTemperature::Liner.at(400.0, 380.0), 380.0);
    }

    #[test]
    fn density_laws() {
        let l = Lubricant::sae_15w40();
        assert!((l.rho(288.15, 0.0) - 875.0).abs() < 1e-9);
        // Dowson–Higginson limit at infinite pressure: 1 + 0.6/1.7 = 1.3529.
        assert!((l.rho(288.15, 1e14) / 875.0 - (1.0 + 0.6 / 1.7)).abs() < 1e-4);
        assert!(l.rho(373.15, 0.0) < 875.0);
    }

    #[test]
    fn bad_constants_rejected() {
        let mut l = Lubricant::sae_15w40();
        l.vogel_a = -1e-4;
        let e = l.validate().unwrap_err();
        assert!(e.to_string().contains("vogel_a"), "{e}");
    }
}
