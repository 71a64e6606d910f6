//! The fitted Gaussian process: options, hyperparameters, [`fit`] (initial values, active set,
//! optimisation, exact-prediction factor) and prediction.

use crate::likelihood::{
    hyperparameters_from_variables, variables_from_hyperparameters, EvaluationFailure, LikelihoodProblem,
};
use crate::optimiser::{minimise, Objective, Settings};
use crate::random::sample_without_replacement;
use crate::{Inputs, LearnError};
use faer::{Mat, Par};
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
    /// Most quasi-Newton iterations (fminunc's default, 400); 0 keeps `warm_start` (or the initial
    /// values) as the hyperparameters and fits β only.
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
            max_iterations: 400,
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Rows the hyperparameters were estimated on.
    pub active_set_rows: usize,
    pub iterations: usize,
    pub evaluations: usize,
    /// Whether the gradient test was met within `max_iterations` (fitrgp returns its last
    /// point either way; so does [`fit`]).
    pub converged: bool,
    /// ‖∇NLL‖_∞ at the returned point, in the optimisation variables (0, not computed, when
    /// `max_iterations` is 0 and the hyperparameters were given).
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
    pub(crate) hyperparameters: Hyperparameters,
    pub(crate) noise_lower_bound: f64,
    pub(crate) beta: Vec<f64>,
    pub(crate) negative_log_likelihood: f64,
    pub(crate) summary: FitSummary,
    pub(crate) training_inputs: Inputs,
    pub(crate) training_targets: Vec<f64>,
    /// α = V⁻¹(y − Hβ̂) on all training rows.
    pub(crate) alpha: Vec<f64>,
    /// Lower Cholesky factor of V on all training rows (predictive variances).
    pub(crate) factor: Mat<f64>,
    pub(crate) par: Par,
}

/// Fits the Gaussian process to inputs `x` (rows × d) and targets `y` (one per row): fitrgp's
/// initial values from all rows, hyperparameters and β̂ on the active set, then the factor for
/// exact prediction on all rows with those θ̂, σ̂ and β̂ (β is not re-estimated).
pub fn fit(x: &Inputs, y: &[f64], options: &FitOptions) -> Result<GaussianProcess, LearnError> {
    check_fit_arguments(x, y, options)?;
    let initial = InitialValues::of(x, y)?;
    let par = parallelism(options.threads);
    let active_rows = sample_without_replacement(x.rows(), options.active_set_size.min(x.rows()), options.seed);
    let (active_x, active_y) = if active_rows.len() == x.rows() {
        (x.clone(), y.to_vec())
    } else {
        (x.select_rows(&active_rows), active_rows.iter().map(|&i| y[i]).collect())
    };
    let problem = LikelihoodProblem::new(&active_x, &active_y, initial.noise_lower_bound, par);
    let start_hyperparameters = options.warm_start.clone().unwrap_or(initial.hyperparameters);
    let start = variables_from_hyperparameters(
        &clamp_noise(start_hyperparameters, initial.noise_lower_bound),
        initial.noise_lower_bound,
    );
    let estimate = estimate_hyperparameters(&problem, start, options.max_iterations)?;
    let summary = FitSummary { active_set_rows: active_rows.len(), ..estimate.summary };
    let (hyperparameters, on_the_bound) = above_the_bound(
        hyperparameters_from_variables(&estimate.point, initial.noise_lower_bound),
        initial.noise_lower_bound,
    );
    // When the active set is every row (up to 2000 of them), the last evaluation already
    // factored V on all rows at θ̂, bit for bit the matrix conditioning would build again
    // (unless σ was moved off the bound just now).
    let factor = (active_rows.len() == x.rows() && !on_the_bound).then_some(estimate.factor);
    GaussianProcess::condition(
        x.clone(),
        y.to_vec(),
        hyperparameters,
        initial.noise_lower_bound,
        estimate.beta,
        estimate.value,
        summary,
        factor,
        par,
    )
}

