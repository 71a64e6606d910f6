//! Lowering CSV text into a [`Dataset`]: the header checked against the layout, then every cell,
//! collecting all problems rather than stopping at the first.

use std::collections::BTreeMap;

use crate::dataset::{Dataset, Split, IDENTITY_COLUMNS, MEASURE_COLUMNS, PROVENANCE_COLUMNS};
use crate::dataset_problems::{DatasetError, DatasetProblem};
use crate::layout;
use ppg_sensors::{timing_columns, PAIRS};

/// A column of the first layout under its current name: `LCA-Fem_ptt_ff_ms` → `LCA_Fem_ptt_ff_ms`.
fn current_name(name: &str) -> String {
    for pair in &PAIRS {
        if let Some(rest) = name.strip_prefix(pair.name) {
            if rest.starts_with("_ptt_") {
                return format!("{}{rest}", pair.column_stem());
            }
        }
    }
    name.to_string()
}

/// A flag column of the export (`simulated`, `rejected_<criterion>`): `true`/`false`, read as 1/0.
fn is_flag_column(name: &str) -> bool {
    name == layout::SIMULATED || name.starts_with(layout::REJECTED_PREFIX)
}

/// A column name that is shaped like a timing (`…_ptt_…_ms`, `…_pat_…_ms`) but is not a layout name.
pub(crate) fn column_name_problem(name: &str) -> Option<DatasetProblem> {
    let timing_like = (name.contains("_ptt_") || name.contains("_pat_")) && name.ends_with("_ms");
    (timing_like && !timing_columns().iter().any(|c| c == name))
        .then(|| DatasetProblem::UnknownTimingColumn { column: name.to_string() })
}

struct ColumnHeader {
    names: Vec<String>,
    subject: usize,
    split: usize,
    accepted: usize,
    numeric: Vec<usize>,
    /// (column name, field) of each provenance column present.
    provenance: Vec<(String, usize)>,
}

fn read_header(names: Vec<String>, problems: &mut Vec<DatasetProblem>) -> Option<ColumnHeader> {
    let names: Vec<String> = names.iter().map(|name| current_name(name)).collect();
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            problems.push(DatasetProblem::DuplicateColumn { column: name.clone() });
        }
        problems.extend(column_name_problem(name));
    }
    let position = |column: &str| names.iter().position(|n| n == column);
    for column in IDENTITY_COLUMNS.iter().chain(MEASURE_COLUMNS.iter()) {
        if position(column).is_none() {
            problems.push(DatasetProblem::MissingColumn { column: column.to_string() });
        }
    }
    let text = |name: &str| IDENTITY_COLUMNS.contains(&name) || PROVENANCE_COLUMNS.contains(&name);
    let numeric = (0..names.len()).filter(|&i| !text(&names[i])).collect();
    let provenance = PROVENANCE_COLUMNS
        .iter()
        .filter_map(|column| position(column).map(|field| (column.to_string(), field)))
        .collect();
    Some(ColumnHeader {
        provenance,
        subject: position(layout::SUBJECT)?,
        split: position(layout::SPLIT)?,
        accepted: position(layout::ACCEPTED)?,
        numeric,
        names,
    })
}

fn parse_number(text: &str, line: usize, column: &str, problems: &mut Vec<DatasetProblem>) -> Option<f64> {
    let text = text.trim();
    if text.is_empty() {
        return None;
    }
    match text.parse::<f64>() {
        Ok(value) if value.is_finite() => Some(value),
        Ok(value) => {
            problems.push(DatasetProblem::NonFinite { line, column: column.to_string(), value });
            None
        }
        Err(_) => {
            problems.push(DatasetProblem::NotANumber { line, column: column.to_string(), value: text.to_string() });
            None
        }
    }
}

fn parse_flag(text: &str, line: usize, column: &str, problems: &mut Vec<DatasetProblem>) -> Option<f64> {
    match text.trim() {
        "true" | "1" => Some(1.0),
        "false" | "0" => Some(0.0),
        "" => None,
        other => {
            problems.push(DatasetProblem::NotANumber { line, column: column.to_string(), value: other.to_string() });
            None
        }
    }
}

fn parse_split(text: &str, line: usize, problems: &mut Vec<DatasetProblem>) -> Split {
    match text.trim() {
        "train" => Split::Train,
        "test" => Split::Test,
        "" => {
            problems.push(DatasetProblem::Empty { line, column: layout::SPLIT.into() });
            Split::Train
        }
        other => {
            problems.push(DatasetProblem::InvalidSplit { line, value: other.to_string() });
            Split::Train
        }
    }
}

fn parse_accepted(text: &str, line: usize, problems: &mut Vec<DatasetProblem>) -> bool {
    match text.trim() {
        "true" | "1" => true,
        "false" | "0" => false,
        "" => {
            problems.push(DatasetProblem::Empty { line, column: layout::ACCEPTED.into() });
            false
        }
        other => {
            problems.push(DatasetProblem::InvalidAccepted { line, value: other.to_string() });
            false
        }
    }
}

