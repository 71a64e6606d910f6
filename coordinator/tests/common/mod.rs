//! Shared by the coordinator's integration tests: results in the documented JSON shapes.
// Each test crate uses part of this module.
#![allow(dead_code)]

use std::collections::BTreeMap;

use ppg_sensors::{PAIR_NAMES, SENSOR_KEYS};
use serde_json::{json, Value};

pub fn provenance(worker: &str) -> Value {
    json!({"code_version": "0.1.0", "host": "h", "worker_id": worker, "wall_time_s": 0.5,
           "discretization": "noop", "time_step_s": 0.0, "beats": 0, "elements": 0})
}

/// A simulate result with two waveform sites of the given lengths (`samples` is what it claims).
pub fn simulate_result(samples: usize, site_lengths: [usize; 2]) -> Value {
    let series =
        |n: usize, scale: f64| (0..n).map(|i| scale * (1.0 + (i as f64 * 0.1).sin() * 0.2)).collect::<Vec<f64>>();
    let timing = json!({"ptt_ff_ms": 80.0, "ptt_p_ms": 150.0, "ptt_d_ms": 100.0, "dat_ms": {"missing": "no_notch"},
                        "pat_ff_ms": 120.0, "pat_p_ms": 190.0, "pat_d_ms": 140.0, "pat_dat_ms": {"missing": "no_notch"}});
    let timings: BTreeMap<&str, Value> = SENSOR_KEYS.iter().map(|s| (*s, timing.clone())).collect();
    let difference = json!({"ff_ms": 45.0, "p_ms": 50.0, "d_ms": 47.0, "dat_ms": {"missing": "no_notch"}});
    let differences: BTreeMap<&str, Value> = PAIR_NAMES.iter().map(|d| (*d, difference.clone())).collect();
    let sites: Vec<Value> = ["left_carotid", "right_radial"]
        .iter()
        .zip(site_lengths)
        .map(|(name, n)| json!({"name": name, "pressure_pa": series(n, 1.2e4), "flow_m3_s": series(n, 1e-5), "area_m2": series(n, 3e-5)}))
        .collect();
    json!({"kind": "simulate", "provenance": provenance("w"), "summary": {"aortic_mbp_mmhg": 93.0,
           "brachial_left_sbp_mmhg": 131.0, "brachial_left_dbp_mmhg": 76.0,
           "brachial_right_sbp_mmhg": 130.0, "brachial_right_dbp_mmhg": 76.5},
           "timings": timings, "differences": differences,
           "targets": {"apwv_m_s": 7.1, "dbp_mmhg": 78.0, "sbp_mmhg": 121.0, "sv_ml": 70.0},
           "acceptance": {"accepted": false, "reasons": [{"criterion": "pp_amplification", "detail": "too low"}],
                          "reflection_coefficient": 0.05},
           "path_length_cm": {"LCA": 17.0}, "hr_bpm": 72.0,
           "waveforms": {"sample_interval_s": 0.001, "samples": samples, "sites": sites}})
}

/// `text` as one gzip member.
pub fn gzip(text: &str) -> Vec<u8> {
    use std::io::Write;
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    encoder.write_all(text.as_bytes()).unwrap();
    encoder.finish().unwrap()
}

/// SplitMix64 (`random_streams`) on [0, 1), its top 53 bits: portable test data.
pub fn uniform(state: &mut u64) -> f64 {
    (random_streams::splitmix64(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// A dataset with the LCA columns only: aPWV follows the foot PTT, SV and DBP follow HR.
pub fn synthetic_csv(train: usize, test: usize) -> String {
    let mut state = 5;
    let mut text = String::from(
        "subject,split,accepted,hr_bpm,apwv_m_s,dbp_mmhg,sbp_mmhg,sv_ml,LCA_ptt_ff_ms,LCA_ptt_p_ms,LCA_ptt_d_ms,LCA_ptt_dat_ms\n",
    );
    for i in 0..train + test {
        let mut u = || uniform(&mut state);
        let (ff, hr) = (40.0 + 80.0 * u(), 55.0 + 55.0 * u());
        let split = if i < train { "train" } else { "test" };
        let accepted = i % 10 != 9;
        text.push_str(&format!(
            "{i},{split},{accepted},{hr},{},{},{},{},{ff},{},{},{}\n",
            12.0 - 0.05 * ff + 0.1 * u(),
            50.0 + 0.4 * hr + 3.0 * u(),
            100.0 + 40.0 * u(),
            130.0 - 0.8 * hr + 2.0 * u(),
            100.0 + 100.0 * u(),
            50.0 + 80.0 * u(),
            250.0 + 100.0 * u(),
        ));
    }
    text
}
