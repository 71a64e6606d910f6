//! The baseline subject against the closed-loop issue's calibration targets, and its golden
//! summary. Eleven beats of the whole circulation take about a minute at Δt = 10 µs (the
//! summary at the paper's 2 µs agrees to four digits; BENCHMARKS.md), so the test runs when
//! RUN_SLOW_TESTS is set (CI sets it). `PULSEFARM_BLESS=1` rewrites the golden file instead of
//! comparing with it — the only way it changes.

use anatomy::Subject;
use pulse::haemodynamics::{summarise, Summary};
use simulate::{run_subject, RunSettings};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/baseline_summary.csv");

fn slow_tests_enabled() -> bool {
    std::env::var_os("RUN_SLOW_TESTS").is_some_and(|v| v != "0")
}

fn baseline_summary() -> Summary {
    let settings = RunSettings::paper_train().with_time_step(1.0e-5).unwrap();
    let run = run_subject(&Subject::baseline(), &settings, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    summarise(&run).unwrap()
}

/// (key, low, high): the closed-loop issue's targets for the baseline at HR 75.
const TARGETS: &[(&str, f64, f64)] = &[
    ("sv_ml", 75.0, 91.0),
    ("co_l_min", 5.6, 6.8),
    ("peak_aortic_flow_ml_s", 467.0, 587.0),
    ("time_to_peak_flow_ms", 65.0, 95.0),
    ("lvet_ms", 257.0, 307.0),
    ("regurgitant_volume_ml", 0.5, 3.0),
    ("aortic_sbp_mmhg", 110.0, 130.0),
    ("aortic_dbp_mmhg", 70.0, 90.0),
    ("lvedp_mmhg", 8.0, 12.0),
    ("ra_mean_mmhg", 2.0, 6.0),
    ("pa_sbp_mmhg", 20.0, 30.0),
    ("pa_dbp_mmhg", 5.0, 15.0),
    ("pep_ms", 50.0, 110.0),
    ("apwv_m_s", 4.0, 7.0),
    ("coronary_flow_fraction", 0.03, 0.06),
    ("periodicity_rel", 0.0, 0.01),
    ("aortic_flow_rms_rel", 0.0, 0.15),
];

#[test]
fn the_baseline_meets_its_calibration_targets_and_matches_its_golden_summary() {
    if !slow_tests_enabled() {
        eprintln!("skipped: set RUN_SLOW_TESTS=1 to run the baseline subject");
        return;
    }
    let summary = baseline_summary();
    let entries = summary.entries();
    let value = |key: &str| entries.iter().find(|(k, _)| *k == key).unwrap().1;
    let misses: Vec<String> = TARGETS
        .iter()
        .filter(|(key, low, high)| !(low..=high).contains(&&value(key)))
        .map(|(key, low, high)| format!("{key} = {:.4} outside [{low}, {high}]", value(key)))
        .collect();
    let brachial_pp = value("brachial_left_sbp_mmhg") - value("brachial_left_dbp_mmhg");
    let aortic_pp = value("aortic_sbp_mmhg") - value("aortic_dbp_mmhg");
    assert!(brachial_pp > aortic_pp, "brachial PP {brachial_pp} must exceed aortic PP {aortic_pp}");
    assert!(value("blood_volume_drift_rel").abs() <= 1e-6);
    if std::env::var_os("PULSEFARM_BLESS").is_some() {
        let text: String = std::iter::once("key,value\n".to_string())
            .chain(entries.iter().map(|(k, v)| format!("{k},{v:.10e}\n")))
            .collect();
        std::fs::create_dir_all(std::path::Path::new(GOLDEN).parent().unwrap()).unwrap();
        std::fs::write(GOLDEN, text).unwrap();
    } else {
        let golden =
            std::fs::read_to_string(GOLDEN).expect("the golden summary exists (bless it with PULSEFARM_BLESS=1)");
        for line in golden.lines().skip(1) {
            let (key, stored) = line.split_once(',').unwrap();
            let stored: f64 = stored.parse().unwrap();
            let now = value(key);
            // Bit-identical on x86-64 (scalar and vector kernels agree); the tolerance allows
            // other platforms' libm and summation order.
            let tolerance = 1e-6 * stored.abs().max(1e-3);
            assert!((now - stored).abs() <= tolerance, "{key}: {now} vs golden {stored}");
        }
    }
    assert!(misses.is_empty(), "baseline misses its targets:\n{}", misses.join("\n"));
}
