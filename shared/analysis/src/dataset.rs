//! The subjects dataset (issue 6's CSV layout): one row per virtual subject with `subject`,
//! `split` (`train` or `test`), `accepted`, HR, the four targets, the timing columns
//! `<site>_<ptt|pat>_<ff|p|d|dat>_ms` and the differences `<pair>_ptt_<…>_ms`, then any sampled
//! parameters. An empty cell is a missing value. Reading lists every problem with its line and
//! column at once; writing gives the layout back, numbers in shortest round-trip form.

use crate::dataset_problems::{DatasetError, DatasetProblem};
use crate::grid::Target;
use crate::layout;
use ppg_sensors::timing_columns;
use std::collections::{BTreeMap, HashMap};

/// The columns every dataset must hold besides the timings and sampled parameters.
pub const IDENTITY_COLUMNS: [&str; 3] = [layout::SUBJECT, layout::SPLIT, layout::ACCEPTED];
/// Optional text columns that say where the rows came from: the study's seed, its population id
/// (what must agree for chunks to be one database) and the code version of the workers that
/// simulated them. A dataset holds one value of each (empty cells aside).
pub const PROVENANCE_COLUMNS: [&str; 3] = [layout::SEED, layout::POPULATION_ID, layout::CODE_VERSION];
/// HR and the four targets, in the layout's order.
pub const MEASURE_COLUMNS: [&str; 5] = [
    layout::HEART_RATE,
    Target::AorticPulseWaveVelocity.column(),
    Target::DiastolicPressure.column(),
    Target::SystolicPressure.column(),
    Target::StrokeVolume.column(),
];

/// Which of the paper's two databases a subject belongs to (`train` or `test` in the dataset,
/// the farm's database and its wire format).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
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

    pub fn parse(text: &str) -> Option<Split> {
        [Split::Train, Split::Test].into_iter().find(|split| split.label() == text)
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
    /// The provenance columns the dataset has (of [`PROVENANCE_COLUMNS`]) and each one's value.
    provenance: BTreeMap<String, String>,
}

/// Why datasets could not be merged into one (chunks of one database).
#[derive(Clone, Debug, PartialEq)]
pub struct MergeError(pub String);

impl std::fmt::Display for MergeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MergeError {}

impl Dataset {
    /// Reads the CSV layout; every problem in the text is reported, each with its line and column.
    pub fn from_csv(text: &str) -> Result<Dataset, DatasetError> {
        crate::dataset_reader::read_dataset(text)
    }

    /// Reads a table of text cells (the export's table in memory: `coordinator analyze --db`)
    /// with the checks of [`Dataset::from_csv`], each problem at the line the row would have.
    pub fn from_cells<R, C>(names: Vec<String>, rows: R) -> Result<Dataset, DatasetError>
    where
        R: IntoIterator<Item = C>,
        C: AsRef<[String]>,
    {
        crate::dataset_reader::read_cells(names, rows)
    }