fn check_fit_arguments(x: &Inputs, y: &[f64], options: &FitOptions) -> Result<(), LearnError> {
    if y.len() != x.rows() {
        return Err(LearnError::ShapeMismatch {
            what: "fit: targets (one per input row)",
            expected: x.rows(),
            found: y.len(),
        });
    }
    if let Some(row) = y.iter().position(|v| !v.is_finite()) {
        return Err(LearnError::NonFinite { what: "fit: targets", row, column: 0 });
    }
    // β has 1 + d entries; the active set needs more rows than that for a residual to remain.
    let needed = x.columns() + 2;
    if x.rows() < needed {
        return Err(LearnError::TooFewRows { what: "fit: training rows", rows: x.rows(), needed });
    }
    if options.active_set_size < needed {
        return Err(LearnError::InvalidOption {
            what: "fit: active_set_size",
            reason: format!(
                "{} is below the {needed} rows a fit with {} inputs needs",
                options.active_set_size,
                x.columns()
            ),
        });
    }
    if x.rows() > options.exact_prediction_limit {
        return Err(LearnError::TooManyRowsForExactPrediction {
            rows: x.rows(),
            limit: options.exact_prediction_limit,
        });
    }
    if let Some(warm) = &options.warm_start {
        check_warm_start(warm, x.columns())?;
    }
    Ok(())
}

fn check_warm_start(warm: &Hyperparameters, columns: usize) -> Result<(), LearnError> {
    if warm.length_scales.len() != columns {
        return Err(LearnError::ShapeMismatch {
            what: "fit: warm-start length scales",
            expected: columns,
            found: warm.length_scales.len(),
        });
    }
    let all = warm.length_scales.iter().chain([&warm.signal_sd, &warm.noise_sd]);
    if all.into_iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(LearnError::InvalidOption {
            what: "fit: warm start",
            reason: "hyperparameters must be finite and positive".into(),
        });
    }
    Ok(())
}

/// σ = σ_LB + e^γ equals σ_LB in floating point once e^γ is below σ_LB's last bit (a fit that
/// wants no noise at all drives γ there); such a σ has no γ, so no model could be rebuilt from
/// it ([`GaussianProcess::with_hyperparameters`] refuses it). It moves to the smallest σ whose γ
/// is finite, a few units in the last place above the bound; `true` if it moved.
fn above_the_bound(mut h: Hyperparameters, noise_lower_bound: f64) -> (Hyperparameters, bool) {
    if h.noise_sd - noise_lower_bound > 0.0 {
        return (h, false);
    }
    h.noise_sd = noise_lower_bound * (1.0 + 4.0 * f64::EPSILON);
    (h, true)
}

/// A start σ at or below σ_LB has no γ; it moves to just above the bound.
fn clamp_noise(mut h: Hyperparameters, noise_lower_bound: f64) -> Hyperparameters {
    h.noise_sd = h.noise_sd.max(noise_lower_bound * (1.0 + 1e-3));
    h
}

fn parallelism(threads: usize) -> Par {
    if threads <= 1 {
        Par::Seq
    } else {
        Par::rayon(threads)
    }
}

/// fitrgp's initial values and noise bound, from all training rows (standard deviations with
/// the n − 1 denominator, as MATLAB's `std`).
struct InitialValues {
    hyperparameters: Hyperparameters,
    noise_lower_bound: f64,
}

impl InitialValues {
    fn of(x: &Inputs, y: &[f64]) -> Result<InitialValues, LearnError> {
        let mut length_scales = Vec::with_capacity(x.columns());
        for j in 0..x.columns() {
            let sd = sample_standard_deviation(&x.column(j));
            if sd == 0.0 {
                return Err(LearnError::ConstantValues { what: "fit: inputs", column: Some(j) });
            }
            length_scales.push(sd.max(1e-3));
        }
        let target_sd = sample_standard_deviation(y);
        if target_sd == 0.0 {
            return Err(LearnError::ConstantValues { what: "fit: targets", column: None });
        }
        let start_sd = (target_sd / std::f64::consts::SQRT_2).max(1e-3);
        Ok(InitialValues {
            hyperparameters: Hyperparameters { length_scales, signal_sd: start_sd, noise_sd: start_sd },
            noise_lower_bound: (1e-2 * target_sd).max(1e-3),
        })
    }
}

