//! Applying a saved predictor to measured timings: a model file (learn's `ModelFile`, JSON) and
//! a CSV whose header names the model's inputs (other columns are ignored) give one
//! `prediction,sd` line per row, sd being the predictive standard deviation of a new observation.
//! Every problem of the input is reported with its line and column.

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
        write!(f, "cannot predict: {} problem(s):", self.problems.len())?;
        for problem in &self.problems {
            write!(f, "\n  {problem}")?;
        }
        Ok(())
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

/// The inputs of the CSV, in the model's column order.
fn read_inputs(input_names: &[String], csv_text: &str) -> Result<Inputs, PredictError> {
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
    Inputs::new(rows, input_names.len(), values).map_err(|e| refuse(PredictProblem::Prediction(e.to_string())))
}

/// `prediction,sd` then one line per input row, numbers in shortest round-trip form.
pub fn predict_csv(model_json: &str, input_csv: &str) -> Result<String, PredictError> {
    let (file, model) = load_model(model_json)?;
    let inputs = read_inputs(&file.input_names, input_csv)?;
    let predictions = model.predict(&inputs).map_err(|e| refuse(PredictProblem::Prediction(e.to_string())))?;
    let mut out = String::from("prediction,sd\n");
    for p in predictions {
        out.push_str(&format!("{},{}\n", p.mean, p.sd));
    }
    Ok(out)
}
