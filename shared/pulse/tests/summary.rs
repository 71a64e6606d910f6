//! The haemodynamic summary on a synthetic beat with known answers.

use pulse::haemodynamics::{summarise, MMHG};
use simulate::{BeatRecord, ChamberRecord, SiteRecord, SubjectRun, SITES};

const DT: f64 = 1.0e-4;

/// A 0.8 s beat: ejection as a half-sine of 500 mL/s peak from 80 ms to 380 ms; aortic pressure
/// 80 mmHg falling to its valley at 80 ms, rising to 120 mmHg, then decaying.
fn synthetic_run() -> SubjectRun {
    let n = 8000;
    let t = |k: usize| k as f64 * DT;
    let valve: Vec<f64> = (0..n)
        .map(|k| {
            let s = (t(k) - 0.08) / 0.3;
            if (0.0..=1.0).contains(&s) {
                500e-6 * (std::f64::consts::PI * s).sin()
            } else if s > 1.0 && s < 1.05 {
                -20e-6
            } else {
                0.0
            }
        })
        .collect();
    let pressure: Vec<f64> = (0..n)
        .map(|k| {
            let x = t(k);
            let mmhg = if x < 0.08 {
                82.0 - 25.0 * x
            } else if x < 0.25 {
                80.0 + 40.0 * ((x - 0.08) / 0.17)
            } else {
                120.0 - 40.0 * ((x - 0.25) / 0.55)
            };
            mmhg * MMHG
        })
        .collect();
    let site = |name: &str| SiteRecord {
        name: name.into(),
        pressure_pa: pressure
            .iter()
            .map(|p| {
                if name.contains("brachial") {
                    p * 1.1
                } else if name.contains("pulmonary") {
                    p / 5.0
                } else {
                    *p
                }
            })
            .collect(),
        flow_m3_s: vec![if name.contains("coronary") { 2.0e-6 } else { 0.0 }; n],
        area_m2: vec![1e-4; n],
        wave_speed_m_s: vec![if name == "aortic_arch" { 5.5 } else { 7.0 }; n],
    };
    let chamber = |name: &str, p: f64| ChamberRecord {
        name: name.into(),
        pressure_pa: vec![p * MMHG; n],
        volume_m3: vec![1e-4; n],
    };
    SubjectRun {
        last_beat: BeatRecord {
            r_wave_s: 8.0,
            duration_s: 0.8,
            sample_interval_s: DT,
            sites: SITES.iter().map(|s| site(s.name)).collect(),
            chambers: vec![
                chamber("left_atrium", 8.0),
                chamber("left_ventricle", 10.0),
                chamber("right_atrium", 4.0),
                chamber("right_ventricle", 5.0),
            ],
            aortic_valve_flow_m3_s: valve,
        },
        previous_beat_aortic_pressure_pa: pressure.iter().map(|p| p + 0.4 * MMHG).collect(),
        blood_volume_drift_rel: 1e-13,
        steps: 42,
        elements: 1,
        time_step_s: 1e-5,
        max_substeps: 1,
        element_steps_per_s: 1e5,
        stability_retries: 0,
        first_failure: None,
    }
}

#[test]
fn the_summary_of_a_known_beat() {
    let s = summarise(&synthetic_run()).unwrap();
    let close = |a: f64, b: f64, tol: f64| assert!((a - b).abs() <= tol, "{a} vs {b}");
    close(s.hr_bpm, 75.0, 1e-9);
    // ∫ half-sine = 2/π · peak · duration = 95.49 mL, less the 0.5 mL of back-flow.
    close(s.sv_ml, 2.0 / std::f64::consts::PI * 500.0 * 0.3 - 20.0 * 0.015, 0.3);
    close(s.co_l_min, s.sv_ml * 75.0 / 1000.0, 1e-9);
    close(s.aortic_sbp_mmhg, 120.0, 0.01);
    close(s.aortic_dbp_mmhg, 80.0, 0.01);
    close(s.brachial_left_sbp_mmhg, 132.0, 0.02);
    close(s.pep_ms, 80.0, 0.11);
    close(s.lvet_ms, 300.0, 0.2);
    close(s.time_to_peak_flow_ms, 150.0, 0.2);
    close(s.peak_aortic_flow_ml_s, 500.0, 0.01);
    close(s.regurgitant_volume_ml, 20.0 * 0.015, 0.01);
    close(s.apwv_m_s, 5.5, 1e-12);
    close(s.lvedp_mmhg, 10.0, 1e-9);
    close(s.ra_mean_mmhg, 4.0, 1e-9);
    close(s.pa_sbp_mmhg, 24.0, 0.01);
    close(s.coronary_flow_fraction, 2.0 * 2.0 * 0.8 / s.sv_ml, 1e-3);
    close(s.periodicity_rel, 0.4 / 40.0, 1e-9);
}

#[test]
fn a_run_without_samples_is_an_error_not_a_panic() {
    let mut run = synthetic_run();
    for site in &mut run.last_beat.sites {
        site.pressure_pa.truncate(3);
    }
    assert!(summarise(&run).is_err());
    let mut run = synthetic_run();
    run.last_beat.sites.retain(|s| s.name != "aortic_arch");
    assert!(summarise(&run).unwrap_err().to_string().contains("aortic_arch"));
}

#[test]
fn the_ms2015_bands_read_differences_of_the_summary() {
    use pulse::haemodynamics::{ms2015_band_misses, MS2015_BASELINE_BANDS};
    let summary = std::collections::BTreeMap::from([
        ("sv_ml", 80.0),
        ("co_l_min", 6.0),
        ("peak_aortic_flow_ml_s", 520.0),
        ("lvet_ms", 285.0),
        ("time_to_peak_flow_ms", 80.0),
        ("regurgitant_volume_ml", 1.3),
        ("aortic_mbp_mmhg", 100.0),
        ("radial_left_mbp_mmhg", 79.9),
        ("femoral_right_mbp_mmhg", 96.0),
        ("radial_left_sbp_mmhg", 98.0),
        ("aortic_sbp_mmhg", 115.0),
    ]);
    let value = |key: &str| summary.get(key).copied();
    let fall = MS2015_BASELINE_BANDS.iter().find(|b| b.name == "radial_mbp_fall_mmhg").unwrap();
    assert!((fall.value(value).unwrap() - 20.1).abs() < 1e-9);
    let misses = ms2015_band_misses(value);
    assert_eq!(misses.len(), 2, "{misses:?}");
    assert!(misses[0].starts_with("radial_mbp_fall_mmhg = 20.1000 outside [-inf, 5]"), "{misses:?}");
    assert!(misses[1].starts_with("radial_sbp_amplification_mmhg = -17.0000 outside [0, inf]"), "{misses:?}");
    assert!(ms2015_band_misses(|_| None).iter().all(|m| m.ends_with("not in the summary")));
}
