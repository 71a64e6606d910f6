//! Leasing: one atomic claim per free worker slot (`UPDATE … WHERE id = (SELECT … LIMIT 1)
//! RETURNING …`, since SQLite is built without `UPDATE … LIMIT`), a fresh 128-bit token, the
//! attempt counted and recorded as `running`. A slot that asks for several jobs (`jobs` > 1)
//! and whose first job is a lockstep preset's simulation gets, in the same transaction, the next
//! runnable jobs that can share its batch ([`SimulateSpec::runs_in_lockstep_with`]), each claimed
//! and recorded exactly as a job leased alone, with its own token.

use protocol::farm::{JobSpec, Lease, LeaseRequest, LeaseResponse, SimulateSpec};
use sqlx::{Sqlite, Transaction};

use super::{new_token, Clock, Fault, Millis, QueueError, Store};

/// How long a worker waits before asking again when nothing is runnable.
const WAIT_CAP_S: f64 = 5.0;

/// Leases the next runnable job to `request.worker_id`, or says to wait or that the study is done.
pub async fn lease(store: &Store, request: &LeaseRequest, clock: &dyn Clock) -> Result<LeaseResponse, QueueError> {
    if store.settings.fault == Fault::RacyClaim {
        return racy_lease(store, request, clock).await;
    }
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    if upsert_worker(&mut tx, request, now).await? {
        tx.commit().await?;
        return Err(QueueError::WorkerQuarantined { worker_id: request.worker_id.clone() });
    }
    let token = new_token();
    let expires = now.plus_seconds(store.settings.lease_ttl_s);
    // The claim names its index: the planner would otherwise pick `(state, not_before_ms)` and
    // sort every queued job by id (150 ms a lease at the paper's 11 778 jobs instead of 0.03 ms).
    let claimed: Option<(i64, i64, String)> = sqlx::query_as(
        "UPDATE jobs SET state = 'leased', attempts = attempts + 1, lease_token = ?1, lease_expires_ms = ?2, \
         lease_worker = ?3, updated_ms = ?4 \
         WHERE id = (SELECT id FROM jobs INDEXED BY jobs_queued_ready WHERE state = 'queued' AND not_before_ms <= ?4 AND attempts < max_attempts \
                     ORDER BY id LIMIT 1) \
         RETURNING id, attempts, spec_json",
    )
    .bind(&token)
    .bind(expires.0)
    .bind(&request.worker_id)
    .bind(now.0)
    .fetch_optional(&mut *tx)
    .await?;
    let response = match claimed {
        Some((job_id, attempt, spec)) => {
            record_attempt(&mut tx, job_id, attempt, &token, &request.worker_id, now).await?;
            let first = leased(store, job_id, attempt, token, &spec)?;
            let mates = match &first.spec {
                JobSpec::Simulate(first_spec) if request.jobs > 1 && first_spec.discretization.steps_in_lockstep() => {
                    claim_batch_mates(store, &mut tx, request, first_spec, now).await?
                }
                _ => Vec::new(),
            };
            if mates.is_empty() {
                LeaseResponse::Leased(first)
            } else {
                LeaseResponse::LeasedBatch { leases: std::iter::once(first).chain(mates).collect() }
            }
        }
        None => nothing_runnable(&mut tx, now).await?,
    };
    tx.commit().await?;
    Ok(response)
}

/// How far past the first job a batch looks for jobs that can share it, per job asked for: a
/// study's jobs of one preset are consecutive (training, then test), so the window is seldom
/// more than the batch.
const BATCH_WINDOW_PER_JOB: i64 = 4;

/// Up to `request.jobs − 1` more runnable jobs, in the queue's order among the next
/// `BATCH_WINDOW_PER_JOB · (jobs − 1)` runnable simulations of `first`'s split, that can run in
/// one lockstep batch with `first`, each claimed and recorded as a lease of its own.
async fn claim_batch_mates(
    store: &Store,
    tx: &mut Transaction<'static, Sqlite>,
    request: &LeaseRequest,
    first: &SimulateSpec,
    now: Millis,
) -> Result<Vec<Lease>, QueueError> {
    let wanted = i64::from(request.jobs) - 1;
    // Within a study the split fixes the preset: only those specs are read (each holds its
    // subject file) and checked.
    let candidates: Vec<(i64, String)> = sqlx::query_as(
        "SELECT id, spec_json FROM jobs INDEXED BY jobs_queued_ready WHERE state = 'queued' AND not_before_ms <= ?1 \
         AND attempts < max_attempts AND kind = 'simulate' AND split = ?3 ORDER BY id LIMIT ?2",
    )
    .bind(now.0)
    .bind(wanted * BATCH_WINDOW_PER_JOB)
    .bind(first.split.label())
    .fetch_all(&mut **tx)
    .await?;
    let expires = now.plus_seconds(store.settings.lease_ttl_s);
    let mut mates = Vec::new();
    for (job_id, spec_json) in candidates {
        if mates.len() as i64 == wanted {
            break;
        }
        let spec = parse_spec(job_id, &spec_json)?;
        if !matches!(&spec, JobSpec::Simulate(spec) if spec.runs_in_lockstep_with(first)) {
            continue;
        }
        let token = new_token();
        let attempt: i64 = sqlx::query_scalar(
            "UPDATE jobs SET state = 'leased', attempts = attempts + 1, lease_token = ?1, lease_expires_ms = ?2, \
             lease_worker = ?3, updated_ms = ?4 WHERE id = ?5 AND state = 'queued' RETURNING attempts",
        )
        .bind(&token)
        .bind(expires.0)
        .bind(&request.worker_id)
        .bind(now.0)
        .bind(job_id)
        .fetch_one(&mut **tx)
        .await?;
        record_attempt(tx, job_id, attempt, &token, &request.worker_id, now).await?;
        mates.push(lease_of(store, job_id, attempt, token, spec));
    }
    Ok(mates)
}

