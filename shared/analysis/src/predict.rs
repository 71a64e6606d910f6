//! Applying a saved predictor to measured timings: a model file (learn's `ModelFile`, JSON) and
//! a CSV whose header names the model's inputs (other columns are ignored) give one
//! `prediction,sd,outside_training_range` line per row, sd being the predictive standard
//! deviation of a new observation and the last field the inputs (`;`-separated) whose value lies
//! outside the range of the training data the model conditions on — there the prediction is an
//! extrapolation and sd says little of its error. Every problem of the input is reported with its
//! line and column.

use learn::{GaussianProcess, Inputs, ModelFile};
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum PredictProblem {
    /// The model file is not JSON of the model format, or does not describe a usable model.
    Model(String),
    Syntax {
        line: usize,
        message: String,
    },
    /// The input header lacks a column the model needs.
    MissingColumn {
        column: String,
    },
    FieldCount {
        line: usize,
        expected: usize,
        found: usize,
    },
    Empty {
        line: usize,
        column: String,
    },
    NotANumber {
        line: usize,
        column: String,
        value: String,
    },
    NoRows,
    /// The model refused the inputs (should not happen after the checks above).
    Prediction(String),
    /// The prediction of a row is not a finite number (inputs far beyond the training data).
    NotFinite {
        line: usize,
    },
}

impl fmt::Display for PredictProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PredictProblem::Model(message) => write!(f, "model file: {message}"),
            PredictProblem::Syntax { line, message } => write!(f, "line {line}: not valid CSV: {message}"),
            PredictProblem::MissingColumn { column } => write!(f, "header: the model's input `{column}` is missing"),
            PredictProblem::FieldCount { line, expected, found } => {
                write!(f, "line {line}: {found} fields, the header has {expected}")
            }
            PredictProblem::Empty { line, column } => {
                write!(f, "line {line}, column `{column}`: empty (the model needs it)")
            }
            PredictProblem::NotANumber { line, column, value } => {
                write!(f, "line {line}, column `{column}`: `{value}` is not a finite number")
            }
            PredictProblem::NoRows => write!(f, "the input has a header but no rows"),
            PredictProblem::Prediction(message) => write!(f, "prediction: {message}"),
            PredictProblem::NotFinite { line } => write!(
                f,
                "line {line}: the prediction is not a finite number (the inputs lie far outside the training data)"
            ),
        }
    }
}

/// Every problem found.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictError {
    pub problems: Vec<PredictProblem>,
}

impl fmt::Display for PredictError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::dataset_problems::write_problems(f, "cannot predict:", &self.problems)
    }
}

impl std::error::Error for PredictError {}

fn refuse(problem: PredictProblem) -> PredictError {
    PredictError { problems: vec![problem] }
}

/// The model a model file's JSON text describes, with its file.
pub fn load_model(model_json: &str) -> Result<(ModelFile, GaussianProcess), PredictError> {
    let file: ModelFile = serde_json::from_str(model_json).map_err(|e| refuse(PredictProblem::Model(e.to_string())))?;
    let model = GaussianProcess::from_model_file(&file).map_err(|e| refuse(PredictProblem::Model(e.to_string())))?;
    Ok((file, model))
}

