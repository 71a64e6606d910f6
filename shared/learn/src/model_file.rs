//! The saved predictor: everything exact prediction needs, as serde data (JSON in practice), so a
//! saved model predicts without refitting.

use crate::{FitSummary, GaussianProcess, Hyperparameters, Inputs, LearnError};
use faer::Par;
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
    pub summary: FitSummary,
}

const KERNEL: &str = "ardmatern32";
const BASIS: &str = "linear";

/// Largest |α_stored − α_recomputed| / max|α| a file may show: anything more means the inputs,
/// targets, hyperparameters or β̂ were changed after the fit.
const ALPHA_AGREEMENT: f64 = 1e-6;

impl GaussianProcess {
    /// The model as a file, its inputs named `z1`, `z2`, … and its target `y` until
    /// [`ModelFile::with_names`] names them.
    pub fn to_model_file(&self) -> ModelFile {
        let x = &self.training_inputs;
        ModelFile {
            format: MODEL_FILE_FORMAT.into(),
            input_names: (1..=x.columns()).map(|j| format!("z{j}")).collect(),
            target_name: "y".into(),
            kernel: KERNEL.into(),
            basis: BASIS.into(),
            hyperparameters: self.hyperparameters.clone(),
            noise_lower_bound: self.noise_lower_bound,
            beta: self.beta.clone(),
            training_inputs: (0..x.rows()).map(|i| x.row(i).to_vec()).collect(),
            training_targets: self.training_targets.clone(),
            alpha: self.alpha.clone(),
            negative_log_likelihood: self.negative_log_likelihood,
            summary: self.summary.clone(),
        }
    }

    /// The model a file describes. The Cholesky factor is recomputed from the training rows; the
    /// stored α is used as it is, after checking that it agrees with the recomputed one.
    pub fn from_model_file(file: &ModelFile) -> Result<GaussianProcess, LearnError> {
        file.check_header()?;
        let inputs = Inputs::from_rows(&file.training_inputs)
            .map_err(|e| LearnError::InvalidModelFile { problem: format!("training_inputs: {e}") })?;
        file.check_sizes(&inputs)?;
        let mut model = GaussianProcess::condition(
            inputs,
            file.training_targets.clone(),
            file.hyperparameters.clone(),
            file.noise_lower_bound,
            file.beta.clone(),
            file.negative_log_likelihood,
            file.summary.clone(),
            None,
            Par::Seq,
        )
        .map_err(|e| LearnError::InvalidModelFile { problem: e.to_string() })?;
        let scale = model.alpha.iter().fold(0.0f64, |m, a| m.max(a.abs())).max(f64::MIN_POSITIVE);
        let disagreement = model.alpha.iter().zip(&file.alpha).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
        if disagreement.is_nan() || disagreement > ALPHA_AGREEMENT {
            return Err(LearnError::InvalidModelFile {
                problem: format!("alpha disagrees with the training data by {disagreement:.3e} (relative)"),
            });
        }
        model.alpha = file.alpha.clone();
        Ok(model)
    }
}

impl ModelFile {
    fn check_header(&self) -> Result<(), LearnError> {
        let problem = if self.format != MODEL_FILE_FORMAT {
            format!("format is {:?}, expected {MODEL_FILE_FORMAT:?}", self.format)
        } else if self.kernel != KERNEL {
            format!("kernel is {:?}, only {KERNEL:?} is supported", self.kernel)
        } else if self.basis != BASIS {
            format!("basis is {:?}, only {BASIS:?} is supported", self.basis)
        } else {
            return Ok(());
        };
        Err(LearnError::InvalidModelFile { problem })
    }

    fn check_sizes(&self, inputs: &Inputs) -> Result<(), LearnError> {
        let (n, d) = (inputs.rows(), inputs.columns());
        let h = &self.hyperparameters;
        let sizes = [
            ("input_names", self.input_names.len(), d),
            ("hyperparameters.length_scales", h.length_scales.len(), d),
            ("beta", self.beta.len(), d + 1),
            ("training_targets", self.training_targets.len(), n),
            ("alpha", self.alpha.len(), n),
        ];
        for (what, found, expected) in sizes {
            if found != expected {
                return Err(LearnError::InvalidModelFile {
                    problem: format!("{what}: {found} entries, expected {expected}"),
                });
            }
        }
        let positive = h.length_scales.iter().chain([&h.signal_sd, &h.noise_sd, &self.noise_lower_bound]);
        if positive.into_iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(LearnError::InvalidModelFile {
                problem: "hyperparameters and noise_lower_bound must be finite and positive".into(),
            });
        }
        let finite = self.beta.iter().chain(&self.training_targets).chain(&self.alpha);
        if finite.into_iter().any(|v| !v.is_finite()) {
            return Err(LearnError::InvalidModelFile {
                problem: "beta, training_targets and alpha must be finite".into(),
            });
        }
        Ok(())
    }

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
