//! One module per physical effect of the ring pack, each a small type with a narrow interface.
//!
//! * [`flow_factors`]: the [`FlowFactors`] interface (Patir–Cheng flow and shear-stress factors vs h/σ);
//! * [`contact`]: the [`ContactCurve`] interface (asperity contact pressure and area ratio vs separation);
//! * [`lubricant`]: Vogel/Roelands viscosity, density, liner temperature profile (thesis 2.13–2.15);
//! * [`kinematics`]: slider-crank with pin offset (thesis 3.1);
//! * [`reynolds`]: the averaged Reynolds film solver with JFO cavitation (thesis 2.2–2.12, 2.26–2.28);
//! * [`ring_cycle`]: one ring in quasi-static radial equilibrium over an engine cycle.
//!
//! Implementations come from the characterisation stage (`characterise::flow_factors`,
//! `characterise::contact`); the simulator only sees these traits.
pub mod flow_factors;
pub mod contact;
pub mod lubricant;
pub mod kinematics;
pub mod reynolds;
pub mod ring_cycle;
pub mod ring_dynamics;
pub mod wear;

pub use contact::ContactCurve;
pub use flow_factors::FlowFactors;
