//! The profiled negative log-likelihood of the active set and its analytic gradient.
//!
//! With V = K + σ²I and β̂ = (HᵀV⁻¹H)⁻¹HᵀV⁻¹y (generalised least squares at every (θ, σ):
//! maximum likelihood, not REML), r = y − Hβ̂:
//!   NLL = ½ rᵀV⁻¹r + Σ log L_ii + (n/2) log 2π.
//! The optimisation variables are φ = (log ℓ_1, …, log ℓ_d, log σ_f, γ) with σ = σ_LB + e^γ.
//! Because β̂ minimises the NLL at each φ, it drops out of the gradient:
//!   ∂NLL/∂φ = ½ tr((V⁻¹ − ααᵀ) ∂V/∂φ), α = V⁻¹r,
//! with ∂V/∂log ℓ_m = 3σ_f² e^{−√3 r}(z_m − z'_m)²/ℓ_m² (zero on the diagonal), ∂V/∂log σ_f = 2K
//! and ∂V/∂γ = 2σe^γ I. V⁻¹ is formed once and each trace is an element-wise sum over the lower
//! triangle, so one evaluation costs O(n³ + d n²).

use crate::kernel::{decay, linear_basis, MaternArd};
use crate::linalg::{cholesky_lower, column, inverse_from_factor, product, solve_lower, solve_lower_transpose};
use crate::{Hyperparameters, Inputs, LearnError};
use faer::{Mat, Par};

/// NLL (and gradient, when asked) at one point.
#[derive(Clone, Debug)]
pub(crate) struct Evaluation {
    pub(crate) value: f64,
    pub(crate) gradient: Vec<f64>,
    pub(crate) beta: Vec<f64>,
    /// The lower Cholesky factor of V at this point, on the problem's rows.
    pub(crate) factor: Mat<f64>,
}

/// Why an evaluation has no value: V or HᵀV⁻¹H not numerically positive definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EvaluationFailure {
    Covariance { pivot: usize },
    NormalMatrix { pivot: usize },
}

/// The active set's data and the noise bound: the function the optimiser minimises.
pub(crate) struct LikelihoodProblem<'a> {
    x: &'a Inputs,
    y: &'a [f64],
    basis: Mat<f64>,
    noise_lower_bound: f64,
    par: Par,
}

/// (ℓ, σ_f, σ) from φ.
pub(crate) fn hyperparameters_from_variables(phi: &[f64], noise_lower_bound: f64) -> Hyperparameters {
    let d = phi.len() - 2;
    Hyperparameters {
        length_scales: phi[..d].iter().map(|v| v.exp()).collect(),
        signal_sd: phi[d].exp(),
        noise_sd: noise_lower_bound + phi[d + 1].exp(),
    }
}

/// φ from (ℓ, σ_f, σ); σ must exceed σ_LB.
pub(crate) fn variables_from_hyperparameters(h: &Hyperparameters, noise_lower_bound: f64) -> Vec<f64> {
    let mut phi: Vec<f64> = h.length_scales.iter().map(|l| l.ln()).collect();
    phi.push(h.signal_sd.ln());
    phi.push((h.noise_sd - noise_lower_bound).ln());
    phi
}

