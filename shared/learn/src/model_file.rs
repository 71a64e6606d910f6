//! The saved predictor: everything exact prediction needs, as serde data (JSON in practice), so a
//! saved model predicts without refitting.

use crate::{Hyperparameters, LearnError};
use serde::{Deserialize, Serialize};

/// The format tag of [`ModelFile::format`].
pub const MODEL_FILE_FORMAT: &str = "pulsefarm-gp/1";

/// A fitted Gaussian process as data. Loading recomputes the Cholesky factor of the training
/// covariance from `training_inputs` and the hyperparameters (an n×n factor would be hundreds of
/// megabytes of JSON) and checks that α = V⁻¹(y − Hβ̂) agrees with the stored `alpha`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// Always [`MODEL_FILE_FORMAT`].
    pub format: String,
    /// One name per input column, in column order.
    pub input_names: Vec<String>,
    pub target_name: String,
    /// "ardmatern32": k = σ_f²(1 + √3 r) e^{−√3 r}, r² = Σ_m (z_m − z'_m)²/ℓ_m².
    pub kernel: String,
    /// "linear": h(z) = [1, z_1, …, z_d].
    pub basis: String,
    pub hyperparameters: Hyperparameters,
    pub noise_lower_bound: f64,
    /// β̂, one per basis function.
    pub beta: Vec<f64>,
    /// The training rows prediction conditions on (all of them, not only the active set).
    pub training_inputs: Vec<Vec<f64>>,
    pub training_targets: Vec<f64>,
    /// α = V⁻¹(y − Hβ̂) on the training rows.
    pub alpha: Vec<f64>,
    /// At the optimum, on the active set.
    pub negative_log_likelihood: f64,
}

impl ModelFile {
    /// The same file with these input and target names; one name per input column.
    pub fn with_names(mut self, input_names: Vec<String>, target_name: String) -> Result<ModelFile, LearnError> {
        let columns = self.hyperparameters.length_scales.len();
        if input_names.len() != columns {
            return Err(LearnError::ShapeMismatch {
                what: "model file: input names",
                expected: columns,
                found: input_names.len(),
            });
        }
        self.input_names = input_names;
        self.target_name = target_name;
        Ok(self)
    }
}
