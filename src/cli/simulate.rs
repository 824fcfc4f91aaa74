//! `topo simulate` and `topo merge`.
use super::{characterise, ingest, progress, synth};
use anyhow::Context;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use topo::pipeline::simulate::batch::{assemble_summary, run_cases, BatchInputs, Case, Shard};
use topo::pipeline::simulate::config::ModelConfig;

/// The ring pack (top, 2nd and oil control ring) over engine cycles with 2D ring dynamics.
///
/// For each case (surface × load point) writes OUT/traces/surface=<id>/lp<N>_2d.parquet (crank-angle
/// traces: film, pressures, forces, friction, gas flows, lift, twist; units in the column names and the
/// schema metadata, with the model configuration hash), OUT/cases/<id>/lp<N>_2d.parquet (its summary row)
/// and joins all case summaries into OUT/summary.parquet (friction power and FMEP per ring, minimum films,
/// wear rates, oil consumption, blow-by, 2nd-land pressure, and the surface's roughness parameters).
///
/// Cases whose inputs (scan file, settings, model configuration, code version) are unchanged are skipped;
/// an interrupted run resumes. Reads OUT/surfaces.parquet, OUT/flow_factors.parquet and
/// OUT/contact_curves.parquet (`--all` runs ingest and characterise first when their inputs changed).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Surface ids to simulate (repeatable). Default with --all: every surface.
    #[arg(long = "surface", value_name = "ID")]
    pub surfaces: Vec<String>,
    /// Load points of pipelines/loadmap.toml, 1-based (repeatable). Default: all.
    #[arg(long = "load-point", value_name = "N")]
    pub load_points: Vec<usize>,
    /// The whole pipeline for every scan in SURFACES at every load point: synth (when SURFACES holds no
    /// scan) -> ingest -> characterise -> simulate, each stage skipped when its inputs have not changed.
    #[arg(long)]
    pub all: bool,
    /// Folder of scans for --all.
    #[arg(long = "surfaces-dir", default_value = "surfaces")]
    pub surfaces_dir: PathBuf,
    /// Folder of the model files (engine.toml, ringpack.toml, lubricant.toml, loadmap.toml, simulate.toml).
    #[arg(long, default_value = "pipelines")]
    pub config: PathBuf,
    /// A calibration overlay (`topo calibrate`'s OUT/calibration/calibrated.toml) applied over the model
    /// files; it enters the cases' input hash.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Redo cases (and with --all, stages) even when up to date.
    #[arg(long)]
    pub force: bool,
    /// Run only slice K of N of the cases (deterministic round robin), e.g. `--shard 3/8`; read from
    /// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT when not given inside a Slurm job array. Join the
    /// shards' results with `topo merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

