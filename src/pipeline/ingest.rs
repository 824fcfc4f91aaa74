//! `topo ingest`: read scans, remove form, filter (ISO 16610), compute every parameter, write
//! `out/surfaces.parquet` and the processed height maps `out/heights/<surface_id>.npy`.
//!
//! Height maps are stored as `.npy` (f64 metres, `(ny, nx)` rows = y, NaN = not measured): the later stages
//! read them with [`crate::formats::npy`] in one `read` call, and an analyst opens them with `numpy.load`.
//! Their spacing is in `surfaces.parquet` (`dx_um`, `dy_um`).
use crate::characterise::Roughness;
use crate::formats::{self, AnnotatedRegions, ReadOptions};
use crate::surface::{filter, level, HeightMap, Scan};
use crate::units::{parse_quantity, ConfigError, Dimension};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Form removal before filtering.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Form {
    /// Leave the heights as measured.
    None,
    /// Least-squares plane.
    Plane,
    /// Least-squares polynomial of this total order (2 removes a liner's cylinder locally).
    Polynomial(usize),
}

/// The L-filter (separates roughness from waviness).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LFilter {
    /// No L-filter: parameters on the form-removed surface.
    None,
    /// ISO 16610-61 Gaussian, cut-off in m.
    Gaussian(f64),
    /// ISO 16610-71 robust Gaussian regression, cut-off in m (ISO 13565-1 for plateau-honed surfaces).
    RobustGaussian(f64),
}

/// Settings of the ingest stage, resolved to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct IngestSettings {
    /// Form removal.
    pub form: Form,
    /// S-filter (Gaussian low-pass that removes the shortest wavelengths), cut-off in m.
    pub s_filter: Option<f64>,
    /// L-filter.
    pub l_filter: LFilter,
    /// Reader options: spacing and unit of header-less formats, annotated regions of masked scans.
    pub read: ReadOptions,
}

impl Default for IngestSettings {
    fn default() -> Self {
        Self {
            form: Form::Polynomial(2),
            s_filter: None,
            l_filter: LFilter::RobustGaussian(800e-6),
            read: ReadOptions::default(),
        }
    }
}

impl IngestSettings {
    /// A one-line description for table metadata and reports.
    pub fn describe(&self) -> String {
        let form = match self.form {
            Form::None => "none".to_string(),
            Form::Plane => "plane".to_string(),
            Form::Polynomial(o) => format!("polynomial order {o}"),
        };
        let s = self
            .s_filter
            .map_or("none".to_string(), |c| format!("gaussian {:.4} um", c * 1e6));
        let l = match self.l_filter {
            LFilter::None => "none".to_string(),
            LFilter::Gaussian(c) => format!("gaussian {:.4} um", c * 1e6),
            LFilter::RobustGaussian(c) => format!("robust gaussian {:.4} um", c * 1e6),
        };
        let mut d = format!("form: {form}; S-filter: {s}; L-filter: {l}");
        // only the non-default choice is named, so settings written before the option existed read the same
        if self.read.annotated == AnnotatedRegions::Exclude {
            d.push_str("; annotated mask regions: excluded");
        }
        d
    }

    /// Read `pipelines/ingest.toml`-style settings.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file and key.
    pub fn from_toml_file(path: &Path) -> Result<Self, ConfigError> {
        crate::units::load_config(path, Self::from_toml_str)
    }

