//! The HTTP API through `tower::ServiceExt::oneshot` on a real SQLite file: each lifecycle path,
//! wrong tokens, malformed, oversized and non-finite results (4xx, nothing stored).

use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use coordinator::queue::{create_study, create_test_study, Clock, Millis, QueueSettings, Store, TestStudy};
use coordinator::{app, AppState};
use http_body_util::BodyExt;
use protocol::farm::*;
use serde_json::{json, Value};
use tower::ServiceExt;

mod common;
use common::{provenance, simulate_result};

const TOKEN: &str = "0123456789abcdef0123456789abcdef";

/// A clock the test moves by hand.
#[derive(Default)]
struct ManualClock(AtomicI64);

impl Clock for ManualClock {
    fn now(&self) -> Millis {
        Millis(self.0.load(Ordering::SeqCst))
    }
}

struct Farm {
    router: axum::Router,
    clock: Arc<ManualClock>,
    store: Store,
    _dir: tempfile::TempDir,
}

impl Farm {
    async fn open(settings: QueueSettings) -> (Farm, Store) {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("farm.sqlite"), settings).await.unwrap();
        let clock = Arc::new(ManualClock(AtomicI64::new(1_000_000)));
        let router = app(AppState::new(store.clone(), TOKEN.into(), clock.clone()));
        (Farm { router, clock, store: store.clone(), _dir: dir }, store)
    }

    async fn noop(jobs: u64) -> Farm {
        let (farm, store) = Farm::open(QueueSettings::default()).await;
        let study = TestStudy { jobs, payload_bytes: 3, work_ms: 0, max_attempts: 3, failures: vec![] };
        create_test_study(&store, &study, &Millis(0)).await.unwrap();
        farm
    }

    async fn call(&self, method: &str, uri: &str, token: Option<&str>, body: Option<Vec<u8>>) -> (StatusCode, Value) {
        let mut request = Request::builder().method(method).uri(uri).header("content-type", "application/json");
        if let Some(token) = token {
            request = request.header("authorization", format!("Bearer {token}"));
        }
        let request = request.body(body.map_or_else(Body::empty, Body::from)).unwrap();
        let response = self.router.clone().oneshot(request).await.unwrap();
        let status = response.status();
        let bytes = response.into_body().collect().await.unwrap().to_bytes();
        let value =
            serde_json::from_slice(&bytes).unwrap_or_else(|_| Value::String(String::from_utf8_lossy(&bytes).into()));
        (status, value)
    }

    async fn post(&self, uri: &str, body: Value) -> (StatusCode, Value) {
        self.call("POST", uri, Some(TOKEN), Some(body.to_string().into_bytes())).await
    }

    async fn get(&self, uri: &str) -> (StatusCode, Value) {
        self.call("GET", uri, None, None).await
    }

    async fn lease(&self, worker: &str) -> (i64, String, Value) {
        let (status, body) =
            self.post("/api/v1/lease", json!({"worker_id": worker, "host": "h", "version": "0.1.0", "slots": 1})).await;
        assert_eq!(status, StatusCode::OK, "{body}");
        assert_eq!(body["status"], "leased", "{body}");
        (body["job_id"].as_i64().unwrap(), body["lease_token"].as_str().unwrap().to_string(), body)
    }

    fn advance(&self, seconds: i64) {
        self.clock.0.fetch_add(seconds * 1000, Ordering::SeqCst);
    }
}

fn noop_result(worker: &str) -> Value {
    json!({"kind": "noop", "provenance": provenance(worker), "payload": "abc"})
}

