//! Reading `summary.parquet` (arrow-rs reader by default, polars with the `polars` cargo feature): keys, roughness predictors (from the table or joined from
//! `surfaces.parquet`), output columns with their units, and the row groups the regressions run on.
// With the polars reader the arrow helpers below are unused.
#![cfg_attr(feature = "polars", allow(dead_code, unused_imports))]
use super::AnalyseError;
use arrow_array::{Array, Float64Array, Int32Array, Int64Array, RecordBatch, UInt32Array};
use arrow_schema::DataType;
use std::collections::HashMap;
use std::path::Path;

#[cfg(feature = "polars")]
#[path = "data_polars.rs"]
mod data_polars;
#[cfg(feature = "polars")]
pub use data_polars::read_summary;

/// Key column: surface id (Utf8).
pub const SURFACE_ID: &str = "surface_id";
/// Key column: load point number (Int64).
pub const LOAD_POINT: &str = "load_point";
/// Key column: ring-dynamics model (Utf8, `"2d"` or `"3d"`).
pub const DYNAMICS: &str = "dynamics";

/// The four roughness parameters the thesis' chapter 4 trends use (columns of `surfaces.parquet`, µm):
/// Sa (ISO 25178-2 4.1.7), Sk, Spk, Svk (ISO 13565-2 / ISO 25178-2 Sk family).
pub const PREDICTORS: [&str; 4] = ["Sa_um", "Sk_um", "Spk_um", "Svk_um"];

/// Every parameter column of `surfaces.parquet` (as [`crate::characterise::Roughness::columns`] names them)
/// plus its grid columns: a summary column whose name starts with one of these is an input, not an output.
pub const ROUGHNESS_COLUMNS: [&str; 38] = [
    "Sa_um",
    "Sq_um",
    "Ssk",
    "Sku",
    "Sp_um",
    "Sv_um",
    "Sz_um",
    "Sdq",
    "Sdr_pct",
    "Sal_um",
    "Str",
    "Std_deg",
    "Sk_um",
    "Spk_um",
    "Svk_um",
    "Smr1_pct",
    "Smr2_pct",
    "Spq_um",
    "Svq_um",
    "Smq_pct",
    "Sxp_um",
    "Vmp_ml_m2",
    "Vmc_ml_m2",
    "Vvc_ml_m2",
    "Vvv_ml_m2",
    "Spd_1_mm2",
    "Spc_1_um",
    "S10z_um",
    "S5p_um",
    "S5v_um",
    "summit_density_1_mm2",
    "summit_radius_um",
    "summit_sigma_um",
    "eta_beta_sigma",
    "sigma_over_beta",
    "dx_um",
    "dy_um",
    "mask_fraction",
];

/// A Float64 column with its unit (from the `topo:unit` field metadata, else the name's unit suffix).
#[derive(Debug, Clone, PartialEq)]
pub struct NamedColumn {
    /// Column name (`fmep_bar_total`).
    pub name: String,
    /// Unit string (`bar`); empty for dimensionless.
    pub unit: String,
    /// Values, one per summary row; NaN where null.
    pub values: Vec<f64>,
}

/// The summary table as the analysis needs it: one entry per row (surface × load point × dynamics).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Surface id per row.
    pub surface_id: Vec<String>,
    /// Load point per row.
    pub load_point: Vec<i64>,
    /// Dynamics model per row (`"2d"`, `"3d"`).
    pub dynamics: Vec<String>,
    /// The [`PREDICTORS`] columns, in that order (µm).
    pub predictors: Vec<NamedColumn>,
    /// Every output column (Float64, not a key, not a roughness column), in table order.
    pub outputs: Vec<NamedColumn>,
    /// Row groups: (dynamics, load point or `None` = pooled over load points, row indices), dynamics in
    /// first-seen order, then load points ascending, then pooled — in order of first appearance.
    pub groups: Vec<Group>,
}

/// Rows sharing a dynamics model and a load point (or all load points: pooled).
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Dynamics model.
    pub dynamics: String,
    /// Load point; `None` for the pooled group.
    pub load_point: Option<i64>,
    /// Indices into the [`Summary`] row vectors.
    pub rows: Vec<usize>,
}

impl Group {
    /// `"1"`, `"2"`, … or `"pooled"`.
    pub fn label(&self) -> String {
        self.load_point
            .map_or_else(|| "pooled".to_string(), |lp| lp.to_string())
    }
}

impl Summary {
    /// Output column by name.
    pub fn output(&self, name: &str) -> Option<&NamedColumn> {
        self.outputs.iter().find(|c| c.name == name)
    }
}

