//! The bias-corrected and accelerated (BCa) bootstrap interval (Efron 1987) from given bootstrap
//! replicates and jackknife values, and portable resample indices.
//!
//! The algorithm (notes on the paper's statistics): z₀ = Φ⁻¹((#{θ* < θ̂} + ½#{θ* = θ̂})/B);
//! s_i = mean(θ₍·₎) − θ₍ᵢ₎; a = Σs³ / (6 (Σs²)^{3/2}); with z = Φ⁻¹((1 − level)/2),
//! α₁ = Φ(z₀ + (z₀ + z)/(1 − a(z₀ + z))), α₂ = Φ(z₀ + (z₀ − z)/(1 − a(z₀ − z))), and the interval
//! is the α₁ and α₂ quantiles of θ*.
//!
//! Two quantile rules: MATLAB's `prctile` (the paper's `bootci`) is Hyndman & Fan's type 5,
//! scipy's `bootstrap` uses NumPy's default, type 7. At B = 500 they differ in the third decimal.
//!
//! The jackknife scale. The paper's "partial jackknife" uses k = 500 random leave-one-out fits of
//! n = 5222. Each sum in a is over the k values taken, so Σ_k s³ ≈ (k/n) Σ_n s³ and
//! Σ_k s² ≈ (k/n) Σ_n s²; the raw formula then gives (k/n)/(k/n)^{3/2} = √(n/k) times the full
//! jackknife's a (≈ 3.2 at the paper's sizes). [`JackknifeScale::Raw`] applies the formula as it
//! stands (what MATLAB's and scipy's code do with whatever values they are given);
//! [`JackknifeScale::PartialCorrected`] multiplies it by √(k/n), an estimate of the full
//! jackknife's a.

use crate::random::{Stream, RESAMPLE_DOMAIN};
use crate::LearnError;
use normal_distribution::{cdf as standard_normal_cdf, quantile as standard_normal_quantile};

/// How a quantile of the bootstrap replicates is interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuantileRule {
    /// Hyndman & Fan type 5, MATLAB `prctile`: the i-th smallest of B sits at p = (i − ½)/B,
    /// linear in between, the extremes outside.
    MatlabType5,
    /// Hyndman & Fan type 7, NumPy's default `percentile` (scipy.stats.bootstrap): the i-th
    /// smallest sits at p = (i − 1)/(B − 1).
    ScipyType7,
}

/// Whether the acceleration is scaled for a partial jackknife (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JackknifeScale {
    /// a as the formula gives it from the values passed (right for a full jackknife).
    Raw,
    /// The values are k random leave-one-out values of a sample of `sample_size` = n; a is
    /// multiplied by √(k/n).
    PartialCorrected { sample_size: usize },
}

/// A BCa interval with the quantities that made it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub low: f64,
    pub high: f64,
    pub bias_correction_z0: f64,
    pub acceleration: f64,
    /// α₁ and α₂: the quantile levels of the replicates taken as `low` and `high`.
    pub low_level: f64,
    pub high_level: f64,
}

/// The BCa interval at confidence `level` (0.95 for the paper) from the estimate θ̂, the B
/// bootstrap replicates θ* and the jackknife values θ₍ᵢ₎.
pub fn bca_interval(
    estimate: f64,
    replicates: &[f64],
    jackknife: &[f64],
    level: f64,
    rule: QuantileRule,
    jackknife_scale: JackknifeScale,
) -> Result<Interval, LearnError> {
    check_arguments(estimate, replicates, jackknife, level)?;
    let bias_correction_z0 = bias_correction(estimate, replicates)?;
    let acceleration = acceleration(jackknife, jackknife_scale)?;
    let z = standard_normal_quantile((1.0 - level) / 2.0);
    let adjusted = |z_edge: f64| {
        let shifted = bias_correction_z0 + z_edge;
        standard_normal_cdf(bias_correction_z0 + shifted / (1.0 - acceleration * shifted))
    };
    let low_level = adjusted(z);
    let high_level = adjusted(-z);
    if !low_level.is_finite() || !high_level.is_finite() {
        return Err(LearnError::DegenerateBootstrap {
            reason: format!("adjusted levels not finite (z0 = {bias_correction_z0}, a = {acceleration})"),
        });
    }
    let mut sorted = replicates.to_vec();
    sorted.sort_by(f64::total_cmp);
    Ok(Interval {
        low: quantile(&sorted, low_level, rule),
        high: quantile(&sorted, high_level, rule),
        bias_correction_z0,
        acceleration,
        low_level,
        high_level,
    })
}

