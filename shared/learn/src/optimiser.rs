//! BFGS (Nocedal & Wright 2006, algorithm 6.1) with a line search satisfying the strong Wolfe
//! conditions (their algorithms 3.5 and 3.6: bracketing, then zoom by safeguarded cubic
//! interpolation). A point where the objective cannot be evaluated (a failed Cholesky) counts as
//! +∞, so the line search backs away from it; the optimiser never stops on one.

/// The objective: value and gradient at a point, or None where it has no value.
pub(crate) trait Objective {
    fn value_and_gradient(&mut self, point: &[f64]) -> Option<(f64, Vec<f64>)>;
}

/// Stopping rules, fminunc-like: ‖∇f‖_∞ ≤ gradient_tolerance · max(1, |f|), or a step with
/// ‖Δx‖_∞ ≤ step_tolerance · (1 + ‖x‖_∞), or `max_iterations`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    pub(crate) max_iterations: usize,
    pub(crate) gradient_tolerance: f64,
    pub(crate) step_tolerance: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Minimum {
    pub(crate) point: Vec<f64>,
    pub(crate) value: f64,
    pub(crate) gradient: Vec<f64>,
    pub(crate) iterations: usize,
    pub(crate) evaluations: usize,
    pub(crate) converged: bool,
}

const SUFFICIENT_DECREASE: f64 = 1e-4;
const CURVATURE: f64 = 0.9;

/// One trial point of the line search along x + t·p.
#[derive(Clone, Debug)]
struct Trial {
    step: f64,
    value: f64,
    slope: f64,
    gradient: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn infinity_norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn along(x: &[f64], direction: &[f64], step: f64) -> Vec<f64> {
    x.iter().zip(direction).map(|(xi, pi)| xi + step * pi).collect()
}

struct LineSearch<'a, O: Objective> {
    objective: &'a mut O,
    x: &'a [f64],
    direction: &'a [f64],
    value_at_zero: f64,
    slope_at_zero: f64,
    evaluations: usize,
}

impl<O: Objective> LineSearch<'_, O> {
    fn trial(&mut self, step: f64) -> Option<Trial> {
        self.evaluations += 1;
        let (value, gradient) = self.objective.value_and_gradient(&along(self.x, self.direction, step))?;
        if !value.is_finite() || gradient.iter().any(|g| !g.is_finite()) {
            return None;
        }
        Some(Trial { step, value, slope: dot(&gradient, self.direction), gradient })
    }

    fn sufficient_decrease(&self, trial: &Trial) -> bool {
        trial.value <= self.value_at_zero + SUFFICIENT_DECREASE * trial.step * self.slope_at_zero
    }

    fn curvature_met(&self, trial: &Trial) -> bool {
        trial.slope.abs() <= -CURVATURE * self.slope_at_zero
    }

    /// Algorithm 3.5: expand until a step brackets a Wolfe point, then zoom.
    fn search(&mut self, initial_step: f64) -> Option<Trial> {
        let mut previous = Trial { step: 0.0, value: self.value_at_zero, slope: self.slope_at_zero, gradient: vec![] };
        let mut step = initial_step;
        for i in 0..30 {
            let Some(trial) = self.trial(step) else {
                return self.zoom(previous, None, step);
            };
            if !self.sufficient_decrease(&trial) || (i > 0 && trial.value >= previous.value) {
                let high_step = trial.step;
                return self.zoom(previous, Some(trial), high_step);
            }
            if self.curvature_met(&trial) {
                return Some(trial);
            }
            if trial.slope >= 0.0 {
                let high_step = previous.step;
                return self.zoom(trial, Some(previous), high_step);
            }
            previous = trial;
            step *= 2.0;
        }
        (previous.step > 0.0).then_some(previous)
    }

    /// Algorithm 3.6: shrink [low, high] (low satisfies sufficient decrease and has the lower
    /// value) until a trial meets the curvature condition. `high` is None where the objective
    /// failed; the trial is then the bisection point. Falls back to `low` (a decrease without the
    /// curvature condition) if the interval collapses.
    fn zoom(&mut self, mut low: Trial, mut high: Option<Trial>, mut high_step: f64) -> Option<Trial> {
        for _ in 0..40 {
            let width = high_step - low.step;
            if width.abs() <= 1e-14 * high_step.abs().max(1e-300) {
                break;
            }
            let candidate = high.as_ref().and_then(|h| cubic_minimiser(&low, h));
            let (lower, upper) = (low.step + 0.1 * width, high_step - 0.1 * width);
            let (lower, upper) = (lower.min(upper), lower.max(upper));
            let step = match candidate {
                Some(c) if c > lower && c < upper => c,
                _ => 0.5 * (low.step + high_step),
            };
            match self.trial(step) {
                None => {
                    high = None;
                    high_step = step;
                }
                Some(trial) if !self.sufficient_decrease(&trial) || trial.value >= low.value => {
                    high_step = trial.step;
                    high = Some(trial);
                }
                Some(trial) => {
                    if self.curvature_met(&trial) {
                        return Some(trial);
                    }
                    if trial.slope * (high_step - low.step) >= 0.0 {
                        high_step = low.step;
                        high = Some(low);
                    }
                    low = trial;
                }
            }
        }
        (low.step > 0.0).then_some(low)
    }
}

