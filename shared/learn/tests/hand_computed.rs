//! Cases worked out by hand: a three-point posterior, MATLAB's (type 5) and NumPy's (type 7)
//! quantiles, BCa at zero bias and acceleration, the partial-jackknife scale, Φ and Φ⁻¹, and
//! the portable resamples.

use learn::bootstrap::{bca_interval, quantile, resample_indices, JackknifeScale, QuantileRule};
use learn::{pearson, standard_normal_cdf, standard_normal_quantile, GaussianProcess, Hyperparameters, Inputs};

/// z = (0, 1, 2), y = (1, 3, 2), ℓ = 1, σ_f = 1, σ = 0.5 (σ_LB = 0.1), predicted at z* = 0.5.
///
/// Matérn 3/2: k(r) = (1 + √3 r) e^{−√3 r}, so k(0) = 1, k(1) = 2.7320508·0.1769212 =
/// 0.4833577245965077, k(2) = 4.4641016·0.0313011 = 0.1397313501923147, k(½) = 0.7848876539574506,
/// k(3/2) = 0.2677566068644093.
/// V = K + ¼I = [[1.25, k1, k2], [k1, 1.25, k1], [k2, k1, 1.25]], det V = 1.4099243937495642.
/// GLS with H = [1, z]: the design and V are symmetric about z = 1, so the slope is the
/// symmetric difference (y₃ − y₁)/2 = 0.5 exactly, and the intercept is the V⁻¹-weighted mean of
/// y − 0.5 z = (1, 2.5, 1): β̂₀ = 1.324348875405658. Residuals r = (−0.3243489, 1.1756511,
/// −0.3243489), α = V⁻¹r = (−0.7667533883228549, 1.5335067766457093, −0.766753388322855).
/// NLL = ½ rᵀα + ½ log det V + (3/2) log 2π = 4.078713722847393.
/// Mean at ½: β̂₀ + ½β̂₁ + (k(½), k(½), k(3/2))·α = 1.970860857971193.
/// Variance: 1 − k*ᵀV⁻¹k* + ¼ = 0.5389895889253661, sd 0.7341591032775975.
/// (The arithmetic, with the 3 × 3 adjugate inverse, was done in plain double precision.)
#[test]
fn three_point_posterior_matches_the_hand_calculation() {
    let x = Inputs::from_rows(&[vec![0.0], vec![1.0], vec![2.0]]).unwrap();
    let h = Hyperparameters { length_scales: vec![1.0], signal_sd: 1.0, noise_sd: 0.5 };
    let model = GaussianProcess::with_hyperparameters(&x, &[1.0, 3.0, 2.0], &h, 0.1).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-13;
    assert!(close(model.beta()[0], 1.324348875405658) && close(model.beta()[1], 0.5), "{:?}", model.beta());
    assert!(close(model.negative_log_likelihood(), 4.078713722847393));
    let p = model.predict(&Inputs::from_rows(&[vec![0.5]]).unwrap()).unwrap()[0];
    assert!(close(p.mean, 1.970860857971193), "mean {}", p.mean);
    assert!(close(p.sd, 0.7341591032775975), "sd {}", p.sd);
}

#[test]
fn quantile_rules_match_matlab_prctile_and_numpy_percentile() {
    let sorted = [1.0, 2.0, 3.0, 4.0];
    // prctile([1 2 3 4], 30): position n·p + ½ = 1.7 (1-based) → 1.7; below ½/n the minimum.
    assert_eq!(quantile(&sorted, 0.30, QuantileRule::MatlabType5), 1.7);
    assert_eq!(quantile(&sorted, 0.10, QuantileRule::MatlabType5), 1.0);
    assert_eq!(quantile(&sorted, 0.95, QuantileRule::MatlabType5), 4.0);
    // np.percentile([1, 2, 3, 4], 30): position (n − 1)·p = 0.9 (0-based) → 1.9.
    assert!((quantile(&sorted, 0.30, QuantileRule::ScipyType7) - 1.9).abs() < 1e-15);
    assert_eq!(quantile(&sorted, 1.0, QuantileRule::ScipyType7), 4.0);
}

/// θ* = 1, …, 100 and θ̂ = 50.5: half below, so z₀ = 0; symmetric jackknife values, so a = 0;
/// the levels are then exactly 0.025 and 0.975. Type 5: 100·0.025 + ½ = 3 (1-based) → 3, and
/// 100·0.975 + ½ = 98 → 98. Type 7: 1 + 99·0.025 = 3.475 and 1 + 99·0.975 = 97.525.
#[test]
fn bca_without_bias_or_acceleration_is_the_percentile_interval() {
    let replicates: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    let jackknife = [-1.0, 0.0, 1.0];
    let matlab =
        bca_interval(50.5, &replicates, &jackknife, 0.95, QuantileRule::MatlabType5, JackknifeScale::Raw).unwrap();
    assert!(matlab.bias_correction_z0.abs() < 1e-16 && matlab.acceleration == 0.0, "{matlab:?}");
    assert!((matlab.low_level - 0.025).abs() < 1e-15 && (matlab.high_level - 0.975).abs() < 1e-15);
    assert!((matlab.low - 3.0).abs() < 1e-12 && (matlab.high - 98.0).abs() < 1e-12, "{matlab:?}");
    let scipy =
        bca_interval(50.5, &replicates, &jackknife, 0.95, QuantileRule::ScipyType7, JackknifeScale::Raw).unwrap();
    assert!((scipy.low - 3.475).abs() < 1e-12 && (scipy.high - 97.525).abs() < 1e-12, "{scipy:?}");
}

