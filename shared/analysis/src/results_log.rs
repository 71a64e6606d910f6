//! The append-only results log: JSON lines, a header naming the dataset and the options that
//! decide the numbers, then one [`ResultRecord`] per finished item. The caller persists the text;
//! on restart it hands it back and the runner skips the items it holds. A log written for another
//! dataset or other options is refused rather than mixed in; a torn last line (a run killed
//! mid-write) is dropped and its item simply runs again. A log of point fits alone (B = 0) may be
//! extended by a run with intervals: the replicate options decide nothing a point fit computes.

use crate::runner::EvaluationOptions;
use crate::work::{ResultRecord, WorkKind};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The format tag of the header line.
pub const RESULTS_LOG_FORMAT: &str = "pulsefarm-analysis-log/1";

/// The first line of a log: what its records are valid for.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogHeader {
    pub format: String,
    pub dataset_fingerprint: String,
    pub study_seed: u64,
    pub bootstrap_reps: usize,
    /// `full` or `partial:<k>` (the correction is applied when intervals are formed, not here).
    pub jackknife: String,
    pub warm_start_replicates: bool,
    /// `refit` (the paper's; logs written before the option read so) or `fixed-hyperparameters`.
    #[serde(default = "refit_label")]
    pub replicate_fits: String,
    pub active_set_size: usize,
    pub max_iterations: usize,
}

fn refit_label() -> String {
    crate::runner::ReplicateFits::Refit.label().to_string()
}

impl LogHeader {
    pub fn new(dataset_fingerprint: &str, options: &EvaluationOptions) -> LogHeader {
        LogHeader {
            format: RESULTS_LOG_FORMAT.to_string(),
            dataset_fingerprint: dataset_fingerprint.to_string(),
            study_seed: options.study_seed,
            bootstrap_reps: options.bootstrap_reps,
            jackknife: options.jackknife.label(),
            warm_start_replicates: options.warm_start_replicates,
            replicate_fits: options.replicate_fits.label().to_string(),
            active_set_size: options.fit.active_set_size,
            max_iterations: options.fit.max_iterations,
        }
    }

    /// The header as one log line, newline included.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a header always serialises") + "\n"
    }
}

/// One record as one log line, newline included.
pub fn record_line(record: &ResultRecord) -> String {
    serde_json::to_string(record).expect("records hold only finite numbers or null") + "\n"
}

/// Why a log cannot be resumed.
#[derive(Clone, Debug, PartialEq)]
pub enum LogError {
    /// Line 1 is not a header of this format.
    NotALog { message: String },
    /// The log was written for another dataset or other options.
    Mismatch { field: &'static str, log: String, now: String },
    /// A line other than the last is not a record.
    BadLine { line: usize, message: String },
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LogError::NotALog { message } => {
                write!(f, "results log: line 1 is not a {RESULTS_LOG_FORMAT} header: {message}")
            }
            LogError::Mismatch { field, log, now } => write!(
                f,
                "results log: written with {field} = {log}, this run has {now}; use another --out or delete the log"
            ),
            LogError::BadLine { line, message } => write!(f, "results log: line {line} is not a record: {message}"),
        }
    }
}

impl std::error::Error for LogError {}

fn compare(field: &'static str, log: impl ToString, now: impl ToString) -> Result<(), LogError> {
    let (log, now) = (log.to_string(), now.to_string());
    if log == now {
        Ok(())
    } else {
        Err(LogError::Mismatch { field, log, now })
    }
}

/// The records of a log written under `expected`; an empty text is an empty log.
pub fn read_log(text: &str, expected: &LogHeader) -> Result<Vec<ResultRecord>, LogError> {
    let mut lines = text.split_inclusive('\n').enumerate();
    let Some((_, first)) = lines.next() else { return Ok(Vec::new()) };
    let header: LogHeader =
        serde_json::from_str(first.trim()).map_err(|e| LogError::NotALog { message: e.to_string() })?;
    compare("format", &header.format, &expected.format)?;
    compare("dataset fingerprint", &header.dataset_fingerprint, &expected.dataset_fingerprint)?;
    compare("study seed", header.study_seed, expected.study_seed)?;
    // A log of point fits alone (B = 0) holds nothing the replicate options decide: a run with
    // intervals extends it, fitting only the reps (points now, intervals later).
    if header.bootstrap_reps > 0 {
        compare("bootstrap reps", header.bootstrap_reps, expected.bootstrap_reps)?;
        compare("jackknife", &header.jackknife, &expected.jackknife)?;
        compare("warm start of replicates", header.warm_start_replicates, expected.warm_start_replicates)?;
        compare("replicate fits", &header.replicate_fits, &expected.replicate_fits)?;
    }
    compare("active set size", header.active_set_size, expected.active_set_size)?;
    compare("max iterations", header.max_iterations, expected.max_iterations)?;
    let mut records = Vec::new();
    for (index, line) in lines {
        let complete = line.ends_with('\n');
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<ResultRecord>(line.trim()) {
            Ok(record) if header.bootstrap_reps == 0 && record.kind != WorkKind::Point => {
                return Err(LogError::BadLine {
                    line: index + 1,
                    message: format!("a {:?} record in a log of point fits alone (bootstrap reps 0)", record.kind),
                })
            }
            Ok(record) => records.push(record),
            Err(_) if !complete => break,
            Err(error) => return Err(LogError::BadLine { line: index + 1, message: error.to_string() }),
        }
    }
    Ok(records)
}
