//! Conditioning a fitted Gaussian process on all training rows (one Cholesky of V, α) and exact
//! prediction: means h(z)ᵀβ̂ + k(z, Z)α and the standard deviation of a new observation.

use crate::gp::{FitSummary, GaussianProcess, Hyperparameters, Prediction};
use crate::kernel::{linear_basis, MaternArd};
use crate::likelihood::{checked_variables, not_positive_definite, LikelihoodProblem};
use crate::linalg::{cholesky_lower, column, product, solve_lower, solve_lower_transpose};
use crate::{Inputs, LearnError};
use faer::{Mat, Par};

impl GaussianProcess {
    /// The model conditioned on all training rows: one Cholesky of V and α = V⁻¹(y − Hβ̂).
    /// `factor` is V's lower factor on exactly these rows at exactly these hyperparameters when
    /// the caller already has it (the likelihood's last evaluation, when the active set is every
    /// row); otherwise it is computed here.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn condition(
        training_inputs: Inputs,
        training_targets: Vec<f64>,
        hyperparameters: Hyperparameters,
        noise_lower_bound: f64,
        beta: Vec<f64>,
        negative_log_likelihood: f64,
        summary: FitSummary,
        factor: Option<Mat<f64>>,
        par: Par,
    ) -> Result<GaussianProcess, LearnError> {
        let factor = match factor {
            Some(factor) => factor,
            None => {
                let kernel = MaternArd::new(&hyperparameters.length_scales, hyperparameters.signal_sd);
                let covariance = kernel.training_covariance(&training_inputs, hyperparameters.noise_sd.powi(2));
                cholesky_lower(covariance, par).map_err(|pivot| LearnError::NotPositiveDefinite {
                    what: "training covariance (all rows)",
                    pivot,
                })?
            }
        };
        let mean = product(&linear_basis(&training_inputs), false, &column(&beta), par);
        let mut alpha = Mat::from_fn(training_targets.len(), 1, |i, _| training_targets[i] - mean[(i, 0)]);
        solve_lower(&factor, &mut alpha, par);
        solve_lower_transpose(&factor, &mut alpha, par);
        let alpha: Vec<f64> = (0..alpha.nrows()).map(|i| alpha[(i, 0)]).collect();
        // A degenerate design (e.g. a bootstrap resample with fewer distinct rows than basis
        // columns) can leave β̂ or α non-finite; that is an error here, never a NaN prediction.
        if let Some(row) = beta.iter().position(|b| !b.is_finite()) {
            return Err(LearnError::NonFinite { what: "fit: GLS coefficient beta", row, column: 0 });
        }
        if let Some(row) = alpha.iter().position(|a| !a.is_finite()) {
            return Err(LearnError::NonFinite { what: "fit: weights alpha = V^-1 (y - H beta)", row, column: 0 });
        }
        Ok(GaussianProcess {
            hyperparameters,
            noise_lower_bound,
            beta,
            negative_log_likelihood,
            summary,
            training_inputs,
            training_targets,
            alpha,
            factor,
            par,
        })
    }

    /// The model at given hyperparameters, conditioned on all rows of `x` with β̂ by GLS on them
    /// (no optimisation): for checking against hand calculations and other implementations.
    pub fn with_hyperparameters(
        x: &Inputs,
        y: &[f64],
        hyperparameters: &Hyperparameters,
        noise_lower_bound: f64,
    ) -> Result<GaussianProcess, LearnError> {
        let phi = checked_variables(x, y, hyperparameters, noise_lower_bound)?;
        let problem = LikelihoodProblem::new(x, y, noise_lower_bound, Par::Seq);
        let evaluation = problem.evaluate(&phi, true).map_err(not_positive_definite)?;
        let gradient_norm = evaluation.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let summary =
            FitSummary { active_set_rows: x.rows(), iterations: 0, evaluations: 1, converged: false, gradient_norm };
        let h = hyperparameters.clone();
        GaussianProcess::condition(
            x.clone(),
            y.to_vec(),
            h,
            noise_lower_bound,
            evaluation.beta,
            evaluation.value,
            summary,
            // Not the evaluation's factor: that one is at exp(ln ℓ), which may differ from the
            // given ℓ in the last bit.
            None,
            Par::Seq,
        )
    }

    /// Mean and standard deviation of a new observation at each row of `x`:
    /// mean = h(z)ᵀβ̂ + k(z, Z)α, var = σ_f² − ‖L⁻¹k(Z, z)‖² + σ².
    pub fn predict(&self, x: &Inputs) -> Result<Vec<Prediction>, LearnError> {
        self.check_prediction_inputs(x)?;
        let kernel = self.kernel();
        let noise_variance = self.hyperparameters.noise_sd.powi(2);
        let mut predictions = Vec::with_capacity(x.rows());
        // Blocks of rows bound the n × block workspace of the variance solve.
        for block_start in (0..x.rows()).step_by(PREDICTION_BLOCK_ROWS) {
            let rows: Vec<usize> = (block_start..(block_start + PREDICTION_BLOCK_ROWS).min(x.rows())).collect();
            let block = x.select_rows(&rows);
            let cross = kernel.cross_covariance(&block, &self.training_inputs);
            let means = self.means_from_cross_covariance(&block, &cross);
            let mut whitened = cross.transpose().to_owned();
            solve_lower(&self.factor, &mut whitened, self.par);
            for (k, mean) in means.into_iter().enumerate() {
                let explained: f64 = (0..whitened.nrows()).map(|i| whitened[(i, k)].powi(2)).sum();
                let latent_variance = (kernel.signal_variance() - explained).max(0.0);
                predictions.push(Prediction { mean, sd: (latent_variance + noise_variance).sqrt() });
            }
        }
        if let Some(row) = predictions.iter().position(|p| !(p.mean.is_finite() && p.sd.is_finite())) {
            return Err(LearnError::NonFinite { what: "predict: mean or sd", row, column: 0 });
        }
        Ok(predictions)
    }

    /// The predictive means only, without the O(n²)-per-row variances (what the bootstrap needs).
    pub fn predict_mean(&self, x: &Inputs) -> Result<Vec<f64>, LearnError> {
        self.check_prediction_inputs(x)?;
        let kernel = self.kernel();
        let mut means = Vec::with_capacity(x.rows());
        for block_start in (0..x.rows()).step_by(PREDICTION_BLOCK_ROWS) {
            let rows: Vec<usize> = (block_start..(block_start + PREDICTION_BLOCK_ROWS).min(x.rows())).collect();
            let block = x.select_rows(&rows);
            let cross = kernel.cross_covariance(&block, &self.training_inputs);
            means.extend(self.means_from_cross_covariance(&block, &cross));
        }
        if let Some(row) = means.iter().position(|m| !m.is_finite()) {
            return Err(LearnError::NonFinite { what: "predict: mean", row, column: 0 });
        }
        Ok(means)
    }

    fn check_prediction_inputs(&self, x: &Inputs) -> Result<(), LearnError> {
        let expected = self.training_inputs.columns();
        if x.columns() != expected {
            return Err(LearnError::ShapeMismatch { what: "predict: input columns", expected, found: x.columns() });
        }
        Ok(())
    }

    fn kernel(&self) -> MaternArd {
        MaternArd::new(&self.hyperparameters.length_scales, self.hyperparameters.signal_sd)
    }

    fn means_from_cross_covariance(&self, block: &Inputs, cross: &Mat<f64>) -> Vec<f64> {
        let trend = product(&linear_basis(block), false, &column(&self.beta), self.par);
        let correction = product(cross, false, &column(&self.alpha), self.par);
        (0..block.rows()).map(|i| trend[(i, 0)] + correction[(i, 0)]).collect()
    }
}

/// Rows predicted together (a 5222 × 256 workspace is 11 MB).
const PREDICTION_BLOCK_ROWS: usize = 256;
