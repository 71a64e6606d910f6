//! The subjects dataset (issue 6's CSV layout): one row per virtual subject with `subject`,
//! `split` (`train` or `test`), `accepted`, HR, the four targets, the timing columns
//! `<site>_<ptt|pat>_<ff|p|d|dat>_ms` and the differences `<pair>_ptt_<…>_ms`, then any sampled
//! parameters. An empty cell is a missing value. Reading lists every problem with its line and
//! column at once; writing gives the layout back, numbers in shortest round-trip form.

use crate::dataset_problems::{DatasetError, DatasetProblem};
use crate::grid::timing_columns;
use std::collections::{BTreeMap, HashMap};

/// The columns every dataset must hold besides the timings and sampled parameters.
pub const IDENTITY_COLUMNS: [&str; 3] = ["subject", "split", "accepted"];
/// HR and the four targets, in the layout's order.
pub const MEASURE_COLUMNS: [&str; 5] = ["hr_bpm", "apwv_m_s", "dbp_mmhg", "sbp_mmhg", "sv_ml"];

/// Which of the paper's two databases a subject belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    Train,
    Test,
}

impl Split {
    pub fn label(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// One subject as the export builds it: the values it has, by column name.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectRecord {
    pub subject: String,
    pub split: Split,
    pub accepted: bool,
    /// Numeric values by column; a column without an entry is missing for this subject.
    pub values: BTreeMap<String, f64>,
}

/// A validated dataset: every numeric cell finite or missing, subjects unique.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    subjects: Vec<String>,
    splits: Vec<Split>,
    accepted: Vec<bool>,
    columns: Vec<String>,
    /// Column-major: `values[column][row]`.
    values: Vec<Vec<Option<f64>>>,
    index: HashMap<String, usize>,
}

impl Dataset {
    /// Reads the CSV layout; every problem in the text is reported, each with its line and column.
    pub fn from_csv(text: &str) -> Result<Dataset, DatasetError> {
        crate::dataset_reader::read_dataset(text)
    }

    /// Builds a dataset from records (the export's route): the identity columns, HR and targets,
    /// all 60 timing columns, then the other columns the records use, sorted by name.
    pub fn from_records(records: &[SubjectRecord]) -> Result<Dataset, DatasetError> {
        let mut problems = Vec::new();
        let standard: Vec<String> = MEASURE_COLUMNS.iter().map(|c| c.to_string()).chain(timing_columns()).collect();
        let mut extras: Vec<String> = records
            .iter()
            .flat_map(|r| r.values.keys())
            .filter(|name| !standard.contains(name))
            .cloned()
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        for (row, record) in records.iter().enumerate() {
            for (column, value) in &record.values {
                if !value.is_finite() {
                    problems.push(DatasetProblem::NonFinite { line: row + 2, column: column.clone(), value: *value });
                }
            }
        }
        for name in &extras {
            if let Some(problem) = crate::dataset_reader::column_name_problem(name) {
                problems.push(problem);
            }
        }
        let mut columns = standard;
        columns.append(&mut extras);
        let values = columns
            .iter()
            .map(|name| records.iter().map(|r| r.values.get(name).copied().filter(|v| v.is_finite())).collect())
            .collect();
        let dataset = Dataset::assemble(
            records.iter().map(|r| r.subject.clone()).collect(),
            records.iter().map(|r| r.split).collect(),
            records.iter().map(|r| r.accepted).collect(),
            columns,
            values,
        );
        problems.extend(dataset.duplicate_subject_problems(|row| row + 2));
        if problems.is_empty() {
            Ok(dataset)
        } else {
            Err(DatasetError { problems })
        }
    }

    pub(crate) fn assemble(
        subjects: Vec<String>,
        splits: Vec<Split>,
        accepted: Vec<bool>,
        columns: Vec<String>,
        values: Vec<Vec<Option<f64>>>,
    ) -> Dataset {
        let index = columns.iter().enumerate().map(|(i, name)| (name.clone(), i)).collect();
        Dataset { subjects, splits, accepted, columns, values, index }
    }

    /// A subject named twice, reported at its second line; `line_of(row)` is the row's line.
    pub(crate) fn duplicate_subject_problems(&self, line_of: impl Fn(usize) -> usize) -> Vec<DatasetProblem> {
        let mut first_line: HashMap<&str, usize> = HashMap::new();
        let mut problems = Vec::new();
        for (row, subject) in self.subjects.iter().enumerate() {
            if let Some(&first) = first_line.get(subject.as_str()) {
                problems.push(DatasetProblem::DuplicateSubject { line: line_of(row), subject: subject.clone(), first });
            } else {
                first_line.insert(subject, line_of(row));
            }
        }
        problems
    }

    /// The CSV layout, in this dataset's column order; an empty cell for a missing value.
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let header: Vec<&str> =
            IDENTITY_COLUMNS.iter().copied().chain(self.columns.iter().map(String::as_str)).collect();
        out.push_str(&header.join(","));
        out.push('\n');
        for row in 0..self.rows() {
            out.push_str(&quote_if_needed(&self.subjects[row]));
            out.push(',');
            out.push_str(self.splits[row].label());
            out.push_str(if self.accepted[row] { ",true" } else { ",false" });
            for column in &self.values {
                out.push(',');
                if let Some(value) = column[row] {
                    out.push_str(&value.to_string());
                }
            }
            out.push('\n');
        }
        out
    }

    pub fn rows(&self) -> usize {
        self.subjects.len()
    }

    pub fn subject(&self, row: usize) -> &str {
        &self.subjects[row]
    }

    pub fn split(&self, row: usize) -> Split {
        self.splits[row]
    }

    pub fn accepted(&self, row: usize) -> bool {
        self.accepted[row]
    }

    /// The numeric columns (HR, targets, timings, sampled parameters) in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// A numeric column by name, one entry per row.
    pub fn column(&self, name: &str) -> Option<&[Option<f64>]> {
        self.index.get(name).map(|&i| self.values[i].as_slice())
    }

    /// A short content fingerprint (FNV-1a of the CSV text), so a results log is never resumed
    /// against a different dataset.
    pub fn fingerprint(&self) -> String {
        format!("{:016x}", crate::seeds::fnv1a(self.to_csv().as_bytes()))
    }
}

fn quote_if_needed(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}
