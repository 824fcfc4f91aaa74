//! One bench file (CSV or Parquet) as named numeric columns, every value with its row for error messages.
//!
//! The CSV reader is deliberately small: comma-separated, one header line naming the columns (order free,
//! surrounding double quotes and a UTF-8 byte-order mark stripped), blank lines and `#` comment lines
//! skipped, every field a number. Bench files are plain numeric tables, so quoting, escaped separators and
//! text fields (what a general CSV crate is for) never occur; a field that is not a number is an error
//! naming its row and column.
use super::BenchError;
use arrow_array::{Array, Float32Array, Float64Array, Int32Array, Int64Array, UInt32Array, UInt64Array};
use std::path::{Path, PathBuf};

/// A table read from one bench file, its columns in the order `expected` gave them.
#[derive(Debug, Clone)]
pub(crate) struct RawTable {
    /// The file, for messages.
    pub file: PathBuf,
    /// Column names, as the caller expected them.
    pub columns: Vec<&'static str>,
    /// `columns[c][r]`: the value of column c in data row r (0-based).
    pub values: Vec<Vec<f64>>,
    /// The 1-based file line of each data row (CSV), `None` for Parquet.
    pub lines: Vec<Option<usize>>,
}

impl RawTable {
    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// Column `name` (one of the expected ones).
    pub fn column(&self, name: &str) -> &[f64] {
        let c = self
            .columns
            .iter()
            .position(|&n| n == name)
            .expect("an expected column");
        &self.values[c]
    }

    /// An error at data row `row` (0-based) and `column`.
    pub fn error_at(&self, row: usize, column: &str, detail: String) -> BenchError {
        BenchError::Value {
            file: self.file.clone(),
            row: row + 1,
            line: self.lines.get(row).copied().flatten(),
            column: column.to_string(),
            detail,
        }
    }
}

/// Check a header against the expected column set: every expected column once, nothing else. Returns the
/// index in `header` of each expected column.
fn match_columns(file: &Path, header: &[String], expected: &[&'static str]) -> Result<Vec<usize>, BenchError> {
    let columns_error = |detail: String| BenchError::Columns {
        file: file.to_path_buf(),
        detail,
    };
    let want = expected.join(", ");
    let mut seen = std::collections::HashSet::new();
    for h in header {
        if !seen.insert(h.as_str()) {
            return Err(columns_error(format!(
                "column `{h}` appears twice; expected exactly: {want}"
            )));
        }
    }
    let missing: Vec<&str> = expected
        .iter()
        .copied()
        .filter(|e| !header.iter().any(|h| h == e))
        .collect();
    let extra: Vec<&str> = header
        .iter()
        .map(String::as_str)
        .filter(|h| !expected.contains(h))
        .collect();
    if !missing.is_empty() || !extra.is_empty() {
        let mut parts = Vec::new();
        if !missing.is_empty() {
            parts.push(format!("missing column(s) {}", quote_list(&missing)));
        }
        if !extra.is_empty() {
            parts.push(format!("extra column(s) {}", quote_list(&extra)));
        }
        return Err(columns_error(format!(
            "{}; expected exactly: {want} (names are case-sensitive, units are in the names)",
            parts.join(", ")
        )));
    }
    Ok(expected
        .iter()
        .map(|e| header.iter().position(|h| h == e).expect("checked above"))
        .collect())
}

fn quote_list(names: &[&str]) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
}

