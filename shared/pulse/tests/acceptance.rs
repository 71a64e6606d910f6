//! Targets and acceptance filters on synthetic beats with known answers.

use pulse::acceptance::{acceptance, brachial_rejections, targets, Rejection};
use pulse::haemodynamics::MMHG;
use simulate::{BeatRecord, SiteRecord, SITES};

const DT: f64 = 1.0e-3;
const N: usize = 800;

/// A beat whose every site has pressure between `dbp` and `sbp` (mmHg), area `area` and wave
/// speed `speed`, with ejection over the first 300 ms.
fn beat(brachial: (f64, f64), abdominal_area: f64, iliac_area: f64) -> BeatRecord {
    let pressure = |(dbp, sbp): (f64, f64)| -> Vec<f64> {
        (0..N)
            .map(|k| (dbp + (sbp - dbp) * (std::f64::consts::PI * k as f64 / N as f64).sin().powi(2)) * MMHG)
            .collect()
    };
    let site = |name: &str| {
        let (area, speed) = match name {
            "distal_abdominal_aorta" => (abdominal_area, 6.0),
            "left_common_iliac" | "right_common_iliac" => (iliac_area, 6.0),
            "aortic_arch" => (4e-4, 5.0),
            _ => (1e-4, 7.0),
        };
        SiteRecord {
            name: name.into(),
            pressure_pa: if name.contains("brachial") { pressure(brachial) } else { pressure((80.0, 120.0)) },
            flow_m3_s: (0..N).map(|k| if k < 300 { 2.5e-4 } else { 0.0 }).collect(),
            area_m2: vec![area; N],
            wave_speed_m_s: vec![speed; N],
        }
    };
    BeatRecord {
        r_wave_s: 8.0,
        duration_s: N as f64 * DT,
        sample_interval_s: DT,
        sites: SITES.iter().map(|s| site(s.name)).collect(),
        chambers: Vec::new(),
        aortic_valve_flow_m3_s: (0..N).map(|k| if k < 300 { 2.5e-4 } else { 0.0 }).collect(),
    }
}

#[test]
fn targets_are_read_where_the_paper_reads_them() {
    let t = targets(&beat((80.0, 125.0), 1.2e-4, 0.6e-4)).unwrap();
    assert!((t.apwv_m_s - 5.0).abs() < 1e-12);
    assert!((t.dbp_mmhg - 80.0).abs() < 1e-9);
    assert!((t.sbp_mmhg - 120.0).abs() < 1e-3);
    assert!((t.sv_ml - 75.0).abs() < 1e-9);
}

#[test]
fn a_matched_bifurcation_and_normal_brachials_are_accepted() {
    // Y_abd = 2 Y_il: R_f = 0.
    let verdict = acceptance(&beat((80.0, 125.0), 1.2e-4, 0.6e-4), 1060.0).unwrap();
    assert!(verdict.accepted, "{:?}", verdict.reasons);
    assert!(verdict.reflection_coefficient.abs() < 1e-12);
}

#[test]
fn every_failing_criterion_is_recorded() {
    // DBP 35, SBP 210, PP 175 at both arms; Y_abd = 4 Y_il: R_f = (4 − 2)/(4 + 2) = 1/3.
    let verdict = acceptance(&beat((35.0, 210.0), 2.4e-4, 0.6e-4), 1060.0).unwrap();
    assert!(!verdict.accepted);
    assert!((verdict.reflection_coefficient - 1.0 / 3.0).abs() < 1e-12);
    let criteria: Vec<&str> = verdict.reasons.iter().map(Rejection::criterion).collect();
    assert_eq!(criteria.iter().filter(|c| **c == "brachial_dbp_below_40").count(), 2);
    assert_eq!(criteria.iter().filter(|c| **c == "brachial_sbp_above_200").count(), 2);
    assert_eq!(criteria.iter().filter(|c| **c == "brachial_pp_above_100").count(), 2);
    assert!(!criteria.contains(&"brachial_pp_below_25"));
    assert_eq!(criteria.iter().filter(|c| **c == "reflection_coefficient_above_0_3").count(), 1);
    assert!(verdict.reasons.iter().any(|r| r.to_string().contains("left brachial DBP 35.0")));
}

#[test]
fn a_valve_that_never_closes_is_an_error() {
    let mut b = beat((80.0, 125.0), 1.2e-4, 0.6e-4);
    b.aortic_valve_flow_m3_s = vec![1e-4; N];
    assert!(acceptance(&b, 1060.0).unwrap_err().to_string().contains("does not close"));
}

#[test]
fn pulse_pressure_too_low_is_its_own_criterion_and_every_probe_is_reported() {
    let verdict = acceptance(&beat((90.0, 110.0), 1.2e-4, 0.6e-4), 1060.0).unwrap();
    let criteria: Vec<&str> = verdict.reasons.iter().map(Rejection::criterion).collect();
    assert_eq!(criteria, ["brachial_pp_below_25", "brachial_pp_below_25"]);
    assert!(verdict.reasons[0].to_string().contains("left brachial PP 20.0 mmHg < 25"), "{}", verdict.reasons[0]);
    let positions: Vec<f64> = verdict.brachial_probes.iter().map(|p| p.position).collect();
    assert_eq!(positions, [0.25, 0.5, 0.75]);
    for probe in &verdict.brachial_probes {
        assert!((probe.left_sbp_mmhg - 110.0).abs() < 1e-3 && (probe.right_dbp_mmhg - 90.0).abs() < 1e-9);
        assert_eq!(brachial_rejections(probe).len(), 2);
    }
}

#[test]
fn every_rejection_names_one_of_the_listed_criteria() {
    let all = [
        Rejection::BrachialDiastolicTooLow { side: "left", dbp_mmhg: 30.0 },
        Rejection::BrachialSystolicTooHigh { side: "left", sbp_mmhg: 210.0 },
        Rejection::BrachialPulsePressureTooHigh { side: "left", pp_mmhg: 110.0 },
        Rejection::BrachialPulsePressureTooLow { side: "left", pp_mmhg: 20.0 },
        Rejection::ReflectionCoefficientTooLarge { reflection_coefficient: 0.4 },
    ];
    let names: Vec<&str> = all.iter().map(Rejection::criterion).collect();
    assert_eq!(names, pulse::acceptance::CRITERIA);
}
