//! The fast presets end to end on a short run of the baseline: the last beat runs at the
//! recording phase's plan, local time stepping is in use, blood volume is conserved across the
//! change of step, and the record is complete.

use anatomy::{adult_circulation, Subject, Tables};
use circulation::plan_time_steps;
use simulate::{run_subject, Preset, FAST_BOUNDS, FAST_MAX_SUBSTEPS, FAST_RECORD};

fn baseline_with_beats(beats: usize) -> Subject {
    let mut subject = Subject::baseline();
    let last = *subject.beats.last().unwrap();
    subject.beats.resize(beats, last);
    subject
}

#[test]
fn a_fast_run_settles_then_records_at_its_own_plan_and_conserves_blood() {
    let subject = baseline_with_beats(3);
    let settings = Preset::FastTrain.settings();
    let run = run_subject(&subject, &settings, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let network = adult_circulation(&Tables::load().unwrap(), &subject, &settings.mesh).unwrap();
    let record =
        plan_time_steps(&network, &FAST_BOUNDS, FAST_RECORD.scheme, FAST_RECORD.largest_step_s, FAST_MAX_SUBSTEPS)
            .unwrap();
    assert_eq!(run.time_step_s, record.time_step_s);
    assert!(run.max_substeps >= 4, "the circle of Willis takes substeps: {}", run.max_substeps);
    assert_eq!(run.stability_retries, 0);
    assert!(run.blood_volume_drift_rel.abs() < 1e-11, "drift {:e}", run.blood_volume_drift_rel);
    let beat = &run.last_beat;
    let expected = (beat.duration_s / beat.sample_interval_s).floor() as usize;
    for site in &beat.sites {
        assert_eq!(site.pressure_pa.len(), expected, "{}", site.name);
        assert!(site.pressure_pa.iter().all(|p| p.is_finite()), "{}", site.name);
    }
    assert_eq!(run.previous_beat_aortic_pressure_pa.len(), expected);
}

#[test]
fn the_fast_presets_take_no_fixed_time_step_and_name_the_ones_that_do() {
    let message = Preset::FastTest.settings().with_time_step(1e-5).unwrap_err();
    assert!(message.contains("fast-test") && message.contains("paper-train"), "{message}");
    assert!(Preset::PaperTrain.settings().with_time_step(2e-4).is_err(), "above the recording interval");
    assert!(Preset::PaperTrain.settings().with_time_step(-1.0).is_err());
    assert!(Preset::PaperTrain.settings().with_time_step(1e-5).is_ok());
    for preset in Preset::ALL {
        assert_eq!(Preset::from_name(preset.name()), Some(preset));
    }
}
