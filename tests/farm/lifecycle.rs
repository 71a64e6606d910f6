//! Workers against a noop study: the whole study done, a refused token, a second coordinator
//! on the same database.

use std::time::Duration;

use super::harness::{count, farm_dir, Coordinator, Worker, FAST_QUEUE};

fn serve_noop(name: &str, jobs: &str, extra: &[&str]) -> Coordinator {
    let dir = farm_dir(name);
    Coordinator::serve(&dir, &[&["--test-jobs", jobs], FAST_QUEUE, extra].concat())
}

#[test]
fn workers_finish_a_noop_study_and_exit_0_with_every_invariant_holding() {
    let coordinator = serve_noop("noop-study", "200", &[]);
    let mut workers = [
        Worker::start(&coordinator, "study-a", &["--slots", "2"]),
        Worker::start(&coordinator, "study-b", &["--slots", "3"]),
    ];
    for worker in &mut workers {
        worker.assert_exits_with(0, Duration::from_secs(60));
        assert!(worker.log().contains("the study is done"), "{}", worker.log());
    }
    let status = coordinator.status();
    assert_eq!(count(&status, "succeeded"), 200, "{status}");
    for state in ["queued", "leased", "failed", "cancelled"] {
        assert_eq!(count(&status, state), 0, "{state}: {status}");
    }
    let workers_view = coordinator.get("/api/v1/workers");
    let succeeded: u64 = workers_view.as_array().unwrap().iter().map(|w| w["succeeded"].as_u64().unwrap()).sum();
    assert_eq!(succeeded, 200, "{workers_view}");
    for worker in &workers {
        assert_eq!(worker.spooled(), Vec::<String>::new(), "every acknowledged result leaves the spool");
    }
    coordinator.assert_finished_and_consistent();
}

#[test]
fn a_wrong_token_is_refused_and_the_worker_exits_78() {
    let coordinator = serve_noop("wrong-token", "5", &[]);
    let wrong = coordinator.dir.join("wrong.token");
    std::fs::write(&wrong, "0123456789abcdef0123456789abcdef\n").unwrap();
    let mut worker = Worker::start_with_token_file(&coordinator, "wrong-token", &wrong, &[]);
    worker.assert_exits_with(78, Duration::from_secs(20));
    assert!(worker.log().contains("401"), "{}", worker.log());
    let empty = coordinator.dir.join("empty.token");
    std::fs::write(&empty, "\n").unwrap();
    let mut worker = Worker::start_with_token_file(&coordinator, "empty-token", &empty, &[]);
    worker.assert_exits_with(78, Duration::from_secs(20));
    assert!(worker.log().contains("the file is empty"), "{}", worker.log());
    let status = coordinator.status();
    assert_eq!((count(&status, "queued"), count(&status, "leased")), (5, 0), "nothing was leased: {status}");
    coordinator.assert_consistent();
}

#[test]
fn a_second_coordinator_on_the_same_database_is_refused() {
    let coordinator = serve_noop("second-coordinator", "3", &[]);
    let (status, stderr) = coordinator.serve_again_elsewhere();
    assert!(!status.success(), "a second coordinator must not serve the same database: {stderr}");
    assert_eq!(status.code(), Some(3), "exit 3: another coordinator holds the database; {stderr}");
    assert!(stderr.contains("farm.sqlite"), "the refusal names the database: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // The first one is unaffected and finishes the study.
    let mut worker = Worker::start(&coordinator, "second-coordinator", &[]);
    worker.assert_exits_with(0, Duration::from_secs(30));
    assert_eq!(count(&coordinator.status(), "succeeded"), 3);
    coordinator.assert_finished_and_consistent();
}

#[test]
fn permanent_failures_are_not_retried_and_retryable_ones_use_their_attempts() {
    let coordinator = serve_noop(
        "failures",
        "4",
        &["--test-fail", "permanent:0", "--test-fail", "retryable:1", "--max-attempts", "2", "--quarantine-after", "5"],
    );
    let mut worker = Worker::start(&coordinator, "failures", &["--slots", "1"]);
    worker.assert_exits_with(0, Duration::from_secs(30));
    let status = coordinator.status();
    assert_eq!((count(&status, "succeeded"), count(&status, "failed")), (2, 2), "{status}");
    let attempts_of = |subject: u64| {
        let jobs: Vec<serde_json::Value> = (1..=4).map(|id| coordinator.get(&format!("/api/v1/jobs/{id}"))).collect();
        let job = jobs.into_iter().find(|j| j["job"]["subject_index"] == subject).expect("the job exists");
        (job["job"]["state"].as_str().unwrap().to_string(), job["attempts"].as_array().unwrap().len())
    };
    assert_eq!(attempts_of(0), ("failed".to_string(), 1), "a permanent failure is never retried");
    assert_eq!(attempts_of(1), ("failed".to_string(), 2), "a retryable failure uses max_attempts");
    assert!(worker.log().contains("failed (permanent)") && worker.log().contains("failed (retryable)"));
    coordinator.assert_finished_and_consistent();
}

#[test]
fn a_worker_that_fails_job_after_job_is_quarantined_and_exits_78() {
    let coordinator = serve_noop(
        "quarantine",
        "6",
        &["--test-fail", "retryable:0,1,2,3,4,5", "--max-attempts", "10", "--quarantine-after", "3"],
    );
    let mut worker = Worker::start(&coordinator, "quarantine", &["--slots", "1"]);
    worker.assert_exits_with(78, Duration::from_secs(30));
    assert!(worker.log().contains("quarantined (403)"), "{}", worker.log());
    assert_eq!(coordinator.status()["workers"]["quarantined"], 1);
    coordinator.assert_consistent();
}