#[tokio::test]
async fn a_job_goes_from_lease_to_done_with_replays_acknowledged() {
    let farm = Farm::noop(1).await;
    let (job, token, lease) = farm.lease("w1").await;
    assert_eq!(lease["spec"], json!({"kind": "noop", "payload_bytes": 3, "fail": null}));
    assert_eq!(lease["heartbeat_interval_s"], 15.0);
    let (status, beat) = farm.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": token})).await;
    assert_eq!((status, beat), (StatusCode::OK, json!({"lease_expires_in_s": 60.0, "cancel": false})));
    let complete = json!({"lease_token": token, "result": noop_result("w1")});
    let (status, outcome) = farm.post(&format!("/api/v1/jobs/{job}/complete"), complete.clone()).await;
    assert_eq!((status, outcome), (StatusCode::OK, json!({"outcome": "recorded"})));
    let (_, outcome) = farm.post(&format!("/api/v1/jobs/{job}/complete"), complete).await;
    assert_eq!(outcome, json!({"outcome": "replay"}));
    let (_, done) =
        farm.post("/api/v1/lease", json!({"worker_id": "w2", "host": "h", "version": "0.1.0", "slots": 1})).await;
    assert_eq!(done, json!({"status": "done"}));
    let (_, status) = farm.get("/api/v1/status").await;
    assert_eq!(status["counts"]["succeeded"], 1);
    assert_eq!(status["eta_s"], 0.0);
    let (_, view) = farm.get(&format!("/api/v1/jobs/{job}")).await;
    assert_eq!(view["job"]["state"], "succeeded");
    assert_eq!(view["attempts"][0]["outcome"], "succeeded");
    assert_eq!(view["result"]["payload"], "abc");
    let (_, workers) = farm.get("/api/v1/workers").await;
    assert_eq!(workers[0]["worker_id"], "w1");
    assert_eq!(workers[0]["succeeded"], 1);
    let (status, metrics) = farm.call("GET", "/metrics", None, None).await;
    assert_eq!(status, StatusCode::OK);
    let metrics = metrics.as_str().unwrap().to_string();
    assert!(metrics.contains("pulsefarm_jobs{state=\"succeeded\"} 1"), "{metrics}");
    assert!(metrics.contains("pulsefarm_completions_total{outcome=\"replay\"} 1"), "{metrics}");
    assert!(coordinator::queue::check_invariants(&farm.store, true).await.unwrap().is_empty());
}

