//! Ring axial dynamics, twist and Archard wear against closed forms (see the unit tests in
//! src/physics/ring_dynamics.rs and src/physics/wear.rs for the detailed ones).