/// Read a CSV bench file with exactly the `expected` columns.
pub(crate) fn read_csv(path: &Path, expected: &[&'static str]) -> Result<RawTable, BenchError> {
    let text = std::fs::read_to_string(path).map_err(|source| BenchError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut index: Option<Vec<usize>> = None;
    let mut width = 0usize;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); expected.len()];
    let mut lines = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let s = raw.trim();
        if s.is_empty() || s.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = s.split(',').map(|f| f.trim().trim_matches('"').trim()).collect();
        let Some(idx) = &index else {
            let header: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
            width = header.len();
            index = Some(match_columns(path, &header, expected)?);
            continue;
        };
        let row = lines.len();
        if fields.len() != width {
            return Err(BenchError::Value {
                file: path.to_path_buf(),
                row: row + 1,
                line: Some(line),
                column: "-".into(),
                detail: format!(
                    "{} fields, the header has {width} ({}); every row needs one value per column",
                    fields.len(),
                    expected.join(", ")
                ),
            });
        }
        for (c, &at) in idx.iter().enumerate() {
            let field = fields[at];
            let v = parse_number(field).map_err(|detail| BenchError::Value {
                file: path.to_path_buf(),
                row: row + 1,
                line: Some(line),
                column: expected[c].to_string(),
                detail,
            })?;
            values[c].push(v);
        }
        lines.push(Some(line));
    }
    if index.is_none() {
        return Err(BenchError::Columns {
            file: path.to_path_buf(),
            detail: format!(
                "empty file: expected a header line `{}` and data rows",
                expected.join(",")
            ),
        });
    }
    Ok(RawTable {
        file: path.to_path_buf(),
        columns: expected.to_vec(),
        values,
        lines,
    })
}

/// A finite number, or what is wrong with the field.
fn parse_number(field: &str) -> Result<f64, String> {
    if field.is_empty() {
        return Err("empty field: every sample needs a value (drop the row or fill it)".into());
    }
    match field.parse::<f64>() {
        Ok(v) if v.is_nan() => Err(format!("{field:?} is NaN: every sample needs a finite value")),
        Ok(v) if v.is_infinite() => Err(format!("{field:?} is infinite: every sample needs a finite value")),
        Ok(v) => Ok(v),
        Err(_) => Err(format!("{field:?} is not a number")),
    }
}

/// Read a Parquet bench file with exactly the `expected` columns (any integer or float type; no nulls).
pub(crate) fn read_parquet(path: &Path, expected: &[&'static str]) -> Result<RawTable, BenchError> {
    let batch = crate::tables::read_parquet(path).map_err(|e| BenchError::Parquet {
        file: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let schema = batch.schema();
    let header: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let idx = match_columns(path, &header, expected)?;
    let n = batch.num_rows();
    let mut values = Vec::with_capacity(expected.len());
    for (c, &at) in idx.iter().enumerate() {
        let col = batch.column(at);
        let name = expected[c];
        let as_f64: Vec<f64> = if let Some(a) = col.as_any().downcast_ref::<Float64Array>() {
            a.values().to_vec()
        } else if let Some(a) = col.as_any().downcast_ref::<Float32Array>() {
            a.values().iter().map(|&v| v as f64).collect()
        } else if let Some(a) = col.as_any().downcast_ref::<Int64Array>() {
            a.values().iter().map(|&v| v as f64).collect()
        } else if let Some(a) = col.as_any().downcast_ref::<Int32Array>() {
            a.values().iter().map(|&v| v as f64).collect()
        } else if let Some(a) = col.as_any().downcast_ref::<UInt64Array>() {
            a.values().iter().map(|&v| v as f64).collect()
        } else if let Some(a) = col.as_any().downcast_ref::<UInt32Array>() {
            a.values().iter().map(|&v| v as f64).collect()
        } else {
            return Err(BenchError::Columns {
                file: path.to_path_buf(),
                detail: format!(
                    "column `{name}` has type {}: need a number column (Float64 or Int64)",
                    col.data_type()
                ),
            });
        };
        for (r, &v) in as_f64.iter().enumerate() {
            let bad = |detail: String| BenchError::Value {
                file: path.to_path_buf(),
                row: r + 1,
                line: None,
                column: name.to_string(),
                detail,
            };
            if col.is_null(r) {
                return Err(bad("null: every sample needs a value (drop the row or fill it)".into()));
            }
            if v.is_nan() {
                return Err(bad("NaN: every sample needs a finite value".into()));
            }
            if v.is_infinite() {
                return Err(bad("infinite: every sample needs a finite value".into()));
            }
        }
        values.push(as_f64);
    }
    Ok(RawTable {
        file: path.to_path_buf(),
        columns: expected.to_vec(),
        values,
        lines: vec![None; n],
    })
}
