//! A lockstep batch through the farm: one worker slot leases four simulations of the
//! `lockstep-train` preset as one batch and runs them in lockstep, while each stays a job of its
//! own. One lane fails (vdb-4242's subject 113, whose compliant arteries draw a bed's end below
//! its tube law's floor in the first beat at every step: its run and three retries at half the
//! steps fail), one is cancelled mid-run; the other two finish and are recorded, the failing
//! job fails with its own error and log, the cancelled one is released by its own heartbeat.

use std::time::Duration;

use super::harness::{count, farm_dir, poll_until, Coordinator, Worker, FAST_QUEUE};

const STUDY: &str = r#"
name = "farm-lockstep-batch"
seed = 4242
first_index = 112
train_subjects = 4
test_subjects = 0
beats = 3
train_discretization = "lockstep-train"
test_discretization = "lockstep-test"
max_attempts = 3
"#;

#[test]
fn a_batch_with_a_failing_and_a_cancelled_lane_fails_and_cancels_those_jobs_alone() {
    let dir = farm_dir("lockstep-batch");
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let coordinator = Coordinator::serve(&dir, &[&["--study", study.to_str().unwrap()], FAST_QUEUE].concat());
    let job_of = |index: u64| -> i64 {
        (1..=4)
            .find(|id| coordinator.get(&format!("/api/v1/jobs/{id}"))["job"]["subject_index"] == index)
            .unwrap_or_else(|| panic!("no job for subject {index}"))
    };
    let (ok_first, failing, cancelled, ok_last) = (job_of(112), job_of(113), job_of(114), job_of(115));

    let mut worker = Worker::start(&coordinator, "lockstep", &["--slots", "1", "--lanes", "4"]);
    // One slot holds all four leases at once.
    poll_until("the slot to lease a batch of four", Duration::from_secs(30), || {
        let workers = coordinator.get("/api/v1/workers");
        let leased = workers.as_array()?.iter().find(|w| w["worker_id"] == "lockstep")?["leased_jobs"].clone();
        (leased.as_array()?.len() == 4).then_some(())
    });
    let answer = coordinator.post(&format!("/api/v1/jobs/{cancelled}/cancel"), &serde_json::json!({}));
    assert_eq!(answer.status, 200, "{}", answer.body);
    worker.assert_exits_with(0, Duration::from_secs(180));
    let log = worker.log();
    assert!(log.contains("in a lockstep batch of 4"), "{log}");
    assert!(log.contains(&format!("job {cancelled}: cancelled by the coordinator")), "{log}");

    let status = coordinator.status();
    assert_eq!(
        (count(&status, "succeeded"), count(&status, "failed"), count(&status, "cancelled")),
        (2, 1, 1),
        "{status}"
    );
    for job in [ok_first, ok_last] {
        let stored = coordinator.get(&format!("/api/v1/jobs/{job}"));
        assert_eq!(stored["job"]["state"], "succeeded", "{stored}");
        let attempts = stored["attempts"].as_array().unwrap();
        assert_eq!(attempts.len(), 1, "{stored}");
        assert_eq!(stored["result"]["provenance"]["discretization"], "lockstep-train", "{stored}");
        assert!(stored["result"]["targets"]["sbp_mmhg"].as_f64().is_some_and(f64::is_finite), "{stored}");
    }
    // The failing lane failed its own job, at once and for good, with its own error and log.
    let stored = coordinator.get(&format!("/api/v1/jobs/{failing}"));
    assert_eq!(stored["job"]["state"], "failed", "{stored}");
    let attempts = stored["attempts"].as_array().unwrap();
    assert_eq!(attempts.len(), 1, "a permanent failure, not retried: {stored}");
    let error = attempts[0]["error"].as_str().unwrap();
    assert!(error.starts_with("the simulation failed:") && error.contains("the last of 4 runs"), "{error}");
    let tail = attempts[0]["log_tail"].as_str().unwrap();
    assert!(
        tail.contains(&format!("leased job {failing} ")) && !tail.contains(&format!("leased job {ok_first} ")),
        "{tail}"
    );
    // The cancelled lane: its lease released by its heartbeat's answer, nothing stored.
    let stored = coordinator.get(&format!("/api/v1/jobs/{cancelled}"));
    assert_eq!(stored["job"]["state"], "cancelled", "{stored}");
    assert!(stored["result"].is_null(), "{stored}");
    coordinator.assert_finished_and_consistent();
}
