//! The invariant checker (`coordinator check --db F`, and the reliability suite on every final
//! database): the lifecycle's promises, checked on what the database recorded.

use std::collections::HashMap;

use sqlx::FromRow;

use super::{QueueError, Store};

/// One broken invariant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Violation {
    pub job_id: Option<i64>,
    pub message: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.job_id {
            Some(id) => write!(f, "job {id}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

#[derive(FromRow)]
struct JobRow {
    id: i64,
    state: String,
    attempts: i64,
    max_attempts: i64,
    lease_token: Option<String>,
    failed_permanently: bool,
    kind: String,
    noop_fail: Option<String>,
}

#[derive(FromRow, Clone)]
struct AttemptRow {
    job_id: i64,
    token: String,
    outcome: String,
    started_ms: i64,
    ended_ms: Option<i64>,
    last_heartbeat_ms: Option<i64>,
    released: bool,
}

/// What the checker read: the jobs, and every lease ever granted by its outcome (a lease given
/// back counted apart). The soak reports it, to show its faults reached the history.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct History {
    pub jobs: u64,
    pub attempts: u64,
    /// Leases by outcome (`succeeded`, `expired`, `duplicate`, …), in name order.
    pub outcomes: Vec<(String, u64)>,
    /// Leases given back by a draining worker without using an attempt.
    pub released: u64,
}

impl std::fmt::Display for History {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let outcomes: Vec<String> = self.outcomes.iter().map(|(outcome, n)| format!("{outcome} {n}")).collect();
        write!(
            f,
            "{} jobs, {} leases (outcomes: {}; given back {})",
            self.jobs,
            self.attempts,
            if outcomes.is_empty() { "none".to_string() } else { outcomes.join(", ") },
            self.released
        )
    }
}

/// The history the checker reads, summed.
pub async fn history(store: &Store) -> Result<History, QueueError> {
    let jobs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs").fetch_one(&store.reader).await?;
    let outcomes: Vec<(String, i64)> =
        sqlx::query_as("SELECT outcome, COUNT(*) FROM attempts GROUP BY outcome ORDER BY outcome")
            .fetch_all(&store.reader)
            .await?;
    let released: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM attempts WHERE released = 1").fetch_one(&store.reader).await?;
    Ok(History {
        jobs: jobs as u64,
        attempts: outcomes.iter().map(|(_, n)| *n as u64).sum(),
        outcomes: outcomes.into_iter().map(|(outcome, n)| (outcome, n as u64)).collect(),
        released: released as u64,
    })
}

/// Every violation in the database; `finished` also demands that nothing is queued or leased.
pub async fn check_invariants(store: &Store, finished: bool) -> Result<Vec<Violation>, QueueError> {
    let jobs: Vec<JobRow> = sqlx::query_as(
        "SELECT id, state, attempts, max_attempts, lease_token, failed_permanently, kind, \
         CASE WHEN kind = 'noop' THEN json_extract(spec_json, '$.fail') END AS noop_fail FROM jobs ORDER BY id",
    )
    .fetch_all(&store.reader)
    .await?;
    let attempts: Vec<AttemptRow> = sqlx::query_as(
        "SELECT job_id, token, outcome, started_ms, ended_ms, last_heartbeat_ms, released FROM attempts \
         ORDER BY job_id, started_ms, id",
    )
    .fetch_all(&store.reader)
    .await?;
    let results: HashMap<i64, String> =
        sqlx::query_as("SELECT job_id, token FROM results").fetch_all(&store.reader).await?.into_iter().collect();
    let mut by_job: HashMap<i64, Vec<AttemptRow>> = HashMap::new();
    for attempt in attempts {
        by_job.entry(attempt.job_id).or_default().push(attempt);
    }
    let mut violations = Vec::new();
    for job in &jobs {
        let mut violation = |message: String| violations.push(Violation { job_id: Some(job.id), message });
        let job_attempts = by_job.get(&job.id).map(Vec::as_slice).unwrap_or(&[]);
        for message in job_violations(job, job_attempts, results.get(&job.id), finished) {
            violation(message);
        }
    }
    let orphans: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM results r LEFT JOIN jobs j ON j.id = r.job_id WHERE j.id IS NULL")
            .fetch_one(&store.reader)
            .await?;
    if orphans > 0 {
        violations.push(Violation { job_id: None, message: format!("{orphans} results belong to no job") });
    }
    Ok(violations)
}

