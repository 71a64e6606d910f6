//! The portable random streams every draw comes from: SplitMix64 derives a key from (study
//! seed, subject index, parameter family, item), and xoshiro256** (Blackman & Vigna 2018)
//! seeded from that key produces the stream. Uniforms take the top 53 bits; normals are the
//! inverse normal CDF (Wichura 1988, AS 241) of a uniform on the open interval.
//!
//! Bit-identical everywhere: the generators are integer arithmetic, and the floating point
//! uses only IEEE 754 correctly rounded operations (+, −, ×, ÷, √) — the logarithm in the
//! normal's tails is [`portable_ln`], written here from those operations, not the platform's
//! libm, whose last bit may differ between machines. Rust never contracts a·b + c into a fused
//! multiply-add on its own, so the same (seed, index) gives the same subject, to the bit, on
//! every machine and with every dependency version (the one dependency, `random-streams`, is
//! integer arithmetic with no dependencies of its own).

pub use random_streams::splitmix64;
use random_streams::Xoshiro256StarStar;

/// FNV-1a (64 bit) of a name: the item key of a per-segment or per-bed stream, so that a
/// segment's draws do not depend on where it sits in the tables.
pub fn name_key(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |hash, byte| (hash ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// A xoshiro256** stream.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stream {
    generator: Xoshiro256StarStar,
}

impl Stream {
    /// The stream of one parameter family (and item: a segment's or bed's [`name_key`], 0 for
    /// subject-level variables) of subject `index` of the study `seed`. Each key component
    /// passes through SplitMix64 in turn; the four words of state are the next four SplitMix64
    /// outputs from the key, as Vigna recommends for seeding xoshiro.
    pub fn new(seed: u64, index: u64, family: u64, item: u64) -> Stream {
        let mut key = seed;
        for part in [index, family, item] {
            key = splitmix64(&mut key) ^ part;
        }
        let mut key = splitmix64(&mut key);
        Stream::from_splitmix_seed(&mut key)
    }

    /// A stream whose state is four SplitMix64 outputs from `seed` (never all zero: SplitMix64's
    /// output is a bijection of distinct states).
    pub fn from_splitmix_seed(seed: &mut u64) -> Stream {
        Stream { generator: Xoshiro256StarStar::from_splitmix_seed(seed) }
    }

    /// A stream with the given raw state (for the reference vectors of the tests).
    pub fn from_state(state: [u64; 4]) -> Stream {
        Stream { generator: Xoshiro256StarStar::from_state(state) }
    }

    /// xoshiro256**'s next output.
    pub fn next_u64(&mut self) -> u64 {
        self.generator.next_u64()
    }

    /// Uniform on [0, 1): the top 53 bits times 2⁻⁵³ (exact).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on [low, high).
    pub fn uniform_between(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.uniform()
    }

    /// A standard normal: Φ⁻¹ of (k + ½)·2⁻⁵³, k the top 53 bits, so the argument is never 0 or
    /// 1 and |z| < 8.3. One uniform per normal: no hidden state, a fixed cost per draw.
    pub fn standard_normal(&mut self) -> f64 {
        let k = self.next_u64() >> 11;
        inverse_normal_cdf((k as f64 + 0.5) * (1.0 / (1u64 << 53) as f64))
    }

    /// 𝒩(mean, sd).
    pub fn normal(&mut self, mean: f64, sd: f64) -> f64 {
        mean + sd * self.standard_normal()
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
pub fn inverse_normal_cdf(p: f64) -> f64 {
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

    #[test]
    fn splitmix64_matches_its_reference_outputs() {
        // Vigna's splitmix64.c from state 0.
        let mut state = 0;
        assert_eq!(splitmix64(&mut state), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(&mut state), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(splitmix64(&mut state), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn xoshiro_first_output_follows_the_scrambler() {
        // result = rotl(s1·5, 7)·9 = rotl(10, 7)·9 = 11520 for s = (1, 2, 3, 4).
        let mut stream = Stream::from_state([1, 2, 3, 4]);
        assert_eq!(stream.next_u64(), 11520);
        assert_eq!(stream.next_u64(), 0);
    }

    #[test]
    fn ln_agrees_with_the_platform_to_a_few_ulp() {
        let mut stream = Stream::new(1, 2, 3, 4);
        for _ in 0..100_000 {
            let x = f64::from_bits(stream.next_u64() >> 2);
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
            let ours = inverse_normal_cdf(p);
            assert!((ours - z).abs() <= 1e-14 * z.abs().max(1.0), "Φ⁻¹({p}) = {ours}, expected {z}");
        }
    }
}
