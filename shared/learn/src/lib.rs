//! Gaussian-process regression as MATLAB's `fitrgp` does it by default (the paper's regressor,
//! section 4), Pearson's r, and BCa bootstrap intervals.
//!
//! # Brief overview
//! [`Inputs`] is the validated input matrix. [`fit`] takes it with the targets and [`FitOptions`]
//! and returns a [`GaussianProcess`]: Matérn 3/2 kernel on one ARD Euclidean distance, linear
//! basis h(z) = [1, z] with β profiled out by generalised least squares (maximum likelihood),
//! Gaussian noise σ = σ_LB + e^γ; hyperparameters are estimated on a random active set of
//! min(2000, n) rows, then one Cholesky on all rows serves exact prediction
//! ([`GaussianProcess::predict`], returning [`Prediction`]s). A fitted model becomes a
//! [`ModelFile`] (serde) and back. [`pearson`] is the figure of merit; [`bootstrap`] turns
//! replicates and jackknife values into a BCa [`bootstrap::Interval`].
//!
//! Underneath: `kernel` (covariances and their derivatives), `likelihood` (the profiled negative
//! log-likelihood and its analytic gradient), `optimiser` (BFGS with a Wolfe line search),
//! `random` (portable SplitMix64/xoshiro256** draws); Φ and Φ⁻¹ are the `normal-distribution`
//! crate's, the same Φ⁻¹ the population draws with.
//!
//! Dense linear algebra is faer's, sequential (`Par::Seq`) unless [`FitOptions::threads`] asks
//! otherwise, so that one fit per core never oversubscribes. f64 throughout. No I/O, no clock, no
//! environment, no global random state; bad data is a [`LearnError`], never a panic or a NaN.

pub mod bootstrap;
mod error;
mod gp;
mod inputs;
mod kernel;
mod likelihood;
mod linalg;
mod model_file;
mod optimiser;
mod pearson;
mod prediction;
mod random;

pub use error::LearnError;
pub use gp::{fit, sample_standard_deviation, FitOptions, FitSummary, GaussianProcess, Hyperparameters, Prediction};
pub use inputs::Inputs;
pub use likelihood::{profiled_likelihood, ProfiledLikelihood};
pub use model_file::{ModelFile, MODEL_FILE_FORMAT};
pub use normal_distribution::{cdf as standard_normal_cdf, quantile as standard_normal_quantile};
pub use pearson::pearson;