#[tokio::test]
async fn wrong_or_missing_tokens_are_401_and_views_need_none() {
    let farm = Farm::noop(1).await;
    let lease = json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1}).to_string().into_bytes();
    for token in [None, Some("fedcba9876543210fedcba9876543210"), Some("short")] {
        let (status, body) = farm.call("POST", "/api/v1/lease", token, Some(lease.clone())).await;
        assert_eq!(status, StatusCode::UNAUTHORIZED);
        assert_eq!(body["code"], "unauthorized");
    }
    let (status, _) = farm.call("POST", "/api/v1/jobs/1/cancel", Some("nope"), None).await;
    assert_eq!(status, StatusCode::UNAUTHORIZED);
    for uri in [
        "/api/v1/status",
        "/api/v1/workers",
        "/api/v1/failures",
        "/api/v1/histograms",
        "/api/v1/examples?n=2",
        "/healthz",
        "/readyz",
    ] {
        assert_eq!(farm.get(uri).await.0, StatusCode::OK, "{uri}");
    }
    let (status, page) = farm.call("GET", "/", None, None).await;
    assert_eq!(status, StatusCode::OK);
    assert!(page.as_str().unwrap().contains("<html") || page.as_str().unwrap().contains("<!DOCTYPE"));
    let (status, body) = farm.get("/api/v1/nothing").await;
    assert_eq!((status, body["code"].as_str()), (StatusCode::NOT_FOUND, Some("not_found")));
    assert_eq!(farm.get("/api/v1/jobs/999").await.0, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn lost_leases_are_409_and_failures_retry_then_release_keeps_the_attempt() {
    let farm = Farm::noop(2).await;
    let (job, token, _) = farm.lease("w").await;
    let (status, body) =
        farm.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": "f".repeat(32)})).await;
    assert_eq!((status, body["code"].as_str()), (StatusCode::CONFLICT, Some("lease_lost")));
    let fail = json!({"lease_token": token, "permanent": false, "error": "flaky disk", "log_tail": "tail"});
    let (status, body) = farm.post(&format!("/api/v1/jobs/{job}/fail"), fail.clone()).await;
    assert_eq!((status, body["outcome"].as_str()), (StatusCode::OK, Some("retry_scheduled")));
    assert!(body["not_before_in_s"].as_f64().unwrap() > 20.0);
    assert_eq!(farm.post(&format!("/api/v1/jobs/{job}/fail"), fail).await.0, StatusCode::CONFLICT);
    let (other, token, _) = farm.lease("w").await;
    assert_ne!(other, job);
    let (_, body) = farm.post(&format!("/api/v1/jobs/{other}/release"), json!({"lease_token": token})).await;
    assert_eq!(body, json!({"outcome": "released"}));
    let (_, view) = farm.get(&format!("/api/v1/jobs/{other}")).await;
    assert_eq!((view["job"]["state"].as_str(), view["job"]["attempts"].as_u64()), (Some("queued"), Some(0)));
    let (_, failures) = farm.get("/api/v1/failures").await;
    assert_eq!(failures[0]["error"], "flaky disk");
    assert_eq!(failures[0]["log_tail"], "tail");
    farm.advance(120);
    let (_, status) = farm.get("/api/v1/status").await;
    assert_eq!(status["counts"]["queued"], 2);
}

#[tokio::test]
async fn a_heartbeats_beat_shows_on_the_workers_view_and_a_bad_one_is_refused_by_name() {
    let farm = Farm::noop(2).await;
    let (job, token, _) = farm.lease("w1").await;
    let path = format!("/api/v1/jobs/{job}/heartbeat");
    let (status, _) = farm.post(&path, json!({"lease_token": token, "beat": 7})).await;
    assert_eq!(status, StatusCode::OK);
    // A heartbeat without a beat keeps the last one said.
    let (status, _) = farm.post(&path, json!({"lease_token": token})).await;
    assert_eq!(status, StatusCode::OK);
    let (_, workers) = farm.get("/api/v1/workers").await;
    let w1 = workers.as_array().unwrap().iter().find(|w| w["worker_id"] == "w1").unwrap().clone();
    assert_eq!(w1["leased_jobs"], json!([job]));
    assert_eq!(w1["beats"], json!({job.to_string(): 7}));
    for bad in [json!(0), json!(1001)] {
        let (status, error) = farm.post(&path, json!({"lease_token": token, "beat": bad})).await;
        assert_eq!(status, StatusCode::BAD_REQUEST, "{error}");
        assert!(error["message"].as_str().unwrap().starts_with("beat: "), "{error}");
    }
    // Once the job is done it is no longer leased, and its beat leaves the view.
    let complete = json!({"lease_token": token, "result": noop_result("w1")});
    assert_eq!(farm.post(&format!("/api/v1/jobs/{job}/complete"), complete).await.0, StatusCode::OK);
    let (_, workers) = farm.get("/api/v1/workers").await;
    let w1 = workers.as_array().unwrap().iter().find(|w| w["worker_id"] == "w1").unwrap().clone();
    assert_eq!(w1["beats"], json!({}));
}

#[tokio::test]
async fn cancel_reaches_the_worker_on_its_heartbeat() {
    let farm = Farm::noop(1).await;
    let (job, token, _) = farm.lease("w").await;
    let (status, body) = farm.call("POST", &format!("/api/v1/jobs/{job}/cancel"), Some(TOKEN), None).await;
    assert_eq!((status, body), (StatusCode::OK, json!({"outcome": "cancelled"})));
    let (_, beat) = farm.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": token})).await;
    assert_eq!(beat["cancel"], true);
    farm.post(&format!("/api/v1/jobs/{job}/release"), json!({"lease_token": token})).await;
    let (status, body) = farm.call("POST", &format!("/api/v1/jobs/{job}/cancel"), Some(TOKEN), None).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let (_, done) =
        farm.post("/api/v1/lease", json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1})).await;
    assert_eq!(done["status"], "done");
}

