//! The API driven by hand over raw HTTP, as a misbehaving or unlucky worker would: a lost
//! acknowledgement (the same result twice), a late result from an expired lease, a duplicate
//! from the re-lease, a token that never belonged to the job, malformed and oversized bodies.

use std::time::Duration;

use serde_json::{json, Value};

use super::harness::{count, farm_dir, fast_queue, poll_until, Coordinator, FAST_QUEUE};
use super::http::request;

pub fn lease_request(worker_id: &str) -> Value {
    json!({ "worker_id": worker_id, "host": "system-test", "version": "0.1.0", "slots": 1 })
}

/// Leases one job as `worker_id`: (job id, token).
pub fn lease(coordinator: &Coordinator, worker_id: &str) -> (i64, String) {
    let answer = coordinator.post("/api/v1/lease", &lease_request(worker_id));
    assert_eq!(answer.status, 200, "{}", answer.body);
    let body = answer.json();
    assert_eq!(body["status"], "leased", "{body}");
    (body["job_id"].as_i64().unwrap(), body["lease_token"].as_str().unwrap().to_string())
}

pub fn noop_result(worker_id: &str, payload: &str) -> Value {
    json!({
        "kind": "noop",
        "provenance": {
            "code_version": "0.1.0 (system test)", "host": "system-test", "worker_id": worker_id,
            "wall_time_s": 0.0, "discretization": "noop", "time_step_s": 0.0, "beats": 0, "elements": 0
        },
        "payload": payload,
    })
}

pub fn complete(coordinator: &Coordinator, job_id: i64, token: &str, result: &Value) -> super::http::Response {
    coordinator.post(&format!("/api/v1/jobs/{job_id}/complete"), &json!({ "lease_token": token, "result": result }))
}

fn heartbeat_status(coordinator: &Coordinator, job_id: i64, token: &str) -> u16 {
    coordinator.post(&format!("/api/v1/jobs/{job_id}/heartbeat"), &json!({ "lease_token": token })).status
}

fn job_state(coordinator: &Coordinator, job_id: i64) -> String {
    let job = coordinator.get(&format!("/api/v1/jobs/{job_id}"));
    job["job"]["state"].as_str().or(job["state"].as_str()).unwrap_or_else(|| panic!("no state in {job}")).to_string()
}

#[test]
fn a_lost_acknowledgement_a_late_result_and_a_duplicate_are_each_recorded_once() {
    let dir = farm_dir("raw-duplicates");
    let coordinator = Coordinator::serve(&dir, &[&["--test-jobs", "2"], FAST_QUEUE].concat());
    // The acknowledgement was lost: the worker sends the same result with the same token again.
    let (first, token) = lease(&coordinator, "raw-a");
    let result = noop_result("raw-a", "");
    let answer = complete(&coordinator, first, &token, &result);
    assert_eq!((answer.status, answer.json()["outcome"].clone()), (200, json!("recorded")), "{}", answer.body);
    let answer = complete(&coordinator, first, &token, &result);
    assert_eq!((answer.status, answer.json()["outcome"].clone()), (200, json!("replay")), "{}", answer.body);
    // The second job's first lease expires (a paused worker) and the job is leased again.
    let (second, stale) = lease(&coordinator, "raw-paused");
    assert_ne!(second, first);
    poll_until("the expired lease to be reaped", Duration::from_secs(20), || {
        (job_state(&coordinator, second) == "queued").then_some(())
    });
    assert_eq!(heartbeat_status(&coordinator, second, &stale), 409, "an expired lease is lost");
    let (again, fresh) = lease(&coordinator, "raw-b");
    assert_eq!(again, second);
    assert_ne!(fresh, stale);
    // The paused worker posts late, first: it counts (the simulation is deterministic).
    let answer = complete(&coordinator, second, &stale, &noop_result("raw-paused", ""));
    assert_eq!((answer.status, answer.json()["outcome"].clone()), (200, json!("recorded")), "{}", answer.body);
    assert_eq!(heartbeat_status(&coordinator, second, &fresh), 409, "the re-lease ended with the result");
    let answer = complete(&coordinator, second, &fresh, &noop_result("raw-b", ""));
    assert_eq!(answer.status, 200, "{}", answer.body);
    assert_eq!(answer.json(), json!({ "outcome": "duplicate", "checksum_matches": true }));
    let never = complete(&coordinator, second, "ffffffffffffffffffffffffffffffff", &noop_result("raw-c", ""));
    assert_eq!((never.status, never.json()["code"].clone()), (409, json!("lease_lost")), "{}", never.body);
    let status = coordinator.status();
    assert_eq!(count(&status, "succeeded"), 2, "{status}");
    coordinator.assert_finished_and_consistent();
}

