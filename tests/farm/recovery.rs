//! Recovery: a job that crashes its worker every time ends `failed` after its attempts (not in
//! a loop), and a coordinator killed −9 mid-study and restarted loses nothing.

use std::time::{Duration, Instant};

use super::harness::{count, farm_dir, poll_until, Coordinator, Worker, FAST_QUEUE};

#[test]
fn a_job_that_crashes_its_worker_every_time_ends_failed_after_its_attempts() {
    let dir = farm_dir("crash-every-time");
    let coordinator = Coordinator::serve(
        &dir,
        &[&["--test-jobs", "4", "--test-fail", "crash:2", "--max-attempts", "3"], FAST_QUEUE].concat(),
    );
    // The supervisor's loop (systemd Restart=, a Slurm requeue): start the worker again, with
    // the same spool, whenever it dies, until it exits 0 because the study is done. (A crash can
    // also take down the upload of the job before, still in flight: the spool resends it.)
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut crashes = 0;
    loop {
        assert!(Instant::now() < deadline, "the study never finished; {crashes} crashes");
        let mut worker = Worker::start(&coordinator, "crash", &["--slots", "1"]);
        let status = worker.wait(Duration::from_secs(30));
        if status.success() {
            break;
        }
        assert!(
            status.code().is_none(),
            "a crash is an abort (a signal), not an exit code: {status}\n{}",
            worker.log()
        );
        assert!(worker.log().contains("told to crash"), "{}", worker.log());
        crashes += 1;
    }
    assert_eq!(crashes, 3, "one crash per attempt, max_attempts = 3");
    let status = coordinator.status();
    assert_eq!((count(&status, "succeeded"), count(&status, "failed")), (3, 1), "{status}");
    let failures = coordinator.get("/api/v1/failures");
    assert!(!failures.as_array().unwrap().is_empty(), "the failed job is listed: {failures}");
    coordinator.assert_finished_and_consistent();
}

#[test]
fn a_coordinator_killed_mid_study_and_restarted_loses_nothing() {
    let dir = farm_dir("coordinator-restart");
    let jobs = 400;
    let mut coordinator = Coordinator::serve(&dir, &[&["--test-jobs", &jobs.to_string()], FAST_QUEUE].concat());
    let mut workers = [
        Worker::start(&coordinator, "restart-a", &["--slots", "2"]),
        Worker::start(&coordinator, "restart-b", &["--slots", "2"]),
    ];
    coordinator.wait_for_status("some progress", Duration::from_secs(30), |s| count(s, "succeeded") >= 40);
    coordinator.kill();
    // The workers notice (lease and upload errors) and keep their finished results spooled.
    poll_until("the workers to see the coordinator gone", Duration::from_secs(20), || {
        workers.iter().all(|w| w.log().contains("failed, re")).then_some(())
    });
    coordinator.start();
    for worker in &mut workers {
        worker.assert_exits_with(0, Duration::from_secs(90));
        assert_eq!(worker.spooled(), Vec::<String>::new(), "{}", worker.log());
    }
    let status = coordinator.status();
    assert_eq!(count(&status, "succeeded"), jobs, "{status}");
    assert_eq!(count(&status, "failed"), 0, "{status}");
    coordinator.assert_finished_and_consistent();
}

#[test]
fn a_worker_that_loses_the_coordinator_exits_75_and_resends_its_spool_when_started_again() {
    let dir = farm_dir("unreachable");
    let jobs = 300;
    let mut coordinator = Coordinator::serve(&dir, &[&["--test-jobs", &jobs.to_string()], FAST_QUEUE].concat());
    let mut worker = Worker::start(&coordinator, "unreachable", &["--slots", "4", "--unreachable-budget-s", "1"]);
    coordinator.wait_for_status("some progress", Duration::from_secs(30), |s| count(s, "succeeded") >= 20);
    coordinator.kill();
    worker.assert_exits_with(75, Duration::from_secs(20));
    assert!(worker.log().contains("has not answered for"), "{}", worker.log());
    let spooled = worker.spooled().len();
    coordinator.start();
    let mut worker = Worker::start(&coordinator, "unreachable", &["--slots", "4"]);
    worker.assert_exits_with(0, Duration::from_secs(60));
    if spooled > 0 {
        assert!(worker.log().contains(&format!("resending {spooled} result(s)")), "{}", worker.log());
    }
    assert_eq!(worker.spooled(), Vec::<String>::new());
    assert_eq!(count(&coordinator.status(), "succeeded"), jobs);
    coordinator.assert_finished_and_consistent();
}
