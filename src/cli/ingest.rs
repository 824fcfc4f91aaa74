//! `topo ingest`.
use super::progress;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use topo::pipeline::ingest::{collect_inputs, ingest_batch, IngestSettings, LFilter};

/// Read scan files, remove form, filter, compute parameters.
///
/// Writes OUT/surfaces.parquet (one row per surface; every parameter with a unit suffix, units in the
/// schema metadata) and OUT/heights/<surface_id>.npy (conditioned heights, f64 metres, (ny, nx), NaN = not
/// measured). Failed files are listed on stderr; the exit code is 1 if any failed.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scan files or directories (default: surfaces/). Formats: x3p sdf sur plu dat al3d opd nms tmd txt/csv xyz npy.
    pub inputs: Vec<PathBuf>,
    /// Settings file (form removal, S- and L-filter). Default: pipelines/ingest.toml when present, else
    /// polynomial order 2 + robust Gaussian L-filter 800 µm.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the L-filter cut-off, in µm (keeps the filter type; 0 turns the L-filter off).
    #[arg(long, value_name = "UM")]
    pub lc: Option<f64>,
    /// Grid spacing for header-less text/npy files, in µm (dx = dy).
    #[arg(long, value_name = "UM")]
    pub spacing: Option<f64>,
    /// Leave out the annotated regions of scans with an annotation mask (X3P bindata/mask.png): their
    /// points count as not measured. Default (and `[mask] annotated_regions` in the settings): every
    /// measured point is evaluated.
    #[arg(long)]
    pub exclude_annotated: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let default_cfg = PathBuf::from("pipelines/ingest.toml");
    let mut settings = match (&a.config, default_cfg.exists()) {
        (Some(p), _) => IngestSettings::from_toml_file(p)?,
        (None, true) => IngestSettings::from_toml_file(&default_cfg)?,
        (None, false) => IngestSettings::default(),
    };
    if let Some(lc) = a.lc {
        anyhow::ensure!(
            lc >= 0.0 && lc.is_finite(),
            "--lc must be a non-negative number of µm, got {lc}"
        );
        settings.l_filter = match (lc, settings.l_filter) {
            (0.0, _) => LFilter::None,
            (_, LFilter::Gaussian(_)) => LFilter::Gaussian(lc * 1e-6),
            _ => LFilter::RobustGaussian(lc * 1e-6),
        };
    }
    if let Some(s) = a.spacing {
        anyhow::ensure!(
            s > 0.0 && s.is_finite(),
            "--spacing must be a positive number of µm, got {s}"
        );
        settings.read.spacing = Some((s * 1e-6, s * 1e-6));
    }
    if a.exclude_annotated {
        settings.read.annotated = topo::formats::AnnotatedRegions::Exclude;
    }
    let inputs = if a.inputs.is_empty() {
        vec![PathBuf::from("surfaces")]
    } else {
        a.inputs.clone()
    };
    let files = collect_inputs(&inputs)?;
    anyhow::ensure!(
        !files.is_empty(),
        "no scan files found in {:?}; run `topo synth` to create the bundled surfaces",
        inputs
    );
    let pb = progress::bar(files.len() as u64, "ingest", a.quiet);
    let t0 = std::time::Instant::now();
    let report = ingest_batch(&files, &settings, &a.out, &|_| pb.inc(1)).context("ingest")?;
    pb.finish_and_clear();
    for (f, e) in &report.failures {
        eprintln!("failed: {}: {e}", f.display());
    }
    println!(
        "ingested {} of {} surfaces in {:.2} s ({}) -> {}",
        report.surfaces.len(),
        files.len(),
        t0.elapsed().as_secs_f64(),
        settings.describe(),
        a.out.join("surfaces.parquet").display()
    );
    Ok(if report.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
