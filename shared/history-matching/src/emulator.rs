//! One Gaussian-process emulator per output over the unit cube, and its leave-one-out check.
//!
//! The GP is `learn`'s (the paper's regressor: Matérn 3/2 on one ARD distance, a linear basis with
//! β by generalised least squares, hyperparameters by maximum likelihood). Its predictive
//! standard deviation includes the fitted noise σ: every design point runs the same subjects, so
//! an output is a deterministic but step-like function of the knobs (a subject crossing a
//! filter's threshold moves a count by one), and the noise term is where that roughness goes.

use learn::{FitOptions, GaussianProcess, Inputs, LearnError};

/// Why an emulator cannot be built or used.
#[derive(Clone, Debug, PartialEq)]
pub enum EmulatorError {
    /// Fewer design points than a fit of `dimensions` knobs with a linear basis can take.
    TooFewPoints { output: String, points: usize, needed: usize },
    /// The GP itself refused (non-finite values, a singular covariance, …).
    Learn { output: String, error: LearnError },
}

impl std::fmt::Display for EmulatorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EmulatorError::TooFewPoints { output, points, needed } => {
                write!(f, "the emulator of {output} needs at least {needed} design points, got {points}")
            }
            EmulatorError::Learn { output, error } => write!(f, "the emulator of {output}: {error}"),
        }
    }
}

impl std::error::Error for EmulatorError {}

/// A fitted emulator of one output.
#[derive(Clone, Debug)]
pub struct Emulator {
    pub output: String,
    model: Model,
}

#[derive(Clone, Debug)]
enum Model {
    Process(GaussianProcess),
    /// Every design point gave the same value (no subject of any point crossed a rare filter, say):
    /// that value everywhere, with no emulator variance of its own (the target's binomial and
    /// discrepancy variances remain).
    Constant(f64),
}

/// One design point predicted by the emulator fitted to all the others (the same
/// hyperparameters, β re-estimated): the check of Bastos & O'Hagan (2009).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeaveOneOut {
    pub observed: f64,
    pub mean: f64,
    pub sd: f64,
}

impl LeaveOneOut {
    /// (observed − predicted) / sd: about 𝒩(0, 1) for a valid emulator, so about 95 % within ±2
    /// (0 for a constant emulator that predicts its point exactly).
    pub fn standardised_error(&self) -> f64 {
        if self.observed == self.mean {
            0.0
        } else {
            (self.observed - self.mean) / self.sd
        }
    }
}

fn inputs(points: &[Vec<f64>], output: &str) -> Result<Inputs, EmulatorError> {
    Inputs::from_rows(points).map_err(|error| EmulatorError::Learn { output: output.to_string(), error })
}

/// The emulator of `output` from its values `y` at the design's unit-cube `points`.
pub fn fit_emulator(output: &str, points: &[Vec<f64>], y: &[f64]) -> Result<Emulator, EmulatorError> {
    let dimensions = points.first().map_or(0, Vec::len);
    // A linear basis has d + 1 coefficients; the kernel wants a few points more.
    let needed = dimensions + 3;
    if points.len() < needed {
        return Err(EmulatorError::TooFewPoints { output: output.to_string(), points: points.len(), needed });
    }
    let x = inputs(points, output)?;
    if let Some(&first) = y.first().filter(|first| first.is_finite() && y.iter().all(|v| v == *first)) {
        return Ok(Emulator { output: output.to_string(), model: Model::Constant(first) });
    }
    let gp = learn::fit(&x, y, &FitOptions::default())
        .map_err(|error| EmulatorError::Learn { output: output.to_string(), error })?;
    Ok(Emulator { output: output.to_string(), model: Model::Process(gp) })
}

impl Emulator {
    /// Mean and standard deviation at each point of the unit cube.
    pub fn predict(&self, points: &[Vec<f64>]) -> Result<Vec<(f64, f64)>, EmulatorError> {
        let x = inputs(points, &self.output)?;
        match &self.model {
            Model::Constant(value) => Ok(vec![(*value, 0.0); x.rows()]),
            Model::Process(gp) => {
                let predictions =
                    gp.predict(&x).map_err(|error| EmulatorError::Learn { output: self.output.clone(), error })?;
                Ok(predictions.into_iter().map(|p| (p.mean, p.sd)).collect())
            }
        }
    }