/// A complete simulate result, valid but for what a test breaks.
fn simulate_result(worker_id: &str) -> Value {
    let timing = json!({
        "ptt_ff_ms": 30.0, "ptt_p_ms": 90.0, "ptt_d_ms": 40.0, "dat_ms": 300.0,
        "pat_ff_ms": 80.0, "pat_p_ms": 140.0, "pat_d_ms": 90.0, "pat_dat_ms": {"missing": "no_notch"}
    });
    let difference = json!({ "ff_ms": 50.0, "p_ms": 40.0, "d_ms": 45.0, "dat_ms": {"missing": "no_notch"} });
    let sites = ["LCA", "RCA", "LRad", "RRad", "RFem", "LFem"];
    let mut result = noop_result(worker_id, "");
    result["kind"] = json!("simulate");
    result.as_object_mut().unwrap().remove("payload");
    result["provenance"]["discretization"] = json!("paper-train");
    result["summary"] = json!({ "hr_bpm": 75.0, "sv_ml": 70.0 });
    result["timings"] = Value::Object(sites.iter().map(|s| (s.to_string(), timing.clone())).collect());
    result["differences"] = json!({ "LCA-Fem": difference, "LCA-RCA": difference, "LRad-RRad": difference });
    result["targets"] = json!({ "apwv_m_s": 6.0, "dbp_mmhg": 80.0, "sbp_mmhg": 120.0, "sv_ml": 70.0 });
    result["acceptance"] = json!({ "accepted": true, "reasons": [], "reflection_coefficient": 0.1 });
    result["path_length_cm"] = Value::Object(sites.iter().map(|s| (s.to_string(), json!(20.0))).collect());
    result["hr_bpm"] = json!(75.0);
    let wave: Vec<f64> = (0..20).map(|k| 1.0e4 + k as f64).collect();
    result["waveforms"] = json!({
        "sample_interval_s": 0.001, "samples": 20,
        "sites": [{ "name": "left_carotid", "pressure_pa": wave, "flow_m3_s": wave, "area_m2": wave }]
    });
    result
}

#[test]
fn malformed_and_oversized_results_are_refused_and_nothing_is_stored() {
    let dir = farm_dir("raw-malformed");
    let coordinator = Coordinator::serve(&dir, &[&["--test-jobs", "1"], &fast_queue("60")[..]].concat());
    let (job, token) = lease(&coordinator, "raw-malformed");
    let path = format!("/api/v1/jobs/{job}/complete");
    let send = |body: &[u8]| request(&coordinator.addr, "POST", &path, Some(&coordinator.token()), Some(body)).unwrap();
    let refusals = [
        ("not JSON", send(b"{\"lease_token\": \"abc\", \"result\": {"), 400, None),
        (
            "no provenance",
            send(json!({ "lease_token": token, "result": { "kind": "noop", "payload": "" } }).to_string().as_bytes()),
            400,
            Some("provenance"),
        ),
        (
            "a number out of range",
            send(
                format!("{{\"lease_token\": \"{token}\", \"result\": {}}}", simulate_result("m"))
                    .replace("\"hr_bpm\":75.0}", "\"hr_bpm\":1e999}")
                    .as_bytes(),
            ),
            400,
            None,
        ),
        (
            "waveforms of unequal length",
            {
                let mut result = simulate_result("m");
                result["waveforms"]["sites"][0]["flow_m3_s"] = json!([1.0, 2.0]);
                send(json!({ "lease_token": token, "result": result }).to_string().as_bytes())
            },
            400,
            Some("waveforms.sites[0].flow_m3_s"),
        ),
        (
            "an unknown site",
            {
                let mut result = simulate_result("m");
                result["waveforms"]["sites"][0]["name"] = json!("left_ear");
                send(json!({ "lease_token": token, "result": result }).to_string().as_bytes())
            },
            400,
            Some("left_ear"),
        ),
        (
            "17 MiB",
            send(
                json!({ "lease_token": token, "result": noop_result("m", &"x".repeat(17 << 20)) })
                    .to_string()
                    .as_bytes(),
            ),
            413,
            None,
        ),
    ];
    for (what, answer, status, names) in refusals {
        assert_eq!(answer.status, status, "{what}: {}", answer.body);
        let body = answer.json();
        assert!(body["code"].is_string() && body["message"].is_string(), "{what}: {body}");
        if let Some(part) = names {
            assert!(body["message"].as_str().unwrap().contains(part), "{what}: the message names {part}: {body}");
        }
        assert_eq!(job_state(&coordinator, job), "leased", "{what}: nothing was stored");
    }
    let answer = complete(&coordinator, job, &token, &noop_result("raw-malformed", "ok"));
    assert_eq!((answer.status, answer.json()["outcome"].clone()), (200, json!("recorded")), "{}", answer.body);
    coordinator.assert_finished_and_consistent();
}