fn check_arguments(estimate: f64, replicates: &[f64], jackknife: &[f64], level: f64) -> Result<(), LearnError> {
    if !(level > 0.0 && level < 1.0) {
        return Err(LearnError::InvalidOption {
            what: "bca_interval: level",
            reason: format!("{level} is not in (0, 1)"),
        });
    }
    if !estimate.is_finite() {
        return Err(LearnError::NonFinite { what: "bca_interval: estimate", row: 0, column: 0 });
    }
    if replicates.len() < 2 {
        return Err(LearnError::TooFewRows { what: "bca_interval: replicates", rows: replicates.len(), needed: 2 });
    }
    if jackknife.len() < 2 {
        return Err(LearnError::TooFewRows {
            what: "bca_interval: jackknife values",
            rows: jackknife.len(),
            needed: 2,
        });
    }
    for (what, values) in [("bca_interval: replicates", replicates), ("bca_interval: jackknife values", jackknife)] {
        if let Some(row) = values.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what, row, column: 0 });
        }
    }
    Ok(())
}

/// z₀ = Φ⁻¹ of the fraction of replicates below the estimate, ties counted half.
fn bias_correction(estimate: f64, replicates: &[f64]) -> Result<f64, LearnError> {
    let below = replicates.iter().filter(|&&t| t < estimate).count() as f64;
    let equal = replicates.iter().filter(|&&t| t == estimate).count() as f64;
    let fraction = (below + 0.5 * equal) / replicates.len() as f64;
    if fraction <= 0.0 || fraction >= 1.0 {
        return Err(LearnError::DegenerateBootstrap {
            reason: format!("all {} replicates lie on one side of the estimate {estimate}", replicates.len()),
        });
    }
    Ok(standard_normal_quantile(fraction))
}

/// a = Σs³ / (6 (Σs²)^{3/2}), s_i = mean − θ₍ᵢ₎, scaled for a partial jackknife.
fn acceleration(jackknife: &[f64], scale: JackknifeScale) -> Result<f64, LearnError> {
    let mean = jackknife.iter().sum::<f64>() / jackknife.len() as f64;
    let (sum_squares, sum_cubes) = jackknife.iter().fold((0.0, 0.0), |(s2, s3), value| {
        let s = mean - value;
        (s2 + s * s, s3 + s * s * s)
    });
    if sum_squares == 0.0 {
        return Err(LearnError::DegenerateBootstrap { reason: "all jackknife values are equal".into() });
    }
    let raw = sum_cubes / (6.0 * sum_squares.powf(1.5));
    match scale {
        JackknifeScale::Raw => Ok(raw),
        JackknifeScale::PartialCorrected { sample_size } if sample_size >= 1 => {
            Ok(raw * (jackknife.len() as f64 / sample_size as f64).sqrt())
        }
        JackknifeScale::PartialCorrected { .. } => Err(LearnError::InvalidOption {
            what: "bca_interval: jackknife sample size",
            reason: "must be at least 1".into(),
        }),
    }
}

/// The `level` quantile (0 ≤ level ≤ 1) of sorted values by `rule`.
pub fn quantile(sorted: &[f64], level: f64, rule: QuantileRule) -> f64 {
    let count = sorted.len();
    // `position` is the 0-based fractional index of the quantile in the sorted values.
    let position = match rule {
        QuantileRule::MatlabType5 => count as f64 * level - 0.5,
        QuantileRule::ScipyType7 => (count - 1) as f64 * level,
    };
    if position <= 0.0 {
        return sorted[0];
    }
    if position >= (count - 1) as f64 {
        return sorted[count - 1];
    }
    let below = position.floor() as usize;
    let fraction = position - below as f64;
    let (a, b) = (sorted[below], sorted[below + 1]);
    // NumPy's lerp: from the nearer end, which keeps the result monotone and equal to NumPy's to
    // the last bit.
    if fraction >= 0.5 {
        b - (b - a) * (1.0 - fraction)
    } else {
        a + (b - a) * fraction
    }
}

/// n indices drawn uniformly with replacement from 0..n: bootstrap resample `rep` of the stream
/// `seed`. The same (n, seed, rep) gives the same indices on every machine.
pub fn resample_indices(n: usize, seed: u64, rep: u64) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let mut stream = Stream::new(seed, RESAMPLE_DOMAIN, rep);
    (0..n).map(|_| stream.below(n)).collect()
}
