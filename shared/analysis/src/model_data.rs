//! The rows one regressor uses: accepted subjects of the split that have every input and the
//! target, and the counts of those left out, which the report shows.

use crate::dataset::{Dataset, Split};
use crate::grid::ModelKey;
use learn::{Inputs, LearnError};
use std::fmt;

/// How many rows a model leaves out, and why.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LeftOut {
    /// Rows the acceptance filters rejected (the same for every model).
    pub not_accepted: usize,
    /// Accepted training rows lacking an input or the target.
    pub missing_train: usize,
    /// Accepted test rows lacking an input or the target.
    pub missing_test: usize,
}

/// The dataset rows of one model, in dataset order.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelData {
    pub input_columns: Vec<String>,
    pub target_column: String,
    pub train_rows: Vec<usize>,
    pub test_rows: Vec<usize>,
    pub left_out: LeftOut,
}

/// A model the dataset cannot serve because it lacks a column.
#[derive(Clone, Debug, PartialEq)]
pub struct MissingColumn {
    pub model: String,
    pub column: String,
}

impl fmt::Display for MissingColumn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "model {}: the dataset has no column `{}`", self.model, self.column)
    }
}

impl ModelData {
    /// Selects the rows of `key`'s model.
    pub fn select(dataset: &Dataset, key: &ModelKey) -> Result<ModelData, MissingColumn> {
        let input_columns = key.setup.columns(&key.inputs);
        let target_column = key.target.column().to_string();
        let mut columns = Vec::new();
        for name in input_columns.iter().chain(std::iter::once(&target_column)) {
            let column =
                dataset.column(name).ok_or_else(|| MissingColumn { model: key.name(), column: name.clone() })?;
            columns.push(column);
        }
        let mut data = ModelData {
            input_columns,
            target_column,
            train_rows: Vec::new(),
            test_rows: Vec::new(),
            left_out: LeftOut::default(),
        };
        for row in 0..dataset.rows() {
            let complete = columns.iter().all(|column| column[row].is_some());
            match (dataset.accepted(row), complete, dataset.split(row)) {
                (false, _, _) => data.left_out.not_accepted += 1,
                (true, true, Split::Train) => data.train_rows.push(row),
                (true, true, Split::Test) => data.test_rows.push(row),
                (true, false, Split::Train) => data.left_out.missing_train += 1,
                (true, false, Split::Test) => data.left_out.missing_test += 1,
            }
        }
        Ok(data)
    }

    /// The inputs and targets of these dataset rows (all selected rows are complete).
    pub fn matrices(&self, dataset: &Dataset, rows: &[usize]) -> Result<(Inputs, Vec<f64>), LearnError> {
        let columns: Vec<&[Option<f64>]> =
            self.input_columns.iter().map(|name| dataset.column(name).expect("checked by select")).collect();
        let target = dataset.column(&self.target_column).expect("checked by select");
        let mut values = Vec::with_capacity(rows.len() * columns.len());
        for &row in rows {
            values.extend(columns.iter().map(|column| column[row].expect("complete row")));
        }
        let y = rows.iter().map(|&row| target[row].expect("complete row")).collect();
        Ok((Inputs::new(rows.len(), columns.len(), values)?, y))
    }
}