/// The inputs of the CSV, in the model's column order, and each row's line.
fn read_inputs(input_names: &[String], csv_text: &str) -> Result<(Inputs, Vec<usize>), PredictError> {
    let mut problems = Vec::new();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(csv_text.as_bytes());
    let mut records = reader.records();
    let header: Vec<String> = match records.next() {
        Some(Ok(record)) => record.iter().map(|s| s.trim().to_string()).collect(),
        Some(Err(e)) => return Err(refuse(PredictProblem::Syntax { line: 1, message: e.to_string() })),
        None => Vec::new(),
    };
    let mut positions = Vec::new();
    for name in input_names {
        match header.iter().position(|h| h == name) {
            Some(position) => positions.push(position),
            None => problems.push(PredictProblem::MissingColumn { column: name.clone() }),
        }
    }
    if !problems.is_empty() {
        return Err(PredictError { problems });
    }
    let mut values = Vec::new();
    let mut rows = 0;
    let mut lines = Vec::new();
    for record in records {
        let record = match record {
            Ok(record) => record,
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line() as usize);
                problems.push(PredictProblem::Syntax { line, message: e.to_string() });
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line() as usize);
        if record.len() != header.len() {
            problems.push(PredictProblem::FieldCount { line, expected: header.len(), found: record.len() });
            continue;
        }
        rows += 1;
        lines.push(line);
        for (&position, name) in positions.iter().zip(input_names) {
            let text = record[position].trim();
            match text.parse::<f64>() {
                _ if text.is_empty() => problems.push(PredictProblem::Empty { line, column: name.clone() }),
                Ok(value) if value.is_finite() => values.push(value),
                _ => problems.push(PredictProblem::NotANumber { line, column: name.clone(), value: text.to_string() }),
            }
        }
    }
    if rows == 0 && problems.is_empty() {
        problems.push(PredictProblem::NoRows);
    }
    if !problems.is_empty() {
        return Err(PredictError { problems });
    }
    let inputs =
        Inputs::new(rows, input_names.len(), values).map_err(|e| refuse(PredictProblem::Prediction(e.to_string())))?;
    Ok((inputs, lines))
}

/// A number in shortest round-trip form, in exponent notation when plain digits would be long.
fn number(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude != 0.0 && !(1e-4..1e15).contains(&magnitude) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// The predictions' table and what a user must know about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Predicted {
    /// `prediction,sd,outside_training_range`, then one line per input row.
    pub csv: String,
    /// One sentence per input with rows outside the training range (empty if none is).
    pub warnings: Vec<String>,
}

/// Predicts every row of `input_csv` with the model of `model_json`; see the module's text.
pub fn predict_csv(model_json: &str, input_csv: &str) -> Result<Predicted, PredictError> {
    let (file, model) = load_model(model_json)?;
    let (inputs, lines) = read_inputs(&file.input_names, input_csv)?;
    let predictions = model.predict(&inputs).map_err(|e| refuse(PredictProblem::Prediction(e.to_string())))?;
    let not_finite: Vec<PredictProblem> = predictions
        .iter()
        .zip(&lines)
        .filter(|(p, _)| !(p.mean.is_finite() && p.sd.is_finite()))
        .map(|(_, &line)| PredictProblem::NotFinite { line })
        .collect();
    if !not_finite.is_empty() {
        return Err(PredictError { problems: not_finite });
    }
    // The training data's range of each input.
    let ranges: Vec<(f64, f64)> = (0..file.input_names.len())
        .map(|column| {
            file.training_inputs
                .iter()
                .map(|row| row[column])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
        })
        .collect();
    let mut outside_by_input = vec![Vec::new(); ranges.len()];
    let mut csv = String::from("prediction,sd,outside_training_range\n");
    for (row, (p, &line)) in predictions.iter().zip(&lines).enumerate() {
        let mut outside = Vec::new();
        for (column, &(lo, hi)) in ranges.iter().enumerate() {
            let value = inputs.row(row)[column];
            if !(lo..=hi).contains(&value) {
                outside.push(file.input_names[column].as_str());
                outside_by_input[column].push(line);
            }
        }
        csv.push_str(&format!("{},{},{}\n", number(p.mean), number(p.sd), outside.join(";")));
    }
    let warnings = outside_by_input
        .iter()
        .enumerate()
        .filter(|(_, lines)| !lines.is_empty())
        .map(|(column, lines)| {
            let (lo, hi) = ranges[column];
            let shown: Vec<String> = lines.iter().take(10).map(|l| l.to_string()).collect();
            let more = if lines.len() > 10 { format!(" and {} more", lines.len() - 10) } else { String::new() };
            format!(
                "{}: {} of {} rows outside the training data's range {} … {} (lines {}{more}): their predictions \
                 are extrapolations",
                file.input_names[column],
                lines.len(),
                predictions.len(),
                number(lo),
                number(hi),
                shown.join(", ")
            )
        })
        .collect();
    Ok(Predicted { csv, warnings })
}
