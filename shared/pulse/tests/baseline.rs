//! The baseline subject against the closed-loop issue's calibration targets, and its golden
//! summary. Eleven beats of the whole circulation take about a minute at Δt = 10 µs (the
//! summary at the paper's 2 µs agrees to four digits; BENCHMARKS.md), so the test runs when
//! RUN_SLOW_TESTS is set (CI sets it). `PULSEFARM_BLESS=1` rewrites the golden file instead of
//! comparing with it — the only way it changes.

use anatomy::Subject;
use pulse::haemodynamics::{baseline_target_misses, summarise, Summary};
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

#[test]
fn the_baseline_meets_its_calibration_targets_and_matches_its_golden_summary() {
    if !slow_tests_enabled() {
        eprintln!("skipped: set RUN_SLOW_TESTS=1 to run the baseline subject");
        return;
    }
    let summary = baseline_summary();
    let entries = summary.entries();
    let value = |key: &str| entries.iter().find(|(k, _)| *k == key).unwrap().1;
    let misses = baseline_target_misses(|key| entries.iter().find(|(k, _)| *k == key).map(|e| e.1));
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
    // The calibrated baseline (issue 29's point, docs/model.md "History matching") misses two of
    // the closed-loop issue's targets, by the amounts docs/model.md reports; any other miss, or
    // either of these two coming back into its band unnoticed, fails here.
    let missed: Vec<&str> = misses.iter().map(|m| m.split(' ').next().unwrap_or("")).collect();
    assert_eq!(missed, KNOWN_MISSES, "the baseline's misses changed:\n{}", misses.join("\n"));
}

/// The targets the calibrated baseline misses (docs/model.md, "History matching": aortic SBP
/// 106–107 mmHg against 110–130, PEP 43 ms against 50–110).
const KNOWN_MISSES: [&str; 2] = ["aortic_sbp_mmhg", "pep_ms"];