#[tokio::test]
async fn malformed_and_oversized_bodies_are_4xx_and_nothing_is_stored() {
    let farm = Farm::noop(1).await;
    let (job, token, _) = farm.lease("w").await;
    let uri = format!("/api/v1/jobs/{job}/complete");
    let (status, body) = farm.call("POST", &uri, Some(TOKEN), Some(b"{not json".to_vec())).await;
    assert_eq!((status, body["code"].as_str()), (StatusCode::BAD_REQUEST, Some("invalid_request")));
    let wrong_shape =
        json!({"lease_token": token, "result": {"kind": "noop", "provenance": provenance("w"), "payload": 5}});
    let (status, body) = farm.post(&uri, wrong_shape).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert!(body["message"].as_str().unwrap().contains("result"), "{body}");
    let overflowing = format!(
        r#"{{"lease_token": "{token}", "result": {{"kind": "noop", "provenance": {{"code_version": "0", "host": "h", "worker_id": "w", "wall_time_s": 1e999, "discretization": "noop", "time_step_s": 0, "beats": 0, "elements": 0}}, "payload": ""}}}}"#
    );
    let (status, body) = farm.call("POST", &uri, Some(TOKEN), Some(overflowing.into_bytes())).await;
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
    let huge = vec![b' '; MAX_BODY_BYTES + 1];
    let (status, body) = farm.call("POST", &uri, Some(TOKEN), Some(huge)).await;
    assert_eq!((status, body["code"].as_str()), (StatusCode::PAYLOAD_TOO_LARGE, Some("payload_too_large")));
    let bad_id = farm.post("/api/v1/jobs/seven/heartbeat", json!({"lease_token": token})).await;
    assert_eq!(bad_id.0, StatusCode::BAD_REQUEST);
    let (_, view) = farm.get(&format!("/api/v1/jobs/{job}")).await;
    assert_eq!((view["job"]["state"].as_str(), &view["result"]), (Some("leased"), &Value::Null));
}

const STUDY: &str = r#"
name = "tiny"
seed = 7
train_subjects = 1
test_subjects = 1
beats = 3
train_discretization = "paper-train"
test_discretization = "paper-test"
"#;

#[tokio::test]
async fn a_simulate_result_is_validated_stored_and_served_with_its_waveforms() {
    let (farm, store) = Farm::open(QueueSettings::default()).await;
    create_study(&store, &StudyFile::from_toml(STUDY).unwrap(), &Millis(0)).await.unwrap();
    let (job, token, lease) = farm.lease("w").await;
    assert_eq!(lease["spec"]["kind"], "simulate");
    assert_eq!(lease["spec"]["subject"]["format"], protocol::SUBJECT_FORMAT);
    assert!(protocol::subject_from_json(&lease["spec"]["subject"].to_string()).is_ok());
    let uri = format!("/api/v1/jobs/{job}/complete");
    let (status, body) = farm.post(&uri, json!({"lease_token": token, "result": noop_result("w")})).await;
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
    let (status, body) =
        farm.post(&uri, json!({"lease_token": token, "result": simulate_result(800, [800, 799])})).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    let message = body["message"].as_str().unwrap();
    assert!(message.contains("result.waveforms.sites[1].pressure_pa: 799 values"), "{message}");
    let (status, body) =
        farm.post(&uri, json!({"lease_token": token, "result": simulate_result(800, [800, 800])})).await;
    assert_eq!((status, body), (StatusCode::OK, json!({"outcome": "recorded"})));
    let (_, waveforms) = farm.get(&format!("/api/v1/jobs/{job}/waveforms")).await;
    assert_eq!(waveforms["samples"], 800);
    let stored = waveforms["sites"][1]["pressure_pa"][10].as_f64().unwrap();
    let sent = 1.2e4 * (1.0 + (1.0f64).sin() * 0.2);
    assert!((stored - sent).abs() < 1e-3, "{stored} vs {sent}");
    let (_, view) = farm.get(&format!("/api/v1/jobs/{job}")).await;
    assert!(view["result"].get("waveforms").is_none());
    assert_eq!(view["result"]["targets"]["sbp_mmhg"], 121.0);
    let (_, status) = farm.get("/api/v1/status").await;
    assert_eq!(
        status["acceptance"],
        json!({"results": 1, "accepted": 0, "rejected_by_criterion": {"pp_amplification": 1}})
    );
    let (_, examples) = farm.get("/api/v1/examples?n=3").await;
    assert_eq!(examples["examples"][0]["sites"][0]["name"], "left_carotid");
    let (_, histograms) = farm.get("/api/v1/histograms").await;
    assert_eq!(histograms["accepted"], 0);
    let (second, token, _) = farm.lease("w").await;
    let mut accepted = simulate_result(800, [800, 800]);
    accepted["acceptance"] = json!({"accepted": true, "reasons": [], "reflection_coefficient": null});
    let (status, _) =
        farm.post(&format!("/api/v1/jobs/{second}/complete"), json!({"lease_token": token, "result": accepted})).await;
    assert_eq!(status, StatusCode::OK);
    let (_, histograms) = farm.get("/api/v1/histograms").await;
    assert_eq!(histograms["accepted"], 1);
    let variables = histograms["variables"].as_object().unwrap();
    let names: Vec<&str> = variables.keys().map(String::as_str).collect();
    assert_eq!(names, ["apwv_m_s", "co_l_min", "dbp_mmhg", "hr_bpm", "mbp_mmhg", "pp_mmhg", "sbp_mmhg", "sv_ml"]);
    assert_eq!(variables["co_l_min"]["edges"], json!([4.54, 5.54]));
    assert_eq!(variables["pp_mmhg"]["counts"], json!([1]));
    assert_eq!(variables["mbp_mmhg"]["edges"][0], 92.5);
}

