//! `topo simulate`: the ring pack of one surface at one load point over engine cycles.
pub mod config;
