//! Reading `summary.parquet` with polars: keys, roughness predictors (from the table or joined from
//! `surfaces.parquet`), output columns with their units, and the row groups the regressions run on
//! (polars `group_by_stable`).
use super::AnalyseError;
use crate::tables::simulate::{self as columns, summary};
use polars::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Key column: surface id (Utf8).
pub const SURFACE_ID: &str = columns::SURFACE_ID.name;
/// Key column: load point number (Int64).
pub const LOAD_POINT: &str = columns::LOAD_POINT.name;
/// Key column: ring-dynamics model (Utf8, `"2d"` or `"3d"`).
pub const DYNAMICS: &str = columns::DYNAMICS.name;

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

/// Summary columns that describe the load point rather than respond to the surface (engine speed, load, the
/// prescribed cylinder pressure): kept as [`Summary::conditions`] for labelling, not fitted.
pub const CONDITION_COLUMNS: [&str; 3] = [summary::SPEED.name, summary::LOAD.name, summary::P_CYL_PEAK.name];

/// Solver diagnostics in the summary (Newton iterations, the oil-mass balance check): neither outputs nor
/// conditions.
pub const DIAGNOSTIC_COLUMNS: [&str; 2] = [summary::MEAN_NEWTON_ITERATIONS.name, summary::OIL_BALANCE.name];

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
    /// Every output column (Float64, not a key, roughness, condition or diagnostic column), in table order.
    pub outputs: Vec<NamedColumn>,
    /// The [`CONDITION_COLUMNS`] the summary has (speed, load), per row.
    pub conditions: Vec<NamedColumn>,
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

    /// The operating conditions of a group's first row, e.g. `1200 rpm, 25 % load` (empty when the summary
    /// has no condition columns).
    pub fn condition_label(&self, g: &Group) -> String {
        let Some(&r) = g.rows.first() else {
            return String::new();
        };
        if g.load_point.is_none() {
            return "all load points".into();
        }
        let get = |n: &str| self.conditions.iter().find(|c| c.name == n).map(|c| c.values[r]);
        let mut parts = Vec::new();
        if let Some(v) = get(summary::SPEED.name).filter(|v| v.is_finite()) {
            parts.push(format!("{v:.0} rpm"));
        }
        if let Some(v) = get(summary::LOAD.name).filter(|v| v.is_finite()) {
            parts.push(format!("{v:.0} % load"));
        }
        parts.join(", ")
    }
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

fn polars_err(path: &Path) -> impl Fn(PolarsError) -> AnalyseError + '_ {
    move |e| AnalyseError::Read {
        path: path.to_path_buf(),
        detail: e.to_string(),
    }
}

fn read_df(path: &Path) -> Result<DataFrame, AnalyseError> {
    let file = std::fs::File::open(path).map_err(|e| AnalyseError::Read {
        path: path.to_path_buf(),
        detail: format!("{e}: run `topo simulate --all` (summary) or `topo ingest` (surfaces) first"),
    })?;
    ParquetReader::new(file).finish().map_err(polars_err(path))
}

/// Units per column from the Parquet file's Arrow schema (`topo:unit`); polars does not carry field metadata.
fn units_of(path: &Path) -> HashMap<String, String> {
    let Ok(file) = std::fs::File::open(path) else {
        return HashMap::new();
    };
    let Ok(b) = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file) else {
        return HashMap::new();
    };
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

fn f64_values(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>, AnalyseError> {
    let col = df.column(name).map_err(|_| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing".into(),
    })?;
    let ca = col.f64().map_err(|_| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: format!("expected Float64, found {}", col.dtype()),
    })?;
    Ok(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

fn str_values(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<String>, AnalyseError> {
    let col = df.column(name).map_err(|_| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing: the summary's key columns are surface_id, load_point, dynamics".into(),
    })?;
    let ca = col.str().map_err(|_| AnalyseError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: format!("expected Utf8, found {}", col.dtype()),
    })?;
    Ok(ca.iter().map(|v| v.unwrap_or_default().to_string()).collect())
}