/// Every error response is counted once in `/metrics`, by status and code, whichever layer
/// made it: the token check, the body reader, the queue, the router's fallback and method check.
#[tokio::test]
async fn every_error_response_is_counted_by_status_and_code() {
    let farm = Farm::noop(2).await;
    let (job, token, _) = farm.lease("w").await;
    let mut expected: std::collections::BTreeMap<(u16, &str), u64> = Default::default();
    let mut expect =
        |status: StatusCode, code: &'static str| *expected.entry((status.as_u16(), code)).or_default() += 1;
    let lease = json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1}).to_string().into_bytes();
    for _ in 0..7 {
        let (status, _) = farm.call("POST", "/api/v1/lease", Some("wrong"), Some(lease.clone())).await;
        expect(status, "unauthorized");
    }
    let uri = format!("/api/v1/jobs/{job}/complete");
    for body in [b"{not json".to_vec(), b"[]".to_vec(), b"{\"lease_token\": 5}".to_vec()] {
        let (status, _) = farm.call("POST", &uri, Some(TOKEN), Some(body)).await;
        expect(status, "invalid_request");
    }
    for _ in 0..4 {
        let (status, _) = farm.call("POST", &uri, Some(TOKEN), Some(vec![b' '; MAX_BODY_BYTES + 1])).await;
        expect(status, "payload_too_large");
    }
    for uri in ["/api/v1/nothing", "/api/v1/jobs/999", "/nothing/at/all"] {
        let (status, _) = farm.get(uri).await;
        expect(status, "not_found");
    }
    let (status, _) = farm.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": "f".repeat(32)})).await;
    expect(status, "lease_lost");
    // A method the route does not take: axum's own 405, without the API's body.
    let (status, _) = farm.call("DELETE", "/api/v1/status", None, None).await;
    assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED);
    expect(status, "none");
    let (_, beat) = farm.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": token})).await;
    assert_eq!(beat["cancel"], false, "a success is not counted");

    let (status, metrics) = farm.call("GET", "/metrics", None, None).await;
    assert_eq!(status, StatusCode::OK);
    let metrics = metrics.as_str().unwrap();
    let counted: std::collections::BTreeMap<(u16, String), u64> = metrics
        .lines()
        .filter_map(|line| line.strip_prefix("pulsefarm_http_errors_total{status=\""))
        .map(|rest| {
            let (status, rest) = rest.split_once("\",code=\"").unwrap();
            let (code, value) = rest.split_once("\"} ").unwrap();
            ((status.parse().unwrap(), code.to_string()), value.parse().unwrap())
        })
        .collect();
    let expected: std::collections::BTreeMap<(u16, String), u64> =
        expected.into_iter().map(|((status, code), n)| ((status, code.to_string()), n)).collect();
    assert_eq!(counted, expected, "{metrics}");
}

