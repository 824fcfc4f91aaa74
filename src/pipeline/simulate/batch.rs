//! Many cases (surface × load point) in parallel, resumable and shardable.
//!
//! Each finished case leaves two files under `out/`: its crank-angle traces
//! `traces/surface=<id>/lp<N>_2d.parquet` and its one-row summary `cases/<id>/lp<N>_2d.parquet`, whose
//! schema metadata records the case's input hash (surface scan file, characterisation settings, model
//! configuration, code version). A re-run skips a case whose summary carries the same hash; an interrupted
//! run leaves only whole files (atomic writes), so it resumes where it stopped. [`assemble_summary`] joins
//! the per-case summaries into `out/summary.parquet` (also across shards: `topo merge`).
use super::config::{LoadPoint, ModelConfig};
use super::{load_surface, simulate_case, summary_batch, traces_batch, SummaryRow, DYNAMICS_2D};
use crate::tables::{self, TableError};
use crate::{Error, Result};
use arrow_array::RecordBatch;
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// One case of a batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Case {
    /// Surface id.
    pub surface: String,
    /// Load point index (1-based).
    pub load_point: usize,
}

impl Case {
    /// `surface <id> load point <n>`.
    pub fn label(&self) -> String {
        format!("surface {} load point {}", self.surface, self.load_point)
    }
}

/// A deterministic slice `k` of `n` (1-based) of a case list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1..=n.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parse `K/N` (1 <= K <= N).
    ///
    /// # Errors
    /// [`Error::Case`] with the expected form.
    pub fn parse(s: &str) -> Result<Self> {
        let bad = || Error::Case {
            case: format!("--shard {s}"),
            detail: "expected K/N with 1 <= K <= N, e.g. 3/8".into(),
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// The shard of a Slurm job array: `SLURM_ARRAY_TASK_ID` (0- or 1-based as `SLURM_ARRAY_TASK_MIN`
    /// says) of `SLURM_ARRAY_TASK_COUNT`, if set.
    pub fn from_slurm() -> Option<Self> {
        let get = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<usize>().ok());
        let (id, count) = (get("SLURM_ARRAY_TASK_ID")?, get("SLURM_ARRAY_TASK_COUNT")?);
        let min = get("SLURM_ARRAY_TASK_MIN").unwrap_or(0);
        let k = id.checked_sub(min)? + 1;
        (k <= count).then_some(Shard { k, n: count })
    }

    /// Cases of this shard: every n-th case starting at k-1 (round robin keeps shards balanced when the
    /// list is sorted by surface).
    pub fn select(&self, cases: &[Case]) -> Vec<Case> {
        cases.iter().skip(self.k - 1).step_by(self.n).cloned().collect()
    }
}

/// What a batch did.
#[derive(Debug, Default)]
pub struct BatchReport {
    /// Cases run now.
    pub done: Vec<Case>,
    /// Cases skipped because their results are up to date.
    pub skipped: Vec<Case>,
    /// Failed cases with their message.
    pub failures: Vec<(Case, String)>,
    /// Crank-angle plots (SVG or PNG) that could not be drawn or written, each naming the file. The case's
    /// tables are complete; `--force` redraws.
    pub plot_warnings: Vec<String>,
}

/// Path of a case's traces table.
pub fn traces_path(out: &Path, c: &Case) -> PathBuf {
    out.join("traces")
        .join(format!("surface={}", c.surface))
        .join(format!("lp{}_{DYNAMICS_2D}.parquet", c.load_point))
}

/// Path of a case's one-row summary.
pub fn case_summary_path(out: &Path, c: &Case) -> PathBuf {
    out.join("cases")
        .join(&c.surface)
        .join(format!("lp{}_{DYNAMICS_2D}.parquet", c.load_point))
}

/// Metadata key of a case's input hash.
pub const META_INPUT_HASH: &str = "topo:input_hash";

