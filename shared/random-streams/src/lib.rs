//! The portable integer generators behind every keyed draw in pulsefarm: SplitMix64 (Steele, Lea
//! & Flood 2014) to turn keys into seeds, and xoshiro256** (Blackman & Vigna 2018) for the
//! streams. Integer arithmetic only, no dependencies: the same seed gives the same numbers on
//! every machine. How a key is built from (seed, index, …) and how numbers become uniforms,
//! normals or indices is each user's own (`population::random`, `learn`'s resamples).

/// 2⁶⁴/φ, the increment of SplitMix64.
const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 output function (Stafford's "Mix13").
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One step of SplitMix64 from `state`: the next state's output.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(GOLDEN_GAMMA);
    mix(*state)
}

/// A xoshiro256** generator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Xoshiro256StarStar {
    state: [u64; 4],
}

impl Xoshiro256StarStar {
    /// State = four SplitMix64 outputs from `seed`, as Vigna recommends (never all zero:
    /// SplitMix64's output is a bijection of distinct states).
    pub fn from_splitmix_seed(seed: &mut u64) -> Self {
        Xoshiro256StarStar { state: [splitmix64(seed), splitmix64(seed), splitmix64(seed), splitmix64(seed)] }
    }

    /// The given raw state (for reference vectors).
    pub fn from_state(state: [u64; 4]) -> Self {
        Xoshiro256StarStar { state }
    }

    /// The next output.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
}
