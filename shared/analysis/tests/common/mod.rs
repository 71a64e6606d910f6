//! A synthetic subjects dataset with known relationships, for the evaluation and end-to-end tests.
//!
//! At LCA: the foot PTT carries aPWV (aPWV = 12 − 0.05·PTT_ff + small noise), HR carries SV and
//! DBP, the peak, steepest rise and notch are noise; the LCA–Fem differences are noise too.

#![allow(dead_code)]

use analysis::{Dataset, Split, SubjectRecord};
use std::collections::BTreeMap;

/// A small portable generator (SplitMix64) for test data.
pub struct TestRandom(u64);

impl TestRandom {
    pub fn new(seed: u64) -> Self {
        TestRandom(seed)
    }

    /// Uniform on [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn between(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.uniform()
    }
}

/// `train` + `test` subjects; every `rejected_every`-th is not accepted, and subject 3 lacks its
/// dicrotic notch.
pub fn synthetic_dataset(train: usize, test: usize, rejected_every: usize, seed: u64) -> Dataset {
    let mut random = TestRandom::new(seed);
    let records: Vec<SubjectRecord> = (0..train + test)
        .map(|i| {
            let ptt_ff = random.between(40.0, 120.0);
            let hr = random.between(55.0, 110.0);
            let mut values = BTreeMap::new();
            values.insert("LCA_ptt_ff_ms".to_string(), ptt_ff);
            values.insert("LCA_ptt_p_ms".to_string(), random.between(100.0, 200.0));
            values.insert("LCA_ptt_d_ms".to_string(), random.between(50.0, 130.0));
            if i != 3 {
                values.insert("LCA_ptt_dat_ms".to_string(), random.between(250.0, 350.0));
            }
            for fiducial in ["ff", "p", "d", "dat"] {
                values.insert(format!("LCA_Fem_ptt_{fiducial}_ms"), random.between(20.0, 80.0));
            }
            values.insert("hr_bpm".to_string(), hr);
            values.insert("apwv_m_s".to_string(), 12.0 - 0.05 * ptt_ff + random.between(-0.1, 0.1));
            values.insert("sv_ml".to_string(), 130.0 - 0.8 * hr + random.between(-2.0, 2.0));
            values.insert("dbp_mmhg".to_string(), 50.0 + 0.4 * hr + random.between(-3.0, 3.0));
            values.insert("sbp_mmhg".to_string(), random.between(100.0, 140.0));
            values.insert("heart.e_max".to_string(), random.between(1.0, 3.0));
            SubjectRecord {
                subject: format!("{}", 1000 + i),
                split: if i < train { Split::Train } else { Split::Test },
                accepted: rejected_every == 0 || i % rejected_every != rejected_every - 1,
                values,
            }
        })
        .collect();
    Dataset::from_records(&records).expect("a valid synthetic dataset")
}