/// The sample standard deviation (n − 1): what fitrgp starts each length scale from.
pub fn sample_standard_deviation(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// The optimiser's view of the likelihood: a failed factorisation has no value (+∞).
struct NegativeLogLikelihood<'p, 'a> {
    problem: &'p LikelihoodProblem<'a>,
}

impl Objective for NegativeLogLikelihood<'_, '_> {
    fn value_and_gradient(&mut self, point: &[f64]) -> Option<(f64, Vec<f64>)> {
        self.problem.evaluate(point, true).ok().map(|e| (e.value, e.gradient))
    }
}

struct Estimate {
    point: Vec<f64>,
    value: f64,
    beta: Vec<f64>,
    /// V's factor on the active set at `point`.
    factor: Mat<f64>,
    summary: FitSummary,
}

fn estimate_hyperparameters(
    problem: &LikelihoodProblem<'_>,
    start: Vec<f64>,
    max_iterations: usize,
) -> Result<Estimate, LearnError> {
    if max_iterations == 0 {
        // No optimisation: the hyperparameters are the start, and one evaluation without a
        // gradient gives the likelihood and β̂ there (a bootstrap rep that keeps its point fit's θ̂).
        let at_start = problem.evaluate(&start, false).map_err(|failure| LearnError::OptimisationFailed {
            reason: format!("no likelihood at the given hyperparameters ({})", describe(failure)),
        })?;
        return Ok(Estimate {
            summary: FitSummary {
                active_set_rows: 0,
                iterations: 0,
                evaluations: 1,
                converged: false,
                gradient_norm: 0.0,
            },
            point: start,
            value: at_start.value,
            beta: at_start.beta,
            factor: at_start.factor,
        });
    }
    let first = problem.evaluate(&start, true).map_err(|failure| LearnError::OptimisationFailed {
        reason: format!("no likelihood at the initial values ({})", describe(failure)),
    })?;
    let settings = Settings { max_iterations, gradient_tolerance: 1e-6, step_tolerance: 1e-6 };
    let minimum = minimise(&mut NegativeLogLikelihood { problem }, start, (first.value, first.gradient), settings);
    // β̂ at the optimum (the optimiser carries only value and gradient).
    let at_minimum = problem.evaluate(&minimum.point, false).map_err(|failure| LearnError::OptimisationFailed {
        reason: format!("no likelihood at the optimum ({})", describe(failure)),
    })?;
    Ok(Estimate {
        summary: FitSummary {
            active_set_rows: 0,
            iterations: minimum.iterations,
            evaluations: minimum.evaluations + 1,
            converged: minimum.converged,
            gradient_norm: minimum.gradient.iter().fold(0.0, |m, g| m.max(g.abs())),
        },
        point: minimum.point,
        value: at_minimum.value,
        beta: at_minimum.beta,
        factor: at_minimum.factor,
    })
}

fn describe(failure: EvaluationFailure) -> String {
    match failure {
        EvaluationFailure::Covariance { pivot } => format!("covariance not positive definite at pivot {pivot}"),
        EvaluationFailure::NormalMatrix { pivot } => format!("GLS matrix HᵀV⁻¹H singular at pivot {pivot}"),
    }
}

impl GaussianProcess {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_noise_sd_on_its_bound_moves_just_above_it_and_a_model_rebuilds_from_it() {
        // The history match's case (2026-12-25): a fit that wanted no noise drove e^γ below the
        // bound's last bit, and σ came back equal to the bound.
        let lower = 0.018535527550151653;
        let on_the_bound =
            Hyperparameters { length_scales: vec![0.5], signal_sd: 1.0, noise_sd: lower + (-45.0f64).exp() };
        assert_eq!(on_the_bound.noise_sd, lower);
        let x = Inputs::new(4, 1, vec![0.0, 0.3, 0.6, 1.0]).unwrap();
        let y = [0.0, 1.0, 0.5, 2.0];
        assert!(GaussianProcess::with_hyperparameters(&x, &y, &on_the_bound, lower).is_err());
        let (moved, was_moved) = above_the_bound(on_the_bound, lower);
        assert!(was_moved);
        assert!(moved.noise_sd > lower && moved.noise_sd < lower * (1.0 + 1e-14));
        let model = GaussianProcess::with_hyperparameters(&x, &y, &moved, lower).unwrap();
        assert!(model.predict(&x).unwrap().iter().all(|p| p.mean.is_finite() && p.sd.is_finite()));
        // σ above the bound is left exactly as it is.
        let above = Hyperparameters { noise_sd: lower * 1.5, ..moved };
        let (kept, was_moved) = above_the_bound(above.clone(), lower);
        assert!(!was_moved);
        assert_eq!(kept, above);
    }
}
