//! The polars reader of `summary.parquet` (cargo feature `polars`): the same [`Summary`] as the default
//! arrow-rs reader, with the row groups formed by polars `group_by_stable`.
use super::{
    unit_from_name, Group, NamedColumn, Summary, DYNAMICS, LOAD_POINT, PREDICTORS, ROUGHNESS_COLUMNS, SURFACE_ID,
};
use crate::analyse::AnalyseError;
use polars::prelude::*;
use std::collections::HashMap;
use std::path::Path;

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

    let mut outputs = Vec::new();
    for (name, dt) in df.schema().iter() {
        let name = name.as_str();
        if *dt != DataType::Float64 || [SURFACE_ID, LOAD_POINT, DYNAMICS].contains(&name) {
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

    let groups = group_rows(&df, summary, &dynamics, &load_point)?;
    Ok(Summary {
        surface_id,
        load_point,
        dynamics,
        predictors,
        outputs,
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
