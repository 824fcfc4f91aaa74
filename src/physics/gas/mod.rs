//! Gas flow through the ring pack (thesis 2.20–2.21): isentropic orifices between ideal-gas chambers.
//!
//! * [`orifice`]: signed isentropic orifice mass flow with discharge coefficient (thesis 2.20), regularised
//!   at Δp → 0;
//! * [`network`]: a [`GasNetwork`] of chambers (ideal gas, thesis 2.21; or fixed-pressure boundaries) and
//!   orifices with per-step areas, integrated by implicit Euler with Newton (unconditionally stable);
//! * [`ring_pack`]: the three-ring topology [`RingPackGas`] (combustion chamber, lands, grooves, crankcase)
//!   with ring lift and end gaps as per-step inputs, blow-by and blow-back as outputs, and the optional
//!   paths of the effect library ([`LeakPaths`]: bore-distortion leaks, the one-way reverse blow-by);
//! * [`end_gap`]: the end-gap thermal law with the ring-temperature multiplier z (thesis 3.3).
//!
//! Chamber gas is isothermal at a temperature given per step (thesis 2.3: "isothermal change of state");
//! an orifice carries the temperature of its upstream chamber. SI throughout: Pa abs, K, kg, m, s.
pub mod orifice;
pub mod network;
pub mod ring_pack;
pub mod end_gap;

pub use end_gap::{EndGapThermal, RingTemperatureLaw};
pub use network::{ChamberId, GasNetwork, OrificeId, OrificeKind};
pub use orifice::{orifice_flow, orifice_flow_derivs};
pub use ring_pack::{
    FixedOrifice, LeakPaths, LoadLeak, RingPackGas, RingPackGeometry, RingPackInputs, RingPackStep, DEFAULT_PSI,
};

/// Properties of the gas (combustion products treated as one ideal gas).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasProperties {
    /// Isentropic exponent κ (> 1).
    pub kappa: f64,
    /// Specific gas constant R, J/(kg K).
    pub gas_constant: f64,
}

impl Default for GasProperties {
    /// κ = 1.33 (physics.md's polytropic exponent, also used by the Wiebe model), R = 287 J/(kg K) (air;
    /// lean diesel exhaust differs by < 1 %).
    fn default() -> Self {
        GasProperties {
            kappa: 1.33,
            gas_constant: 287.0,
        }
    }
}

/// Normal conditions for volumetric blow-by: 1.013 bar, 20 °C (DIN 1343 uses 0 °C; blow-by meters and
/// the thesis' l/min figures use 20 °C).
pub const NORMAL_PRESSURE: f64 = 1.013e5;
/// Normal temperature for volumetric blow-by, K (20 °C).
pub const NORMAL_TEMPERATURE: f64 = 293.15;

/// Mass flow (kg/s) to volume flow at normal conditions (1.013 bar, 20 °C), litres per minute:
/// V̇ = ṁ R T_n / p_n.
pub fn normal_litres_per_minute(mass_flow: f64, gas: &GasProperties) -> f64 {
    normal_volume_flow(mass_flow, gas, NORMAL_TEMPERATURE, NORMAL_PRESSURE) * 1e3 * 60.0
}

/// Mass flow (kg/s) to volume flow (m³/s) at the normal conditions `t_n` (K), `p_n` (Pa): V̇ = ṁ R T_n / p_n.
pub fn normal_volume_flow(mass_flow: f64, gas: &GasProperties, t_n: f64, p_n: f64) -> f64 {
    mass_flow * gas.gas_constant * t_n / p_n
}

/// A gas network could not be built or stepped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GasError {
    /// A parameter or per-step input is outside its physical range.
    #[error("gas network: {field}: {detail}")]
    Parameter {
        /// The field or input (e.g. `chamber top_land volume`, `ring 2 lift`).
        field: String,
        /// What is wrong and what is allowed.
        detail: String,
    },
    /// Newton did not converge within its iteration limit (should not happen for physical inputs; halve dt).
    #[error("gas network: Newton did not converge in {iterations} iterations (residual {residual:e} Pa, dt {dt:e} s); try a smaller step")]
    NoConvergence {
        /// Iterations made.
        iterations: usize,
        /// Final scaled residual, Pa.
        residual: f64,
        /// Time step, s.
        dt: f64,
    },
}
