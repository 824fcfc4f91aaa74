//! Engine-bench data in: one bench folder read, validated and held in SI (issue 15 §1).
//!
//! A bench folder holds any of four channels, each as CSV or as Parquet with the same columns:
//!
//! | file | columns | content |
//! |---|---|---|
//! | `blowby.csv` | `load_point, rpm, load_pct, blowby_l_min` | one row per load point; l/min at 0 °C, 1.01325 bar |
//! | `p2ndland.csv` | `load_point, crank_deg, p_bar` | 2nd-land pressure, absolute |
//! | `pcyl.csv` | `load_point, crank_deg, p_bar` | cylinder pressure, absolute |
//! | `friction.csv` | `load_point, crank_deg, friction_N` | floating-liner force, + toward the cylinder head |
//!
//! and an optional `bench.toml` ([`config`]). Traces: firing TDC = 0°, one full cycle on [−360°, 360°)
//! (or [0°, 720°) when `bench.toml` says so) at a uniform step, each load point's rows together and in
//! increasing crank angle. Every file present must hold the same load points. Any violation is a
//! [`BenchError`] naming the file, and where it applies the row and column, with the fix.
//!
//! Inside, everything is SI: crank angles in radians (firing TDC 0, [−π·2, π·2)), pressures in Pa, force
//! in N, speed in rad/s, load as a fraction, blow-by in m³/s at normal conditions.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

pub mod config;
pub mod convert;
pub mod noise;
mod table;

pub use config::{BenchConfig, CrankConvention, FrictionRings, GivenNoise, LoadPointTemperatures, Ring};
use table::RawTable;

/// Bench data could not be read or is not valid; every variant names the file (and row and column where
/// one applies) and what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A file or the folder could not be read.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The folder is missing, holds no bench file, or holds a channel twice.
    #[error("{}: {detail}", .dir.display())]
    Folder {
        /// The bench folder.
        dir: PathBuf,
        /// What is wrong and the fix.
        detail: String,
    },
    /// The header does not name exactly the expected columns, or a column has the wrong type.
    #[error("{}: {detail}", .file.display())]
    Columns {
        /// The bench file.
        file: PathBuf,
        /// Missing and extra columns, the expected set.
        detail: String,
    },
    /// One value is malformed or out of its physical range.
    #[error("{}: row {row}{}, column `{column}`: {detail}", .file.display(), line_text(.line))]
    Value {
        /// The bench file.
        file: PathBuf,
        /// 1-based data row (the header is not counted).
        row: usize,
        /// 1-based line in a CSV file.
        line: Option<usize>,
        /// The column.
        column: String,
        /// What is wrong and what is allowed.
        detail: String,
    },
    /// One load point's trace as a whole is unusable (does not cover the cycle, too few samples).
    #[error("{}: load point {load_point} (rows {first_row}..{last_row}): {detail}", .file.display())]
    Trace {
        /// The bench file.
        file: PathBuf,
        /// The load point.
        load_point: u32,
        /// 1-based data row of its first sample.
        first_row: usize,
        /// 1-based data row of its last sample.
        last_row: usize,
        /// What is wrong and the fix.
        detail: String,
    },
    /// The files do not hold the same load points.
    #[error("{}: {detail}", .file.display())]
    LoadPoints {
        /// The file that lacks a load point (or `bench.toml` naming one no file has).
        file: PathBuf,
        /// Which load point, where it is present.
        detail: String,
    },
    /// `bench.toml` is malformed, has an unknown key or a value out of range.
    #[error("{}: {detail}", .file.display())]
    Config {
        /// `bench.toml`.
        file: PathBuf,
        /// The key and what is wrong (the TOML parser's position where it has one).
        detail: String,
    },
    /// A Parquet file could not be decoded.
    #[error("{}: {detail}", .file.display())]
    Parquet {
        /// The bench file.
        file: PathBuf,
        /// Cause.
        detail: String,
    },
    /// Valid bench data lack what a conversion needs (e.g. a load map without `blowby.csv`).
    #[error("{}: {detail}", .dir.display())]
    Conversion {
        /// The bench folder.
        dir: PathBuf,
        /// What is missing and the fix.
        detail: String,
    },
}

