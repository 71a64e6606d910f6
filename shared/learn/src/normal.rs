//! The standard normal CDF Φ and its inverse, to about 1e-15, written here so the BCa interval
//! needs no special-function crate. Φ(x) = ½ erfc(−x/√2); erfc comes from the positive-term
//! series of erf (no cancellation) below 3 and from its continued fraction at and above 3;
//! Φ⁻¹ starts from Abramowitz & Stegun 26.2.23 (error < 4.5e-4) and polishes it with Halley steps
//! on Φ, which converge cubically.

use std::f64::consts::{PI, SQRT_2};

/// erfc(x) for x ≥ 0.
fn complementary_error_function_nonnegative(x: f64) -> f64 {
    if x < 3.0 {
        // erf(x) = 2/√π e^{−x²} Σ_k 2^k x^{2k+1} / (1·3·…·(2k+1)) (Abramowitz & Stegun 7.1.6).
        let mut term = x;
        let mut sum = x;
        let mut k = 0.0;
        while term > sum * 1e-17 {
            k += 1.0;
            term *= 2.0 * x * x / (2.0 * k + 1.0);
            sum += term;
        }
        1.0 - 2.0 / PI.sqrt() * (-x * x).exp() * sum
    } else {
        // erfc(x) = e^{−x²}/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …)))) (A&S 7.1.14), evaluated
        // from the tail; 60 terms are far more than x ≥ 3 needs for full precision.
        let mut fraction = x;
        for k in (1..=60).rev() {
            fraction = x + (k as f64 / 2.0) / fraction;
        }
        (-x * x).exp() / PI.sqrt() / fraction
    }
}

/// Φ(x), the standard normal CDF; Φ(±∞) = 1 or 0.
pub fn standard_normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let t = x / SQRT_2;
    if t >= 0.0 {
        1.0 - 0.5 * complementary_error_function_nonnegative(t)
    } else {
        0.5 * complementary_error_function_nonnegative(-t)
    }
}

/// Φ⁻¹(p) for 0 < p < 1 (±∞ at 0 and 1, NaN outside).
pub fn standard_normal_quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let tail = p.min(1.0 - p);
    let t = (-2.0 * tail.ln()).sqrt();
    let magnitude = t
        - (2.515517 + 0.802853 * t + 0.010328 * t * t) / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t);
    let mut x = if p < 0.5 { -magnitude } else { magnitude };
    for _ in 0..4 {
        // Halley's step on Φ(x) − p: with u = (Φ(x) − p)/φ(x), x ← x − u/(1 + x u/2).
        let residual = standard_normal_cdf(x) - p;
        let u = residual * (2.0 * PI).sqrt() * (0.5 * x * x).exp();
        x -= u / (1.0 + 0.5 * x * u);
    }
    x
}
