//! The pipeline stages as library functions; the CLI (`src/cli/`) only parses flags and calls these.
pub mod ingest;
pub mod characterise;
pub mod simulate;