/// Jackknife values (0, 0, 3): s = mean − θ₍ᵢ₎ = (1, 1, −2), Σs² = 6, Σs³ = −6, so
/// a = −6/(6·6^{3/2}) = −0.0680413817439772; as 3 of a sample of 12, a·√(3/12) = a/2.
#[test]
fn the_partial_jackknife_scale_is_the_square_root_of_k_over_n() {
    let replicates: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.1).collect();
    let jackknife = [0.0, 0.0, 3.0];
    let rule = QuantileRule::MatlabType5;
    let raw = bca_interval(1.95, &replicates, &jackknife, 0.95, rule, JackknifeScale::Raw).unwrap();
    assert!((raw.acceleration + 0.0680413817439772).abs() < 1e-15, "{}", raw.acceleration);
    let scaled = JackknifeScale::PartialCorrected { sample_size: 12 };
    let corrected = bca_interval(1.95, &replicates, &jackknife, 0.95, rule, scaled).unwrap();
    assert!((corrected.acceleration - raw.acceleration / 2.0).abs() < 1e-16);
    // 20 of the 50 replicates lie below 1.95: z₀ = Φ⁻¹(0.4) (scipy: −0.2533471031357997).
    assert!(
        (raw.bias_correction_z0 + 0.2533471031357997).abs() < 1e-15,
        "z0 = {:e}",
        raw.bias_correction_z0 + 0.2533471031357997
    );
}

#[test]
fn degenerate_bootstraps_are_errors_not_nans() {
    let rule = QuantileRule::ScipyType7;
    let all_above = [2.0, 3.0, 4.0];
    assert!(bca_interval(1.0, &all_above, &[0.0, 1.0], 0.95, rule, JackknifeScale::Raw).is_err());
    assert!(bca_interval(3.0, &all_above, &[1.0, 1.0], 0.95, rule, JackknifeScale::Raw).is_err());
    assert!(bca_interval(3.0, &all_above, &[0.0, 1.0], 1.5, rule, JackknifeScale::Raw).is_err());
    assert!(bca_interval(3.0, &[2.0, f64::NAN], &[0.0, 1.0], 0.95, rule, JackknifeScale::Raw).is_err());
    assert!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
    assert!(pearson(&[1.0, 2.0], &[1.0]).is_err());
    // Two points always give ±1: refused, not reported.
    assert!(pearson(&[1.0, 2.0], &[3.0, 1.0]).is_err());
}

#[test]
fn normal_cdf_and_quantile_agree_with_scipy() {
    // scipy.special.ndtr and ndtri.
    let cases = [(-1.9599639845400545, 0.025), (-1.0, 0.15865525393145707), (0.3, 0.6179114221889526)];
    for (x, p) in cases {
        assert!((standard_normal_cdf(x) - p).abs() < 1e-15, "Φ({x})");
        assert!((standard_normal_quantile(p) - x).abs() < 1e-14, "Φ⁻¹({p})");
    }
    assert!((standard_normal_cdf(-6.0) / 9.865876450376946e-10 - 1.0).abs() < 1e-12);
    assert!((standard_normal_quantile(1e-10) + 6.361340902404056).abs() < 1e-12);
    assert!((standard_normal_quantile(0.9999) - 3.719016485455709).abs() < 1e-12);
}

#[test]
fn resample_indices_are_portable_and_uniform() {
    let first = resample_indices(1000, 42, 7);
    assert_eq!(first, resample_indices(1000, 42, 7));
    assert_ne!(first, resample_indices(1000, 42, 8));
    assert!(first.iter().all(|&i| i < 1000));
    // A resample holds about 1 − 1/e ≈ 63.2 % distinct rows.
    let mut distinct = first.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!((600..=665).contains(&distinct.len()), "{} distinct", distinct.len());
    // The stream is fixed: these values are the generator's, on every machine.
    assert_eq!(&resample_indices(10, 1, 0)[..], &FIRST_RESAMPLE[..]);
}

/// resample_indices(10, 1, 0), recorded when the generator was written.
const FIRST_RESAMPLE: [usize; 10] = [8, 8, 7, 3, 6, 3, 5, 2, 3, 2];