    /// The fitted length scales, one per knob (in unit-cube coordinates: a length scale well
    /// above 1 says the output hardly depends on that knob); none for a constant emulator.
    pub fn length_scales(&self) -> &[f64] {
        match &self.model {
            Model::Constant(_) => &[],
            Model::Process(gp) => &gp.hyperparameters().length_scales,
        }
    }

    /// Whether every design point gave the same value.
    pub fn is_constant(&self) -> bool {
        matches!(self.model, Model::Constant(_))
    }
}

/// Every design point predicted without it, by the emulator's hyperparameters conditioned on the
/// other points.
pub fn leave_one_out(emulator: &Emulator, points: &[Vec<f64>], y: &[f64]) -> Result<Vec<LeaveOneOut>, EmulatorError> {
    let output = &emulator.output;
    let gp = match &emulator.model {
        Model::Constant(value) => {
            return Ok(y.iter().map(|&observed| LeaveOneOut { observed, mean: *value, sd: 0.0 }).collect())
        }
        Model::Process(gp) => gp,
    };
    let learn_error = |error| EmulatorError::Learn { output: output.clone(), error };
    let mut checks = Vec::with_capacity(points.len());
    for left_out in 0..points.len() {
        let rest: Vec<Vec<f64>> =
            points.iter().enumerate().filter(|(i, _)| *i != left_out).map(|(_, p)| p.clone()).collect();
        let rest_y: Vec<f64> = y.iter().enumerate().filter(|(i, _)| *i != left_out).map(|(_, v)| *v).collect();
        let gp = GaussianProcess::with_hyperparameters(
            &inputs(&rest, output)?,
            &rest_y,
            gp.hyperparameters(),
            gp.noise_lower_bound(),
        )
        .map_err(learn_error)?;
        let prediction = gp.predict(&inputs(&points[left_out..=left_out], output)?).map_err(learn_error)?[0];
        checks.push(LeaveOneOut { observed: y[left_out], mean: prediction.mean, sd: prediction.sd });
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maximin_latin_hypercube;

    fn smooth(p: &[f64]) -> f64 {
        40.0 + 10.0 * p[0] - 6.0 * (3.0 * p[1]).sin() + 2.0 * p[2] * p[0]
    }

    #[test]
    fn an_emulator_of_a_smooth_output_predicts_it_and_passes_its_own_check() {
        let points = maximin_latin_hypercube(30, 3, 7, 50);
        let y: Vec<f64> = points.iter().map(|p| smooth(p)).collect();
        let emulator = fit_emulator("smooth", &points, &y).unwrap();
        let test = maximin_latin_hypercube(20, 3, 8, 1);
        for (p, (mean, sd)) in test.iter().zip(emulator.predict(&test).unwrap()) {
            assert!((mean - smooth(p)).abs() < 1.0 && sd < 1.5, "{p:?}: {mean} ± {sd} against {}", smooth(p));
        }
        let checks = leave_one_out(&emulator, &points, &y).unwrap();
        assert_eq!(checks.len(), 30);
        let within = checks.iter().filter(|c| c.standardised_error().abs() <= 3.0).count();
        assert!(within >= 27, "{within} of 30 within ±3");
        assert!(checks.iter().all(|c| (c.mean - c.observed).abs() < 2.0));
    }

    #[test]
    fn too_few_points_and_bad_values_are_errors_that_name_the_output() {
        let points = maximin_latin_hypercube(4, 3, 7, 5);
        let error = fit_emulator("accepted", &points, &[1.0; 4]).unwrap_err();
        assert_eq!(error.to_string(), "the emulator of accepted needs at least 6 design points, got 4");
        let points = maximin_latin_hypercube(10, 3, 7, 5);
        let mut y = vec![1.0; 10];
        y[3] = f64::NAN;
        assert!(fit_emulator("sv_ml", &points, &y).unwrap_err().to_string().starts_with("the emulator of sv_ml:"));
    }

    #[test]
    fn an_output_that_never_moves_is_emulated_as_its_constant() {
        let points = maximin_latin_hypercube(8, 2, 7, 5);
        let emulator = fit_emulator("sbp", &points, &[0.0; 8]).unwrap();
        assert!(emulator.is_constant() && emulator.length_scales().is_empty());
        assert_eq!(emulator.predict(&points[..2]).unwrap(), vec![(0.0, 0.0); 2]);
        let checks = leave_one_out(&emulator, &points, &[0.0; 8]).unwrap();
        assert!(checks.iter().all(|c| c.standardised_error() == 0.0));
    }
}