/// Identifiers with controls or invisible characters are refused, naming the field and the
/// character; failure texts are stored with such characters escaped, their lines kept.
#[tokio::test]
async fn control_characters_are_refused_in_identifiers_and_escaped_in_stored_errors() {
    let farm = Farm::noop(1).await;
    for (field, value, code) in [
        ("worker_id", "w\u{0}1", "U+0000"),
        ("worker_id", "w\n2", "U+000A"),
        ("host", "\u{1b}[31mh", "U+001B"),
        ("version", "0.1\u{202E}", "U+202E"),
    ] {
        let mut lease = json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1});
        lease[field] = json!(value);
        let (status, body) = farm.post("/api/v1/lease", lease).await;
        assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
        let message = body["message"].as_str().unwrap();
        assert!(message.starts_with(&format!("{field}: character")) && message.contains(code), "{message}");
    }
    let (_, workers) = farm.get("/api/v1/workers").await;
    assert_eq!(workers, json!([]), "no refused worker is stored");

    let (job, token, _) = farm.lease("w").await;
    let fail = json!({"lease_token": token, "permanent": true,
                      "error": "\u{1b}[2J\u{202E}diverged at t = 1 s\u{0}\nsecond line", "log_tail": "step 1\r\nstep 2\u{7}"});
    assert_eq!(farm.post(&format!("/api/v1/jobs/{job}/fail"), fail).await.0, StatusCode::OK);
    let (_, view) = farm.get(&format!("/api/v1/jobs/{job}")).await;
    // The queue keeps an error's first line.
    assert_eq!(view["attempts"][0]["error"], "\\u{1b}[2J\\u{202e}diverged at t = 1 s\\u{0}");
    assert_eq!(view["attempts"][0]["log_tail"], "step 1\\u{d}\nstep 2\\u{7}");
    let (_, failures) = farm.get("/api/v1/failures").await;
    assert_eq!(failures[0]["error"], "\\u{1b}[2J\\u{202e}diverged at t = 1 s\\u{0}");
}

/// A lease request's `jobs` is 1 … the widest lockstep batch; outside that it is refused,
/// naming the field, and nothing is leased.
#[tokio::test]
async fn a_lease_request_for_no_jobs_or_more_than_a_batch_holds_is_refused_by_field() {
    let farm = Farm::noop(2).await;
    for jobs in [0, protocol::farm::MAX_JOBS_PER_LEASE + 1] {
        let lease = json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1, "jobs": jobs});
        let (status, body) = farm.post("/api/v1/lease", lease).await;
        assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
        let message = body["message"].as_str().unwrap();
        let bounds = format!("jobs: 1 to {}", protocol::farm::MAX_JOBS_PER_LEASE);
        assert!(message.starts_with(&bounds) && message.ends_with(&format!("got {jobs}")), "{message}");
    }
    let (_, status) = farm.get("/api/v1/status").await;
    assert_eq!(status["counts"]["leased"], 0, "{status}");
    // Noop jobs do not step in lockstep: a slot asking for two gets one.
    let lease = json!({"worker_id": "w", "host": "h", "version": "0", "slots": 1, "jobs": 2});
    let (status, body) = farm.post("/api/v1/lease", lease).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["status"], "leased", "{body}");
}

/// Byte- and value-level mutations for the body fuzzing below.
struct Mutations(u64);

impl Mutations {
    fn below(&mut self, n: usize) -> usize {
        ((common::uniform(&mut self.0) * n as f64) as usize).min(n.saturating_sub(1))
    }

    fn bytes(&mut self, input: &[u8]) -> Vec<u8> {
        const SYNTAX: &[u8] = b"{}[]\":,-+.eE0123456789 \\nu";
        let mut bytes = input.to_vec();
        for _ in 0..1 + self.below(3) {
            let at = self.below(bytes.len() + 1);
            match self.below(5) {
                0 if at < bytes.len() => bytes[at] = (common::uniform(&mut self.0) * 256.0) as u8,
                1 if at < bytes.len() => bytes[at] = SYNTAX[self.below(SYNTAX.len())],
                2 => bytes.insert(at, SYNTAX[self.below(SYNTAX.len())]),
                3 if at < bytes.len() => {
                    let end = (at + 1 + self.below(12)).min(bytes.len());
                    bytes.drain(at..end);
                }
                _ => bytes.truncate(at),
            }
        }
        bytes
    }

    /// One field of a JSON object (at any depth) swapped for a value of another kind.
    fn value(&mut self, body: &Value) -> Value {
        let swaps = [
            json!(null),
            json!(-1),
            json!(1e300),
            json!(18446744073709551615u64),
            json!(""),
            json!("\u{1b}[31m"),
            json!([]),
            json!({}),
            json!(true),
            json!("x".repeat(10_000)),
        ];
        let mut body = body.clone();
        let mut node = &mut body;
        loop {
            let Some(object) = node.as_object_mut() else { break };
            let keys: Vec<String> = object.keys().cloned().collect();
            let key = keys[self.below(keys.len())].clone();
            if object[&key].is_object() && self.below(2) == 0 {
                node = object.get_mut(&key).unwrap();
                continue;
            }
            object.insert(key, swaps[self.below(swaps.len())].clone());
            break;
        }
        body
    }
}