    /// Parse settings from TOML text.
    ///
    /// # Errors
    /// [`ConfigError`] naming the key.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let raw: RawIngest = toml::from_str(text).map_err(|e| ConfigError::File {
            path: PathBuf::from("<ingest settings>"),
            detail: e.to_string(),
        })?;
        let len = |key: &str, v: &str| parse_quantity(key, v, Dimension::Length);
        let form = match raw.form {
            RawForm::None => Form::None,
            RawForm::Plane => Form::Plane,
            RawForm::Polynomial { order } => {
                if order > 6 {
                    return Err(ConfigError::OutOfRange {
                        key: "form.order".into(),
                        detail: format!("{order} > 6; use 1..=6"),
                    });
                }
                Form::Polynomial(order)
            }
        };
        let s_filter = match raw.s_filter {
            RawS::None => None,
            RawS::Gaussian { cutoff } => Some(positive("s_filter.cutoff", len("s_filter.cutoff", &cutoff)?)?),
        };
        let l_filter = match raw.l_filter {
            RawL::None => LFilter::None,
            RawL::Gaussian { cutoff } => {
                LFilter::Gaussian(positive("l_filter.cutoff", len("l_filter.cutoff", &cutoff)?)?)
            }
            RawL::RobustGaussian { cutoff } => {
                LFilter::RobustGaussian(positive("l_filter.cutoff", len("l_filter.cutoff", &cutoff)?)?)
            }
        };
        let mut read = ReadOptions::default();
        if let Some(t) = raw.text {
            let dx = positive("text.dx", len("text.dx", &t.dx)?)?;
            let dy = match t.dy {
                Some(dy) => positive("text.dy", len("text.dy", &dy)?)?,
                None => dx,
            };
            read.spacing = Some((dx, dy));
            if let Some(z) = t.z_unit {
                read.z_scale = Some(len("text.z_unit", &format!("1 {z}"))?);
            }
        }
        if let Some(m) = raw.mask {
            read.annotated = match m.annotated_regions.as_str() {
                "include" => AnnotatedRegions::Include,
                "exclude" => AnnotatedRegions::Exclude,
                other => {
                    return Err(ConfigError::OutOfRange {
                        key: "mask.annotated_regions".into(),
                        detail: format!("{other:?}; use \"include\" (evaluate every measured point) or \"exclude\""),
                    })
                }
            };
        }
        Ok(Self {
            form,
            s_filter,
            l_filter,
            read,
        })
    }

    /// Apply form removal and filters to a scan's height map.
    ///
    /// # Errors
    /// The [`crate::surface::SurfaceError`] of the failing step.
    pub fn condition(&self, map: &HeightMap) -> Result<HeightMap> {
        let formed = match self.form {
            Form::None => map.clone(),
            Form::Plane => level::level_plane(map)?,
            Form::Polynomial(o) => level::remove_polynomial(map, o)?,
        };
        let smoothed = match self.s_filter {
            Some(c) => filter::gaussian_lowpass(&formed, c)?,
            None => formed,
        };
        Ok(match self.l_filter {
            LFilter::None => smoothed,
            LFilter::Gaussian(c) => filter::subtract(&smoothed, &filter::gaussian_lowpass(&smoothed, c)?),
            LFilter::RobustGaussian(c) => filter::subtract(&smoothed, &filter::robust_gaussian_lowpass(&smoothed, c)?),
        })
    }
}