impl<'a> LikelihoodProblem<'a> {
    pub(crate) fn new(x: &'a Inputs, y: &'a [f64], noise_lower_bound: f64, par: Par) -> LikelihoodProblem<'a> {
        LikelihoodProblem { x, y, basis: linear_basis(x), noise_lower_bound, par }
    }

    /// The NLL at φ, and its gradient if `with_gradient`.
    pub(crate) fn evaluate(&self, phi: &[f64], with_gradient: bool) -> Result<Evaluation, EvaluationFailure> {
        let h = hyperparameters_from_variables(phi, self.noise_lower_bound);
        let kernel = MaternArd::new(&h.length_scales, h.signal_sd);
        let covariance = kernel.training_covariance(self.x, h.noise_sd * h.noise_sd);
        let factor = cholesky_lower(covariance, self.par).map_err(|pivot| EvaluationFailure::Covariance { pivot })?;
        let (beta, whitened_residual) = self.generalised_least_squares(&factor)?;
        let n = self.y.len() as f64;
        let quadratic: f64 = (0..whitened_residual.nrows()).map(|i| whitened_residual[(i, 0)].powi(2)).sum();
        let log_determinant_half: f64 = (0..factor.nrows()).map(|i| factor[(i, i)].ln()).sum();
        let value = 0.5 * quadratic + log_determinant_half + 0.5 * n * (2.0 * std::f64::consts::PI).ln();
        let gradient = if with_gradient {
            let mut alpha = whitened_residual;
            solve_lower_transpose(&factor, &mut alpha, self.par);
            self.gradient(&kernel, &h, phi, &factor, &alpha)
        } else {
            Vec::new()
        };
        Ok(Evaluation { value, gradient, beta, factor })
    }

    /// β̂ from the whitened system L⁻¹H β ≈ L⁻¹y, and the whitened residual L⁻¹(y − Hβ̂).
    fn generalised_least_squares(&self, factor: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), EvaluationFailure> {
        let mut whitened_basis = self.basis.clone();
        solve_lower(factor, &mut whitened_basis, self.par);
        let mut whitened_y = column(self.y);
        solve_lower(factor, &mut whitened_y, self.par);
        let normal_matrix = product(&whitened_basis, true, &whitened_basis, self.par);
        let mut right_side = product(&whitened_basis, true, &whitened_y, self.par);
        let normal_factor =
            cholesky_lower(normal_matrix, Par::Seq).map_err(|pivot| EvaluationFailure::NormalMatrix { pivot })?;
        solve_lower(&normal_factor, &mut right_side, Par::Seq);
        solve_lower_transpose(&normal_factor, &mut right_side, Par::Seq);
        let beta: Vec<f64> = (0..right_side.nrows()).map(|i| right_side[(i, 0)]).collect();
        let fitted = product(&whitened_basis, false, &right_side, self.par);
        let residual = Mat::from_fn(whitened_y.nrows(), 1, |i, _| whitened_y[(i, 0)] - fitted[(i, 0)]);
        Ok((beta, residual))
    }

    /// ½ tr((V⁻¹ − ααᵀ) ∂V/∂φ_j) for every j, summed over the lower triangle.
    fn gradient(
        &self,
        kernel: &MaternArd,
        h: &Hyperparameters,
        phi: &[f64],
        factor: &Mat<f64>,
        alpha: &Mat<f64>,
    ) -> Vec<f64> {
        let inverse = inverse_from_factor(factor, self.par);
        let (n, d) = (self.x.rows(), self.x.columns());
        let values = self.x.values();
        let signal_variance = kernel.signal_variance();
        // Off-diagonal sums: Σ_{i>j} W_ij ∂V_ij for the length scales, Σ_{i>j} W_ij K_ij for σ_f.
        let mut length_sums = vec![0.0; d];
        let mut signal_sum = 0.0;
        let mut difference = vec![0.0; d];
        for j in 0..n {
            let zj = &values[j * d..(j + 1) * d];
            for i in j + 1..n {
                let zi = &values[i * d..(i + 1) * d];
                let w = inverse[(i, j)] - alpha[(i, 0)] * alpha[(j, 0)];
                for (m, scaled) in difference.iter_mut().enumerate() {
                    *scaled = kernel.scaled_difference(zi, zj, m);
                }
                let r = difference.iter().map(|v| v * v).sum::<f64>().sqrt();
                let decay = decay(r);
                if decay == 0.0 {
                    // Both derivatives vanish with e^{−√3 r} (and would read ∞ · 0 at r = ∞).
                    continue;
                }
                let weight = w * 3.0 * signal_variance * decay;
                for m in 0..d {
                    length_sums[m] += weight * difference[m] * difference[m];
                }
                signal_sum += w * kernel.covariance_with_decay(r, decay);
            }
        }
        let trace_w: f64 = (0..n).map(|i| inverse[(i, i)] - alpha[(i, 0)] * alpha[(i, 0)]).sum();
        // Each off-diagonal pair appears twice in the full trace; ½ · 2 = 1.
        let mut gradient = length_sums;
        gradient.push(2.0 * signal_sum + trace_w * signal_variance);
        gradient.push((h.noise_sd) * phi[d + 1].exp() * trace_w);
        gradient
    }
}

