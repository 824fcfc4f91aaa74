//! `topo analyse`.
use std::path::PathBuf;
use std::process::ExitCode;

/// Roughness trends of the simulated outputs: OLS of every output against Sa, Sk, Spk, Svk (µm) alone and
/// against the four standardised together, per ring-dynamics model and load point and pooled.
///
/// Reads OUT/summary.parquet (one row per surface × load point × dynamics; run `topo simulate --all` first)
/// and, when it lacks the roughness columns, OUT/surfaces.parquet. Writes OUT/trends.parquet (output ×
/// dynamics × load point or pooled × predictor set × term: estimate, std_error, 95 % interval, t, p, R²,
/// adjusted R², VIF; units in estimate_unit and the field metadata), one SVG and one PNG per dynamics ×
/// output × parameter under OUT/plots/trends/, and OUT/report.md. Exit code 1 when some fits could not be
/// made (their rows say why) or some plots could not be written (named on stderr), 2 when the inputs cannot
/// be read. Only the physical outputs are fitted (friction, FMEP, films, wear, oil consumption, blow-by,
/// 2nd-land pressure), never the bookkeeping columns (cycles, periodic, oil_balance, ...), and only on the
/// cases that ended periodic unless --include-non-periodic.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory holding summary.parquet (and surfaces.parquet); results are written here.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Fit the cases that did not end periodic (summary column periodic = 0) too; by default they are left
    /// out of every fit and counted per load point in report.md and trends.parquet.
    #[arg(long)]
    pub include_non_periodic: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let options = topo::analyse::AnalyseOptions {
        include_non_periodic: a.include_non_periodic,
    };
    let r = topo::analyse::analyse_with(&a.out, &options)?;
    let fits = r.trends.rows.iter().filter(|x| x.term != "intercept").count();
    let failed: Vec<&topo::analyse::TrendRow> = r.trends.rows.iter().filter(|x| x.status == "error").collect();
    for f in &failed {
        eprintln!(
            "fit failed: {} vs {} ({}, load point {}): {}",
            f.output,
            f.predictor_set,
            f.dynamics,
            f.load_point.map_or_else(|| "pooled".to_string(), |l| l.to_string()),
            f.message
        );
    }
    for w in &r.plot_warnings {
        eprintln!("plot not written: {w}");
    }
    let not_periodic = r
        .summary
        .periodic
        .as_ref()
        .map_or(0, |p| p.iter().filter(|x| !**x).count());
    if not_periodic > 0 {
        eprintln!(
            "{not_periodic} of {} cases did not end periodic: {} (see report.md)",
            r.summary.surface_id.len(),
            if a.include_non_periodic {
                "fitted with the others (--include-non-periodic)"
            } else {
                "left out of the fits (--include-non-periodic fits them)"
            }
        );
    }
    println!(
        "analysed {} outputs x {} groups: {} slopes ({} fits failed) in {:.2} s -> {}, {} plots under {}, {}",
        r.summary.outputs.len(),
        r.summary.groups.len(),
        fits,
        failed.len(),
        t0.elapsed().as_secs_f64(),
        r.trends_path.display(),
        r.plots.len(),
        a.out.join("plots").join("trends").display(),
        r.report_path.display()
    );
    Ok(if failed.is_empty() && r.plot_warnings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
