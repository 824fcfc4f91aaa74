//! Readers of the characterisation tables for the simulator: `out/flow_factors.parquet` →
//! [`FlowFactorTable`], `out/contact_curves.parquet` → [`TabulatedContact`], as written by
//! [`crate::pipeline::characterise::characterise_all`] (schemas in [`super::characterise`]).
//!
//! Both readers select the rows of one surface and one model, sort them by separation and build the same
//! monotone (PCHIP) interpolants the characterisation stage uses, so the values at the tabulated levels
//! are the table's rows and the curves between them are C¹ and monotone where the rows are.
//!
//! Not stored in the table, hence reconstructed:
//! * the percolation thresholds H_c of the flow-factor table's lower extension: a model whose first row
//!   already has φ_x = 0 (resp. φ_y) needs none (the factor is 0 below the table); otherwise H_c = 0 is
//!   used, the continuum percolation threshold of the level sets of an isotropic Gaussian surface (the
//!   wetted and the contact phases are images of each other at the mean plane, Zallen & Scher 1971), so
//!   below the first row φ_x falls monotonically to 0 at H = 0;
//! * contact rows with zero pressure (separations beyond the highest summit) are dropped, as
//!   [`TabulatedContact::from_levels`] does: the table's upper extension is the exponential tail.
use super::{column_f64, column_str, read_parquet};
use crate::characterise::contact::TabulatedContact;
use crate::characterise::flow_factors::FlowFactorTable;
use crate::error::{Error, Result};
use std::path::Path;

/// Model names of `flow_factors.parquet`'s `model` column.
pub const FLOW_FACTOR_MODELS: [&str; 2] = ["numerical", "patir_cheng_fit"];
/// Model names of `contact_curves.parquet`'s `model` column.
pub const CONTACT_MODELS: [&str; 3] = ["greenwood_tripp", "bem_elastic", "bem_elastic_plastic"];

/// Indices of the rows of `surface_id` and `model`, or an error naming the file and what is missing.
fn select_rows(
    path: &Path,
    ids: &[String],
    models: &[String],
    surface_id: &str,
    model: &str,
    what: &str,
) -> Result<Vec<usize>> {
    let case = |detail: String| Error::Case {
        case: format!("surface {surface_id}: {what} ({model})"),
        detail,
    };
    if !ids.iter().any(|i| i == surface_id) {
        let mut present: Vec<&str> = ids.iter().map(String::as_str).collect();
        present.sort_unstable();
        present.dedup();
        return Err(case(format!(
            "no rows for surface `{surface_id}` in {} (surfaces present: {}); run `topo characterise` for it",
            path.display(),
            if present.is_empty() {
                "none".into()
            } else {
                present.join(", ")
            }
        )));
    }
    let rows: Vec<usize> = (0..ids.len())
        .filter(|&i| ids[i] == surface_id && models[i] == model)
        .collect();
    if rows.is_empty() {
        let mut present: Vec<&str> = (0..ids.len())
            .filter(|&i| ids[i] == surface_id)
            .map(|i| models[i].as_str())
            .collect();
        present.sort_unstable();
        present.dedup();
        return Err(case(format!(
            "no rows with model `{model}` for surface `{surface_id}` in {} (models present: {})",
            path.display(),
            present.join(", ")
        )));
    }
    Ok(rows)
}

