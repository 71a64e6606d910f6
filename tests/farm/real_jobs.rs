//! Real subjects through the farm, with the faults that need a job that takes a while: a job
//! cancelled mid-simulation (the worker stops it and goes on), a worker drained by SIGTERM
//! mid-simulation (exit 0, the job released, no attempt used), one
//! killed −9 mid-simulation (the lease expires, the job is re-run), one paused (SIGSTOP) past its
//! lease and resumed (its heartbeat is refused, it stops and leases again), and finally the
//! result itself: the database row of a real run.
//!
//! The subject runs two beats at Δt = 10⁻⁵ s (a smoke run, not the paper's discretization):
//! about ten seconds per run in the optimised test build.

use std::time::Duration;

use serde_json::Value;

use super::harness::{count, farm_dir, poll_until, signal, Coordinator, Worker, FAST_QUEUE};

const STUDY: &str = r#"
name = "farm-system-test"
seed = 20190101
train_subjects = 2
test_subjects = 0
beats = 2
train_discretization = "paper-train"
test_discretization = "paper-test"
max_attempts = 5
time_step_s = 1e-5
"#;

/// Waits until `worker` holds a job other than `except` and returns its id.
fn wait_until_leased_by(coordinator: &Coordinator, worker: &str, except: Option<i64>) -> i64 {
    poll_until(&format!("{worker} to lease a job"), Duration::from_secs(30), || {
        let workers = coordinator.get("/api/v1/workers");
        let mine = workers.as_array()?.iter().find(|w| w["worker_id"] == worker)?.clone();
        let mut leased = mine["leased_jobs"].as_array()?.iter().filter_map(|id| id.as_i64());
        leased.find(|id| Some(*id) != except)
    })
}

fn attempts(coordinator: &Coordinator, job: i64) -> Vec<Value> {
    coordinator.get(&format!("/api/v1/jobs/{job}"))["attempts"].as_array().cloned().unwrap_or_default()
}

fn outcomes(coordinator: &Coordinator, job: i64) -> Vec<String> {
    attempts(coordinator, job).iter().map(|a| a["outcome"].as_str().unwrap_or("?").to_string()).collect()
}

#[test]
fn real_subjects_survive_cancel_drain_kill_and_pause_and_are_recorded_once() {
    let dir = farm_dir("real-subject");
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let coordinator = Coordinator::serve(&dir, &[&["--study", study.to_str().unwrap()], FAST_QUEUE].concat());

    // Cancelled mid-simulation: the worker hears it on a heartbeat, stops, and takes the other job.
    let mut drained = Worker::start(&coordinator, "real-drained", &["--slots", "1"]);
    let cancelled = wait_until_leased_by(&coordinator, "real-drained", None);
    let answer = coordinator.post(&format!("/api/v1/jobs/{cancelled}/cancel"), &serde_json::json!({}));
    assert_eq!(answer.status, 200, "{}", answer.body);
    let job = wait_until_leased_by(&coordinator, "real-drained", Some(cancelled));
    assert!(drained.log().contains("cancelled by the coordinator"), "{}", drained.log());

    // SIGTERM mid-simulation: released at once, not failed, and no attempt used.
    signal(drained.pid(), "TERM");
    drained.assert_exits_with(0, Duration::from_secs(20));
    assert!(drained.log().contains("released"), "{}", drained.log());
    assert_eq!(outcomes(&coordinator, job), ["released"]);
    assert_eq!(count(&coordinator.status(), "queued"), 1);

    // kill −9 mid-simulation: the lease expires and the reaper puts the job back.
    let mut killed = Worker::start(&coordinator, "real-killed", &["--slots", "1"]);
    assert_eq!(wait_until_leased_by(&coordinator, "real-killed", None), job);
    killed.kill();
    coordinator
        .wait_for_status("the killed worker's lease to expire", Duration::from_secs(20), |s| count(s, "queued") == 1);
    assert_eq!(outcomes(&coordinator, job), ["released", "expired"]);

    // Paused past the lease, then resumed: the stale heartbeat is refused, the worker stops that
    // run, leases the job again and finishes it.
    let mut paused = Worker::start(&coordinator, "real-paused", &["--slots", "1"]);
    assert_eq!(wait_until_leased_by(&coordinator, "real-paused", None), job);
    signal(paused.pid(), "STOP");
    coordinator
        .wait_for_status("the paused worker's lease to expire", Duration::from_secs(20), |s| count(s, "queued") == 1);
    signal(paused.pid(), "CONT");
    paused.assert_exits_with(0, Duration::from_secs(120));
    assert!(paused.log().contains("lease lost"), "{}", paused.log());
    assert_eq!(outcomes(&coordinator, job), ["released", "expired", "expired", "succeeded"]);

    let status = coordinator.status();
    assert_eq!((count(&status, "succeeded"), count(&status, "cancelled")), (1, 1), "{status}");
    let stored = coordinator.get(&format!("/api/v1/jobs/{job}"));
    let result = &stored["result"];
    assert_eq!(result["kind"], "simulate", "{stored}");
    assert_eq!(result["provenance"]["worker_id"], "real-paused");
    assert_eq!(result["provenance"]["time_step_s"].as_f64(), Some(1e-5));
    for key in ["apwv_m_s", "dbp_mmhg", "sbp_mmhg", "sv_ml"] {
        assert!(result["targets"][key].as_f64().is_some_and(f64::is_finite), "{key}: {result}");
    }
    for site in ["LCA", "RCA", "LRad", "RRad", "RFem", "LFem"] {
        assert!(result["path_length_cm"][site].as_f64().is_some_and(|l| l > 10.0), "{site}: {result}");
        assert!(
            result["timings"][site]["pat_ff_ms"].is_number()
                || result["timings"][site]["pat_ff_ms"]["missing"].is_string()
        );
    }
    assert!(result["acceptance"]["accepted"].is_boolean());
    let waveforms = coordinator.get(&format!("/api/v1/jobs/{job}/waveforms"));
    assert_eq!(waveforms["sample_interval_s"].as_f64(), Some(0.001));
    let samples = waveforms["samples"].as_u64().unwrap();
    assert!((300..2000).contains(&samples), "one beat at 1 ms: {samples}");
    assert!(waveforms["sites"].as_array().unwrap().iter().any(|s| s["name"] == "left_carotid"));
    coordinator.assert_finished_and_consistent();
}
