//! Fits on synthetic data with a known relationship: the fit recovers it; the subset-of-data
//! path; the model-file round trip; bad data refused with errors naming what and where.

use learn::{fit, FitOptions, GaussianProcess, Inputs, LearnError, ModelFile};

/// A small deterministic generator for the test data (SplitMix64 and Box–Muller).
struct TestData {
    state: u64,
}

impl TestData {
    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

const NOISE_SD: f64 = 0.1;

/// y = 2 z1 − z2² + ε, ε ~ N(0, 0.1²); z3 is irrelevant. z ~ U(−2, 2)³.
fn known_relationship(rows: usize, seed: u64) -> (Inputs, Vec<f64>, Vec<f64>) {
    let mut data = TestData { state: seed };
    let mut values = Vec::with_capacity(rows * 3);
    let (mut noisy, mut exact) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
    for _ in 0..rows {
        let z: Vec<f64> = (0..3).map(|_| 4.0 * data.uniform() - 2.0).collect();
        let truth = 2.0 * z[0] - z[1] * z[1];
        exact.push(truth);
        noisy.push(truth + NOISE_SD * data.normal());
        values.extend(z);
    }
    (Inputs::new(rows, 3, values).unwrap(), noisy, exact)
}

fn test_set_correlation(model: &GaussianProcess, seed: u64) -> f64 {
    let (x, _, exact) = known_relationship(400, seed);
    let means = model.predict_mean(&x).unwrap();
    learn::pearson(&means, &exact).unwrap()
}

#[test]
fn the_fit_recovers_a_known_relationship() {
    let (x, y, _) = known_relationship(500, 1);
    let model = fit(&x, &y, &FitOptions::default()).unwrap();
    let h = model.hyperparameters();
    let r = test_set_correlation(&model, 2);
    assert!(r > 0.99, "test-set r = {r}");
    assert!((h.noise_sd / NOISE_SD - 1.0).abs() < 0.1, "noise sd {} against {NOISE_SD}", h.noise_sd);
    // The linear part 2·z1 belongs to the basis: β̂₁ ≈ 2, and the GP needs neither z1 nor the
    // irrelevant z3, whose length scales both grow far beyond the nonlinear z2's.
    let ell = &h.length_scales;
    assert!(ell[2] > 10.0 * ell[1] && ell[0] > 10.0 * ell[1], "z2 must have the shortest scale: {ell:?}");
    let beta = model.beta();
    assert!((beta[1] - 2.0).abs() < 0.05 && beta[3].abs() < 0.05, "β̂ = {beta:?}");
    assert!(model.summary().converged, "{:?}", model.summary());
    assert_eq!(model.summary().active_set_rows, 500);
}

#[test]
fn a_warm_start_reaches_the_same_optimum_in_fewer_evaluations() {
    let (x, y, _) = known_relationship(300, 3);
    let cold = fit(&x, &y, &FitOptions::default()).unwrap();
    let options = FitOptions { warm_start: Some(cold.hyperparameters().clone()), ..FitOptions::default() };
    let warm = fit(&x, &y, &options).unwrap();
    let (a, b) = (cold.negative_log_likelihood(), warm.negative_log_likelihood());
    assert!((a - b).abs() <= 1e-6 * a.abs(), "cold NLL {a}, warm {b}");
    assert!(warm.summary().evaluations < cold.summary().evaluations, "{:?} {:?}", warm.summary(), cold.summary());
}

#[test]
fn a_parallel_fit_reaches_the_sequential_optimum() {
    let (x, y, _) = known_relationship(200, 12);
    let sequential = fit(&x, &y, &FitOptions::default()).unwrap();
    let parallel = fit(&x, &y, &FitOptions { threads: 2, ..FitOptions::default() }).unwrap();
    let (a, b) = (sequential.negative_log_likelihood(), parallel.negative_log_likelihood());
    assert!((a - b).abs() <= 1e-8 * a.abs(), "sequential NLL {a}, parallel {b}");
}

#[test]
fn subset_of_data_estimates_on_the_active_set_and_predicts_with_all_rows() {
    let (x, y, _) = known_relationship(300, 4);
    let options = FitOptions { active_set_size: 120, seed: 9, ..FitOptions::default() };
    let model = fit(&x, &y, &options).unwrap();
    assert_eq!(model.summary().active_set_rows, 120);
    // Same seed, same active set, same model; another seed, another set.
    let again = fit(&x, &y, &options).unwrap();
    assert_eq!(again.hyperparameters(), model.hyperparameters());
    let other = fit(&x, &y, &FitOptions { seed: 10, ..options.clone() }).unwrap();
    assert_ne!(other.hyperparameters(), model.hyperparameters());
    // Prediction conditions on all 300 rows, not only the active set.
    let file = model.to_model_file();
    assert_eq!(file.training_inputs.len(), 300);
    assert!(test_set_correlation(&model, 5) > 0.99);
}

/// fitrgp's real sizes: 2500 rows, an active set of 2000 (tens of seconds: RUN_SLOW_TESTS).
#[test]
fn subset_of_data_at_fitrgp_sizes() {
    if std::env::var_os("RUN_SLOW_TESTS").is_none() {
        eprintln!("skipped: set RUN_SLOW_TESTS=1");
        return;
    }
    let (x, y, _) = known_relationship(2500, 6);
    let model = fit(&x, &y, &FitOptions::default()).unwrap();
    assert_eq!(model.summary().active_set_rows, 2000);
    assert!(test_set_correlation(&model, 7) > 0.995);
    assert!((model.hyperparameters().noise_sd / NOISE_SD - 1.0).abs() < 0.1);
}

/// Also the check that a fit on every row (no active subset) may keep its last likelihood
/// evaluation's factor: the loaded model factors V afresh, and the variances agree bit for bit.
#[test]
fn a_saved_model_predicts_exactly_as_the_fitted_one() {
    let (x, y, _) = known_relationship(150, 8);
    let model = fit(&x, &y, &FitOptions::default()).unwrap();
    let file = model.to_model_file().with_names(vec!["ff".into(), "p".into(), "HR".into()], "aPWV".into()).unwrap();
    let json = serde_json::to_string(&file).unwrap();
    let read: ModelFile = serde_json::from_str(&json).unwrap();
    assert_eq!(read, file);
    assert_eq!(read.format, "pulsefarm-gp/1");
    let loaded = GaussianProcess::from_model_file(&read).unwrap();
    let (new_x, _, _) = known_relationship(50, 9);
    assert_eq!(loaded.predict(&new_x).unwrap(), model.predict(&new_x).unwrap());
}

#[test]
fn a_tampered_model_file_is_refused() {
    let (x, y, _) = known_relationship(60, 10);
    let file = fit(&x, &y, &FitOptions::default()).unwrap().to_model_file();
    let mut wrong_targets = file.clone();
    wrong_targets.training_targets[3] += 1.0;
    let mut wrong_format = file.clone();
    wrong_format.format = "pulsefarm-gp/0".into();
    let mut short_beta = file.clone();
    short_beta.beta.pop();
    for (what, bad) in [("alpha", wrong_targets), ("format", wrong_format), ("beta", short_beta)] {
        match GaussianProcess::from_model_file(&bad) {
            Err(LearnError::InvalidModelFile { problem }) => assert!(problem.contains(what), "{problem}"),
            other => panic!("{what}: expected InvalidModelFile, got {other:?}"),
        }
    }
}

#[test]
fn bad_data_is_refused_with_what_and_where() {
    assert_eq!(
        Inputs::new(2, 2, vec![1.0, 2.0, f64::NAN, 4.0]),
        Err(LearnError::NonFinite { what: "inputs", row: 1, column: 0 })
    );
    assert!(matches!(Inputs::from_rows(&[vec![1.0], vec![1.0, 2.0]]), Err(LearnError::ShapeMismatch { .. })));
    let (x, mut y, _) = known_relationship(20, 11);
    assert!(matches!(fit(&x, &y[..19], &FitOptions::default()), Err(LearnError::ShapeMismatch { .. })));
    y[7] = f64::INFINITY;
    assert_eq!(
        fit(&x, &y, &FitOptions::default()).unwrap_err(),
        LearnError::NonFinite { what: "fit: targets", row: 7, column: 0 }
    );
    let constant_column = Inputs::from_rows(&(0..10).map(|i| vec![i as f64, 5.0]).collect::<Vec<_>>()).unwrap();
    let targets: Vec<f64> = (0..10).map(|i| (i * i) as f64).collect();
    assert_eq!(
        fit(&constant_column, &targets, &FitOptions::default()).unwrap_err(),
        LearnError::ConstantValues { what: "fit: inputs", column: Some(1) }
    );
    let two_rows = Inputs::from_rows(&[vec![0.0], vec![1.0]]).unwrap();
    assert!(matches!(fit(&two_rows, &[0.0, 1.0], &FitOptions::default()), Err(LearnError::TooFewRows { .. })));
    let (x, y, _) = known_relationship(30, 13);
    let small_limit = FitOptions { exact_prediction_limit: 20, ..FitOptions::default() };
    assert_eq!(
        fit(&x, &y, &small_limit).unwrap_err(),
        LearnError::TooManyRowsForExactPrediction { rows: 30, limit: 20 }
    );
    let tiny_active_set = FitOptions { active_set_size: 4, ..FitOptions::default() };
    assert!(matches!(
        fit(&x, &y, &tiny_active_set),
        Err(LearnError::InvalidOption { what: "fit: active_set_size", .. })
    ));
    let model = fit(&constant_column.select_rows(&[0, 1, 2, 3]), &[0.0, 1.0, 3.0, 2.0], &FitOptions::default());
    assert!(model.is_err(), "a constant column is refused on a subset too");
}

/// A length scale driven towards 0 (an optimum a bootstrap resample with duplicated rows can
/// have: 2.4·10⁻³⁰⁶ in a pilot's refit) puts distant rows at r = ∞: the covariance there is its
/// limit 0, so a prediction is the basis part Hβ̂, finite — not (1 + ∞)·0 = NaN, nor the ∞ − ∞ of
/// inputs that overflow once divided by ℓ (400/10⁻³⁰⁶).
#[test]
fn a_vanishing_length_scale_predicts_the_basis_part_far_away_not_nan() {
    let z = |i: usize| 400.0 + i as f64;
    let x = Inputs::from_rows(&(0..10).map(|i| vec![z(i)]).collect::<Vec<_>>()).unwrap();
    let y: Vec<f64> = (0..10).map(|i| 3.0 + 0.5 * z(i) + if i % 2 == 0 { 0.2 } else { -0.2 }).collect();
    let mut file = fit(&x, &y, &FitOptions::default()).unwrap().to_model_file();
    let (signal, noise) = (file.hyperparameters.signal_sd, file.hyperparameters.noise_sd);
    file.hyperparameters.length_scales = vec![1e-306];
    // Distinct training rows are uncorrelated at this ℓ: V = (σ_f² + σ²) I, α = (y − Hβ̂) / that.
    let variance = signal * signal + noise * noise;
    let beta = file.beta.clone();
    file.alpha = (0..10).map(|i| (y[i] - beta[0] - beta[1] * z(i)) / variance).collect();
    let model = GaussianProcess::from_model_file(&file).unwrap();
    let far = Inputs::from_rows(&[vec![1000.5], vec![-2.0e3], vec![404.5]]).unwrap();
    let means = model.predict_mean(&far).unwrap();
    for (mean, at) in means.iter().zip([1000.5, -2.0e3, 404.5]) {
        assert!(mean.is_finite());
        assert!((mean - (beta[0] + beta[1] * at)).abs() < 1e-9 * mean.abs().max(1.0), "{mean} at {at}");
    }
    // At a training row the kernel part is back: k = σ_f² there, 0 elsewhere.
    let at_row = model.predict_mean(&Inputs::from_rows(&[vec![z(3)]]).unwrap()).unwrap()[0];
    let expected = beta[0] + beta[1] * z(3) + signal * signal * file.alpha[3];
    assert!((at_row - expected).abs() < 1e-9 * expected.abs(), "{at_row} vs {expected}");
}