fn job_violations(job: &JobRow, attempts: &[AttemptRow], result_token: Option<&String>, finished: bool) -> Vec<String> {
    let mut v = Vec::new();
    if finished && (job.state == "queued" || job.state == "leased") {
        v.push(format!("still {} at the end of the study", job.state));
    }
    match (job.state == "succeeded", result_token) {
        (true, None) => v.push("succeeded without a result".into()),
        (false, Some(_)) => v.push(format!("has a result but is {}", job.state)),
        _ => {}
    }
    if let Some(token) = result_token {
        match attempts.iter().find(|a| &a.token == token) {
            None => v.push("its result's token belongs to no attempt of the job".into()),
            Some(a) if a.outcome != "succeeded" => v.push(format!("the attempt that made its result is {}", a.outcome)),
            Some(_) => {}
        }
    }
    let succeeded = attempts.iter().filter(|a| a.outcome == "succeeded").count();
    if succeeded > 1 {
        v.push(format!("{succeeded} attempts are recorded as succeeded"));
    }
    if job.attempts > job.max_attempts {
        v.push(format!("{} attempts used, more than the maximum {}", job.attempts, job.max_attempts));
    }
    let counted = attempts.iter().filter(|a| !a.released).count() as i64;
    if counted != job.attempts {
        v.push(format!("the job counts {} attempts but {counted} leases used one", job.attempts));
    }
    if job.state == "failed" && !job.failed_permanently && job.attempts < job.max_attempts {
        v.push(format!("failed after {} of {} attempts without a permanent failure", job.attempts, job.max_attempts));
    }
    if job.kind == "noop" && job.noop_fail.is_none() && job.state == "failed" {
        v.push("a healthy noop job failed".into());
    }
    v.extend(lease_violations(job, attempts));
    v
}

fn lease_violations(job: &JobRow, attempts: &[AttemptRow]) -> Vec<String> {
    let mut v = Vec::new();
    let running: Vec<&AttemptRow> = attempts.iter().filter(|a| a.outcome == "running").collect();
    match (job.state.as_str(), running.as_slice()) {
        ("leased", [one]) if job.lease_token.as_deref() == Some(one.token.as_str()) => {}
        ("leased", _) => v.push(format!("leased, but {} running attempts match its lease", running.len())),
        (_, []) => {}
        (state, _) => v.push(format!("{state}, but {} attempts are still running", running.len())),
    }
    for pair in attempts.windows(2) {
        let (earlier, later) = (&pair[0], &pair[1]);
        match earlier.ended_ms {
            Some(ended) if ended <= later.started_ms => {}
            _ => v.push(format!(
                "a lease was granted at {} ms while the previous one (outcome {}) was still live",
                later.started_ms, earlier.outcome
            )),
        }
    }
    for attempt in attempts {
        if let (Some(beat), Some(ended)) = (attempt.last_heartbeat_ms, attempt.ended_ms) {
            if beat > ended {
                v.push(format!("a heartbeat was accepted {} ms after its lease ended", beat - ended));
            }
        }
    }
    if job.failed_permanently {
        let failing = attempts.iter().rposition(|a| a.outcome == "failed");
        if failing.is_some_and(|i| i + 1 < attempts.len()) {
            v.push("leased again after a permanent failure".into());
        }
        if job.state != "failed" {
            v.push(format!("failed permanently but is {}", job.state));
        }
    }
    v
}
