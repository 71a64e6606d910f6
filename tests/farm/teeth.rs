//! The suite has teeth: many clients race on the queue over raw HTTP, and their history is
//! checked against the notes' invariants together with `coordinator check`. Without a fault
//! both checks pass; with the coordinator's test-only faults (`--test-fault racy-claim`,
//! `--test-fault unfenced-heartbeat`) they must find the violation.
//!
//! - Racy claim: with a long TTL and no failures no job may be leased twice; a claim that reads
//!   the next job and leases it in separate transactions hands one job to two clients.
//! - Unfenced heartbeat: some clients pause past their (short) lease before heartbeating; once
//!   the job has been leased to someone else, that stale heartbeat must be refused (409).

use std::sync::Mutex;
use std::thread;
use std::time::{Duration, Instant};

use serde_json::json;

use super::harness::{farm_dir, fast_queue, Coordinator};
use super::http::request;
use super::raw_api::{lease_request, noop_result};

/// What the clients saw.
#[derive(Debug)]
enum Event {
    Leased {
        job: i64,
        token: String,
        client: usize,
        at: Instant,
    },
    /// A heartbeat sent at `sent` with `token` and its status.
    Heartbeat {
        job: i64,
        token: String,
        sent: Instant,
        status: u16,
    },
}

#[derive(Clone, Copy)]
struct Race {
    clients: usize,
    jobs: u64,
    /// Every `pause_every`-th lease is a paused worker (0: none): it sends nothing until the
    /// job has been leased to someone else, then heartbeats with its stale token.
    pause_every: usize,
    /// How long a healthy client holds a lease (heartbeating) before it completes.
    hold: Duration,
}

struct Client {
    addr: String,
    token: String,
    worker_id: String,
}

impl Client {
    fn post(&self, path: &str, body: serde_json::Value) -> super::http::Response {
        request(&self.addr, "POST", path, Some(&self.token), Some(body.to_string().as_bytes())).unwrap()
    }

    fn heartbeat(&self, job: i64, token: &str) -> (Instant, u16) {
        let sent = Instant::now();
        (sent, self.post(&format!("/api/v1/jobs/{job}/heartbeat"), json!({ "lease_token": token })).status)
    }

    /// Waits (bounded) until the job shows a later attempt than `attempt` holding it.
    fn wait_until_re_leased(&self, job: i64, attempt: u64) {
        let deadline = Instant::now() + Duration::from_secs(3);
        while Instant::now() < deadline {
            let view = request(&self.addr, "GET", &format!("/api/v1/jobs/{job}"), None, None).unwrap().json();
            if view["job"]["state"] == "leased" && view["job"]["attempts"].as_u64() > Some(attempt) {
                return;
            }
            thread::sleep(Duration::from_millis(5));
        }
    }
}

/// One client's loop until the coordinator says the study is done.
/// Returns whether the study finished before the deadline (a broken queue may never finish).
fn run_client(client: &Client, index: usize, race: Race, history: &Mutex<Vec<Event>>, deadline: Instant) -> bool {
    for round in 0.. {
        if Instant::now() > deadline {
            return false;
        }
        let answer = client.post("/api/v1/lease", lease_request(&client.worker_id));
        assert_eq!(answer.status, 200, "{}", answer.body);
        let body = answer.json();
        match body["status"].as_str() {
            Some("done") => return true,
            Some("wait") => {
                thread::sleep(Duration::from_millis(10));
                continue;
            }
            _ => {}
        }
        let job = body["job_id"].as_i64().unwrap();
        let token = body["lease_token"].as_str().unwrap().to_string();
        history.lock().unwrap().push(Event::Leased { job, token: token.clone(), client: index, at: Instant::now() });
        let paused = race.pause_every > 0 && (round * race.clients + index).is_multiple_of(race.pause_every);
        if paused {
            client.wait_until_re_leased(job, body["attempt"].as_u64().unwrap());
        }
        let (sent, status) = client.heartbeat(job, &token);
        history.lock().unwrap().push(Event::Heartbeat { job, token: token.clone(), sent, status });
        if status != 200 {
            continue;
        }
        if !race.hold.is_zero() && !paused {
            thread::sleep(race.hold);
            client.heartbeat(job, &token);
        }
        let result = noop_result(&client.worker_id, "");
        let done =
            client.post(&format!("/api/v1/jobs/{job}/complete"), json!({ "lease_token": token, "result": result }));
        assert!(done.status == 200 || done.status == 409, "{}", done.body);
    }
    unreachable!("the loop ends only by returning")
}