fn hash_files(files: &[PathBuf]) -> String {
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(env!("TOPO_SOURCE_HASH").as_bytes());
    for f in files {
        h.update(f.display().to_string().as_bytes());
        h.update(std::fs::read(f).unwrap_or_default());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Whether a stage's stamp under OUT/.stamps matches `hash`.
fn up_to_date(out: &Path, stage: &str, hash: &str, outputs: &[&str]) -> bool {
    outputs.iter().all(|o| out.join(o).exists())
        && std::fs::read_to_string(out.join(".stamps").join(stage)).is_ok_and(|s| s.trim() == hash)
}

fn stamp(out: &Path, stage: &str, hash: &str) -> anyhow::Result<()> {
    let p = out.join(".stamps").join(stage);
    topo::tables::write_bytes_atomic(&p, hash.as_bytes())?;
    Ok(())
}

/// Run a stage unless its stamp matches `hash` and its outputs exist (or `--force`); stamp it on success.
fn run_stage(
    a: &Args,
    stage: &str,
    hash: &str,
    outputs: &[&str],
    run: impl FnOnce() -> anyhow::Result<ExitCode>,
) -> anyhow::Result<ExitCode> {
    if !a.force && up_to_date(&a.out, stage, hash, outputs) {
        if !a.quiet {
            println!("{stage}: up to date");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let code = run()?;
    if code == ExitCode::SUCCESS {
        stamp(&a.out, stage, hash)?;
    }
    Ok(code)
}

/// synth (if needed) -> ingest -> characterise, each skipped when its inputs are unchanged. Returns the
/// worst exit code.
fn earlier_stages(a: &Args) -> anyhow::Result<ExitCode> {
    let has_scans = std::fs::read_dir(&a.surfaces_dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .any(|e| topo::formats::is_supported(&e.path()))
        })
        .unwrap_or(false);
    if !has_scans {
        let code = synth::run(synth::Args {
            config: PathBuf::from("pipelines/synth.toml"),
            out: a.surfaces_dir.clone(),
            only: vec![],
            npy: false,
            preview: false,
        })?;
        if code != ExitCode::SUCCESS {
            return Ok(code);
        }
    }
    let mut worst = ExitCode::SUCCESS;
    let mut scans = topo::pipeline::ingest::collect_inputs(std::slice::from_ref(&a.surfaces_dir))?;
    scans.sort();
    let ingest_cfg = PathBuf::from("pipelines/ingest.toml");
    let ingest_hash = hash_files(&[scans, vec![ingest_cfg]].concat());
    let code = run_stage(a, "ingest", &ingest_hash, &["surfaces.parquet"], || {
        ingest::run(ingest::Args {
            inputs: vec![a.surfaces_dir.clone()],
            config: None,
            lc: None,
            spacing: None,
            exclude_annotated: false,
            out: a.out.clone(),
            quiet: a.quiet,
        })
    })?;
    if code != ExitCode::SUCCESS {
        worst = code;
    }
    let char_cfg = PathBuf::from("pipelines/characterise.toml");
    let char_hash = hash_files(&[a.out.join(".stamps").join("ingest"), char_cfg.clone()]);
    let outputs = ["flow_factors.parquet", "contact_curves.parquet"];
    let code = run_stage(a, "characterise", &char_hash, &outputs, || {
        characterise::run(characterise::Args {
            config: char_cfg.clone(),
            surfaces: vec![],
            out: a.out.clone(),
            quiet: a.quiet,
        })
    })?;
    if code != ExitCode::SUCCESS {
        worst = code;
    }
    Ok(worst)
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let overlay = a
        .calibration
        .as_deref()
        .map(topo::pipeline::simulate::overlay::Overlay::read)
        .transpose()?;
    let cfg = ModelConfig::load_with(&a.config, overlay.as_ref())?;
    let mut worst = ExitCode::SUCCESS;
    if a.all {
        worst = earlier_stages(&a)?;
    } else if a.surfaces.is_empty() {
        anyhow::bail!("name the surfaces with --surface ID (repeatable), or run every surface with --all");
    }
    // Surfaces and their scan files from the ingest table.
    let table = a.out.join("surfaces.parquet");
    let batch =
        topo::tables::read_parquet(&table).with_context(|| "reading the ingest table (run `topo ingest` first)")?;
    let ids = topo::tables::column_str(&batch, "surface_id", &table)?;
    let sources = topo::tables::column_str(&batch, "source", &table)?;
    for s in &a.surfaces {
        anyhow::ensure!(
            ids.contains(s),
            "surface {s} is not in {} (ingest it first)",
            table.display()
        );
    }
    let chosen: Vec<&String> = ids
        .iter()
        .filter(|id| a.surfaces.is_empty() || a.surfaces.contains(id))
        .collect();
    let n_lp = cfg.load_map.len();
    for &n in &a.load_points {
        anyhow::ensure!(
            (1..=n_lp).contains(&n),
            "--load-point {n}: {} has {n_lp} load points (1..={n_lp})",
            a.config.join("loadmap.toml").display()
        );
    }
    let lps: Vec<usize> = if a.load_points.is_empty() {
        (1..=n_lp).collect()
    } else {
        a.load_points.clone()
    };
    let cases: Vec<Case> = chosen
        .iter()
        .flat_map(|id| {
            lps.iter().map(|&lp| Case {
                surface: (*id).clone(),
                load_point: lp,
            })
        })
        .collect();
    let shard = match &a.shard {
        Some(s) => Some(Shard::parse(s)?),
        None => Shard::from_slurm(),
    };
    let cases = match shard {
        Some(s) => {
            println!(
                "shard {}/{}: {} of {} cases",
                s.k,
                s.n,
                s.select(&cases).len(),
                cases.len()
            );
            s.select(&cases)
        }
        None => cases,
    };
    let inputs = BatchInputs {
        out: a.out.clone(),
        scans: ids.iter().cloned().zip(sources.iter().map(PathBuf::from)).collect(),
        characterise_settings: Some(PathBuf::from("pipelines/characterise.toml")),
        force: a.force,
    };
    let pb = progress::bar(cases.len() as u64, "simulate", a.quiet);
    let t1 = std::time::Instant::now();
    let report = run_cases(&cfg, &cases, &inputs, &|c, skipped| {
        pb.set_message(format!(
            "{} lp{}{}",
            c.surface,
            c.load_point,
            if skipped { " (up to date)" } else { "" }
        ));
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    for (c, e) in &report.failures {
        eprintln!("failed: {}: {e}", c.label());
    }
    for w in &report.plot_warnings {
        eprintln!("plot not written: {w}");
    }
    let rows = assemble_summary(std::slice::from_ref(&a.out), &a.out)?;
    println!(
        "simulated {} cases ({} up to date, {} failed) in {:.1} s; {} rows -> {}; traces under {}",
        report.done.len(),
        report.skipped.len(),
        report.failures.len(),
        t1.elapsed().as_secs_f64(),
        rows,
        a.out.join("summary.parquet").display(),
        a.out.join("traces").display()
    );
    if a.all {
        println!("topo simulate --all: done in {:.1} s", t0.elapsed().as_secs_f64());
    }
    if !report.failures.is_empty() || !report.plot_warnings.is_empty() {
        worst = ExitCode::from(1);
    }
    Ok(worst)
}

/// Join the results of several output directories (shards) into one.
///
/// Reads <FROM>/cases/*/*.parquet of every --from directory, writes OUT/summary.parquet, and copies each
/// shard's traces into OUT/traces/ (when OUT is not the shard's own directory).
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard output directories (repeatable).
    #[arg(long = "from", value_name = "DIR", required = true)]
    pub from: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

fn copy_tree(from: &Path, to: &Path) -> anyhow::Result<usize> {
    let mut n = 0;
    if !from.exists() {
        return Ok(0);
    }
    for e in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let e = e?;
        let target = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            n += copy_tree(&e.path(), &target)?;
        } else {
            let bytes = std::fs::read(e.path()).with_context(|| format!("reading {}", e.path().display()))?;
            topo::tables::write_bytes_atomic(&target, &bytes)?;
            n += 1;
        }
    }
    Ok(n)
}

pub fn merge(a: MergeArgs) -> anyhow::Result<ExitCode> {
    let mut files = 0;
    for d in &a.from {
        anyhow::ensure!(
            d.join("cases").is_dir(),
            "{}: no cases/ folder (not a `topo simulate` output)",
            d.display()
        );
        if d.canonicalize().ok() != a.out.canonicalize().ok() {
            files += copy_tree(&d.join("traces"), &a.out.join("traces"))?;
            files += copy_tree(&d.join("cases"), &a.out.join("cases"))?;
        }
    }
    let rows = assemble_summary(&a.from, &a.out)?;
    println!(
        "merged {} shards: {rows} summary rows, {files} files copied -> {}",
        a.from.len(),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