/// Read `summary` (one row per surface × load point × dynamics) with polars. Roughness predictors are
/// taken from the summary when it has them, else joined by `surface_id` from `surfaces` (the ingest table).
///
/// # Errors
/// [`AnalyseError::Read`] when a file cannot be read; [`AnalyseError::Column`] for a missing or mistyped
/// key or predictor column, or a surface without a row in `surfaces`; [`AnalyseError::NoOutputs`] when
/// the summary has no output column.
pub fn read_summary(summary: &Path, surfaces: &Path) -> Result<Summary, AnalyseError> {
    let df = read_df(summary)?;
    let surface_id = str_values(&df, SURFACE_ID, summary)?;
    let dynamics = str_values(&df, DYNAMICS, summary)?;
    let lp_col = df.column(LOAD_POINT).map_err(|_| AnalyseError::Column {
        path: summary.to_path_buf(),
        column: LOAD_POINT.into(),
        detail: "missing".into(),
    })?;
    let lp_cast = lp_col.cast(&DataType::Int64).map_err(|e| AnalyseError::Column {
        path: summary.to_path_buf(),
        column: LOAD_POINT.into(),
        detail: format!("expected an integer column, found {}: {e}", lp_col.dtype()),
    })?;
    let load_point: Vec<i64> = lp_cast
        .i64()
        .map_err(polars_err(summary))?
        .iter()
        .map(|v| v.unwrap_or(-1))
        .collect();
    let mut units = units_of(summary);
    let names: Vec<String> = df.get_column_names().iter().map(|s| s.to_string()).collect();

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
        units.extend(units_of(surfaces));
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

    let (mut outputs, mut conditions) = (Vec::new(), Vec::new());
    for (name, dt) in df.schema().iter() {
        let name = name.as_str();
        if *dt != DataType::Float64 || [SURFACE_ID, LOAD_POINT, DYNAMICS].contains(&name) {
            continue;
        }
        if ROUGHNESS_COLUMNS.iter().any(|r| name.starts_with(r)) || DIAGNOSTIC_COLUMNS.contains(&name) {
            continue;
        }
        let col = NamedColumn {
            name: name.to_string(),
            unit: units.get(name).cloned().unwrap_or_else(|| unit_from_name(name)),
            values: f64_values(&df, name, summary)?,
        };
        if CONDITION_COLUMNS.contains(&name) {
            conditions.push(col);
        } else {
            outputs.push(col);
        }
    }
    if outputs.is_empty() {
        return Err(AnalyseError::NoOutputs {
            path: summary.to_path_buf(),
        });
    }

    let groups = group_rows(&df, summary, &dynamics, &load_point)?;
    Ok(Summary {
        surface_id,
        load_point,
        dynamics,
        predictors,
        outputs,
        conditions,
        groups,
    })
}

/// Row groups by (dynamics, load point) and by dynamics alone (pooled), with polars `group_by_stable`
/// (groups in order of first appearance; load points then sorted ascending).
fn group_rows(
    df: &DataFrame,
    path: &Path,
    dynamics: &[String],
    load_point: &[i64],
) -> Result<Vec<Group>, AnalyseError> {
    let e = polars_err(path);
    let index_groups = |keys: &[&str]| -> Result<Vec<Vec<usize>>, AnalyseError> {
        let gb = df.group_by_stable(keys.iter().copied()).map_err(&e)?;
        Ok(gb
            .get_groups()
            .iter()
            .map(|g| match g {
                GroupsIndicator::Idx((_, idx)) => idx.iter().map(|&i| i as usize).collect(),
                GroupsIndicator::Slice([first, len]) => (first..first + len).map(|i| i as usize).collect(),
            })
            .collect())
    };
    let by_lp = index_groups(&[DYNAMICS, LOAD_POINT])?;
    let mut groups = Vec::new();
    for rows in index_groups(&[DYNAMICS])? {
        let Some(&first) = rows.first() else { continue };
        let d = &dynamics[first];
        let mut per_lp: Vec<Group> = by_lp
            .iter()
            .filter(|r| r.first().is_some_and(|&i| dynamics[i] == *d))
            .map(|r| Group {
                dynamics: d.clone(),
                load_point: Some(load_point[r[0]]),
                rows: r.clone(),
            })
            .collect();
        per_lp.sort_by_key(|g| g.load_point);
        groups.extend(per_lp);
        groups.push(Group {
            dynamics: d.clone(),
            load_point: None,
            rows,
        });
    }
    Ok(groups)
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
