//! `Inputs`: the regression's input matrix (rows are subjects, columns are timings or HR),
//! row-major and checked finite at construction so the numerics never see unchecked data.

use crate::LearnError;

/// A rows × columns matrix of finite inputs, row-major; at least one row and one column.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    rows: usize,
    columns: usize,
    values: Vec<f64>,
}

impl Inputs {
    /// The matrix whose row `i` is `values[i * columns..(i + 1) * columns]`.
    pub fn new(rows: usize, columns: usize, values: Vec<f64>) -> Result<Inputs, LearnError> {
        if rows == 0 {
            return Err(LearnError::TooFewRows { what: "inputs", rows, needed: 1 });
        }
        if columns == 0 {
            return Err(LearnError::ShapeMismatch { what: "inputs: columns", expected: 1, found: 0 });
        }
        if values.len() != rows * columns {
            return Err(LearnError::ShapeMismatch {
                what: "inputs: values (rows × columns)",
                expected: rows * columns,
                found: values.len(),
            });
        }
        if let Some(position) = values.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "inputs", row: position / columns, column: position % columns });
        }
        Ok(Inputs { rows, columns, values })
    }

    /// The matrix with these rows; every row must have the first row's length.
    pub fn from_rows(rows: &[Vec<f64>]) -> Result<Inputs, LearnError> {
        let columns = rows.first().map_or(0, Vec::len);
        let mut values = Vec::with_capacity(rows.len() * columns);
        for row in rows {
            if row.len() != columns {
                return Err(LearnError::ShapeMismatch {
                    what: "inputs: row length",
                    expected: columns,
                    found: row.len(),
                });
            }
            values.extend_from_slice(row);
        }
        Inputs::new(rows.len(), columns, values)
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Row `i` (panics if `i` is out of range, like slice indexing: that is a programming error).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.columns..(i + 1) * self.columns]
    }

    /// One column as a vector.
    pub fn column(&self, j: usize) -> Vec<f64> {
        (0..self.rows).map(|i| self.values[i * self.columns + j]).collect()
    }

    /// The rows at `indices`, in that order, repeats allowed (a bootstrap resample). Panics on an
    /// index out of range, like slice indexing (indices are the caller's, not data). An empty
    /// `indices` gives a matrix of zero rows, which [`crate::fit`] refuses as too few rows and
    /// prediction answers with no predictions.
    pub fn select_rows(&self, indices: &[usize]) -> Inputs {
        let mut values = Vec::with_capacity(indices.len() * self.columns);
        for &i in indices {
            values.extend_from_slice(self.row(i));
        }
        Inputs { rows: indices.len(), columns: self.columns, values }
    }

    /// All values, row-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}