fn line_text(line: &Option<usize>) -> String {
    line.map(|l| format!(" (line {l})")).unwrap_or_default()
}

/// The measured channels of a bench folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BenchChannel {
    /// Blow-by per load point (`blowby.csv`).
    Blowby,
    /// 2nd-land pressure trace (`p2ndland.csv`).
    SecondLand,
    /// Cylinder pressure trace (`pcyl.csv`).
    Cylinder,
    /// Floating-liner friction force trace (`friction.csv`).
    Friction,
}

impl BenchChannel {
    /// All four, in file order.
    pub const ALL: [BenchChannel; 4] = [
        BenchChannel::Blowby,
        BenchChannel::SecondLand,
        BenchChannel::Cylinder,
        BenchChannel::Friction,
    ];
    /// The three crank-angle traces.
    pub const TRACES: [BenchChannel; 3] = [BenchChannel::SecondLand, BenchChannel::Cylinder, BenchChannel::Friction];

    /// File name without extension (`.csv` or `.parquet`).
    pub fn file_stem(self) -> &'static str {
        match self {
            BenchChannel::Blowby => "blowby",
            BenchChannel::SecondLand => "p2ndland",
            BenchChannel::Cylinder => "pcyl",
            BenchChannel::Friction => "friction",
        }
    }

    /// What the channel measures.
    pub fn description(self) -> &'static str {
        match self {
            BenchChannel::Blowby => "blow-by",
            BenchChannel::SecondLand => "2nd-land pressure",
            BenchChannel::Cylinder => "cylinder pressure",
            BenchChannel::Friction => "friction force",
        }
    }

    /// The file's columns.
    pub fn columns(self) -> &'static [&'static str] {
        match self {
            BenchChannel::Blowby => &["load_point", "rpm", "load_pct", "blowby_l_min"],
            BenchChannel::SecondLand | BenchChannel::Cylinder => &["load_point", "crank_deg", "p_bar"],
            BenchChannel::Friction => &["load_point", "crank_deg", "friction_N"],
        }
    }

    /// The unit of the channel's values in the files (and of its noise σ in `bench.toml`).
    pub fn file_unit(self) -> &'static str {
        match self {
            BenchChannel::Blowby => "l/min",
            BenchChannel::SecondLand | BenchChannel::Cylinder => "bar",
            BenchChannel::Friction => "N",
        }
    }

    /// Factor from the file unit to SI (Pa, N, m³/s).
    pub fn to_si(self) -> f64 {
        match self {
            BenchChannel::Blowby => 1e-3 / 60.0,
            BenchChannel::SecondLand | BenchChannel::Cylinder => 1e5,
            BenchChannel::Friction => 1.0,
        }
    }

    /// Physical range of a trace sample in the file unit, and why.
    fn sample_range(self) -> (f64, f64, &'static str) {
        match self {
            // Absolute pressures: > 0; 400 bar is above any engine's firing pressure (a file in Pa or kPa
            // lands far above it, a gauge-pressure file at or below 0).
            BenchChannel::SecondLand | BenchChannel::Cylinder => (
                0.0,
                400.0,
                "an absolute pressure in bar in (0, 400] (gauge pressure? add the ambient; Pa or kPa? convert to bar)",
            ),
            // A ring pack's friction is some 10..1000 N; 20 kN is beyond any ring-liner contact.
            BenchChannel::Friction => (
                -20_000.0,
                20_000.0,
                "a force in N within ±20000 (kN or mN? convert to N)",
            ),
            BenchChannel::Blowby => unreachable!("blow-by is not a trace"),
        }
    }
}