/// Bounded fuzzing of every body a worker sends (issue 33, item 1): valid lease, heartbeat,
/// complete, fail and release bodies, mutated at the byte level (bytes replaced, inserted,
/// deleted, the text cut) or at the value level (a field at any depth swapped for another kind:
/// null, a negative, huge or out-of-range number, an empty, escape-laden or 10 kB string, an
/// array, an object, a bool), 900 cases against one farm of 200 jobs. No answer is a 5xx, every refusal is
/// the API's error body (a code and a message), and the queue's invariants hold at the end.
#[tokio::test]
async fn mutated_worker_bodies_get_a_4xx_or_a_valid_answer_and_the_queue_stays_sound() {
    // `PULSEFARM_FUZZ_SCALE=K`: K times the cases, against K times the jobs (docs/farm-api.md).
    let scale = std::env::var("PULSEFARM_FUZZ_SCALE").ok().and_then(|s| s.parse::<u64>().ok()).unwrap_or(1).max(1);
    let cases = 900 * scale;
    let farm = Farm::noop(200 * scale).await;
    let mut mutations = Mutations(0x4854_5450);
    let (mut job, mut token, _) = farm.lease("fuzz").await;
    let (mut refused, mut answered) = (0, 0);
    for case in 0..cases {
        let (uri, body) = match case % 5 {
            0 => {
                ("/api/v1/lease".to_string(), json!({"worker_id": "fuzz", "host": "h", "version": "0.1.0", "slots": 1}))
            }
            1 => (format!("/api/v1/jobs/{job}/heartbeat"), json!({"lease_token": token, "beat": 3})),
            2 => (format!("/api/v1/jobs/{job}/complete"), json!({"lease_token": token, "result": noop_result("fuzz")})),
            3 => (
                format!("/api/v1/jobs/{job}/fail"),
                json!({"lease_token": token, "permanent": false, "error": "e", "log_tail": "t"}),
            ),
            _ => (format!("/api/v1/jobs/{job}/release"), json!({"lease_token": token})),
        };
        let bytes = if case % 2 == 0 {
            mutations.bytes(body.to_string().as_bytes())
        } else {
            mutations.value(&body).to_string().into_bytes()
        };
        let (status, answer) = farm.call("POST", &uri, Some(TOKEN), Some(bytes.clone())).await;
        assert!(status.as_u16() < 500, "case {case}: {status} for {}: {answer}", String::from_utf8_lossy(&bytes));
        if status.is_success() {
            answered += 1;
        } else {
            refused += 1;
            let (code, message) = (answer["code"].as_str(), answer["message"].as_str());
            assert!(
                code.is_some_and(|c| !c.is_empty()) && message.is_some_and(|m| !m.is_empty()),
                "case {case}: {status} without the error body: {answer}"
            );
        }
        // Keep a live lease to aim at: when the job has ended or left the lease, take another.
        let (_, view) = farm.get(&format!("/api/v1/jobs/{job}")).await;
        if view["job"]["state"] != "leased" {
            farm.advance(3600);
            let (status, body) = farm
                .post(
                    "/api/v1/lease",
                    json!({"worker_id": format!("fuzz-{case}"), "host": "h", "version": "0.1.0", "slots": 1}),
                )
                .await;
            if status == StatusCode::OK && body["status"] == "leased" {
                (job, token) = (body["job_id"].as_i64().unwrap(), body["lease_token"].as_str().unwrap().to_string());
            }
        }
    }
    assert!(refused > cases / 3 && answered > 0, "{refused} refused, {answered} answered");
    println!("worker bodies: {cases} cases, {answered} answered, {refused} refused with a 4xx, no 5xx");
    // Every invariant of the history holds but one: "a healthy noop job never fails" is the
    // reliability suite's, whose workers never report a failure; here the fuzz itself sends
    // valid `fail` bodies, so healthy jobs fail on purpose.
    let violations: Vec<_> = coordinator::queue::check_invariants(&farm.store, false)
        .await
        .unwrap()
        .into_iter()
        .filter(|v| v.message != "a healthy noop job failed")
        .collect();
    assert!(violations.is_empty(), "{violations:?}");
}
