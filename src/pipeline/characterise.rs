//! `topo characterise`: per surface, the Patir–Cheng flow factors (numerical on the scan, and the fit at
//! the scan's γ) and the asperity contact curves (Greenwood–Tripp from the ingest table's summit statistics,
//! deterministic FFT contact on the scan, elastic and elastic–perfectly plastic). Writes
//! `out/flow_factors.parquet`, `out/contact_curves.parquet` and a plot per surface under `out/plots/`.
use crate::characterise::contact::{BemContact, BemOptions, GreenwoodTripp};
use crate::characterise::flow_factors::{
    compute_flow_factors, gamma_from_scan, CellBoundary, FlowFactorConfig, PatirChengFit,
};
use crate::physics::{ContactCurve, FlowFactors};
use crate::plot::{LinePlot, Series};
use crate::surface::HeightMap;
use crate::tables;
use crate::tables::characterise::{contact_curves_batch, flow_factors_batch, ContactRow, FlowFactorRow};
use crate::units::{parse_quantity, ConfigError, Dimension};
use crate::{Error, Result};
use ndarray::s;
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Settings of the characterisation stage, resolved to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct CharacteriseSettings {
    /// Flow-factor levels and solver settings.
    pub flow: FlowFactorConfig,
    /// Separations h/σ of the contact curves (ascending).
    pub contact_h_over_sigma: Vec<f64>,
    /// Composite modulus E* (thesis 2.16), Pa.
    pub e_composite: f64,
    /// Hardness of the softer surface for the elastic–perfectly-plastic curve, Pa.
    pub hardness: f64,
    /// Largest window side (points) on which the deterministic solvers run; larger scans use their central
    /// window of this size (keeps the lateral resolution that contact depends on).
    pub max_points: usize,
    /// BEM solver settings (tolerance, iterations).
    pub bem: BemOptions,
    /// Which scan axis is the ring's sliding direction (the bore axis). Flow factors are computed with x =
    /// sliding direction, so a scan whose rows run along the bore axis (`SlidingAxis::Y`, as the bundled
    /// surfaces: x circumferential, y axial) is transposed first.
    pub sliding_axis: SlidingAxis,
}

/// The scan axis along which the ring slides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlidingAxis {
    /// Columns (x) run along the bore axis.
    X,
    /// Rows (y) run along the bore axis.
    Y,
}

impl CharacteriseSettings {
    /// One-line description for table metadata.
    pub fn describe(&self) -> String {
        format!(
            "sliding axis: scan {:?}; flow factors: {} levels H {:.2}..{:.2}, {:?} cell, tol {:.0e}; contact: {} levels h/sigma {:.2}..{:.2}, E* {:.1} GPa, H {:.2} GPa, BEM tol {:.0e}; window <= {} points",
            self.sliding_axis,
            self.flow.h_over_sigma.len(),
            self.flow.h_over_sigma.first().copied().unwrap_or(f64::NAN),
            self.flow.h_over_sigma.last().copied().unwrap_or(f64::NAN),
            self.flow.boundary,
            self.flow.tolerance,
            self.contact_h_over_sigma.len(),
            self.contact_h_over_sigma.first().copied().unwrap_or(f64::NAN),
            self.contact_h_over_sigma.last().copied().unwrap_or(f64::NAN),
            self.e_composite * 1e-9,
            self.hardness * 1e-9,
            self.bem.tol,
            self.max_points
        )
    }

