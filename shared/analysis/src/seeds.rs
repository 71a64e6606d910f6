//! Portable keyed seeds: every random choice of the analysis (active sets, bootstrap resamples,
//! the partial jackknife's left-out rows) is a pure function of (study seed, model, rep), so any
//! rep can be recomputed on any machine, in any order, by any farm worker.

/// FNV-1a, 64 bits: a stable hash of a model's name (std's hashers are not stable across releases).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3))
}

/// SplitMix64's finaliser: a bijective mix, so distinct inputs give distinct, well-spread seeds.
pub fn mix(value: u64) -> u64 {
    let mut z = value.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// What a seed of one model is for: each random stream the model draws from gets its own seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedPurpose {
    /// The active-set draw of the fit on the full training set.
    PointActiveSet,
    /// Bootstrap resamples of the training set (rep = bootstrap rep).
    TrainingResample,
    /// Bootstrap resamples of the test set (rep = bootstrap rep).
    TestResample,
    /// The active-set draw of a bootstrap or jackknife refit (rep offset by kind).
    ReplicateActiveSet,
    /// The partial jackknife's choice of left-out training rows.
    JackknifeChoice,
}

/// The seed of one stream of one model: `mix(study seed ⊕ mix(FNV(name)) ⊕ stream)`.
pub fn model_seed(study_seed: u64, model_name: &str, purpose: SeedPurpose) -> u64 {
    mix(study_seed ^ mix(fnv1a(model_name.as_bytes())) ^ mix(purpose as u64 + 1))
}

/// `count` distinct indices below `n` (all of `0..n` when `count ≥ n`), by a partial
/// Fisher–Yates shuffle driven by a SplitMix64 sequence; ascending order.
pub fn distinct_indices(n: usize, count: usize, seed: u64) -> Vec<usize> {
    let mut indices: Vec<usize> = (0..n).collect();
    if count >= n {
        return indices;
    }
    let mut state = seed;
    for i in 0..count {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let remaining = (n - i) as u64;
        // Multiply-shift maps a 64-bit draw onto 0..remaining with negligible bias for n ≪ 2³².
        let draw = ((u128::from(mix(state)) * u128::from(remaining)) >> 64) as usize;
        indices.swap(i, i + draw);
    }
    let mut chosen = indices[..count].to_vec();
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_stable_and_distinct() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c, "the published FNV-1a test vector");
        let a = model_seed(1, "PTT_LCA/ff/aPWV", SeedPurpose::TrainingResample);
        assert_eq!(a, model_seed(1, "PTT_LCA/ff/aPWV", SeedPurpose::TrainingResample));
        assert_ne!(a, model_seed(1, "PTT_LCA/ff/aPWV", SeedPurpose::TestResample));
        assert_ne!(a, model_seed(2, "PTT_LCA/ff/aPWV", SeedPurpose::TrainingResample));
        assert_ne!(a, model_seed(1, "PTT_LCA/p/aPWV", SeedPurpose::TrainingResample));
    }

    #[test]
    fn distinct_indices_are_distinct_in_range_and_reproducible() {
        let chosen = distinct_indices(5222, 500, 7);
        assert_eq!(chosen.len(), 500);
        assert!(chosen.windows(2).all(|w| w[0] < w[1]) && *chosen.last().unwrap() < 5222);
        assert_eq!(chosen, distinct_indices(5222, 500, 7));
        assert_ne!(chosen, distinct_indices(5222, 500, 8));
        assert_eq!(distinct_indices(4, 10, 1), [0, 1, 2, 3]);
    }
}
