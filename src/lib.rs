//! # topo — piston-ring-pack tribology from liner scan to ring-pack trends
//!
//! The crate is a one-way pipeline; each stage hands a typed value to the next:
//!
//! ```text
//! formats  ──Scan──▶ surface ──HeightMap──▶ characterise ──Roughness, FlowFactors, ContactCurve──▶
//!   simulate ──CycleResult──▶ tables (Parquet under out/) ──▶ analyse
//! ```
//!
//! * [`formats`]: one reader per instrument format (X3P, SDF, .sur, .plu, MetroPro, AL3D, OPD, NMS, TMD,
//!   text/XYZ, .npy), all producing a [`surface::Scan`].
//! * [`surface`]: the [`surface::HeightMap`] (heights in metres, `(ny, nx)` rows = y, validity mask,
//!   spacing), form removal and the ISO 16610 filters.
//! * [`characterise`]: ISO 25178-2 / ISO 13565 parameters, summit statistics, flow factors, contact curves.
//! * [`synth`]: the seeded plateau-honed liner generator behind the bundled surfaces.
//! * [`physics`]: one module per physical effect (lubricant laws, kinematics, Reynolds film solver, …).
//! * [`tables`]: Arrow schemas and the atomic Parquet writer.
//! * [`pipeline`]: the stages as library functions (`ingest`, …) that the CLI calls.
//! * [`bench_data`]: an engine-bench folder (blow-by, 2nd-land and cylinder pressure, friction) read and validated.
//! * [`diagnose`]: the statistical and measurement-chain building blocks of `topo diagnose` (issue 16).
//!
//! Units: SI everywhere inside the code (m, Pa, s, kg, K unless a doc comment says otherwise); unit
//! suffixes appear only in table column names and at the configuration boundary ([`units`]).
#![warn(missing_docs)]

// Declared in data-flow order (rustfmt.toml keeps it): scan -> surface -> characterisation -> physics -> tables.
pub mod error;
pub mod units;
pub mod special;
pub mod formats;
pub mod surface;
pub mod characterise;
pub mod synth;
pub mod physics;
pub mod tables;
pub mod plot;
pub mod pipeline;
pub mod bench_data;
pub mod calibrate;
pub mod diagnose;
pub mod analyse;

pub use error::{Error, Result};
