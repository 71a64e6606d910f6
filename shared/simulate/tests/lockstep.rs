//! Subjects of the lockstep presets run in batches give, each, exactly what they give alone:
//! the same record, the same steps and retries, the same error — whatever the batch's width,
//! the order of the subjects, and the failing subject among them.

use anatomy::Subject;
use population::{sample_subject, PopulationSpec};
use std::cell::Cell;

use simulate::{
    run_subject, run_subjects, run_subjects_as_they_end, Preset, SubjectEvents, SubjectRun, SubjectRunError,
};

/// A sampled subject cut to its first `beats` beats (a short run, the same physics).
fn sampled(seed: u64, index: u64, beats: usize) -> Subject {
    let mut subject = sample_subject(&PopulationSpec::default(), seed, index).expect("a subject");
    subject.beats.truncate(beats);
    subject
}

fn same(a: &Result<SubjectRun, SubjectRunError>, b: &Result<SubjectRun, SubjectRunError>) -> bool {
    match (a, b) {
        (Ok(a), Ok(b)) => {
            let bits = |run: &SubjectRun| {
                let mut bits: Vec<u64> =
                    run.last_beat.sites.iter().flat_map(|s| s.pressure_pa.iter().map(|p| p.to_bits())).collect();
                bits.extend(run.last_beat.chambers.iter().flat_map(|c| c.volume_m3.iter().map(|v| v.to_bits())));
                bits.extend(run.previous_beat_aortic_pressure_pa.iter().map(|p| p.to_bits()));
                bits.push(run.blood_volume_drift_rel.to_bits());
                bits
            };
            a == b && bits(a) == bits(b)
        }
        (Err(a), Err(b)) => a.to_string() == b.to_string(),
        _ => false,
    }
}

fn slow_tests_enabled() -> bool {
    std::env::var_os("RUN_SLOW_TESTS").is_some_and(|v| v != "0")
}

/// Runs the subjects alone and in batches of each width; every result must be the same.
fn check_batches_against_alone(subjects: &[Subject], widths: &[usize]) -> Vec<Result<SubjectRun, SubjectRunError>> {
    let settings = Preset::LockstepTrain.settings();
    let alone: Vec<_> = subjects.iter().map(|s| run_subject(s, &settings, &mut |_| {})).collect();
    for &lanes in widths {
        let mut reported = vec![0.0f64; subjects.len()];
        let batched = run_subjects(subjects, &settings, lanes, &mut |i, f| reported[i] = reported[i].max(f));
        for (i, (a, b)) in alone.iter().zip(&batched).enumerate() {
            assert!(same(a, b), "{lanes} lanes: subject {i} differs: {:?} vs {:?}", a.as_ref().err(), b.as_ref().err());
            if a.is_ok() {
                assert_eq!(reported[i], 1.0, "subject {i}'s progress ends at 1");
            }
        }
    }
    alone
}

#[test]
fn subjects_in_lockstep_batches_are_bit_for_bit_their_runs_alone() {
    // Two sampled subjects of three beats in two lanes (other heart rates and stiffnesses), one
    // with too few beats (refused before it runs) and one whose compliant arteries draw a bed's
    // end below its tube law's floor in the first beat at every step (vdb-4242's subject 113,
    // docs/model.md): its lane fails, it is run again at half the steps three times, and fails
    // for good, while the other runs on.
    let subjects = vec![sampled(2026, 0, 3), sampled(2026, 6, 1), sampled(4242, 113, 3), sampled(2026, 1, 3)];
    let alone = check_batches_against_alone(&subjects, &[2]);
    assert!(matches!(alone[1], Err(SubjectRunError::Settings(_))), "{:?}", alone[1].as_ref().err());
    assert!(matches!(alone[2], Err(SubjectRunError::Retried { runs: 4, .. })), "{:?}", alone[2].as_ref().err());
    assert_eq!(alone.iter().filter(|r| r.is_ok()).count(), 2);
}

#[test]
fn whole_sampled_subjects_in_batches_of_four_lanes_are_their_runs_alone() {
    if !slow_tests_enabled() {
        eprintln!("skipped: set RUN_SLOW_TESTS=1 to run six whole subjects in lockstep");
        return;
    }
    // Six subjects in four lanes: both stages full, refilled, then drained.
    let subjects: Vec<Subject> = (0..6).map(|index| sampled(2026, index, usize::MAX)).collect();
    let alone = check_batches_against_alone(&subjects, &[4]);
    assert!(alone.iter().all(|r| r.is_ok()));
}

#[test]
fn presets_that_do_not_run_in_lockstep_run_one_after_the_other() {
    let subjects = vec![sampled(2026, 0, 2)];
    let settings = Preset::FastTrain.settings();
    let batched = run_subjects(&subjects, &settings, 4, &mut |_, _| {});
    assert!(same(&batched[0], &run_subject(&subjects[0], &settings, &mut |_| {})));
}

#[test]
fn a_subject_no_longer_wanted_leaves_its_lane_without_a_result_and_the_others_run_on() {
    // A farm worker's batch whose middle job is cancelled a third of the way through its beats:
    // the other two end with their runs alone, each handed over once, the cancelled one never
    // (its lane freed for the third). Two beats each: a short run, the same physics.
    let subjects = vec![sampled(2026, 0, 2), sampled(2026, 1, 2), sampled(2026, 2, 2)];
    let settings = Preset::LockstepTrain.settings();
    let cancelled = Cell::new(false);
    let mut last_progress = [0.0f64; 3];
    let mut ended = Vec::new();
    run_subjects_as_they_end(
        &subjects,
        &settings,
        2,
        SubjectEvents {
            wanted: &|i| !(i == 1 && cancelled.get()),
            progress: &mut |i, f| {
                last_progress[i] = f;
                if i == 1 && f > 0.33 {
                    cancelled.set(true);
                }
            },
            ended: &mut |i, result| ended.push((i, result)),
        },
    );
    assert!(cancelled.get(), "subject 1 got a third of the way");
    assert!(last_progress[1] < 0.5, "subject 1 stopped soon after: {}", last_progress[1]);
    let mut indices: Vec<usize> = ended.iter().map(|(i, _)| *i).collect();
    indices.sort_unstable();
    assert_eq!(indices, [0, 2], "each wanted subject ends once, the dropped one never");
    for (i, result) in &ended {
        let alone = run_subject(&subjects[*i], &settings, &mut |_| {});
        assert!(same(result, &alone), "subject {i} differs from its run alone");
    }
}