fn read_df(path: &Path) -> Result<RecordBatch, AnalyseError> {
    if !path.exists() {
        return Err(AnalyseError::Read {
            path: path.to_path_buf(),
            detail: "not found: run `topo simulate --all` (summary) or `topo ingest` (surfaces) first".into(),
        });
    }
    Ok(crate::tables::read_parquet(path)?)
}

fn units_of(b: &RecordBatch) -> HashMap<String, String> {
    b.schema()
        .fields()
        .iter()
        .filter_map(|f| {
            f.metadata()
                .get(crate::tables::META_UNIT)
                .map(|u| (f.name().clone(), u.clone()))
        })
        .collect()
}

/// The unit a column name carries after its last recognised suffix (`fmep_bar_total` -> `bar`), for tables
/// written without `topo:unit` metadata.
pub fn unit_from_name(name: &str) -> String {
    const UNITS: [(&str, &str); 14] = [
        ("_W", "W"),
        ("_bar", "bar"),
        ("_um_h", "um/h"),
        ("_um", "um"),
        ("_g_h", "g/h"),
        ("_l_min", "l/min"),
        ("_Pa", "Pa"),
        ("_N", "N"),
        ("_J", "J"),
        ("_pct", "%"),
        ("_deg", "deg"),
        ("_kW", "kW"),
        ("_mm3_h", "mm^3/h"),
        ("_K", "K"),
    ];
    let parts: Vec<&str> = name.split('_').collect();
    // Longest suffix match at a word boundary, scanning from the right (`wear_rate_um_h_liner` -> um/h).
    for end in (1..=parts.len()).rev() {
        for start in (1..end).rev() {
            let cand = format!("_{}", parts[start..end].join("_"));
            if let Some((_, u)) = UNITS.iter().find(|(s, _)| *s == cand) {
                return (*u).to_string();
            }
        }
    }
    String::new()
}

fn f64_values(df: &RecordBatch, name: &str, path: &Path) -> Result<Vec<f64>, AnalyseError> {
    let col = df.column_by_name(name).ok_or_else(|| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing".into(),
    })?;
    let a = col
        .as_any()
        .downcast_ref::<Float64Array>()
        .ok_or_else(|| AnalyseError::Column {
            path: path.to_path_buf(),
            column: name.into(),
            detail: format!("expected Float64, found {}", col.data_type()),
        })?;
    Ok(a.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

fn str_values(df: &RecordBatch, name: &str, path: &Path) -> Result<Vec<String>, AnalyseError> {
    crate::tables::column_str(df, name, path).map_err(|e| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: format!("{e}; the summary's key columns are surface_id, load_point, dynamics"),
    })
}

fn int_values(df: &RecordBatch, name: &str, path: &Path) -> Result<Vec<i64>, AnalyseError> {
    let col = df.column_by_name(name).ok_or_else(|| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing".into(),
    })?;
    let any = col.as_any();
    if let Some(a) = any.downcast_ref::<Int64Array>() {
        return Ok(a.iter().map(|v| v.unwrap_or(-1)).collect());
    }
    if let Some(a) = any.downcast_ref::<Int32Array>() {
        return Ok(a.iter().map(|v| v.map_or(-1, i64::from)).collect());
    }
    if let Some(a) = any.downcast_ref::<UInt32Array>() {
        return Ok(a.iter().map(|v| v.map_or(-1, i64::from)).collect());
    }
    Err(AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: format!("expected Int64, found {}", col.data_type()),
    })
}