/// The input hash of a case: the surface's scan file bytes, the characterisation settings, the model
/// configuration hash, the load point and the code version (package version and source-tree hash).
pub fn input_hash(cfg: &ModelConfig, scan: Option<&Path>, characterise_settings: Option<&Path>, c: &Case) -> String {
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(env!("TOPO_SOURCE_HASH").as_bytes());
    h.update(cfg.hash.as_bytes());
    for p in [scan, characterise_settings].into_iter().flatten() {
        h.update(std::fs::read(p).unwrap_or_default());
    }
    h.update(c.surface.as_bytes());
    h.update(c.load_point.to_le_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn stored_hash(path: &Path) -> Option<String> {
    let file = std::fs::File::open(path).ok()?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).ok()?;
    reader.schema().metadata().get(META_INPUT_HASH).cloned()
}

/// Inputs of a batch besides the model.
#[derive(Debug, Clone)]
pub struct BatchInputs {
    /// Output directory (reads the earlier stages' tables there).
    pub out: PathBuf,
    /// Scan file of each surface id (for the input hash), if known.
    pub scans: Vec<(String, PathBuf)>,
    /// Characterisation settings file (for the input hash).
    pub characterise_settings: Option<PathBuf>,
    /// Redo cases even when up to date.
    pub force: bool,
}

/// Run `cases` in parallel (rayon), skipping up-to-date ones unless `force`; `on_done(case, skipped)` after
/// each. A failed case is recorded and the rest finish.
///
/// # Errors
/// Only for failures that stop the whole batch (none at present: every failure is per case).
pub fn run_cases(
    cfg: &ModelConfig,
    cases: &[Case],
    inp: &BatchInputs,
    on_done: &(dyn Fn(&Case, bool) + Sync),
) -> Result<BatchReport> {
    // Surfaces load once each (flow factors, contact curve, σ), in parallel with the cases that use them.
    let mut ids: Vec<&str> = cases.iter().map(|c| c.surface.as_str()).collect();
    ids.sort();
    ids.dedup();
    let surfaces: Vec<(String, Result<super::SurfaceInputs>)> = ids
        .par_iter()
        .map(|id| (id.to_string(), load_surface(&inp.out, id, cfg)))
        .collect();
    let outcomes: Vec<(Case, std::result::Result<(bool, Vec<String>), String>)> = cases
        .par_iter()
        .map(|c| {
            let r = run_one(cfg, c, inp, &surfaces);
            if r.is_err() {
                // a failed case must not leave an older run's results to be assembled as if current
                let _ = std::fs::remove_file(case_summary_path(&inp.out, c));
                let _ = std::fs::remove_file(traces_path(&inp.out, c));
            }
            on_done(c, matches!(r, Ok((true, _))));
            (c.clone(), r.map_err(|e| e.to_string()))
        })
        .collect();
    let mut report = BatchReport::default();
    for (c, r) in outcomes {
        match r {
            Ok((true, _)) => report.skipped.push(c),
            Ok((false, w)) => {
                report.plot_warnings.extend(w);
                report.done.push(c);
            }
            Err(e) => report.failures.push((c, e)),
        }
    }
    Ok(report)
}

/// Run one case; Ok((true, _)) when skipped as up to date, else Ok((false, plot warnings)).
fn run_one(
    cfg: &ModelConfig,
    c: &Case,
    inp: &BatchInputs,
    surfaces: &[(String, Result<super::SurfaceInputs>)],
) -> Result<(bool, Vec<String>)> {
    let scan = inp
        .scans
        .iter()
        .find(|(id, _)| id == &c.surface)
        .map(|(_, p)| p.as_path());
    let hash = input_hash(cfg, scan, inp.characterise_settings.as_deref(), c);
    let summary_path = case_summary_path(&inp.out, c);
    if !inp.force && traces_path(&inp.out, c).exists() && stored_hash(&summary_path).as_deref() == Some(hash.as_str()) {
        return Ok((true, Vec::new()));
    }
    let surface = match surfaces.iter().find(|(id, _)| id == &c.surface) {
        Some((_, Ok(s))) => s,
        Some((_, Err(e))) => {
            return Err(Error::Case {
                case: c.label(),
                detail: format!("surface inputs: {e}"),
            })
        }
        None => {
            return Err(Error::Case {
                case: c.label(),
                detail: "surface not loaded".into(),
            })
        }
    };
    let lp: &LoadPoint = cfg
        .load_map
        .get(c.load_point.wrapping_sub(1))
        .ok_or_else(|| Error::Case {
            case: c.label(),
            detail: format!(
                "the load map has {} points (1..={})",
                cfg.load_map.len(),
                cfg.load_map.len()
            ),
        })?;
    let t0 = std::time::Instant::now();
    let result = simulate_case(cfg, surface, lp)?;
    if std::env::var_os("TOPO_CASE_LOG").is_some() {
        eprintln!(
            "case {} lp{}: {:.2} s, cycles {}, periodic {}, change {:.3e}, distance {:.3e}, iters {:.2}",
            c.surface,
            c.load_point,
            t0.elapsed().as_secs_f64(),
            result.cycles,
            result.periodic,
            result.periodic_change,
            result.periodic_distance,
            result.mean_iterations
        );
    }
    let traces = traces_batch(&result, &c.surface, lp, cfg)?;
    tables::write_parquet_atomic(&traces_path(&inp.out, c), &traces)?;
    let plot_warnings = write_trace_plots(&inp.out, c, &result);
    let row = SummaryRow::new(&result, surface, lp);
    let batch = summary_batch(&[row], cfg)?;
    let batch = with_metadata(batch, META_INPUT_HASH, hash);
    // summary last: its presence with the hash marks the case as complete
    tables::write_parquet_atomic(&summary_path, &batch)?;
    Ok((false, plot_warnings))
}

/// Path of a case's crank-angle plot `what` (`film`, `friction`, `land_pressure`), SVG; the PNG has the same
/// name with `.png`.
pub fn trace_plot_path(out: &Path, c: &Case, what: &str) -> PathBuf {
    out.join("plots")
        .join("traces")
        .join(&c.surface)
        .join(format!("lp{}_{what}.svg", c.load_point))
}

/// Crank-angle plots of a case, SVG and PNG: minimum film and friction per ring, inter-ring pressures.
/// Returns one message per figure that could not be drawn or written (naming the file); the others are
/// written regardless.
fn write_trace_plots(out: &Path, c: &Case, r: &crate::physics::ring_pack::RingPackResult) -> Vec<String> {
    use crate::plot::{LinePlot, Series};
    let per_ring = |f: &dyn Fn(&crate::physics::ring_pack::RingTrace) -> f64| -> Vec<Series> {
        r.rings
            .iter()
            .enumerate()
            .map(|(i, ring)| Series {
                label: format!("{} ring", ring.name),
                points: r.trace.iter().map(|t| (t.crank_angle_deg, f(&t.rings[i]))).collect(),
                markers: false,
            })
            .collect()
    };
    let lands = |k: usize, name: &str| Series {
        label: name.to_string(),
        points: r
            .trace
            .iter()
            .map(|t| (t.crank_angle_deg, t.p_lands[k] * 1e-5))
            .collect(),
        markers: false,
    };
    let title = |what: &str| format!("{what}: surface {}, load point {}", c.surface, c.load_point);
    let plots = [
        (
            "film",
            LinePlot {
                title: title("Minimum film"),
                x_label: "crank angle [deg], 0 = firing TDC".into(),
                y_label: "h_min [µm]".into(),
                series: per_ring(&|t| t.h_min * 1e6),
                log_y: false,
            },
        ),
        (
            "friction",
            LinePlot {
                title: title("Friction force"),
                x_label: "crank angle [deg], 0 = firing TDC".into(),
                y_label: "friction on the ring [N], + toward the crank".into(),
                series: per_ring(&|t| t.friction),
                log_y: false,
            },
        ),
        (
            "land_pressure",
            LinePlot {
                title: title("Inter-ring pressures"),
                x_label: "crank angle [deg], 0 = firing TDC".into(),
                y_label: "absolute pressure [bar]".into(),
                series: vec![lands(1, "2nd land"), lands(2, "3rd land")],
                log_y: false,
            },
        ),
    ];
    let mut warnings = Vec::new();
    for (what, plot) in plots {
        if let Err(e) = crate::plot::write_figure(&trace_plot_path(out, c, what), &plot) {
            warnings.push(format!("{}: {e}", c.label()));
        }
    }
    warnings
}

fn with_metadata(batch: RecordBatch, key: &str, value: String) -> RecordBatch {
    let mut md = batch.schema().metadata().clone();
    md.insert(key.to_string(), value);
    let schema = std::sync::Arc::new(batch.schema().as_ref().clone().with_metadata(md));
    RecordBatch::try_new(schema, batch.columns().to_vec()).unwrap_or(batch)
}

/// Join every per-case summary under each of `dirs` (`<dir>/cases/*/*.parquet`) into
/// `out/summary.parquet`, sorted by surface and load point; returns the number of rows.
///
/// # Errors
/// [`Error::Table`] when a summary cannot be read or the summaries have different columns.
pub fn assemble_summary(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    let mut files = Vec::new();
    for d in dirs {
        let cases = d.join("cases");
        let Ok(rd) = std::fs::read_dir(&cases) else { continue };
        for s in rd.filter_map(|e| e.ok()) {
            if let Ok(inner) = std::fs::read_dir(s.path()) {
                files.extend(
                    inner
                        .filter_map(|e| e.ok())
                        .map(|e| e.path())
                        .filter(|p| p.extension().is_some_and(|x| x == "parquet")),
                );
            }
        }
    }
    let mut batches = Vec::new();
    for f in &files {
        batches.push((f.clone(), tables::read_parquet(f)?));
    }
    if batches.is_empty() {
        return Ok(0);
    }
    // one row per (surface, load point, dynamics): the first directory that has a case wins
    let key = |b: &RecordBatch, p: &Path| -> Result<(String, i64)> {
        let s = tables::column_str(b, tables::simulate::SURFACE_ID.name, p)?;
        let lp = b
            .column_by_name(tables::simulate::LOAD_POINT.name)
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::Int64Array>())
            .map(|a| a.value(0))
            .ok_or_else(|| TableError::Column {
                path: p.to_path_buf(),
                column: tables::simulate::LOAD_POINT.name.into(),
                detail: "missing or not Int64".into(),
            })?;
        Ok((s.first().cloned().unwrap_or_default(), lp))
    };
    let mut keyed = Vec::new();
    for (p, b) in batches {
        keyed.push((key(&b, &p)?, p, b));
    }
    keyed.sort_by(|a, b| a.0.cmp(&b.0));
    keyed.dedup_by(|later, earlier| later.0 == earlier.0);
    let schema = keyed[0].2.schema();
    let mut parts = Vec::new();
    for (_, p, b) in &keyed {
        if b.schema().fields() != schema.fields() {
            return Err(Error::Table(TableError::Column {
                path: p.clone(),
                column: "*".into(),
                detail: "columns differ from the other cases' summaries (mixed code versions? re-run with --force)"
                    .into(),
            }));
        }
        parts.push(b.clone());
    }
    let mut md = schema.metadata().clone();
    md.remove(META_INPUT_HASH);
    let schema = std::sync::Arc::new(schema.as_ref().clone().with_metadata(md));
    let joined = arrow_select::concat::concat_batches(&schema, &parts).map_err(|e| {
        Error::Table(TableError::Encode {
            path: out.join("summary.parquet"),
            detail: e.to_string(),
        })
    })?;
    tables::write_parquet_atomic(&out.join("summary.parquet"), &joined)?;
    Ok(joined.num_rows())
}
