//! The portable random streams every draw comes from: SplitMix64 derives a key from (study
//! seed, subject index, parameter family, item), and xoshiro256** (Blackman & Vigna 2018)
//! seeded from that key produces the stream. Uniforms take the top 53 bits; normals are the
//! inverse normal CDF (Wichura 1988, AS 241) of a uniform on the open interval.
//!
//! Bit-identical everywhere: the generators are integer arithmetic, and the floating point
//! uses only IEEE 754 correctly rounded operations (+, −, ×, ÷, √) — Φ⁻¹ is
//! `normal_distribution::quantile`, whose logarithm in the tails is written from those
//! operations, not the platform's libm, whose last bit may differ between machines. Rust never
//! contracts a·b + c into a fused multiply-add on its own, so the same (seed, index) gives the
//! same subject, to the bit, on every machine and with every dependency version (the two
//! dependencies, `random-streams` and `normal-distribution`, are integer and IEEE arithmetic with
//! no dependencies of their own).

use normal_distribution::quantile as inverse_normal_cdf;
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
}