/// Read `summary` (one row per surface × load point × dynamics). Roughness predictors are
/// taken from the summary when it has them, else joined by `surface_id` from `surfaces` (the ingest table).
///
/// # Errors
/// [`AnalyseError::Read`] when a file cannot be read; [`AnalyseError::Column`] for a missing or mistyped
/// key or predictor column, or a surface without a row in `surfaces`; [`AnalyseError::NoOutputs`] when
/// the summary has no output column.
#[cfg(not(feature = "polars"))]
pub fn read_summary(summary: &Path, surfaces: &Path) -> Result<Summary, AnalyseError> {
    let df = read_df(summary)?;
    let surface_id = str_values(&df, SURFACE_ID, summary)?;
    let dynamics = str_values(&df, DYNAMICS, summary)?;
    let load_point = int_values(&df, LOAD_POINT, summary)?;
    let mut units = units_of(&df);
    let names: Vec<String> = df.schema().fields().iter().map(|f| f.name().clone()).collect();

    // Predictors: from the summary, or joined from the surfaces table by surface id.
    let mut predictors = Vec::with_capacity(PREDICTORS.len());
    let missing: Vec<&str> = PREDICTORS
        .iter()
        .copied()
        .filter(|p| !names.iter().any(|n| n == p))
        .collect();
    let joined = if missing.is_empty() {
        None
    } else {
        let sdf = read_df(surfaces)?;
        let ids = str_values(&sdf, SURFACE_ID, surfaces)?;
        units.extend(units_of(&sdf));
        let index: HashMap<&str, usize> = ids.iter().enumerate().map(|(i, id)| (id.as_str(), i)).collect();
        let rows: Vec<usize> = surface_id
            .iter()
            .map(|id| {
                index.get(id.as_str()).copied().ok_or_else(|| AnalyseError::Column {
                    path: surfaces.to_path_buf(),
                    column: SURFACE_ID.into(),
                    detail: format!("no row for surface `{id}` of the summary: re-run `topo ingest` on it"),
                })
            })
            .collect::<Result<_, _>>()?;
        Some((sdf, rows))
    };
    for p in PREDICTORS {
        let values = if names.iter().any(|n| n == p) {
            f64_values(&df, p, summary)?
        } else {
            let (sdf, rows) = joined.as_ref().ok_or_else(|| AnalyseError::Column {
                path: summary.to_path_buf(),
                column: p.into(),
                detail: "missing".into(),
            })?;
            let v = f64_values(sdf, p, surfaces)?;
            rows.iter().map(|&r| v[r]).collect()
        };
        predictors.push(NamedColumn {
            name: p.to_string(),
            unit: units.get(p).cloned().unwrap_or_else(|| "um".into()),
            values,
        });
    }

    let mut outputs = Vec::new();
    for f in df.schema().fields() {
        let name = f.name().as_str();
        if *f.data_type() != DataType::Float64 || [SURFACE_ID, LOAD_POINT, DYNAMICS].contains(&name) {
            continue;
        }
        if ROUGHNESS_COLUMNS.iter().any(|r| name.starts_with(r)) {
            continue;
        }
        outputs.push(NamedColumn {
            name: name.to_string(),
            unit: units.get(name).cloned().unwrap_or_else(|| unit_from_name(name)),
            values: f64_values(&df, name, summary)?,
        });
    }
    if outputs.is_empty() {
        return Err(AnalyseError::NoOutputs {
            path: summary.to_path_buf(),
        });
    }

    let groups = group_rows(&dynamics, &load_point);
    Ok(Summary {
        surface_id,
        load_point,
        dynamics,
        predictors,
        outputs,
        groups,
    })
}

/// Row groups by (dynamics, load point) and by dynamics alone (pooled), in order of first appearance; load
/// points sorted ascending.
fn group_rows(dynamics: &[String], load_point: &[i64]) -> Vec<Group> {
    let mut dyns: Vec<&String> = Vec::new();
    for d in dynamics {
        if !dyns.contains(&d) {
            dyns.push(d);
        }
    }
    let mut groups = Vec::new();
    for d in dyns {
        let rows: Vec<usize> = (0..dynamics.len()).filter(|&i| dynamics[i] == *d).collect();
        let mut lps: Vec<i64> = rows.iter().map(|&i| load_point[i]).collect();
        lps.sort_unstable();
        lps.dedup();
        for lp in lps {
            groups.push(Group {
                dynamics: d.clone(),
                load_point: Some(lp),
                rows: rows.iter().copied().filter(|&i| load_point[i] == lp).collect(),
            });
        }
        groups.push(Group {
            dynamics: d.clone(),
            load_point: None,
            rows,
        });
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_from_names() {
        assert_eq!(unit_from_name("fmep_bar_total"), "bar");
        assert_eq!(unit_from_name("friction_power_W_total"), "W");
        assert_eq!(unit_from_name("wear_rate_um_h_liner"), "um/h");
        assert_eq!(unit_from_name("h_min_um_top"), "um");
        assert_eq!(unit_from_name("oil_consumption_g_h_total"), "g/h");
        assert_eq!(unit_from_name("blowby_l_min"), "l/min");
        assert_eq!(unit_from_name("friction_ratio"), "");
    }

    #[test]
    fn roughness_column_list_matches_the_ingest_table() {
        // The list must name every column Roughness::columns writes (else a parameter becomes an "output").
        let z = ndarray::Array2::from_shape_fn((24, 24), |(i, j)| {
            1e-6 * ((i as f64 * 0.7).sin() + (j as f64 * 1.3).cos() + 0.1 * ((i * j) as f64).sin())
        });
        let map = crate::surface::HeightMap::new(z, 1e-6, 1e-6).unwrap();
        let r = crate::characterise::Roughness::compute(&map).unwrap();
        for c in r.columns() {
            assert!(
                ROUGHNESS_COLUMNS.contains(&c.name),
                "{} missing from ROUGHNESS_COLUMNS",
                c.name
            );
        }
    }
}