    /// Builds a dataset from records: the identity columns, HR and targets,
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
        Dataset { subjects, splits, accepted, columns, values, index, provenance: BTreeMap::new() }
    }

    pub(crate) fn with_provenance(mut self, provenance: BTreeMap<String, String>) -> Dataset {
        self.provenance = provenance;
        self
    }

    /// The dataset's provenance: each [`PROVENANCE_COLUMNS`] column it has, with its value.
    pub fn provenance(&self) -> &BTreeMap<String, String> {
        &self.provenance
    }

    /// One dataset of several (the chunks of a database), in the order given; each part is named
    /// (its file) for the errors. Refused, naming the parts: different columns, a provenance
    /// value that differs (another seed, population or code version) or is missing from some, and
    /// a subject in two parts.
    pub fn merge(parts: Vec<(String, Dataset)>) -> Result<Dataset, MergeError> {
        let Some((first_name, first)) = parts.first() else {
            return Err(MergeError("no datasets to merge".into()));
        };
        for (name, part) in &parts[1..] {
            if part.columns != first.columns {
                let only = |a: &Dataset, b: &Dataset| -> Vec<String> {
                    a.columns.iter().filter(|c| !b.columns.contains(c)).cloned().collect()
                };
                let (extra, missing) = (only(part, first), only(first, part));
                let detail = if extra.is_empty() && missing.is_empty() {
                    "the same columns in another order".to_string()
                } else {
                    format!(
                        "columns only in {name}: [{}]; only in {first_name}: [{}]",
                        extra.join(", "),
                        missing.join(", ")
                    )
                };
                return Err(MergeError(format!("{name} and {first_name} have different layouts: {detail}")));
            }
            // The seed first: the likeliest reason, and what the population id also covers.
            for key in PROVENANCE_COLUMNS {
                let (a, b) = (first.provenance.get(key), part.provenance.get(key));
                let (a, b) = (a.filter(|v| !v.is_empty()), b.filter(|v| !v.is_empty()));
                if a != b {
                    let show = |v: Option<&String>| match v {
                        Some(v) if !v.is_empty() => format!("`{v}`"),
                        _ => "none".to_string(),
                    };
                    return Err(MergeError(format!(
                        "{name} and {first_name} are not one database: {key} is {} in {name} and {} in {first_name}",
                        show(b),
                        show(a)
                    )));
                }
            }
        }
        let mut owner: HashMap<&str, &str> = HashMap::new();
        for (name, part) in &parts {
            for subject in &part.subjects {
                if let Some(other) = owner.insert(subject, name) {
                    return Err(MergeError(format!("subject `{subject}` is in both {other} and {name}")));
                }
            }
        }
        let mut merged = Dataset::assemble(
            Vec::new(),
            Vec::new(),
            Vec::new(),
            first.columns.clone(),
            vec![Vec::new(); first.columns.len()],
        );
        merged.provenance = first.provenance.clone();
        for (_, part) in parts {
            merged.subjects.extend(part.subjects);
            merged.splits.extend(part.splits);
            merged.accepted.extend(part.accepted);
            for (column, values) in merged.values.iter_mut().zip(part.values) {
                column.extend(values);
            }
        }
        Ok(merged)
    }

    /// The dataset with its training split cut to the first `n` accepted training subjects, in
    /// row order (the export's subject order: the seed's draws, so a random subsample, and each
    /// smaller cut inside the larger one), for learning curves. The test split and the rejected
    /// training rows are kept as they are (the latter are never fitted). `None` if the dataset
    /// has fewer than `n` accepted training subjects (or `n` is 0).
    pub fn with_training_subjects(&self, n: usize) -> Option<Dataset> {
        let accepted_training = (0..self.rows()).filter(|&r| self.splits[r] == Split::Train && self.accepted[r]);
        if n == 0 || accepted_training.clone().count() < n {
            return None;
        }
        let cut: std::collections::HashSet<usize> = accepted_training.skip(n).collect();
        let keep: Vec<usize> = (0..self.rows()).filter(|r| !cut.contains(r)).collect();
        let mut kept = Dataset::assemble(
            keep.iter().map(|&r| self.subjects[r].clone()).collect(),
            keep.iter().map(|&r| self.splits[r]).collect(),
            keep.iter().map(|&r| self.accepted[r]).collect(),
            self.columns.clone(),
            self.values.iter().map(|column| keep.iter().map(|&r| column[r]).collect()).collect(),
        );
        kept.provenance = self.provenance.clone();
        Some(kept)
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
        let header = IDENTITY_COLUMNS
            .iter()
            .copied()
            .chain(self.columns.iter().map(String::as_str))
            .chain(self.provenance.keys().map(String::as_str));
        let rows = (0..self.rows()).map(|row| {
            [self.subjects[row].clone(), self.splits[row].label().to_string(), self.accepted[row].to_string()]
                .into_iter()
                .chain(self.values.iter().map(move |column| crate::csv_text::number(column[row])))
                .chain(self.provenance.values().cloned())
        });
        crate::csv_text::to_string(header, rows)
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
