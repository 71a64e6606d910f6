//! The likelihood, its gradient, β̂, the predictions and the BCa interval against the independent
//! NumPy/SciPy/scikit-learn oracle (`tools/oracle/gp_oracle.py`, fixtures in `fixtures/`), and the
//! analytic gradient against finite differences of the NLL.

use learn::bootstrap::{bca_interval, JackknifeScale, QuantileRule};
use learn::{pearson, profiled_likelihood, GaussianProcess, Hyperparameters, Inputs};
use serde::Deserialize;

#[derive(Deserialize)]
struct LikelihoodFixture {
    cases: Vec<LikelihoodCase>,
}

#[derive(Deserialize)]
struct LikelihoodCase {
    name: String,
    inputs: Vec<Vec<f64>>,
    targets: Vec<f64>,
    variables: Vec<f64>,
    noise_lower_bound: f64,
    negative_log_likelihood: f64,
    gradient: Vec<f64>,
    beta: Vec<f64>,
    new_inputs: Vec<Vec<f64>>,
    predicted_mean: Vec<f64>,
    predicted_sd: Vec<f64>,
}

fn likelihood_cases() -> Vec<LikelihoodCase> {
    let text = include_str!("fixtures/gp_likelihood.json");
    serde_json::from_str::<LikelihoodFixture>(text).expect("fixture parses").cases
}

/// (ℓ, σ_f, σ) from φ = (log ℓ, log σ_f, γ), σ = σ_LB + e^γ.
fn hyperparameters(variables: &[f64], noise_lower_bound: f64) -> Hyperparameters {
    let d = variables.len() - 2;
    Hyperparameters {
        length_scales: variables[..d].iter().map(|v| v.exp()).collect(),
        signal_sd: variables[d].exp(),
        noise_sd: noise_lower_bound + variables[d + 1].exp(),
    }
}

fn relative_error(found: f64, expected: f64) -> f64 {
    (found - expected).abs() / expected.abs().max(1.0)
}

fn assert_close(what: &str, found: &[f64], expected: &[f64], tolerance: f64) {
    assert_eq!(found.len(), expected.len(), "{what}: lengths");
    for (i, (f, e)) in found.iter().zip(expected).enumerate() {
        assert!(relative_error(*f, *e) <= tolerance, "{what}[{i}]: {f} against {e} (tolerance {tolerance:e})");
    }
}

#[test]
fn likelihood_gradient_and_beta_agree_with_the_oracle() {
    for case in likelihood_cases() {
        let x = Inputs::from_rows(&case.inputs).unwrap();
        let h = hyperparameters(&case.variables, case.noise_lower_bound);
        let at = profiled_likelihood(&x, &case.targets, &h, case.noise_lower_bound).unwrap();
        let name = &case.name;
        assert_close(&format!("{name} NLL"), &[at.negative_log_likelihood], &[case.negative_log_likelihood], 1e-10);
        assert_close(&format!("{name} gradient"), &at.gradient, &case.gradient, 1e-9);
        assert_close(&format!("{name} beta"), &at.beta, &case.beta, 1e-9);
    }
}

#[test]
fn predictions_agree_with_the_oracle() {
    for case in likelihood_cases() {
        let x = Inputs::from_rows(&case.inputs).unwrap();
        let h = hyperparameters(&case.variables, case.noise_lower_bound);
        let model = GaussianProcess::with_hyperparameters(&x, &case.targets, &h, case.noise_lower_bound).unwrap();
        let predictions = model.predict(&Inputs::from_rows(&case.new_inputs).unwrap()).unwrap();
        let means: Vec<f64> = predictions.iter().map(|p| p.mean).collect();
        let sds: Vec<f64> = predictions.iter().map(|p| p.sd).collect();
        assert_close(&format!("{} mean", case.name), &means, &case.predicted_mean, 1e-9);
        assert_close(&format!("{} sd", case.name), &sds, &case.predicted_sd, 1e-9);
        let mean_only = model.predict_mean(&Inputs::from_rows(&case.new_inputs).unwrap()).unwrap();
        assert_eq!(mean_only, means, "{}: predict_mean is predict's mean", case.name);
    }
}

#[test]
fn analytic_gradient_matches_central_differences() {
    for case in likelihood_cases() {
        let x = Inputs::from_rows(&case.inputs).unwrap();
        let nll = |variables: &[f64]| {
            let h = hyperparameters(variables, case.noise_lower_bound);
            profiled_likelihood(&x, &case.targets, &h, case.noise_lower_bound).unwrap().negative_log_likelihood
        };
        let h = hyperparameters(&case.variables, case.noise_lower_bound);
        let analytic = profiled_likelihood(&x, &case.targets, &h, case.noise_lower_bound).unwrap().gradient;
        let step = 1e-5;
        for j in 0..case.variables.len() {
            let (mut up, mut down) = (case.variables.clone(), case.variables.clone());
            up[j] += step;
            down[j] -= step;
            let numeric = (nll(&up) - nll(&down)) / (2.0 * step);
            // Central differences: truncation O(step²) ≈ 1e-10, round-off ≈ 1e-16·NLL/step ≈ 1e-10.
            assert!(
                (numeric - analytic[j]).abs() <= 1e-6 * analytic[j].abs().max(1.0),
                "{} ∂NLL/∂φ{j}: analytic {} numeric {numeric}",
                case.name,
                analytic[j]
            );
        }
    }
}

#[derive(Deserialize)]
struct BcaFixture {
    cases: Vec<BcaCase>,
}

#[derive(Deserialize)]
struct BcaCase {
    a: Vec<f64>,
    b: Vec<f64>,
    resample_indices: Vec<Vec<usize>>,
    estimate: f64,
    level: f64,
    scipy_low: f64,
    scipy_high: f64,
}

#[test]
fn bca_reproduces_scipy_on_identical_resamples() {
    let fixture: BcaFixture = serde_json::from_str(include_str!("fixtures/bca_pearson.json")).unwrap();
    for case in fixture.cases {
        let n = case.a.len();
        let pick = |indices: &[usize]| {
            let a: Vec<f64> = indices.iter().map(|&i| case.a[i]).collect();
            let b: Vec<f64> = indices.iter().map(|&i| case.b[i]).collect();
            pearson(&a, &b).unwrap()
        };
        let estimate = pick(&(0..n).collect::<Vec<_>>());
        assert!(
            relative_error(estimate, case.estimate) < 1e-14,
            "Pearson r {estimate} against scipy {}",
            case.estimate
        );
        let replicates: Vec<f64> = case.resample_indices.iter().map(|indices| pick(indices)).collect();
        let jackknife: Vec<f64> =
            (0..n).map(|left_out| pick(&(0..n).filter(|&i| i != left_out).collect::<Vec<_>>())).collect();
        let interval =
            bca_interval(estimate, &replicates, &jackknife, case.level, QuantileRule::ScipyType7, JackknifeScale::Raw)
                .unwrap();
        assert!((interval.low - case.scipy_low).abs() < 1e-12, "low {} against scipy {}", interval.low, case.scipy_low);
        assert!((interval.high - case.scipy_high).abs() < 1e-12, "high {} against {}", interval.high, case.scipy_high);
    }
}
