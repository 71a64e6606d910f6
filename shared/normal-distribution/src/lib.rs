//! The standard normal distribution: Φ⁻¹ ([`quantile`]: Wichura's AS 241, relative error about
//! 10⁻¹⁶) and Φ ([`cdf`], to about 10⁻¹⁵), the one implementation of each behind the population's
//! normal draws and the BCa interval's bias correction.
//!
//! [`quantile`] and [`portable_ln`] use only IEEE 754 correctly rounded operations (+, −, ×, ÷,
//! √), never the platform's libm, whose last bit may differ between machines: a subject drawn
//! from a seed is the same to the bit everywhere. [`cdf`] uses the platform's `exp` (the BCa
//! interval needs no bit-portability). Φ(x) = ½ erfc(−x/√2); erfc comes from the positive-term
//! series of erf (no cancellation) below 3 and from its continued fraction at and above 3.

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
pub fn cdf(x: f64) -> f64 {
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

/// ln x from +, −, ×, ÷ only: x = m·2ᵉ with m ∈ [√½, √2), ln m = 2 atanh t, t = (m − 1)/(m + 1),
/// |t| ≤ 0.172, summed to t²³ (the next term is below 10⁻¹⁸), and e·ln 2 split in a high part
/// exact in the product and a low part. Within a few ulp of the true value (tested against
/// the platform's); NaN for x < 0 or NaN, −∞ at 0, +∞ at +∞.
pub fn portable_ln(x: f64) -> f64 {
    // ln 2 = LN2_HI + LN2_LO, LN2_HI with its last 11 bits zero so e·LN2_HI is exact.
    const LN2_HI: f64 = 6.931_471_803_691_238_164_9e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 {
        return f64::NEG_INFINITY;
    }
    if x.is_infinite() {
        return x;
    }
    let (mut x, mut exponent) = (x, 0i64);
    if x < f64::MIN_POSITIVE {
        x *= (1u64 << 54) as f64;
        exponent -= 54;
    }
    let bits = x.to_bits();
    exponent += ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | (1023u64 << 52));
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        exponent += 1;
    }
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    // 1 + t²/3 + t⁴/5 + … + t²²/23, by Horner from the smallest term.
    let mut series = 0.0;
    for k in (1..=11).rev() {
        series = (series + 1.0 / (2 * k + 1) as f64) * t2;
    }
    let ln_m = 2.0 * t + 2.0 * t * series;
    let e = exponent as f64;
    e * LN2_HI + (e * LN2_LO + ln_m)
}