/// One load point's crank-angle trace on a uniform grid over the full cycle: sample i at angle
/// `start + i·step`, firing TDC 0, `values.len()·step` = 4π.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Angle of the first sample, rad, in [−2π, −2π + step).
    pub start: f64,
    /// Uniform step, rad (4π / number of samples).
    pub step: f64,
    /// Samples, SI (Pa or N).
    pub values: Vec<f64>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no samples (never, for a validated trace).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Crank angle of sample `i`, degrees.
    pub fn angle_deg(&self, i: usize) -> f64 {
        (self.start + i as f64 * self.step).to_degrees()
    }

    /// All crank angles, degrees.
    pub fn angles_deg(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.angle_deg(i)).collect()
    }
}

/// One load point's trace of a channel.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadPointTrace {
    /// The bench's load-point number.
    pub load_point: u32,
    /// The trace.
    pub trace: Trace,
}

/// One trace channel of the folder: a trace per load point.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceSet {
    /// Which channel.
    pub channel: BenchChannel,
    /// The file read.
    pub source: PathBuf,
    /// Sorted by load point.
    pub traces: Vec<LoadPointTrace>,
}

impl TraceSet {
    /// The trace of `load_point`, if present.
    pub fn trace(&self, load_point: u32) -> Option<&Trace> {
        self.traces
            .iter()
            .find(|t| t.load_point == load_point)
            .map(|t| &t.trace)
    }
}

/// One row of `blowby.csv`, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlowbyPoint {
    /// The bench's load-point number.
    pub load_point: u32,
    /// Engine speed, rad/s.
    pub speed: f64,
    /// Load fraction (1 = 100 %).
    pub load: f64,
    /// Blow-by, m³/s at 0 °C and 1.01325 bar.
    pub blowby: f64,
}

/// The blow-by channel: one point per load point.
#[derive(Debug, Clone, PartialEq)]
pub struct BlowbyTable {
    /// The file read.
    pub source: PathBuf,
    /// Sorted by load point.
    pub points: Vec<BlowbyPoint>,
}

/// A validated bench folder.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchData {
    /// The folder.
    pub dir: PathBuf,
    /// `bench.toml` if present.
    pub config_file: Option<PathBuf>,
    /// Its contents, or the defaults.
    pub config: BenchConfig,
    /// `blowby.csv`.
    pub blowby: Option<BlowbyTable>,
    /// `p2ndland.csv`.
    pub second_land: Option<TraceSet>,
    /// `pcyl.csv`.
    pub cylinder: Option<TraceSet>,
    /// `friction.csv`.
    pub friction: Option<TraceSet>,
}

/// Fewest samples a cycle may have (a 45° step); noise estimation and any comparison need far more, but
/// that is the caller's judgement, not a validity rule.
const MIN_TRACE_SAMPLES: usize = 16;

impl BenchData {
    /// Read and validate the bench folder `dir`.
    ///
    /// # Errors
    /// [`BenchError`] naming the file, row and column of the first problem found.
    pub fn read(dir: &Path) -> Result<Self, BenchError> {
        if !dir.is_dir() {
            return Err(BenchError::Folder {
                dir: dir.to_path_buf(),
                detail: "not a directory: give the bench folder holding blowby.csv, p2ndland.csv, pcyl.csv, \
                         friction.csv (any of them) and optionally bench.toml"
                    .into(),
            });
        }
        let toml_path = dir.join("bench.toml");
        let (config_file, config) = if toml_path.exists() {
            (Some(toml_path.clone()), config::read_bench_toml(&toml_path)?)
        } else {
            (None, BenchConfig::default())
        };
        let blowby = match locate(dir, BenchChannel::Blowby)? {
            Some(raw) => Some(parse_blowby(&raw)?),
            None => None,
        };
        let read_traces = |channel| -> Result<Option<TraceSet>, BenchError> {
            match locate(dir, channel)? {
                Some(raw) => Ok(Some(parse_traces(&raw, channel, &config.crank)?)),
                None => Ok(None),
            }
        };
        let second_land = read_traces(BenchChannel::SecondLand)?;
        let cylinder = read_traces(BenchChannel::Cylinder)?;
        let friction = read_traces(BenchChannel::Friction)?;
        let data = BenchData {
            dir: dir.to_path_buf(),
            config_file,
            config,
            blowby,
            second_land,
            cylinder,
            friction,
        };
        if BenchChannel::ALL.iter().all(|&c| !data.has(c)) {
            return Err(BenchError::Folder {
                dir: dir.to_path_buf(),
                detail: "no bench file: expected any of blowby, p2ndland, pcyl, friction as .csv or .parquet".into(),
            });
        }
        data.check_load_points()?;
        Ok(data)
    }

