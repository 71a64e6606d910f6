//! The queue's load benchmark (`coordinator bench-queue`, hidden): a noop study served over
//! loopback in this process, and hundreds of concurrent HTTP clients — each its own connection,
//! like a worker slot — leasing and completing until the study is done. Then the invariant
//! checker, and a count that every job has exactly one result from one lease.

use std::path::PathBuf;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use protocol::farm::{JobResult, LeaseRequest, LeaseResponse, NoopResult, Provenance};

use crate::queue::{self, QueueSettings, Store, SystemClock, TestStudy};
use crate::{app, AppState};

/// What a benchmark run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    pub jobs: u64,
    pub clients: u32,
    pub payload_bytes: u64,
    /// From the first lease request to the last recorded result.
    pub seconds: f64,
    pub jobs_per_second: f64,
    pub leases: u64,
    pub violations: Vec<String>,
    pub results: u64,
}

/// A benchmark configuration.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub jobs: u64,
    pub clients: u32,
    pub payload_bytes: u64,
    /// Where the database goes (a fresh file; removed first if present).
    pub db: PathBuf,
}

fn noop_result(worker_id: &str, payload_bytes: u64) -> JobResult {
    JobResult::Noop(NoopResult {
        provenance: Provenance {
            code_version: env!("CARGO_PKG_VERSION").into(),
            host: "loopback".into(),
            worker_id: worker_id.into(),
            wall_time_s: 0.0,
            discretization: "noop".into(),
            time_step_s: 0.0,
            beats: 0,
            elements: 0,
            stability_retries: 0,
        },
        payload: "x".repeat(payload_bytes as usize),
    })
}

struct Shared {
    url: String,
    token: String,
    payload_bytes: u64,
    started: Instant,
    last_recorded_us: AtomicI64,
    leases: AtomicU64,
}

async fn client(shared: Arc<Shared>, index: u32) -> Result<(), String> {
    let http = reqwest::Client::builder().pool_max_idle_per_host(1).build().map_err(|e| e.to_string())?;
    let worker_id = format!("bench-{index}");
    let request = LeaseRequest {
        worker_id: worker_id.clone(),
        host: "loopback".into(),
        version: "bench".into(),
        slots: 1,
        jobs: 1,
    };
    let result = noop_result(&worker_id, shared.payload_bytes);
    let auth = format!("Bearer {}", shared.token);
    loop {
        let response = http.post(format!("{}/api/v1/lease", shared.url)).header("authorization", &auth).json(&request);
        let lease: LeaseResponse =
            response.send().await.map_err(|e| e.to_string())?.json().await.map_err(|e| e.to_string())?;
        match lease {
            LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, .. }) => {
                shared.leases.fetch_add(1, Ordering::Relaxed);
                let body = protocol::farm::CompleteRequest { lease_token, result: result.clone() };
                let url = format!("{}/api/v1/jobs/{job_id}/complete", shared.url);
                let answer = http
                    .post(url)
                    .header("authorization", &auth)
                    .json(&body)
                    .send()
                    .await
                    .map_err(|e| e.to_string())?;
                if !answer.status().is_success() {
                    return Err(format!("complete of job {job_id}: {}", answer.status()));
                }
                let elapsed = shared.started.elapsed().as_micros() as i64;
                shared.last_recorded_us.fetch_max(elapsed, Ordering::Relaxed);
            }
            LeaseResponse::Wait { .. } => tokio::time::sleep(Duration::from_millis(50)).await,
            LeaseResponse::Done => return Ok(()),
            LeaseResponse::LeasedBatch { .. } => return Err("a batch answered a one-job lease request".into()),
        }
    }
}

/// Runs the benchmark: serve, load, check.
pub async fn bench_queue(options: &BenchOptions) -> Result<BenchReport, String> {
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(crate::serve::beside(&options.db, suffix));
    }
    let store = Store::open(&options.db, QueueSettings::default()).await.map_err(|e| e.to_string())?;
    let study = TestStudy {
        jobs: options.jobs,
        payload_bytes: options.payload_bytes,
        work_ms: 0,
        max_attempts: 3,
        failures: vec![],
    };
    queue::create_test_study(&store, &study, &SystemClock).await.map_err(|e| e.to_string())?;
    let token = queue::new_token();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.map_err(|e| e.to_string())?;
    let address = listener.local_addr().map_err(|e| e.to_string())?;
    let router = app(AppState::new(store.clone(), token.clone(), Arc::new(SystemClock)));
    let server = tokio::spawn(async move { axum::serve(listener, router).await });
    let shared = Arc::new(Shared {
        url: format!("http://{address}"),
        token,
        payload_bytes: options.payload_bytes,
        started: Instant::now(),
        last_recorded_us: AtomicI64::new(0),
        leases: AtomicU64::new(0),
    });
    let clients: Vec<_> = (0..options.clients).map(|i| tokio::spawn(client(shared.clone(), i))).collect();
    for handle in clients {
        handle.await.map_err(|e| e.to_string())??;
    }
    server.abort();
    let seconds = shared.last_recorded_us.load(Ordering::Relaxed) as f64 / 1e6;
    let violations = queue::check_invariants(&store, true).await.map_err(|e| e.to_string())?;
    let results: i64 = sqlx::query_scalar("SELECT COUNT(DISTINCT job_id) FROM results")
        .fetch_one(&store.reader)
        .await
        .map_err(|e| e.to_string())?;
    store.close().await;
    Ok(BenchReport {
        jobs: options.jobs,
        clients: options.clients,
        payload_bytes: options.payload_bytes,
        seconds,
        jobs_per_second: options.jobs as f64 / seconds,
        leases: shared.leases.load(Ordering::Relaxed),
        violations: violations.iter().map(|v| v.to_string()).collect(),
        results: results as u64,
    })
}