/// Φ⁻¹(p) for 0 < p < 1: Wichura's AS 241 (PPND16, Appl. Statist. 37:477, 1988), relative
/// error about 10⁻¹⁶, with [`portable_ln`] in the tails. ±∞ at 0 and 1, NaN outside [0, 1].
pub fn quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        let numerator =
            ((((((2509.080_928_730_122_672_7 * r + 33430.575_583_588_128_105) * r + 67265.770_927_008_700_853) * r
                + 45921.953_931_549_871_457)
                * r
                + 13731.693_765_509_461_125)
                * r
                + 1971.590_950_306_551_442_7)
                * r
                + 133.141_667_891_784_377_45)
                * r
                + 3.387_132_872_796_366_608;
        let denominator =
            ((((((5226.495_278_852_854_561 * r + 28729.085_735_721_942_674) * r + 39307.895_800_092_710_61) * r
                + 21213.794_301_586_595_867)
                * r
                + 5394.196_021_424_751_107_7)
                * r
                + 687.187_007_492_057_908_3)
                * r
                + 42.313_330_701_600_911_252)
                * r
                + 1.0;
        return q * numerator / denominator;
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    let mut r = (-portable_ln(tail)).sqrt();
    let value = if r <= 5.0 {
        r -= 1.6;
        let numerator = ((((((7.745_450_142_783_414_076_4e-4 * r + 0.022_723_844_989_269_184_583_3) * r
            + 0.241_780_725_177_450_611_77)
            * r
            + 1.270_458_252_452_368_382_58)
            * r
            + 3.647_848_324_763_204_605_04)
            * r
            + 5.769_497_221_460_691_405_5)
            * r
            + 4.630_337_846_156_545_295_9)
            * r
            + 1.423_437_110_749_683_577_34;
        let denominator = ((((((1.050_750_071_644_416_843_24e-9 * r + 5.475_938_084_995_344_946e-4) * r
            + 0.015_198_666_563_616_457_196_6)
            * r
            + 0.148_103_976_427_480_074_59)
            * r
            + 0.689_767_334_985_100_004_55)
            * r
            + 1.676_384_830_183_803_849_4)
            * r
            + 2.053_191_626_637_758_821_87)
            * r
            + 1.0;
        numerator / denominator
    } else {
        r -= 5.0;
        let numerator = ((((((2.010_334_399_292_288_132_65e-7 * r + 2.711_555_568_743_487_578_15e-5) * r
            + 0.001_242_660_947_388_078_438_6)
            * r
            + 0.026_532_189_526_576_123_093)
            * r
            + 0.296_560_571_828_504_891_23)
            * r
            + 1.784_826_539_917_291_335_8)
            * r
            + 5.463_784_911_164_114_369_9)
            * r
            + 6.657_904_643_501_103_777_2;
        let denominator = ((((((2.044_263_103_389_939_785_64e-15 * r + 1.421_511_758_316_445_888_7e-7) * r
            + 1.846_318_317_510_054_681_8e-5)
            * r
            + 7.868_691_311_456_132_591e-4)
            * r
            + 0.014_875_361_290_850_614_852_5)
            * r
            + 0.136_929_880_922_735_805_31)
            * r
            + 0.599_832_206_555_887_937_69)
            * r
            + 1.0;
        numerator / denominator
    };
    if q < 0.0 {
        -value
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 (Vigna), for test inputs without a dependency.
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    #[test]
    fn ln_agrees_with_the_platform_to_a_few_ulp() {
        let mut state = 1;
        for _ in 0..100_000 {
            let x = f64::from_bits(next(&mut state) >> 2);
            if !x.is_finite() || x == 0.0 {
                continue;
            }
            let (ours, theirs) = (portable_ln(x), x.ln());
            assert!((ours - theirs).abs() <= 4.0 * f64::EPSILON * theirs.abs().max(1e-300), "{x}: {ours} vs {theirs}");
        }
        for x in [1.0, 0.5, 2.0, 1e-300, 5e-324, 0.999_999_999_999, 1.000_000_000_001] {
            let (ours, theirs) = (portable_ln(x), x.ln());
            assert!((ours - theirs).abs() <= 4.0 * f64::EPSILON * theirs.abs().max(1e-16), "{x}: {ours} vs {theirs}");
        }
        assert_eq!(portable_ln(1.0), 0.0);
    }

    #[test]
    fn the_inverse_cdf_gives_the_known_quantiles() {
        let known = [
            (0.5, 0.0),
            (0.975, 1.959_963_984_540_054),
            (0.9, 1.281_551_565_544_600_4),
            (0.99, 2.326_347_874_040_840_8),
            (0.841_344_746_068_542_9, 1.0),
            (1e-10, -6.361_340_902_404_056),
            (1e-20, -9.262_340_089_798_408),
            (0.025, -1.959_963_984_540_054),
        ];
        for (p, z) in known {
            let ours = quantile(p);
            assert!((ours - z).abs() <= 1e-14 * z.abs().max(1.0), "Φ⁻¹({p}) = {ours}, expected {z}");
        }
    }

    #[test]
    fn the_cdf_gives_the_known_probabilities() {
        // Φ at whole and half sigmas (Abramowitz & Stegun table 26.1, 15 digits).
        let known = [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_542_9),
            (-1.0, 0.158_655_253_931_457_05),
            (1.959_963_984_540_054, 0.975),
            (2.5, 0.993_790_334_674_223_9),
            (3.0, 0.998_650_101_968_369_9),
            (-3.0, 0.001_349_898_031_630_094_6),
        ];
        for (x, p) in known {
            assert!((cdf(x) - p).abs() < 1e-15, "Φ({x}) = {}, expected {p}", cdf(x));
        }
        // The far tail relative to its size, where 1 − Φ would have lost every digit.
        assert!((cdf(-6.0) / 9.865_876_450_376_946e-10 - 1.0).abs() < 1e-12);
        assert!((cdf(-10.0) / 7.619_853_024_160_527e-24 - 1.0).abs() < 1e-12);
        assert_eq!(cdf(f64::INFINITY), 1.0);
        assert_eq!(cdf(f64::NEG_INFINITY), 0.0);
        assert!(cdf(f64::NAN).is_nan());
    }

    #[test]
    fn quantile_and_cdf_invert_each_other() {
        let mut state = 7;
        for _ in 0..10_000 {
            // p on (0, 1), densest in the tails: a uniform raised to a random power.
            let u = ((next(&mut state) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
            let p = if next(&mut state) % 2 == 0 { u * u * u } else { 1.0 - u * u * u };
            let x = quantile(p);
            let back = cdf(x);
            // Φ is accurate to 1e-15 absolutely (the erf series loses relative digits for
            // 2.5σ–4.2σ as erfc = 1 − erf), and relatively in the far tail (the continued
            // fraction, beyond 4.2σ).
            let tail = p.min(1.0 - p);
            let allowed = if tail < 1e-8 { 1e-12 * tail } else { 2e-15 };
            assert!((back - p).abs() <= allowed, "Φ(Φ⁻¹({p})) = {back}");
        }
    }

    #[test]
    fn the_ends_and_outside() {
        assert_eq!(quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(quantile(1.0), f64::INFINITY);
        assert!(quantile(-0.1).is_nan() && quantile(1.1).is_nan() && quantile(f64::NAN).is_nan());
        assert!(portable_ln(-1.0).is_nan() && portable_ln(f64::NAN).is_nan());
        assert_eq!(portable_ln(0.0), f64::NEG_INFINITY);
        assert_eq!(portable_ln(f64::INFINITY), f64::INFINITY);
    }
}