/// Reads the layout of [`Dataset::from_csv`].
pub(crate) fn read_dataset(text: &str) -> Result<Dataset, DatasetError> {
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(text.as_bytes());
    let mut records = reader.records();
    let names = match records.next() {
        Some(Ok(record)) => record.iter().map(|s| s.trim().to_string()).collect(),
        Some(Err(error)) => {
            let line = error.position().map_or(1, |p| p.line() as usize);
            return Err(DatasetError { problems: vec![DatasetProblem::Syntax { line, message: error.to_string() }] });
        }
        None => Vec::new(),
    };
    let mut problems = Vec::new();
    let Some(header) = read_header(names, &mut problems) else { return Err(DatasetError { problems }) };
    let mut lowering = Lowering::new(header, problems);
    for record in records {
        match record {
            Ok(record) => {
                let line = record.position().map_or(0, |p| p.line() as usize);
                let cells: Vec<&str> = record.iter().collect();
                lowering.row(line, &cells);
            }
            Err(error) => {
                let line = error.position().map_or(0, |p| p.line() as usize);
                lowering.problems.push(DatasetProblem::Syntax { line, message: error.to_string() });
            }
        }
    }
    lowering.finish()
}

/// Reads the layout from its header and rows of cells (a table in memory, as the export builds
/// it): the checks of [`read_dataset`], each problem at the line the row would have in CSV.
pub(crate) fn read_cells<R, C>(names: Vec<String>, rows: R) -> Result<Dataset, DatasetError>
where
    R: IntoIterator<Item = C>,
    C: AsRef<[String]>,
{
    let mut problems = Vec::new();
    let Some(header) = read_header(names, &mut problems) else { return Err(DatasetError { problems }) };
    let mut lowering = Lowering::new(header, problems);
    for (row, cells) in rows.into_iter().enumerate() {
        let cells: Vec<&str> = cells.as_ref().iter().map(String::as_str).collect();
        lowering.row(row + 2, &cells);
    }
    lowering.finish()
}

/// The dataset being read, row by row, with every problem met so far.
struct Lowering {
    header: ColumnHeader,
    problems: Vec<DatasetProblem>,
    subjects: Vec<String>,
    splits: Vec<Split>,
    accepted: Vec<bool>,
    lines: Vec<usize>,
    values: Vec<Vec<Option<f64>>>,
    /// Each provenance column's distinct non-empty values, in the order met.
    provenance: Vec<Vec<String>>,
}

impl Lowering {
    fn new(header: ColumnHeader, problems: Vec<DatasetProblem>) -> Lowering {
        Lowering {
            values: vec![Vec::new(); header.numeric.len()],
            provenance: vec![Vec::new(); header.provenance.len()],
            header,
            problems,
            subjects: Vec::new(),
            splits: Vec::new(),
            accepted: Vec::new(),
            lines: Vec::new(),
        }
    }

    /// One row of cells, at its line of the file.
    fn row(&mut self, line: usize, record: &[&str]) {
        let (header, problems) = (&self.header, &mut self.problems);
        if record.len() == 1 && record[0].trim().is_empty() {
            return;
        }
        if record.len() != header.names.len() {
            problems.push(DatasetProblem::FieldCount { line, expected: header.names.len(), found: record.len() });
            return;
        }
        let subject = record[header.subject].trim();
        if subject.is_empty() {
            problems.push(DatasetProblem::Empty { line, column: layout::SUBJECT.into() });
        }
        self.subjects.push(subject.to_string());
        self.lines.push(line);
        self.splits.push(parse_split(record[header.split], line, problems));
        self.accepted.push(parse_accepted(record[header.accepted], line, problems));
        for (slot, &field) in header.numeric.iter().enumerate() {
            let name = &header.names[field];
            let value = if is_flag_column(name) {
                parse_flag(record[field], line, name, problems)
            } else {
                parse_number(record[field], line, name, problems)
            };
            self.values[slot].push(value);
        }
        for (seen, (_, field)) in self.provenance.iter_mut().zip(&header.provenance) {
            let value = record[*field].trim();
            if !value.is_empty() && !seen.iter().any(|v| v == value) {
                seen.push(value.to_string());
            }
        }
    }

    fn finish(self) -> Result<Dataset, DatasetError> {
        let Lowering { header, mut problems, subjects, splits, accepted, lines, values, provenance } = self;
        if subjects.is_empty() && problems.is_empty() {
            problems.push(DatasetProblem::NoRows);
        }
        let mut stated = BTreeMap::new();
        for (mut seen, (column, _)) in provenance.into_iter().zip(header.provenance) {
            if seen.len() > 1 {
                seen.truncate(4);
                problems.push(DatasetProblem::MixedProvenance { column, values: seen });
            } else {
                stated.insert(column, seen.pop().unwrap_or_default());
            }
        }
        let columns = header.numeric.iter().map(|&i| header.names[i].clone()).collect();
        let dataset = Dataset::assemble(subjects, splits, accepted, columns, values).with_provenance(stated);
        problems.extend(dataset.duplicate_subject_problems(|row| lines[row]));
        if problems.is_empty() {
            Ok(dataset)
        } else {
            Err(DatasetError { problems })
        }
    }
}
