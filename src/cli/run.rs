//! `topo run`: the main job on the bundled defaults.
use super::simulate;
use std::path::PathBuf;
use std::process::ExitCode;

/// The whole pipeline on the bundled defaults: generate the bundled liner surfaces if SURFACES holds no
/// scan yet (`topo synth`), ingest and characterise them, simulate the ring pack for every surface at every
/// load point of pipelines/loadmap.toml (`topo simulate --all`; stages whose inputs did not change are
/// skipped), then the roughness trends, plots and report (`topo analyse`). Outputs under OUT/.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of scans; generated from pipelines/synth.toml when it holds none.
    #[arg(long, default_value = "surfaces")]
    surfaces: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Redo every stage even when its inputs did not change.
    #[arg(long)]
    force: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let mut worst = simulate::run(simulate::Args {
        surfaces: vec![],
        load_points: vec![],
        all: true,
        surfaces_dir: a.surfaces.clone(),
        config: PathBuf::from("pipelines"),
        calibration: None,
        out: a.out.clone(),
        force: a.force,
        shard: None,
        quiet: a.quiet,
    })?;
    let t1 = std::time::Instant::now();
    match topo::analyse::analyse(&a.out) {
        Ok(r) => {
            for w in &r.plot_warnings {
                eprintln!("analyse: plot not written: {w}");
                worst = ExitCode::from(1);
            }
            println!(
                "analyse: {} trend rows, {} plots (SVG + PNG) in {:.1} s -> {}, {}",
                r.trends.rows.len(),
                r.plots.len(),
                t1.elapsed().as_secs_f64(),
                r.trends_path.display(),
                r.report_path.display()
            )
        }
        Err(e) => {
            eprintln!("analyse: {e}");
            worst = ExitCode::from(1);
        }
    }
    println!(
        "topo run: done in {:.1} s; tables in {}, report {}",
        t0.elapsed().as_secs_f64(),
        a.out.display(),
        a.out.join("report.md").display()
    );
    Ok(worst)
}
