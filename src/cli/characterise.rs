//! `topo characterise`.
use super::progress;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use topo::pipeline::characterise::{characterise_all, select_surfaces, CharacteriseSettings};

/// Flow factors and asperity contact curves for every ingested surface.
///
/// Reads OUT/surfaces.parquet and OUT/heights/<surface_id>.npy (run `topo ingest` first). Writes
/// OUT/flow_factors.parquet (surface_id, model, H, phi_x, phi_y, phi_s_x, phi_s_y, phi_f, phi_fs, phi_fp;
/// models `numerical` = Patir–Cheng factors computed on the scan, `patir_cheng_fit` = the published fits at
/// the scan's Peklenik number), OUT/contact_curves.parquet (surface_id, model, separation_um, h_over_sigma,
/// contact_pressure_Pa, contact_area_ratio; models greenwood_tripp, bem_elastic, bem_elastic_plastic) and
/// two SVG plots per surface under OUT/plots/. Failed surfaces are listed; exit code 1 if any failed.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Settings: separation levels (h/σ), composite modulus E* and hardness (with units), solver tolerances.
    #[arg(long, default_value = "pipelines/characterise.toml")]
    pub config: PathBuf,
    /// Only these surface ids (repeatable). Default: every surface in OUT/surfaces.parquet.
    #[arg(long = "surface", value_name = "ID")]
    pub surfaces: Vec<String>,
    /// Output directory (also where the ingest tables are read).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let settings = CharacteriseSettings::from_toml_file(&a.config)?;
    let inputs =
        select_surfaces(&a.out, &a.surfaces).with_context(|| "reading the ingest table (run `topo ingest` first)")?;
    let pb = progress::bar(inputs.len() as u64, "characterise", a.quiet);
    let t0 = std::time::Instant::now();
    let report = characterise_all(&a.out, &inputs, !a.surfaces.is_empty(), &settings, &|_| pb.inc(1))?;
    pb.finish_and_clear();
    for (id, e) in &report.failures {
        eprintln!("failed: {id}: {e}");
    }
    for w in &report.plot_warnings {
        eprintln!("plot not written: {w}");
    }
    println!(
        "characterised {} of {} surfaces in {:.1} s -> {}, {}",
        report.done.len(),
        report.done.len() + report.failures.len(),
        t0.elapsed().as_secs_f64(),
        a.out.join("flow_factors.parquet").display(),
        a.out.join("contact_curves.parquet").display()
    );
    Ok(if report.failures.is_empty() && report.plot_warnings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