    /// Whether the folder has `channel`.
    pub fn has(&self, channel: BenchChannel) -> bool {
        match channel {
            BenchChannel::Blowby => self.blowby.is_some(),
            c => self.traces(c).is_some(),
        }
    }

    /// The trace set of a trace channel (`None` for blow-by or when absent).
    pub fn traces(&self, channel: BenchChannel) -> Option<&TraceSet> {
        match channel {
            BenchChannel::Blowby => None,
            BenchChannel::SecondLand => self.second_land.as_ref(),
            BenchChannel::Cylinder => self.cylinder.as_ref(),
            BenchChannel::Friction => self.friction.as_ref(),
        }
    }

    /// The file a channel was read from.
    pub fn source(&self, channel: BenchChannel) -> Option<&Path> {
        match channel {
            BenchChannel::Blowby => self.blowby.as_ref().map(|b| b.source.as_path()),
            c => self.traces(c).map(|t| t.source.as_path()),
        }
    }

    /// The load points (the same in every file present), ascending.
    pub fn load_points(&self) -> Vec<u32> {
        self.load_point_sets()
            .first()
            .map(|(_, s)| s.iter().copied().collect())
            .unwrap_or_default()
    }

    /// The measured temperatures of `load_point`, if `bench.toml` gives any.
    pub fn temperatures(&self, load_point: u32) -> Option<&LoadPointTemperatures> {
        self.config.temperatures.iter().find(|t| t.load_point == load_point)
    }

    fn load_point_sets(&self) -> Vec<(&Path, BTreeSet<u32>)> {
        let mut sets = Vec::new();
        if let Some(b) = &self.blowby {
            sets.push((b.source.as_path(), b.points.iter().map(|p| p.load_point).collect()));
        }
        for c in BenchChannel::TRACES {
            if let Some(t) = self.traces(c) {
                sets.push((t.source.as_path(), t.traces.iter().map(|t| t.load_point).collect()));
            }
        }
        sets
    }