/// The profiled likelihood at one point, in the optimisation variables φ.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfiledLikelihood {
    pub negative_log_likelihood: f64,
    /// ∂NLL/∂φ, φ = (log ℓ_1, …, log ℓ_d, log σ_f, γ), σ = σ_LB + e^γ.
    pub gradient: Vec<f64>,
    /// β̂ by GLS at these hyperparameters.
    pub beta: Vec<f64>,
}

/// The NLL that [`crate::fit`] minimises, at given hyperparameters on all rows of `x` (for
/// checking against an independent implementation, or profiling the likelihood by hand).
pub fn profiled_likelihood(
    x: &Inputs,
    y: &[f64],
    hyperparameters: &Hyperparameters,
    noise_lower_bound: f64,
) -> Result<ProfiledLikelihood, LearnError> {
    let phi = checked_variables(x, y, hyperparameters, noise_lower_bound)?;
    let problem = LikelihoodProblem::new(x, y, noise_lower_bound, Par::Seq);
    let evaluation = problem.evaluate(&phi, true).map_err(not_positive_definite)?;
    Ok(ProfiledLikelihood {
        negative_log_likelihood: evaluation.value,
        gradient: evaluation.gradient,
        beta: evaluation.beta,
    })
}

/// φ for hyperparameters that fit `x` and `y`, with σ > σ_LB > 0.
pub(crate) fn checked_variables(
    x: &Inputs,
    y: &[f64],
    h: &Hyperparameters,
    noise_lower_bound: f64,
) -> Result<Vec<f64>, LearnError> {
    if y.len() != x.rows() {
        return Err(LearnError::ShapeMismatch {
            what: "targets (one per input row)",
            expected: x.rows(),
            found: y.len(),
        });
    }
    if let Some(row) = y.iter().position(|v| !v.is_finite()) {
        return Err(LearnError::NonFinite { what: "targets", row, column: 0 });
    }
    if h.length_scales.len() != x.columns() {
        return Err(LearnError::ShapeMismatch {
            what: "length scales",
            expected: x.columns(),
            found: h.length_scales.len(),
        });
    }
    let positive = h.length_scales.iter().chain([&h.signal_sd, &noise_lower_bound]);
    if positive.into_iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(LearnError::InvalidOption {
            what: "hyperparameters",
            reason: "length scales, signal sd and the noise lower bound must be finite and positive".into(),
        });
    }
    if !(h.noise_sd.is_finite() && h.noise_sd > noise_lower_bound) {
        return Err(LearnError::InvalidOption {
            what: "hyperparameters: noise sd",
            reason: format!("{} must exceed the lower bound {noise_lower_bound}", h.noise_sd),
        });
    }
    Ok(variables_from_hyperparameters(h, noise_lower_bound))
}

pub(crate) fn not_positive_definite(failure: EvaluationFailure) -> LearnError {
    match failure {
        EvaluationFailure::Covariance { pivot } => LearnError::NotPositiveDefinite { what: "covariance V", pivot },
        EvaluationFailure::NormalMatrix { pivot } => {
            LearnError::NotPositiveDefinite { what: "GLS normal matrix HᵀV⁻¹H", pivot }
        }
    }
}
