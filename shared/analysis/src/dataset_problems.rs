//! What can be wrong with a dataset, each problem naming its line (the header is line 1) and
//! column; a refused dataset lists all of them at once.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum DatasetProblem {
    /// The text is not CSV at this line (unbalanced quotes, invalid UTF-8).
    Syntax {
        line: usize,
        message: String,
    },
    /// The header lacks a column the layout requires.
    MissingColumn {
        column: String,
    },
    DuplicateColumn {
        column: String,
    },
    /// A header name shaped like a timing column that the layout does not define (a typo such as
    /// `LCA_ptt_FF_ms` would otherwise pass as a sampled parameter).
    UnknownTimingColumn {
        column: String,
    },
    /// A row with a different number of fields from the header.
    FieldCount {
        line: usize,
        expected: usize,
        found: usize,
    },
    /// `subject`, `split` or `accepted` is empty.
    Empty {
        line: usize,
        column: String,
    },
    InvalidSplit {
        line: usize,
        value: String,
    },
    InvalidAccepted {
        line: usize,
        value: String,
    },
    NotANumber {
        line: usize,
        column: String,
        value: String,
    },
    NonFinite {
        line: usize,
        column: String,
        value: f64,
    },
    DuplicateSubject {
        line: usize,
        subject: String,
        first: usize,
    },
    /// No subject rows at all.
    NoRows,
    /// A provenance column (`seed`, `population_id`, `code_version`) with more than one value: the
    /// rows are not one study's (the first values found, in row order).
    MixedProvenance {
        column: String,
        values: Vec<String>,
    },
}

impl fmt::Display for DatasetProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DatasetProblem::Syntax { line, message } => write!(f, "line {line}: not valid CSV: {message}"),
            DatasetProblem::MissingColumn { column } => write!(f, "header: required column `{column}` is missing"),
            DatasetProblem::DuplicateColumn { column } => write!(f, "header: column `{column}` appears twice"),
            DatasetProblem::UnknownTimingColumn { column } => write!(
                f,
                "header: `{column}` looks like a timing column but is not one of the layout's \
                 `<site>_<ptt|pat>_<ff|p|d|dat>_ms` or `<pair>_ptt_<ff|p|d|dat>_ms` names"
            ),
            DatasetProblem::FieldCount { line, expected, found } => {
                write!(f, "line {line}: {found} fields, the header has {expected}")
            }
            DatasetProblem::Empty { line, column } => write!(f, "line {line}, column `{column}`: empty"),
            DatasetProblem::InvalidSplit { line, value } => {
                write!(f, "line {line}, column `split`: `{value}` is neither `train` nor `test`")
            }
            DatasetProblem::InvalidAccepted { line, value } => {
                write!(f, "line {line}, column `accepted`: `{value}` is not true/false (or 1/0)")
            }
            DatasetProblem::NotANumber { line, column, value } => {
                write!(f, "line {line}, column `{column}`: `{value}` is not a number")
            }
            DatasetProblem::NonFinite { line, column, value } => {
                write!(f, "line {line}, column `{column}`: {value} is not finite (leave the cell empty if missing)")
            }
            DatasetProblem::DuplicateSubject { line, subject, first } => {
                write!(f, "line {line}, column `subject`: `{subject}` already appears on line {first}")
            }
            DatasetProblem::NoRows => write!(f, "the dataset has a header but no subjects"),
            DatasetProblem::MixedProvenance { column, values } => write!(
                f,
                "column `{column}`: the rows hold several values ({}): one dataset is one study's subjects",
                values.join(", ")
            ),
        }
    }
}

/// A refused dataset: every problem found.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetError {
    pub problems: Vec<DatasetProblem>,
}

impl fmt::Display for DatasetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_problems(f, "the dataset has", &self.problems)
    }
}

/// `<heading> N problem(s):` and each problem on an indented line of its own: how the final
/// stage's refusals list everything they found.
pub(crate) fn write_problems<P: fmt::Display>(
    f: &mut fmt::Formatter<'_>,
    heading: &str,
    problems: &[P],
) -> fmt::Result {
    write!(f, "{heading} {} problem(s):", problems.len())?;
    for problem in problems {
        write!(f, "\n  {problem}")?;
    }
    Ok(())
}

impl std::error::Error for DatasetError {}
