//! The fitted Gaussian process: options, hyperparameters, [`fit`] (initial values, active set,
//! optimisation, exact-prediction factor) and prediction.

use crate::{Inputs, LearnError, ModelFile};
use serde::{Deserialize, Serialize};

/// How [`fit`] runs; the defaults are `fitrgp`'s.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Rows of the random active set the hyperparameters are estimated on (fitrgp: subset of
    /// data above 2000 rows, `ActiveSetSize` 2000).
    pub active_set_size: usize,
    /// Most training rows for exact prediction (fitrgp: `PredictMethod` exact up to 10000).
    pub exact_prediction_limit: usize,
    /// Seed of the active-set draw (portable generator: the same set on every machine).
    pub seed: u64,
    /// Most quasi-Newton iterations.
    pub max_iterations: usize,
    /// Start the optimiser here instead of at fitrgp's initial values (a bootstrap refit can
    /// start from the point estimate's hyperparameters).
    pub warm_start: Option<Hyperparameters>,
    /// Threads for faer inside this one fit; 1 (the default) is sequential.
    pub threads: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            active_set_size: 2000,
            exact_prediction_limit: 10_000,
            seed: 0,
            max_iterations: 1000,
            warm_start: None,
            threads: 1,
        }
    }
}

/// The kernel and noise hyperparameters: ℓ_1..ℓ_d, σ_f and σ (standard deviations, not variances).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    pub length_scales: Vec<f64>,
    pub signal_sd: f64,
    pub noise_sd: f64,
}

/// How the optimisation went.
#[derive(Clone, Debug, PartialEq)]
pub struct FitSummary {
    /// Rows the hyperparameters were estimated on.
    pub active_set_rows: usize,
    pub iterations: usize,
    pub evaluations: usize,
    /// Whether the gradient test was met within `max_iterations` (fitrgp returns its last
    /// point either way; so does [`fit`]).
    pub converged: bool,
    /// ‖∇NLL‖_∞ at the returned point, in the optimisation variables.
    pub gradient_norm: f64,
}

/// A predictive distribution at one input row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    pub mean: f64,
    /// Standard deviation of a new observation (includes the noise σ).
    pub sd: f64,
}

/// A fitted model: θ̂, σ̂, σ_LB, β̂ and what exact prediction on the training rows needs.
#[derive(Clone, Debug)]
pub struct GaussianProcess {
    hyperparameters: Hyperparameters,
    noise_lower_bound: f64,
    beta: Vec<f64>,
    negative_log_likelihood: f64,
    summary: FitSummary,
}

/// Fits the Gaussian process to inputs `x` (rows × d) and targets `y` (one per row).
pub fn fit(x: &Inputs, y: &[f64], options: &FitOptions) -> Result<GaussianProcess, LearnError> {
    let _ = (x, y, options);
    Err(LearnError::NotImplementedYet)
}

impl GaussianProcess {
    /// Mean and standard deviation of a new observation at each row of `x`.
    pub fn predict(&self, x: &Inputs) -> Result<Vec<Prediction>, LearnError> {
        let _ = x;
        Err(LearnError::NotImplementedYet)
    }

    /// The predictive means only (no O(n²) per row variance: what the bootstrap needs).
    pub fn predict_mean(&self, x: &Inputs) -> Result<Vec<f64>, LearnError> {
        let _ = x;
        Err(LearnError::NotImplementedYet)
    }

    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyperparameters
    }

    /// σ_LB, the noise standard deviation's lower bound.
    pub fn noise_lower_bound(&self) -> f64 {
        self.noise_lower_bound
    }

    /// β̂ of the basis [1, z_1, …, z_d].
    pub fn beta(&self) -> &[f64] {
        &self.beta
    }

    /// The negative log-likelihood at the optimum, on the active set.
    pub fn negative_log_likelihood(&self) -> f64 {
        self.negative_log_likelihood
    }

    pub fn summary(&self) -> &FitSummary {
        &self.summary
    }

    /// The model as a file (inputs named `z1`…, the target `y`: see [`ModelFile::with_names`]).
    pub fn to_model_file(&self) -> ModelFile {
        todo_model_file()
    }

    /// The model a file describes; recomputes the prediction factor from the training rows.
    pub fn from_model_file(file: &ModelFile) -> Result<GaussianProcess, LearnError> {
        let _ = file;
        Err(LearnError::NotImplementedYet)
    }
}

fn todo_model_file() -> ModelFile {
    ModelFile {
        format: crate::MODEL_FILE_FORMAT.into(),
        input_names: Vec::new(),
        target_name: String::new(),
        kernel: String::new(),
        basis: String::new(),
        hyperparameters: Hyperparameters { length_scales: Vec::new(), signal_sd: 0.0, noise_sd: 0.0 },
        noise_lower_bound: 0.0,
        beta: Vec::new(),
        training_inputs: Vec::new(),
        training_targets: Vec::new(),
        alpha: Vec::new(),
        negative_log_likelihood: 0.0,
    }
}
