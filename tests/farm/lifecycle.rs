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

/// `--log-format json` on both sides: every log line is one JSON object, and each job's lease,
/// result and completion name the job and the worker as keys, on the coordinator and the worker.
#[test]
fn json_logs_name_the_job_and_the_worker_of_every_lease_and_result() {
    let coordinator = serve_noop("json-logs", "6", &["--log-format", "json"]);
    let mut worker = Worker::start(&coordinator, "json-w", &["--slots", "2", "--log-format", "json"]);
    worker.assert_exits_with(0, Duration::from_secs(60));
    let parse = |log: &str, who: &str| -> Vec<serde_json::Value> {
        log.lines()
            .map(|line| {
                serde_json::from_str(line).unwrap_or_else(|e| panic!("{who}: not one JSON object ({e}): {line}"))
            })
            .collect()
    };
    let served = parse(&coordinator.log(), "coordinator");
    let worked = parse(&worker.log(), "worker");
    let with = |events: &[serde_json::Value], message: &str, job: u64| {
        events.iter().any(|e| {
            e["message"] == message && e["job"].as_u64() == Some(job) && e["worker"] == "json-w" && e["level"] == "INFO"
        })
    };
    let mut leased: Vec<u64> =
        served.iter().filter(|e| e["message"] == "leased").filter_map(|e| e["job"].as_u64()).collect();
    leased.sort_unstable();
    leased.dedup();
    assert_eq!(leased.len(), 6, "six jobs leased: {served:?}");
    for job in leased {
        assert!(with(&served, "leased", job), "job {job}'s lease has no worker key: {served:?}");
        assert!(with(&served, "result", job), "no result of job {job} in the coordinator's log: {served:?}");
        let worker_names = worked.iter().any(|e| {
            e["job"].as_u64() == Some(job)
                && e["worker"] == "json-w"
                && e["message"].as_str().is_some_and(|m| m.starts_with(&format!("job {job} complete")))
        });
        assert!(worker_names, "the worker's completion of job {job} has no job and worker keys: {worked:?}");
    }
    coordinator.assert_finished_and_consistent();
}

#[test]
fn a_rust_log_that_does_not_parse_is_refused_at_start_by_both_binaries() {
    let output = std::process::Command::new(crate::coordinator_binary())
        .args(["sample", "--seed", "1", "--index", "0"])
        .env("RUST_LOG", "info,[oops")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("RUST_LOG=\"info,[oops\""), "{stderr}");
    // The worker's bad configuration is 78: a supervisor does not restart it.
    let output = std::process::Command::new(crate::worker_binary())
        .args(["subject", "baseline"])
        .env("RUST_LOG", "info,[oops")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(78));
    assert!(String::from_utf8_lossy(&output.stderr).contains("RUST_LOG=\"info,[oops\""));
}