/// The flow factors of one surface from `out_dir/flow_factors.parquet`: `source` is the table's model,
/// `"numerical"` (computed on the scan) or `"patir_cheng_fit"`. Factors are dimensionless functions of
/// H = h/σ with x the sliding direction (φ_s, φ_fs, φ_fp of the table are the x ones); interpolation and
/// extensions as [`FlowFactorTable`] (lower extension: see the module doc).
///
/// # Errors
/// [`Error::Table`] when the file is missing or lacks a column; [`Error::Case`] naming the file when the
/// surface or the model has no rows (listing those present), or the rows do not make a table (fewer than
/// 2 levels, repeated or non-finite H).
pub fn load_flow_factors(out_dir: &Path, surface_id: &str, source: &str) -> Result<FlowFactorTable> {
    let path = out_dir.join("flow_factors.parquet");
    let batch = read_parquet(&path)?;
    let ids = column_str(&batch, "surface_id", &path)?;
    let models = column_str(&batch, "model", &path)?;
    let rows = select_rows(&path, &ids, &models, surface_id, source, "flow factors")?;
    let names = ["H", "phi_x", "phi_y", "phi_s_x", "phi_f", "phi_fs", "phi_fp"];
    let mut cols = Vec::with_capacity(names.len());
    for n in names {
        let c = column_f64(&batch, n, &path)?;
        cols.push(rows.iter().map(|&i| c[i]).collect::<Vec<f64>>());
    }
    // ascending in H (the writer's order, but a merged table need not keep it)
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| cols[0][a].total_cmp(&cols[0][b]));
    let cols: Vec<Vec<f64>> = cols.iter().map(|c| order.iter().map(|&k| c[k]).collect()).collect();
    // H_c: not stored; a first row at φ = 0 makes it irrelevant, else the isotropic continuum value 0
    let hc = |c: &[f64]| if c[0] <= 0.0 { cols[0][0] } else { 0.0 };
    let percolation = (hc(&cols[1]), hc(&cols[2]));
    FlowFactorTable::new(
        &cols[0],
        cols[1].clone(),
        cols[2].clone(),
        cols[3].clone(),
        cols[4].clone(),
        cols[5].clone(),
        cols[6].clone(),
        percolation,
    )
    .map_err(|e| Error::Case {
        case: format!("surface {surface_id}: flow factors ({source})"),
        detail: format!("{}: {e}", path.display()),
    })
}

/// The contact curve of one surface from `out_dir/contact_curves.parquet`: `method` is the table's model,
/// `"greenwood_tripp"`, `"bem_elastic"` or `"bem_elastic_plastic"`. Separations in metres (the table's
/// `separation_um` × 10⁻⁶), pressures in Pa; interpolation and extensions as [`TabulatedContact`]. Rows
/// with zero pressure are dropped (module doc).
///
/// # Errors
/// [`Error::Table`] when the file is missing or lacks a column; [`Error::Case`] naming the file when the
/// surface or the method has no rows (listing those present) or the rows are not a monotone curve
/// (the [`crate::characterise::contact::ContactError::BadTable`] message says which rows).
pub fn load_contact_curve(out_dir: &Path, surface_id: &str, method: &str) -> Result<TabulatedContact> {
    let path = out_dir.join("contact_curves.parquet");
    let batch = read_parquet(&path)?;
    let ids = column_str(&batch, "surface_id", &path)?;
    let models = column_str(&batch, "model", &path)?;
    let rows = select_rows(&path, &ids, &models, surface_id, method, "contact curve")?;
    let h = column_f64(&batch, "separation_um", &path)?;
    let p = column_f64(&batch, "contact_pressure_Pa", &path)?;
    let a = column_f64(&batch, "contact_area_ratio", &path)?;
    let mut pts: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|&&i| p[i] > 0.0)
        .map(|&i| (h[i] * 1e-6, p[i], a[i]))
        .collect();
    // An elastic–plastic curve saturates at full plastic contact (p = H at the closest levels): of a run
    // of equal pressures keep the one at the largest separation, so the curve stays strictly decreasing.
    pts.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut kept: Vec<(f64, f64, f64)> = Vec::with_capacity(pts.len());
    for q in pts.into_iter().rev() {
        // only an equal-pressure run is collapsed; a pressure that rises with separation stays an error
        if kept.last().is_none_or(|last| (q.1 - last.1).abs() > 1e-12 * last.1) {
            kept.push(q);
        }
    }
    kept.reverse();
    let pts = kept;
    TabulatedContact::new(&pts).map_err(|e| Error::Case {
        case: format!("surface {surface_id}: contact curve ({method})"),
        detail: format!("{}: {e}", path.display()),
    })
}
