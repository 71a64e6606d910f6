//! The portable generator behind the active-set draw and the bootstrap resamples: SplitMix64
//! (Steele, Lea & Flood 2014) turns (seed, stream) into a key and seeds xoshiro256** (Blackman &
//! Vigna 2018). Integer arithmetic only, so the same seed gives the same indices on every machine
//! and with every dependency version.

use random_streams::{splitmix64, Xoshiro256StarStar};

/// The key domain of the active-set draw ("active" in ASCII).
const ACTIVE_SET_DOMAIN: u64 = 0x6163_7469_7665;
/// The key domain of the bootstrap resamples ("resample" in ASCII).
pub(crate) const RESAMPLE_DOMAIN: u64 = 0x7265_7361_6d70_6c65;

/// A xoshiro256** stream.
#[derive(Clone, Debug)]
pub(crate) struct Stream {
    generator: Xoshiro256StarStar,
}

impl Stream {
    /// The stream of (`seed`, `domain`, `item`): each key part passes through SplitMix64 in turn,
    /// and the next four SplitMix64 outputs are the state, as Vigna recommends for seeding xoshiro.
    /// `domain` keeps the active-set draw and the bootstrap resamples apart for the same seed.
    pub(crate) fn new(seed: u64, domain: u64, item: u64) -> Stream {
        let mut key = seed;
        for part in [domain, item] {
            let mut state = key ^ part;
            key = splitmix64(&mut state);
        }
        Stream { generator: Xoshiro256StarStar::from_splitmix_seed(&mut key) }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.generator.next_u64()
    }

    /// A uniform integer in 0..bound without modulo bias (Lemire's multiply-and-reject).
    pub(crate) fn below(&mut self, bound: usize) -> usize {
        let bound = bound as u64;
        let threshold = bound.wrapping_neg() % bound;
        loop {
            let product = (self.next_u64() as u128) * (bound as u128);
            if (product as u64) >= threshold {
                return (product >> 64) as usize;
            }
        }
    }
}

/// `size` distinct indices of 0..n drawn without replacement (a partial Fisher–Yates shuffle),
/// sorted so the active set keeps the training order.
pub(crate) fn sample_without_replacement(n: usize, size: usize, seed: u64) -> Vec<usize> {
    let mut stream = Stream::new(seed, ACTIVE_SET_DOMAIN, 0);
    let mut indices: Vec<usize> = (0..n).collect();
    for i in 0..size.min(n) {
        let j = i + stream.below(n - i);
        indices.swap(i, j);
    }
    indices.truncate(size.min(n));
    indices.sort_unstable();
    indices
}