fn parse_spec(job_id: i64, spec: &str) -> Result<JobSpec, QueueError> {
    serde_json::from_str(spec).map_err(|e| QueueError::Corrupt(format!("the spec of job {job_id}: {e}")))
}

fn leased(store: &Store, job_id: i64, attempt: i64, token: String, spec: &str) -> Result<Lease, QueueError> {
    Ok(lease_of(store, job_id, attempt, token, parse_spec(job_id, spec)?))
}

fn lease_of(store: &Store, job_id: i64, attempt: i64, token: String, spec: JobSpec) -> Lease {
    Lease {
        job_id,
        lease_token: token,
        lease_expires_in_s: store.settings.lease_ttl_s,
        heartbeat_interval_s: store.settings.heartbeat_interval_s,
        attempt: attempt as u32,
        spec,
    }
}

/// Registers or refreshes the worker; true when it is quarantined.
async fn upsert_worker(
    tx: &mut Transaction<'static, Sqlite>,
    request: &LeaseRequest,
    now: Millis,
) -> Result<bool, QueueError> {
    let quarantined: Option<i64> = sqlx::query_scalar(
        "INSERT INTO workers (worker_id, host, version, slots, first_seen_ms, last_seen_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?5) \
         ON CONFLICT (worker_id) DO UPDATE SET host = ?2, version = ?3, slots = ?4, last_seen_ms = ?5 \
         RETURNING quarantined_ms",
    )
    .bind(&request.worker_id)
    .bind(&request.host)
    .bind(&request.version)
    .bind(request.slots as i64)
    .bind(now.0)
    .fetch_one(&mut **tx)
    .await?;
    Ok(quarantined.is_some())
}

async fn record_attempt(
    tx: &mut Transaction<'static, Sqlite>,
    job_id: i64,
    attempt: i64,
    token: &str,
    worker_id: &str,
    now: Millis,
) -> Result<(), QueueError> {
    sqlx::query(
        "INSERT INTO attempts (job_id, attempt, token, worker_id, outcome, started_ms) VALUES (?, ?, ?, ?, 'running', ?)",
    )
    .bind(job_id)
    .bind(attempt)
    .bind(token)
    .bind(worker_id)
    .bind(now.0)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

/// `wait` while anything is queued or leased (with the time until the next backoff ends) or the
/// study is still open for jobs to come (a fit study between phases), else `done`.
async fn nothing_runnable(tx: &mut Transaction<'static, Sqlite>, now: Millis) -> Result<LeaseResponse, QueueError> {
    let (open, next_ms): (i64, Option<i64>) = sqlx::query_as(
        "SELECT COUNT(*), MIN(CASE WHEN state = 'queued' THEN not_before_ms END) FROM jobs \
         WHERE state IN ('queued', 'leased')",
    )
    .fetch_one(&mut **tx)
    .await?;
    if open == 0 {
        let study_open: Option<i64> =
            sqlx::query_scalar("SELECT open FROM study WHERE id = 1").fetch_optional(&mut **tx).await?;
        if study_open.unwrap_or(0) == 0 {
            return Ok(LeaseResponse::Done);
        }
        return Ok(LeaseResponse::Wait { retry_after_s: WAIT_CAP_S });
    }
    let until_next = next_ms.map_or(WAIT_CAP_S, |next| now.seconds_until(Millis(next)));
    Ok(LeaseResponse::Wait { retry_after_s: until_next.clamp(1.0, WAIT_CAP_S) })
}

/// The deliberately broken claim of `--test-fault racy-claim`: the next job is read in one
/// transaction and leased in another, without checking it is still queued, so two workers can
/// hold the same job at once. One job, whatever `jobs` asks for.
async fn racy_lease(store: &Store, request: &LeaseRequest, clock: &dyn Clock) -> Result<LeaseResponse, QueueError> {
    let now = clock.now();
    let mut tx = store.begin_write().await?;
    let quarantined = upsert_worker(&mut tx, request, now).await?;
    let candidate: Option<i64> = sqlx::query_scalar(
        "SELECT id FROM jobs INDEXED BY jobs_queued_ready WHERE state = 'queued' AND not_before_ms <= ? AND attempts < max_attempts ORDER BY id LIMIT 1",
    )
    .bind(now.0)
    .fetch_optional(&mut *tx)
    .await?;
    if quarantined {
        tx.commit().await?;
        return Err(QueueError::WorkerQuarantined { worker_id: request.worker_id.clone() });
    }
    let Some(job_id) = candidate else {
        let response = nothing_runnable(&mut tx, now).await?;
        tx.commit().await?;
        return Ok(response);
    };
    tx.commit().await?;
    // The window in which another lease reads the same candidate.
    tokio::time::sleep(std::time::Duration::from_millis(2)).await;
    let token = new_token();
    let mut tx = store.begin_write().await?;
    let (attempt, spec): (i64, String) = sqlx::query_as(
        "UPDATE jobs SET state = 'leased', attempts = attempts + 1, lease_token = ?, lease_expires_ms = ?, \
         lease_worker = ?, updated_ms = ? WHERE id = ? RETURNING attempts, spec_json",
    )
    .bind(&token)
    .bind(now.plus_seconds(store.settings.lease_ttl_s).0)
    .bind(&request.worker_id)
    .bind(now.0)
    .bind(job_id)
    .fetch_one(&mut *tx)
    .await?;
    record_attempt(&mut tx, job_id, attempt, &token, &request.worker_id, now).await?;
    tx.commit().await?;
    Ok(LeaseResponse::Leased(leased(store, job_id, attempt, token, &spec)?))
}