/// Runs the clients until the study is done or 10 s have passed; returns the history and
/// whether every client saw the study finish.
fn race(coordinator: &Coordinator, race: Race) -> (Vec<Event>, bool) {
    let history = Mutex::new(Vec::new());
    let deadline = Instant::now() + Duration::from_secs(10);
    let finished = thread::scope(|scope| {
        let clients: Vec<_> = (0..race.clients)
            .map(|index| {
                let client = Client {
                    addr: coordinator.addr.clone(),
                    token: coordinator.token(),
                    worker_id: format!("racer-{index}"),
                };
                let history = &history;
                scope.spawn(move || run_client(&client, index, race, history, deadline))
            })
            .collect();
        clients.into_iter().all(|client| client.join().expect("a racing client panicked"))
    });
    (history.into_inner().unwrap(), finished)
}

/// The invariants a client history can show: no job leased twice while nothing could have
/// expired (`long_ttl`), and no heartbeat accepted after the job was leased to someone else.
fn history_violations(history: &[Event], long_ttl: bool) -> Vec<String> {
    let mut violations = Vec::new();
    let leases: Vec<(i64, &str, usize, Instant)> = history
        .iter()
        .filter_map(|e| match e {
            Event::Leased { job, token, client, at } => Some((*job, token.as_str(), *client, *at)),
            _ => None,
        })
        .collect();
    if long_ttl {
        let mut jobs: Vec<i64> = leases.iter().map(|l| l.0).collect();
        jobs.sort_unstable();
        for pair in jobs.windows(2).filter(|p| p[0] == p[1]) {
            violations.push(format!("job {} leased twice with no lease able to expire", pair[0]));
        }
    }
    for event in history {
        let Event::Heartbeat { job, token, sent, status: 200 } = event else { continue };
        if let Some(later) = leases.iter().find(|l| l.0 == *job && l.1 != token && l.3 < *sent) {
            let own = leases.iter().find(|l| l.1 == token).map(|l| l.3);
            if own.is_some_and(|own| own < later.3) {
                violations.push(format!(
                    "job {job}: a heartbeat with a superseded token was accepted (re-leased to racer-{})",
                    later.2
                ));
            }
        }
    }
    violations
}

/// Runs a race and both checks; the violations found, empty when the queue held.
fn violations_found(name: &str, fault: Option<&str>, lease_ttl_s: &'static str, settings: Race) -> Vec<String> {
    let dir = farm_dir(name);
    let jobs = settings.jobs.to_string();
    // The races are about the claim and the fence, not about attempts: with 0.4 s leases on a
    // loaded machine an honest client's hold can outlast its lease now and then, and three
    // expiries would fail a healthy job (seen in CI while the smoke study ran alongside).
    let mut args = vec!["--test-jobs", &jobs, "--max-attempts", "1000"];
    args.extend(fast_queue(lease_ttl_s));
    if let Some(fault) = fault {
        args.extend(["--test-fault", fault]);
    }
    let coordinator = Coordinator::serve(&dir, &args);
    let long_ttl = settings.pause_every == 0;
    let (history, finished) = race(&coordinator, settings);
    let mut violations = history_violations(&history, long_ttl);
    if !finished {
        violations.push(format!("the study did not finish: {}", coordinator.status()["counts"]));
    }
    let (passed, report) = coordinator.check(true);
    eprintln!("{name}: coordinator check {}", if passed { "passed" } else { "failed" });
    if !passed {
        violations.push(format!("coordinator check: {report}"));
    }
    if !violations.is_empty() {
        eprintln!("{name}: {} violation(s) found, the first: {}", violations.len(), violations[0]);
    }
    violations
}

fn claim_race() -> Race {
    Race { clients: 16, jobs: 150, pause_every: 0, hold: Duration::ZERO }
}

fn heartbeat_race() -> Race {
    Race { clients: 8, jobs: 40, pause_every: 7, hold: Duration::from_millis(100) }
}

#[test]
fn racing_clients_never_share_a_job_and_a_racy_claim_is_caught() {
    let clean = violations_found("teeth-claim-clean", None, "60", claim_race());
    assert!(clean.is_empty(), "violations without a fault: {clean:#?}");
    // A race may, rarely, not interleave badly; three tries make a miss very unlikely.
    let caught = (0..3).any(|i| {
        !violations_found(&format!("teeth-claim-racy-{i}"), Some("racy-claim"), "60", claim_race()).is_empty()
    });
    assert!(caught, "the suite did not notice a racy claim");
}

#[test]
fn stale_heartbeats_are_refused_and_an_unfenced_heartbeat_is_caught() {
    let clean = violations_found("teeth-heartbeat-clean", None, "0.4", heartbeat_race());
    assert!(clean.is_empty(), "violations without a fault: {clean:#?}");
    let caught = (0..3).any(|i| {
        !violations_found(&format!("teeth-heartbeat-unfenced-{i}"), Some("unfenced-heartbeat"), "0.4", heartbeat_race())
            .is_empty()
    });
    assert!(caught, "the suite did not notice an unfenced heartbeat");
}
