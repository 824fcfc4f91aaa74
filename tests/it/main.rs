//! topo's integration tests: one binary, one module per stage. Fixtures from `../shared/` (CI has it).
mod common;
mod formats;
mod formats_a;
mod formats_b;
mod surface;
mod parameters;
mod synth;
mod flow_factors;
mod characterise;
mod reynolds;
mod pipeline;
mod cli;
mod analyse;