/// The minimiser of the cubic through two trials' values and slopes (Nocedal & Wright 3.59).
fn cubic_minimiser(a: &Trial, b: &Trial) -> Option<f64> {
    let d1 = a.slope + b.slope - 3.0 * (a.value - b.value) / (a.step - b.step);
    let discriminant = d1 * d1 - a.slope * b.slope;
    if discriminant < 0.0 {
        return None;
    }
    let d2 = (b.step - a.step).signum() * discriminant.sqrt();
    let step = b.step - (b.step - a.step) * (b.slope + d2 - d1) / (b.slope - a.slope + 2.0 * d2);
    step.is_finite().then_some(step)
}

/// H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ, ρ = 1/(yᵀs): the BFGS inverse-Hessian update.
fn update_inverse_hessian(h: &mut [Vec<f64>], s: &[f64], y: &[f64]) {
    let n = s.len();
    let rho = 1.0 / dot(y, s);
    let hy: Vec<f64> = (0..n).map(|i| dot(&h[i], y)).collect();
    let yhy = dot(y, &hy);
    for i in 0..n {
        for j in 0..n {
            h[i][j] += -rho * (hy[i] * s[j] + s[i] * hy[j]) + (rho * rho * yhy + rho) * s[i] * s[j];
        }
    }
}

fn identity(n: usize, scale: f64) -> Vec<Vec<f64>> {
    (0..n).map(|i| (0..n).map(|j| if i == j { scale } else { 0.0 }).collect()).collect()
}

/// Minimises the objective from `start`, where it has value and gradient `(value, gradient)`.
pub(crate) fn minimise<O: Objective>(
    objective: &mut O,
    start: Vec<f64>,
    (value, gradient): (f64, Vec<f64>),
    settings: Settings,
) -> Minimum {
    let n = start.len();
    let mut state = Minimum { point: start, value, gradient, iterations: 0, evaluations: 1, converged: false };
    let mut inverse_hessian = identity(n, 1.0);
    let mut scaled_yet = false;
    while state.iterations < settings.max_iterations {
        if infinity_norm(&state.gradient) <= settings.gradient_tolerance * state.value.abs().max(1.0) {
            state.converged = true;
            break;
        }
        let mut direction: Vec<f64> = (0..n).map(|i| -dot(&inverse_hessian[i], &state.gradient)).collect();
        if dot(&direction, &state.gradient) >= 0.0 {
            inverse_hessian = identity(n, 1.0);
            direction = state.gradient.iter().map(|g| -g).collect();
        }
        // Before curvature information exists, the first step moves at most 1 in any variable.
        let initial_step = if scaled_yet { 1.0 } else { (1.0 / infinity_norm(&direction)).min(1.0) };
        let mut search = LineSearch {
            objective,
            x: &state.point,
            direction: &direction,
            value_at_zero: state.value,
            slope_at_zero: dot(&state.gradient, &direction),
            evaluations: 0,
        };
        let found = search.search(initial_step);
        state.evaluations += search.evaluations;
        state.iterations += 1;
        let Some(trial) = found else {
            if scaled_yet {
                // Restart from steepest descent once before giving up.
                inverse_hessian = identity(n, 1.0);
                scaled_yet = false;
                continue;
            }
            break;
        };
        let s: Vec<f64> = direction.iter().map(|p| trial.step * p).collect();
        let y: Vec<f64> = trial.gradient.iter().zip(&state.gradient).map(|(a, b)| a - b).collect();
        let curvature = dot(&y, &s);
        if curvature > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if !scaled_yet {
                inverse_hessian = identity(n, curvature / dot(&y, &y));
                scaled_yet = true;
            }
            update_inverse_hessian(&mut inverse_hessian, &s, &y);
        }
        state.point = along(&state.point, &direction, trial.step);
        state.value = trial.value;
        state.gradient = trial.gradient;
        if infinity_norm(&s) <= settings.step_tolerance * (1.0 + infinity_norm(&state.point)) {
            state.converged =
                infinity_norm(&state.gradient) <= settings.gradient_tolerance * state.value.abs().max(1.0);
            break;
        }
    }
    state
}