    /// Read `pipelines/characterise.toml`.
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
        let raw: RawSettings = toml::from_str(text).map_err(|e| ConfigError::File {
            path: PathBuf::from("<characterise settings>"),
            detail: e.to_string(),
        })?;
        let levels = |key: &str, r: &RawLevels, min: f64| -> Result<Vec<f64>, ConfigError> {
            if !(r.from >= min && r.to > r.from && r.levels >= 2 && r.levels <= 200) {
                return Err(ConfigError::OutOfRange {
                    key: key.into(),
                    detail: format!(
                        "need {min} <= from < to and 2..=200 levels, got from {} to {} levels {}",
                        r.from, r.to, r.levels
                    ),
                });
            }
            Ok((0..r.levels)
                .map(|i| r.from + (r.to - r.from) * i as f64 / (r.levels - 1) as f64)
                .collect())
        };
        let flow = FlowFactorConfig {
            h_over_sigma: levels("flow_factors.h_over_sigma", &raw.flow_factors.h_over_sigma, 1e-3)?,
            boundary: match raw.flow_factors.boundary.as_str() {
                "mirror" => CellBoundary::Mirror,
                "periodic" => CellBoundary::Periodic,
                other => {
                    return Err(ConfigError::OutOfRange {
                        key: "flow_factors.boundary".into(),
                        detail: format!("{other:?}: use \"mirror\" (measured scans) or \"periodic\""),
                    })
                }
            },
            tolerance: raw.flow_factors.tolerance,
            max_iterations: raw.flow_factors.max_iterations,
            ..FlowFactorConfig::default()
        };
        let pa = |key: &str, v: &str| parse_quantity(key, v, Dimension::Pressure);
        let e_composite = pa("contact.e_composite", &raw.contact.e_composite)?;
        let hardness = pa("contact.hardness", &raw.contact.hardness)?;
        for (k, v) in [("contact.e_composite", e_composite), ("contact.hardness", hardness)] {
            if v <= 0.0 {
                return Err(ConfigError::OutOfRange {
                    key: k.into(),
                    detail: format!("must be positive, got {v} Pa"),
                });
            }
        }
        if raw.contact.max_points < 16 {
            return Err(ConfigError::OutOfRange {
                key: "contact.max_points".into(),
                detail: format!("{} < 16", raw.contact.max_points),
            });
        }
        Ok(Self {
            flow,
            contact_h_over_sigma: levels("contact.h_over_sigma", &raw.contact.h_over_sigma, -10.0)?,
            e_composite,
            hardness,
            max_points: raw.contact.max_points,
            bem: BemOptions {
                tol: raw.contact.tolerance,
                ..BemOptions::default()
            },
            sliding_axis: match raw.sliding_axis.as_str() {
                "x" => SlidingAxis::X,
                "y" => SlidingAxis::Y,
                other => {
                    return Err(ConfigError::OutOfRange {
                        key: "sliding_axis".into(),
                        detail: format!("{other:?}: use \"x\" or \"y\" (the scan axis along the bore)"),
                    })
                }
            },
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSettings {
    sliding_axis: String,
    flow_factors: RawFlow,
    contact: RawContact,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLevels {
    from: f64,
    to: f64,
    levels: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFlow {
    h_over_sigma: RawLevels,
    boundary: String,
    tolerance: f64,
    max_iterations: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContact {
    h_over_sigma: RawLevels,
    e_composite: String,
    hardness: String,
    max_points: usize,
    tolerance: f64,
}

/// The ingest-table values the contact model needs for one surface.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceInputs {
    /// Surface id.
    pub id: String,
    /// RMS roughness Sq, m (σ of h/σ).
    pub sq: f64,
    /// Greenwood–Tripp η·β·σ.
    pub eta_beta_sigma: f64,
    /// Greenwood–Tripp σ/β.
    pub sigma_over_beta: f64,
    /// Column spacing of the stored height map, m.
    pub dx: f64,
    /// Row spacing, m.
    pub dy: f64,
}

/// Load the conditioned height map `ingest` stored for a surface (`heights/<id>.npy`, metres).
///
/// # Errors
/// The reader's error naming the file (missing: run `topo ingest` first).
pub fn load_height_map(out_dir: &Path, s: &SurfaceInputs) -> Result<HeightMap> {
    let path = out_dir.join("heights").join(format!("{}.npy", s.id));
    let bytes = std::fs::read(&path).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    let opts = crate::formats::ReadOptions {
        spacing: Some((s.dx, s.dy)),
        z_scale: Some(1.0),
        ..Default::default()
    };
    Ok(crate::formats::npy::parse(&path, &bytes, &opts)?.map)
}

/// Both tables' rows for one surface.
#[derive(Debug, Clone, Default)]
pub struct Characterisation {
    /// Flow-factor rows (numerical, then fit).
    pub flow: Vec<FlowFactorRow>,
    /// Contact rows (GT, BEM elastic, BEM elastic–plastic).
    pub contact: Vec<ContactRow>,
}

fn case(id: &str, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Case {
        case: format!("surface {id}: {what}"),
        detail: e.to_string(),
    }
}

/// The central window of at most `n × n` points.
fn central_window(map: &HeightMap, n: usize) -> HeightMap {
    let (ny, nx) = (map.ny(), map.nx());
    let (wy, wx) = (ny.min(n), nx.min(n));
    let (y0, x0) = ((ny - wy) / 2, (nx - wx) / 2);
    let h = map.heights().slice(s![y0..y0 + wy, x0..x0 + wx]).to_owned();
    HeightMap::new(h, map.dx(), map.dy()).expect("spacing already validated")
}

/// Characterise one surface.
///
/// # Errors
/// [`Error::Case`] naming the surface and the step (σ = 0, too few valid points, non-convergence…).
pub fn characterise_surface(
    inputs: &SurfaceInputs,
    map: &HeightMap,
    s: &CharacteriseSettings,
) -> Result<Characterisation> {
    let id = inputs.id.as_str();
    if !(inputs.sq.is_finite() && inputs.sq > 0.0) {
        return Err(case(
            id,
            "input",
            format!(
                "Sq = {} m: a surface with zero roughness has no flow factors or contact curve (h/sigma undefined)",
                inputs.sq
            ),
        ));
    }
    let window = central_window(map, s.max_points);
    let window = match s.sliding_axis {
        SlidingAxis::X => window,
        // Transpose so that x (columns) is the sliding direction of the flow-factor and contact solvers.
        SlidingAxis::Y => HeightMap::new(window.heights().t().to_owned(), window.dy(), window.dx())
            .expect("spacing already validated"),
    };
    let mut out = Characterisation::default();

    // Flow factors: numerical on the scan (σ = the window's own RMS), and the Patir–Cheng fit at the scan's γ.
    let numeric = compute_flow_factors(&window, &s.flow).map_err(|e| case(id, "flow factors", e))?;
    for l in &numeric.levels {
        out.flow.push(FlowFactorRow {
            surface_id: id.to_string(),
            model: "numerical".into(),
            h_over_sigma: l.h_over_sigma,
            phi_x: l.phi_x,
            phi_y: l.phi_y,
            phi_s_x: l.phi_s_x,
            phi_s_y: l.phi_s_y,
            phi_f: l.phi_f,
            phi_fs: l.phi_fs_x,
            phi_fp: l.phi_fp_x,
        });
    }
    let gamma = gamma_from_scan(&window).map_err(|e| case(id, "gamma", e))?;
    let fit_x = PatirChengFit::new(gamma).map_err(|e| case(id, "Patir-Cheng fit", e))?;
    let fit_y = PatirChengFit::new(1.0 / gamma).map_err(|e| case(id, "Patir-Cheng fit", e))?;
    for &h in &s.flow.h_over_sigma {
        out.flow.push(FlowFactorRow {
            surface_id: id.to_string(),
            model: "patir_cheng_fit".into(),
            h_over_sigma: h,
            phi_x: fit_x.phi_x(h),
            phi_y: fit_x.phi_y(h),
            phi_s_x: fit_x.phi_s(h),
            phi_s_y: fit_y.phi_s(h),
            phi_f: fit_x.phi_f(h),
            phi_fs: fit_x.phi_fs(h),
            phi_fp: fit_x.phi_fp(h),
        });
    }

    // Contact: Greenwood–Tripp from the ingest table (σ = Sq), then the deterministic curves on the window.
    let sigma = inputs.sq;
    let gt = GreenwoodTripp::new(inputs.eta_beta_sigma, inputs.sigma_over_beta, sigma, s.e_composite)
        .map_err(|e| case(id, "Greenwood-Tripp", e))?;
    for &hs in &s.contact_h_over_sigma {
        let h = hs * sigma;
        out.contact.push(ContactRow {
            surface_id: id.to_string(),
            model: "greenwood_tripp".into(),
            separation: h,
            h_over_sigma: hs,
            contact_pressure: gt.pressure(h),
            contact_area_ratio: gt.area_ratio(h),
        });
    }
    // Separations from large to small so each level warm-starts from a lighter one.
    let mut separations: Vec<f64> = s.contact_h_over_sigma.iter().map(|hs| hs * sigma).collect();
    separations.reverse();
    for (model, hardness) in [("bem_elastic", None), ("bem_elastic_plastic", Some(s.hardness))] {
        let mut bem = BemContact::new(&window, s.e_composite, BemOptions { hardness, ..s.bem })
            .map_err(|e| case(id, model, e))?;
        let levels = bem.curve_at_separations(&separations).map_err(|e| case(id, model, e))?;
        for l in levels.iter().rev() {
            out.contact.push(ContactRow {
                surface_id: id.to_string(),
                model: model.into(),
                separation: l.separation,
                h_over_sigma: l.separation / sigma,
                contact_pressure: l.mean_pressure,
                contact_area_ratio: l.area_ratio,
            });
        }
    }
    Ok(out)
}

/// The flow-factor and contact-pressure figures of one surface (vs H = h/σ), to write with
/// [`crate::plot::write_figure`] (SVG + PNG).
pub fn plot_surface(id: &str, c: &Characterisation) -> (LinePlot, LinePlot) {
    let series = |model: &str, f: fn(&FlowFactorRow) -> f64, label: &str| Series {
        label: format!("{label} {model}"),
        points: c
            .flow
            .iter()
            .filter(|r| r.model == model)
            .map(|r| (r.h_over_sigma, f(r)))
            .collect(),
        markers: model == "numerical",
    };
    let flow = LinePlot {
        title: format!("{id}: flow factors"),
        x_label: "H = h/σ [-]".into(),
        y_label: "flow factor [-]".into(),
        series: vec![
            series("numerical", |r| r.phi_x, "phi_x"),
            series("patir_cheng_fit", |r| r.phi_x, "phi_x"),
            series("numerical", |r| r.phi_y, "phi_y"),
            series("numerical", |r| r.phi_s_x, "phi_s"),
            series("patir_cheng_fit", |r| r.phi_s_x, "phi_s"),
        ],
        log_y: false,
    };
    let contact = LinePlot {
        title: format!("{id}: asperity contact pressure"),
        x_label: "H = h/σ [-]".into(),
        y_label: "contact pressure [MPa]".into(),
        series: ["greenwood_tripp", "bem_elastic", "bem_elastic_plastic"]
            .iter()
            .map(|m| Series {
                label: (*m).to_string(),
                points: c
                    .contact
                    .iter()
                    .filter(|r| r.model == *m)
                    .map(|r| (r.h_over_sigma, r.contact_pressure * 1e-6))
                    .collect(),
                markers: *m != "greenwood_tripp",
            })
            .collect(),
        log_y: true,
    };
    (flow, contact)
}

/// Outcome of a characterisation batch.
#[derive(Debug, Default)]
pub struct CharacteriseReport {
    /// Surfaces characterised, in table order.
    pub done: Vec<String>,
    /// Failed surfaces with their message.
    pub failures: Vec<(String, String)>,
    /// Plots (SVG or PNG) that could not be drawn or written, each naming the file; the tables are complete.
    pub plot_warnings: Vec<String>,
}

/// Read the surfaces table's inputs for the contact model.
///
/// # Errors
/// [`crate::tables::TableError`] (as [`Error::Table`]) when the table is missing or lacks a column.
pub fn read_surface_inputs(out_dir: &Path) -> Result<Vec<SurfaceInputs>> {
    let path = out_dir.join("surfaces.parquet");
    let batch = tables::read_parquet(&path)?;
    let ids = tables::column_str(&batch, "surface_id", &path)?;
    let sq = tables::column_f64(&batch, "Sq_um", &path)?;
    let ebs = tables::column_f64(&batch, "eta_beta_sigma", &path)?;
    let sob = tables::column_f64(&batch, "sigma_over_beta", &path)?;
    let dx = tables::column_f64(&batch, "dx_um", &path)?;
    let dy = tables::column_f64(&batch, "dy_um", &path)?;
    Ok((0..batch.num_rows())
        .map(|i| SurfaceInputs {
            id: ids[i].clone(),
            sq: sq[i] * 1e-6,
            eta_beta_sigma: ebs[i],
            sigma_over_beta: sob[i],
            dx: dx[i] * 1e-6,
            dy: dy[i] * 1e-6,
        })
        .collect())
}

/// The surfaces of `out_dir/surfaces.parquet` to characterise: all of them, or those in `only`.
///
/// # Errors
/// The table cannot be read, or an id in `only` is not in it.
pub fn select_surfaces(out_dir: &Path, only: &[String]) -> Result<Vec<SurfaceInputs>> {
    let mut inputs = read_surface_inputs(out_dir)?;
    if !only.is_empty() {
        for id in only {
            if !inputs.iter().any(|i| &i.id == id) {
                return Err(Error::Case {
                    case: format!("surface {id}"),
                    detail: format!("not in {}", out_dir.join("surfaces.parquet").display()),
                });
            }
        }
        inputs.retain(|i| only.contains(&i.id));
    }
    Ok(inputs)
}

/// Characterise `inputs` (from [`select_surfaces`]) in parallel; write both tables and the plots. With
/// `partial`, the tables keep the rows of surfaces not in `inputs`. A failed surface is recorded and the rest
/// finish.
///
/// # Errors
/// Only for failures that stop the batch (a table cannot be written).
pub fn characterise_all(
    out_dir: &Path,
    inputs: &[SurfaceInputs],
    partial: bool,
    s: &CharacteriseSettings,
    on_done: &(dyn Fn(&str) + Sync),
) -> Result<CharacteriseReport> {
    let results: Vec<Result<Characterisation>> = inputs
        .par_iter()
        .map(|inp| {
            let r = load_height_map(out_dir, inp).and_then(|map| characterise_surface(inp, &map, s));
            on_done(&inp.id);
            r
        })
        .collect();
    let mut report = CharacteriseReport::default();
    let (mut flow, mut contact) = (Vec::new(), Vec::new());
    for (inp, r) in inputs.iter().zip(results) {
        match r {
            Ok(c) => {
                let (f, k) = plot_surface(&inp.id, &c);
                for (name, fig) in [("flow_factors", &f), ("contact", &k)] {
                    let svg = out_dir.join("plots").join(format!("{}_{name}.svg", inp.id));
                    if let Err(e) = crate::plot::write_figure(&svg, fig) {
                        report.plot_warnings.push(e.to_string());
                    }
                }
                flow.extend(c.flow);
                contact.extend(c.contact);
                report.done.push(inp.id.clone());
            }
            Err(e) => report.failures.push((inp.id.clone(), e.to_string())),
        }
    }
    if !report.done.is_empty() {
        let d = s.describe();
        // A partial run (`only`) replaces its surfaces' rows and keeps the other surfaces' rows.
        let keep_others = partial;
        let ff = out_dir.join("flow_factors.parquet");
        let cc = out_dir.join("contact_curves.parquet");
        let ff_batch = tables::merge_replacing(&ff, flow_factors_batch(&flow, &d)?, &report.done, keep_others)?;
        let cc_batch = tables::merge_replacing(&cc, contact_curves_batch(&contact, &d)?, &report.done, keep_others)?;
        tables::write_parquet_atomic(&ff, &ff_batch)?;
        tables::write_parquet_atomic(&cc, &cc_batch)?;
    }
    Ok(report)
}
