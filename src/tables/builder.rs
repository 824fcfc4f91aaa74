//! A column-by-column table builder for the wide numeric tables of the simulate stage (traces, summary):
//! each column carries its unit and description into the field metadata.
use super::{field, table_metadata, TableError};
use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use std::sync::Arc;

/// Columns being collected for one table.
#[derive(Debug, Default)]
pub struct TableBuilder {
    fields: Vec<Field>,
    columns: Vec<ArrayRef>,
}

impl TableBuilder {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// A text column.
    pub fn text(mut self, name: &str, description: &str, values: impl IntoIterator<Item = String>) -> Self {
        self.fields.push(field(name, DataType::Utf8, false, "", description));
        self.columns.push(Arc::new(StringArray::from_iter_values(values)));
        self
    }

    /// An integer column.
    pub fn int(mut self, name: &str, description: &str, values: impl IntoIterator<Item = i64>) -> Self {
        self.fields.push(field(name, DataType::Int64, false, "", description));
        self.columns.push(Arc::new(Int64Array::from_iter_values(values)));
        self
    }

    /// A float column with its unit (the unit also ends the column name by convention, e.g. `friction_N`).
    pub fn float(mut self, name: &str, unit: &str, description: &str, values: impl IntoIterator<Item = f64>) -> Self {
        self.fields
            .push(field(name, DataType::Float64, false, unit, description));
        self.columns.push(Arc::new(Float64Array::from_iter_values(values)));
        self
    }

    /// Finish with the table's name and schema metadata (`topo:*` keys).
    ///
    /// # Errors
    /// [`TableError::Encode`] when the columns differ in length (a bug).
    pub fn finish(self, table: &str, extra: &[(&str, String)]) -> Result<RecordBatch, TableError> {
        let schema = Schema::new(self.fields).with_metadata(table_metadata(table, extra));
        RecordBatch::try_new(Arc::new(schema), self.columns).map_err(|e| TableError::Encode {
            path: table.into(),
            detail: e.to_string(),
        })
    }
}
