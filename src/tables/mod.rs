//! Arrow schemas of topo's tables and the atomic Parquet writer.
//!
//! Column names are snake_case (ISO symbols keep their case) with a unit suffix (`Sa_um`, `dx_um`,
//! `mask_fraction`); every field carries `topo:unit` and `topo:description` metadata and every file
//! carries `topo:version`, `topo:table` and the stage settings in its schema metadata. Files are written to
//! `<name>.parquet.tmp` and renamed into place, so an interrupted run never leaves a half-written table.
use arrow_array::RecordBatch;
use arrow_schema::{DataType, Field};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub mod characterise;
pub mod builder;
pub mod readers;
pub mod simulate;
pub mod surfaces;

/// Writing or reading a table failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// File-system failure.
    #[error("{path}: {source}")]
    Io {
        /// the table file
        path: PathBuf,
        /// cause
        source: std::io::Error,
    },
    /// Arrow or Parquet rejected the data.
    #[error("{path}: {detail}")]
    Encode {
        /// the table file
        path: PathBuf,
        /// cause
        detail: String,
    },
    /// A table read back lacks a column or has the wrong type.
    #[error("{path}: column `{column}`: {detail}")]
    Column {
        /// the table file
        path: PathBuf,
        /// column name
        column: String,
        /// what is wrong
        detail: String,
    },
}

/// Metadata key for a field's unit.
pub const META_UNIT: &str = "topo:unit";
/// Metadata key for a field's description.
pub const META_DESCRIPTION: &str = "topo:description";

/// A field with unit and description metadata.
pub fn field(name: &str, dt: DataType, nullable: bool, unit: &str, description: &str) -> Field {
    Field::new(name, dt, nullable).with_metadata(HashMap::from([
        (META_UNIT.to_string(), unit.to_string()),
        (META_DESCRIPTION.to_string(), description.to_string()),
    ]))
}

/// Schema-level metadata every topo table carries.
pub fn table_metadata(table: &str, extra: &[(&str, String)]) -> HashMap<String, String> {
    let mut m = HashMap::from([
        ("topo:version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("topo:table".to_string(), table.to_string()),
    ]);
    for (k, v) in extra {
        m.insert((*k).to_string(), v.clone());
    }
    m
}

/// Write `batch` to `path` as ZSTD-compressed Parquet, atomically (temp file in the same directory, then
/// rename). Creates the parent directory.
///
/// # Errors
/// [`TableError::Io`] or [`TableError::Encode`]; on error no file is left at `path`'s temp name.
pub fn write_parquet_atomic(path: &Path, batch: &RecordBatch) -> Result<(), TableError> {
    let io = |source| TableError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = tmp_path(path);
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(io)?;
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).expect("valid zstd level")))
            .build();
        let enc = |e: parquet::errors::ParquetError| TableError::Encode {
            path: path.to_path_buf(),
            detail: e.to_string(),
        };
        let mut w = ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(enc)?;
        w.write(batch).map_err(enc)?;
        let file = w.into_inner().map_err(enc)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Write bytes atomically (temp file, then rename), for non-Parquet outputs (height maps, plots, reports).
///
/// # Errors
/// [`TableError::Io`].
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), TableError> {
    let io = |source| TableError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = tmp_path(path);
    let r = std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(io);
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// Read a whole Parquet file into one record batch (tables here are small).
///
/// # Errors
/// [`TableError::Io`] or [`TableError::Encode`].
pub fn read_parquet(path: &Path) -> Result<RecordBatch, TableError> {
    let file = std::fs::File::open(path).map_err(|source| TableError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let enc = |e: &dyn std::fmt::Display| TableError::Encode {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    let builder = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| enc(&e))?;
    let schema = builder.schema().clone();
    let reader = builder.build().map_err(|e| enc(&e))?;
    let batches: Vec<RecordBatch> = reader.collect::<Result<_, _>>().map_err(|e| enc(&e))?;
    arrow_select_concat(&schema, &batches).map_err(|e| enc(&e))
}

fn arrow_select_concat(
    schema: &arrow_schema::SchemaRef,
    batches: &[RecordBatch],
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    match batches.len() {
        0 => Ok(RecordBatch::new_empty(schema.clone())),
        // The reader's batches may drop the schema metadata; re-attach the file's schema.
        1 => RecordBatch::try_new(schema.clone(), batches[0].columns().to_vec()),
        _ => {
            // Few, small batches: concatenate column by column.
            let cols = (0..schema.fields().len())
                .map(|i| {
                    let arrays: Vec<&dyn arrow_array::Array> = batches.iter().map(|b| b.column(i).as_ref()).collect();
                    arrow_select::concat::concat(&arrays)
                })
                .collect::<Result<Vec<_>, _>>()?;
            RecordBatch::try_new(schema.clone(), cols)
        }
    }
}

/// A Float64 column by name, as a vector.
///
/// # Errors
/// [`TableError::Column`] when the column is missing or not Float64.
pub fn column_f64(batch: &RecordBatch, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    let col = batch.column_by_name(name).ok_or_else(|| TableError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing: was the table written by this version of topo? re-run the stage that writes it".into(),
    })?;
    let a = col
        .as_any()
        .downcast_ref::<arrow_array::Float64Array>()
        .ok_or_else(|| TableError::Column {
            path: path.to_path_buf(),
            column: name.into(),
            detail: format!("expected Float64, found {}", col.data_type()),
        })?;
    Ok(a.values().to_vec())
}

/// A Utf8 column by name, as a vector.
///
/// # Errors
/// [`TableError::Column`] when the column is missing or not Utf8.
pub fn column_str(batch: &RecordBatch, name: &str, path: &Path) -> Result<Vec<String>, TableError> {
    let col = batch.column_by_name(name).ok_or_else(|| TableError::Column {
        path: path.to_path_buf(),
        column: name.into(),
        detail: "missing: re-run the stage that writes this table".into(),
    })?;
    let a = col
        .as_any()
        .downcast_ref::<arrow_array::StringArray>()
        .ok_or_else(|| TableError::Column {
            path: path.to_path_buf(),
            column: name.into(),
            detail: format!("expected Utf8, found {}", col.data_type()),
        })?;
    Ok(a.iter().map(|v| v.unwrap_or_default().to_string()).collect())
}

/// `new` plus, when `keep_others` and `path` holds a table with the same columns, that table's rows whose
/// `surface_id` is not in `replaced` (so re-running a subset of surfaces updates their rows only).
///
/// # Errors
/// [`TableError`] if the existing table cannot be read or combined.
pub fn merge_replacing(
    path: &Path,
    new: RecordBatch,
    replaced: &[String],
    keep_others: bool,
) -> Result<RecordBatch, TableError> {
    if !keep_others || !path.exists() {
        return Ok(new);
    }
    let old = read_parquet(path)?;
    let enc = |e: arrow_schema::ArrowError| TableError::Encode {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    if old.schema().fields() != new.schema().fields() {
        return Ok(new);
    }
    let ids = column_str(&old, "surface_id", path)?;
    let keep = arrow_array::BooleanArray::from(ids.iter().map(|id| !replaced.contains(id)).collect::<Vec<_>>());
    let old = arrow_select::filter::filter_record_batch(&old, &keep).map_err(enc)?;
    let old = RecordBatch::try_new(new.schema(), old.columns().to_vec()).map_err(enc)?;
    arrow_select_concat(&new.schema(), &[old, new]).map_err(enc)
}