    fn check_load_points(&self) -> Result<(), BenchError> {
        let sets = self.load_point_sets();
        let all: BTreeSet<u32> = sets.iter().flat_map(|(_, s)| s.iter().copied()).collect();
        for (file, set) in &sets {
            if let Some(&lp) = all.difference(set).next() {
                let holders: Vec<String> = sets
                    .iter()
                    .filter(|(_, s)| s.contains(&lp))
                    .map(|(f, _)| file_name(f))
                    .collect();
                return Err(BenchError::LoadPoints {
                    file: file.to_path_buf(),
                    detail: format!(
                        "load point {lp} is in {} but absent from this file: every file needs the same load points",
                        holders.join(", ")
                    ),
                });
            }
        }
        if let (Some(path), Some(t)) = (
            &self.config_file,
            self.config.temperatures.iter().find(|t| !all.contains(&t.load_point)),
        ) {
            return Err(BenchError::LoadPoints {
                file: path.clone(),
                detail: format!(
                    "[[temperatures]] names load point {}, which no bench file has (load points: {})",
                    t.load_point,
                    all.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
                ),
            });
        }
        Ok(())
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The channel's file in `dir` (CSV or Parquet), read; `None` when neither exists.
fn locate(dir: &Path, channel: BenchChannel) -> Result<Option<RawTable>, BenchError> {
    let stem = channel.file_stem();
    let csv = dir.join(format!("{stem}.csv"));
    let parquet = dir.join(format!("{stem}.parquet"));
    match (csv.exists(), parquet.exists()) {
        (true, true) => Err(BenchError::Folder {
            dir: dir.to_path_buf(),
            detail: format!("both {stem}.csv and {stem}.parquet: keep one (which is the measurement is ambiguous)"),
        }),
        (true, false) => Ok(Some(table::read_csv(&csv, channel.columns())?)),
        (false, true) => Ok(Some(table::read_parquet(&parquet, channel.columns())?)),
        (false, false) => Ok(None),
    }
}

/// The load-point number of data row `r`: an integer ≥ 1.
fn load_point_at(raw: &RawTable, r: usize) -> Result<u32, BenchError> {
    let v = raw.column("load_point")[r];
    if v.fract() != 0.0 || v < 1.0 || v > 1e6 {
        return Err(raw.error_at(r, "load_point", format!("{v}: a load point is an integer >= 1")));
    }
    Ok(v as u32)
}

/// Check `v` (column `col`, row `r`) against [lo, hi].
fn in_range(raw: &RawTable, r: usize, col: &str, lo: f64, hi: f64, what: &str) -> Result<f64, BenchError> {
    let v = raw.column(col)[r];
    if v < lo || v > hi {
        return Err(raw.error_at(r, col, format!("{v} is out of range: need {what}")));
    }
    Ok(v)
}

fn parse_blowby(raw: &RawTable) -> Result<BlowbyTable, BenchError> {
    let mut points: Vec<(BlowbyPoint, usize)> = Vec::with_capacity(raw.len());
    for r in 0..raw.len() {
        let load_point = load_point_at(raw, r)?;
        if let Some((_, first)) = points.iter().find(|(p, _)| p.load_point == load_point) {
            return Err(raw.error_at(
                r,
                "load_point",
                format!(
                    "load point {load_point} appears again (first in row {}): one row per load point",
                    first + 1
                ),
            ));
        }
        // Speed and load bounds as the load map's (10..2000 rad/s, 0..2); blow-by of a running engine:
        // 0..1000 l/min (a heavy-duty diesel's is some 10..100).
        let rpm = in_range(raw, r, "rpm", 100.0, 10_000.0, "an engine speed in rpm in [100, 10000]")?;
        let load_pct = in_range(raw, r, "load_pct", 0.0, 200.0, "a load in % in [0, 200]")?;
        let blowby = in_range(raw, r, "blowby_l_min", 0.0, 1000.0, "a blow-by in l/min in [0, 1000]")?;
        points.push((
            BlowbyPoint {
                load_point,
                speed: rpm * std::f64::consts::PI / 30.0,
                load: load_pct / 100.0,
                blowby: blowby * BenchChannel::Blowby.to_si(),
            },
            r,
        ));
    }
    if points.is_empty() {
        return Err(BenchError::Columns {
            file: raw.file.clone(),
            detail: "no data rows: one row per load point expected".into(),
        });
    }
    let mut points: Vec<BlowbyPoint> = points.into_iter().map(|(p, _)| p).collect();
    points.sort_by_key(|p| p.load_point);
    Ok(BlowbyTable {
        source: raw.file.clone(),
        points,
    })
}

/// Relative tolerance on a single crank-angle step against the trace's mean step: written angles are
/// rounded (a 1/3° step printed to 3 decimals deviates by 0.3 %); a missing or doubled sample deviates
/// by 100 %.
const STEP_TOLERANCE: f64 = 0.05;

fn parse_traces(raw: &RawTable, channel: BenchChannel, crank: &CrankConvention) -> Result<TraceSet, BenchError> {
    let value_col = channel.columns()[2];
    let (lo, hi, what) = channel.sample_range();
    let lo_deg = crank.range_start_deg;
    let hi_deg = lo_deg + 720.0;
    let angles = raw.column("crank_deg");
    let values = raw.column(value_col);
    // Contiguous row ranges per load point, in file order.
    let mut groups: Vec<(u32, usize, usize)> = Vec::new();
    for r in 0..raw.len() {
        let lp = load_point_at(raw, r)?;
        let v = values[r];
        let physical = match channel {
            BenchChannel::Friction => (lo..=hi).contains(&v),
            _ => v > lo && v <= hi,
        };
        if !physical {
            return Err(raw.error_at(r, value_col, format!("{v} is out of range: need {what}")));
        }
        let a = angles[r];
        if !(a >= lo_deg && a < hi_deg) {
            return Err(raw.error_at(
                r,
                "crank_deg",
                format!(
                    "{a} deg is outside the crank range {}: firing TDC = {} deg, one cycle per load point; \
                     for traces on [0, 720) set crank_range = \"0..720\" in bench.toml",
                    crank.range_text(),
                    crank.firing_tdc_deg
                ),
            ));
        }
        match groups.last_mut() {
            Some((last, _, end)) if *last == lp => *end = r + 1,
            _ => {
                if let Some((_, start, _)) = groups.iter().find(|g| g.0 == lp) {
                    return Err(raw.error_at(
                        r,
                        "load_point",
                        format!(
                            "load point {lp} appears again after other load points (it started at row {}): \
                             keep each load point's rows together",
                            start + 1
                        ),
                    ));
                }
                groups.push((lp, r, r + 1));
            }
        }
    }
    if groups.is_empty() {
        return Err(BenchError::Columns {
            file: raw.file.clone(),
            detail: "no data rows: one cycle per load point expected".into(),
        });
    }
    let mut traces = Vec::with_capacity(groups.len());
    for &(load_point, start, end) in &groups {
        let trace_error = |detail: String| BenchError::Trace {
            file: raw.file.clone(),
            load_point,
            first_row: start + 1,
            last_row: end,
            detail,
        };
        let a = &angles[start..end];
        let n = a.len();
        if n < MIN_TRACE_SAMPLES {
            return Err(trace_error(format!(
                "{n} samples: a trace needs one full 720° cycle of at least {MIN_TRACE_SAMPLES} uniformly spaced samples"
            )));
        }
        for i in 1..n {
            if a[i] <= a[i - 1] {
                return Err(raw.error_at(
                    start + i,
                    "crank_deg",
                    format!(
                        "{} deg after {} deg: crank angles must increase within a load point (sort the rows; \
                         no repeated samples)",
                        a[i],
                        a[i - 1]
                    ),
                ));
            }
        }
        // The median step: a single missing or shifted sample does not move it, so the error names that row.
        let mut steps: Vec<f64> = a.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        let grid_step = steps[steps.len() / 2];
        // The mean step: rounding of the written angles does not accumulate in it, so it checks drift.
        let mean_step = (a[n - 1] - a[0]) / (n - 1) as f64;
        let steps_ok = (1..n).all(|i| (a[i] - a[i - 1] - grid_step).abs() <= STEP_TOLERANCE * grid_step);
        for i in 1..n {
            let d = a[i] - a[i - 1];
            let off_grid = (a[i] - (a[0] + i as f64 * mean_step)).abs();
            if (d - grid_step).abs() > STEP_TOLERANCE * grid_step || (steps_ok && off_grid > 0.25 * mean_step) {
                return Err(raw.error_at(
                    start + i,
                    "crank_deg",
                    format!(
                        "step of {d} deg from {} deg, the trace's step is {grid_step} deg: the step must be uniform \
                         (a missing, extra or shifted sample?)",
                        a[i - 1]
                    ),
                ));
            }
        }
        let span = n as f64 * mean_step;
        if (span - 720.0).abs() > 0.5 * mean_step {
            return Err(trace_error(format!(
                "{n} samples from {} to {} deg at a step of {mean_step:.6} deg cover {span:.3} deg, not the 720° cycle: \
                 give one full cycle, e.g. {} .. {} deg",
                a[0],
                a[n - 1],
                lo_deg,
                hi_deg - 720.0 / n as f64
            )));
        }
        let step = 720.0 / n as f64;
        // The first sample in firing-TDC-0 angles on [−360, 360); rotate the samples that wrap past 360°.
        let s0 = (a[0] - crank.firing_tdc_deg + 360.0).rem_euclid(720.0) - 360.0;
        let wrap = (0..n)
            .take_while(|&i| s0 + i as f64 * step < 360.0 - 1e-9 * step)
            .count();
        let to_si = channel.to_si();
        let v = &values[start..end];
        let rotated: Vec<f64> = v[wrap..].iter().chain(&v[..wrap]).map(|x| x * to_si).collect();
        let first_deg = if wrap < n { s0 + wrap as f64 * step - 720.0 } else { s0 };
        traces.push(LoadPointTrace {
            load_point,
            trace: Trace {
                start: first_deg.to_radians(),
                step: step.to_radians(),
                values: rotated,
            },
        });
    }
    traces.sort_by_key(|t| t.load_point);
    Ok(TraceSet {
        channel,
        source: raw.file.clone(),
        traces,
    })
}

/// Where a channel's noise σ comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseSource {
    /// `bench.toml [noise]` (wins over the estimate).
    BenchToml,
    /// Estimated from the traces ([`noise::white_noise_sigma`]).
    Estimated,
    /// Neither: the documented default ([`noise::DEFAULT_BLOWBY_REL`] for blow-by).
    Default,
}

/// A channel's noise level: the σ to use, where it comes from, and both candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseEstimate {
    /// The channel.
    pub channel: BenchChannel,
    /// σ to use: SI (Pa, N) for traces, relative for blow-by.
    pub sigma: f64,
    /// Where `sigma` comes from.
    pub source: NoiseSource,
    /// `bench.toml`'s value.
    pub given: Option<f64>,
    /// Estimated from all load points' traces pooled (`None` for blow-by).
    pub estimated: Option<f64>,
    /// Estimated per load point.
    pub per_load_point: Vec<(u32, f64)>,
}

