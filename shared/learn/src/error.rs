//! The one error type of the crate: every refusal is data naming what is wrong and where.

use std::fmt;

/// Why a fit, a prediction, a statistic or an interval could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum LearnError {
    /// A value that must be finite is NaN or infinite (`column` is 0 for a vector).
    NonFinite { what: &'static str, row: usize, column: usize },
    /// Fewer rows (or values) than the computation needs.
    TooFewRows { what: &'static str, rows: usize, needed: usize },
    /// Two sizes that must agree do not.
    ShapeMismatch { what: &'static str, expected: usize, found: usize },
    /// A column of the inputs (or the target, `column: None`) has zero spread, so the linear basis
    /// or the initial values are undefined.
    ConstantValues { what: &'static str, column: Option<usize> },
    /// A covariance matrix (or the GLS normal matrix HᵀV⁻¹H) is not numerically positive definite.
    NotPositiveDefinite { what: &'static str, pivot: usize },
    /// The optimiser found no hyperparameters with a finite likelihood.
    OptimisationFailed { reason: String },
    /// An option or argument is outside its domain.
    InvalidOption { what: &'static str, reason: String },
    /// Exact prediction on more training rows than `FitOptions::exact_prediction_limit`.
    TooManyRowsForExactPrediction { rows: usize, limit: usize },
    /// The bootstrap or jackknife values cannot define a BCa interval.
    DegenerateBootstrap { reason: String },
    /// A model file that does not describe a usable model.
    InvalidModelFile { problem: String },
}

impl fmt::Display for LearnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LearnError::NonFinite { what, row, column } => {
                write!(f, "{what}: non-finite value at row {row}, column {column}")
            }
            LearnError::TooFewRows { what, rows, needed } => {
                write!(f, "{what}: {rows} rows, at least {needed} needed")
            }
            LearnError::ShapeMismatch { what, expected, found } => {
                write!(f, "{what}: expected {expected}, found {found}")
            }
            LearnError::ConstantValues { what, column: Some(column) } => {
                write!(f, "{what}: column {column} is constant (zero standard deviation)")
            }
            LearnError::ConstantValues { what, column: None } => {
                write!(f, "{what}: all values are equal (zero standard deviation)")
            }
            LearnError::NotPositiveDefinite { what, pivot } => {
                write!(f, "{what}: not positive definite (Cholesky failed at pivot {pivot})")
            }
            LearnError::OptimisationFailed { reason } => write!(f, "hyperparameter optimisation failed: {reason}"),
            LearnError::InvalidOption { what, reason } => write!(f, "{what}: {reason}"),
            LearnError::TooManyRowsForExactPrediction { rows, limit } => {
                write!(f, "exact prediction on {rows} training rows exceeds the limit of {limit}")
            }
            LearnError::DegenerateBootstrap { reason } => write!(f, "BCa interval undefined: {reason}"),
            LearnError::InvalidModelFile { problem } => write!(f, "invalid model file: {problem}"),
        }
    }
}

impl std::error::Error for LearnError {}