fn positive(key: &str, v: f64) -> Result<f64, ConfigError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::OutOfRange {
            key: key.into(),
            detail: format!("must be positive, got {v} m"),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIngest {
    form: RawForm,
    s_filter: RawS,
    l_filter: RawL,
    text: Option<RawText>,
    mask: Option<RawMask>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMask {
    annotated_regions: String,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawForm {
    None,
    Plane,
    Polynomial { order: usize },
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawS {
    None,
    Gaussian { cutoff: String },
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawL {
    None,
    Gaussian { cutoff: String },
    RobustGaussian { cutoff: String },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawText {
    dx: String,
    dy: Option<String>,
    z_unit: Option<String>,
}

/// One ingested surface: where it came from, its grid, and its parameters.
#[derive(Debug, Clone)]
pub struct IngestedSurface {
    /// Scan id (file stem).
    pub id: String,
    /// Source file.
    pub source: PathBuf,
    /// Reader used.
    pub format: &'static str,
    /// Instrument from the file header.
    pub instrument: Option<String>,
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Column spacing, m.
    pub dx: f64,
    /// Row spacing, m.
    pub dy: f64,
    /// Fraction of non-measured points in the file (points excluded as annotated do not count).
    pub mask_fraction: f64,
    /// Parameters of the conditioned surface.
    pub roughness: Roughness,
}

/// Ingest one file: read, condition, characterise. Returns the row and the conditioned height map.
///
/// # Errors
/// The reader's, the filters' or the parameters' error; the message names the file.
pub fn ingest_file(path: &Path, settings: &IngestSettings) -> Result<(IngestedSurface, HeightMap)> {
    let scan: Scan = formats::read(path, &settings.read)?;
    let with_path = |e: Error| match e {
        Error::Surface(source) => Error::Format(formats::FormatError::Surface {
            path: path.to_path_buf(),
            source,
        }),
        other => other,
    };
    let conditioned = settings.condition(&scan.map).map_err(with_path)?;
    let roughness = Roughness::compute(&conditioned).map_err(|e| with_path(e.into()))?;
    let n = scan.map.nx() * scan.map.ny();
    // annotated points the reader made non-measured on request were measured in the file
    let excluded: usize = scan
        .metadata
        .get("excluded_annotated_points")
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let row = IngestedSurface {
        id: scan.id.clone(),
        source: scan.source.clone(),
        format: scan.format,
        instrument: scan.instrument.clone(),
        nx: scan.map.nx(),
        ny: scan.map.ny(),
        dx: scan.map.dx(),
        dy: scan.map.dy(),
        mask_fraction: (n - scan.map.n_valid() - excluded) as f64 / n as f64,
        roughness,
    };
    Ok((row, conditioned))
}

/// Expand files and directories into the scan files to ingest, sorted, unsupported files in directories
/// skipped (an unsupported file named explicitly is kept, so that it is reported).
///
/// # Errors
/// [`Error::Io`] for a path that does not exist.
pub fn collect_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|source| Error::Io {
                path: p.clone(),
                source,
            })?;
            let mut v: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && formats::is_supported(f))
                .collect();
            v.sort();
            files.extend(v);
        } else if p.exists() {
            files.push(p.clone());
        } else {
            return Err(Error::Io {
                path: p.clone(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
            });
        }
    }
    Ok(files)
}

/// Outcome of a batch: the surfaces ingested, in input order, and the files that failed with their error.
#[derive(Debug, Default)]
pub struct IngestReport {
    /// Ingested rows, in input order.
    pub surfaces: Vec<IngestedSurface>,
    /// Failed files with the error message.
    pub failures: Vec<(PathBuf, String)>,
}

/// Ingest a batch in parallel, write `out_dir/heights/<id>.npy` per surface and `out_dir/surfaces.parquet`.
/// A failed file is recorded and the rest finish. `on_done` is called once per file (for progress).
///
/// # Errors
/// Only for failures that stop the whole batch (the table cannot be written, duplicate ids).
pub fn ingest_batch(
    files: &[PathBuf],
    settings: &IngestSettings,
    out_dir: &Path,
    on_done: &(dyn Fn(&Path) + Sync),
) -> Result<IngestReport> {
    let heights_dir = out_dir.join("heights");
    let results: Vec<Result<IngestedSurface, String>> = files
        .par_iter()
        .map(|f| {
            let r = ingest_file(f, settings).and_then(|(row, map)| {
                crate::tables::write_bytes_atomic(
                    &heights_dir.join(format!("{}.npy", row.id)),
                    &formats::npy::to_bytes(map.heights()),
                )?;
                Ok(row)
            });
            on_done(f);
            r.map_err(|e| e.to_string())
        })
        .collect();
    let mut report = IngestReport::default();
    for (f, r) in files.iter().zip(results) {
        match r {
            Ok(row) => {
                if report.surfaces.iter().any(|s| s.id == row.id) {
                    report.failures.push((
                        f.clone(),
                        format!(
                            "{}: surface id {:?} is already used by another file in this batch; rename one",
                            f.display(),
                            row.id
                        ),
                    ));
                } else {
                    report.surfaces.push(row);
                }
            }
            Err(e) => report.failures.push((f.clone(), e)),
        }
    }
    if !report.surfaces.is_empty() {
        let batch = crate::tables::surfaces::to_record_batch(&report.surfaces, settings)?;
        crate::tables::write_parquet_atomic(&out_dir.join("surfaces.parquet"), &batch)?;
    }
    Ok(report)
}