impl NoiseEstimate {
    /// |estimated / given − 1| when both exist (diagnosis.md §1: warn above 0.3).
    pub fn disagreement(&self) -> Option<f64> {
        Some((self.estimated? / self.given? - 1.0).abs())
    }
}

impl BenchData {
    /// The noise σ of every channel present: `bench.toml`'s where given, else estimated from the traces
    /// (white noise from 4th differences, MAD; [`noise`]); blow-by without a given value uses
    /// [`noise::DEFAULT_BLOWBY_REL`].
    pub fn noise(&self) -> Vec<NoiseEstimate> {
        let given = &self.config.noise;
        let mut out = Vec::new();
        if self.blowby.is_some() {
            let (sigma, source) = match given.blowby_rel {
                Some(s) => (s, NoiseSource::BenchToml),
                None => (noise::DEFAULT_BLOWBY_REL, NoiseSource::Default),
            };
            out.push(NoiseEstimate {
                channel: BenchChannel::Blowby,
                sigma,
                source,
                given: given.blowby_rel,
                estimated: None,
                per_load_point: Vec::new(),
            });
        }
        for channel in BenchChannel::TRACES {
            let Some(set) = self.traces(channel) else { continue };
            let given = match channel {
                BenchChannel::SecondLand => given.second_land,
                BenchChannel::Cylinder => given.cylinder,
                _ => given.friction,
            };
            let estimated = noise::white_noise_sigma(set.traces.iter().map(|t| t.trace.values.as_slice()));
            let per_load_point = set
                .traces
                .iter()
                .filter_map(|t| Some((t.load_point, noise::white_noise_sigma([t.trace.values.as_slice()])?)))
                .collect();
            let (sigma, source) = match (given, estimated) {
                (Some(g), _) => (g, NoiseSource::BenchToml),
                (None, Some(e)) => (e, NoiseSource::Estimated),
                // Unreachable for validated traces (>= 16 samples each), kept total.
                (None, None) => (0.0, NoiseSource::Default),
            };
            out.push(NoiseEstimate {
                channel,
                sigma,
                source,
                given,
                estimated,
                per_load_point,
            });
        }
        out
    }
}
