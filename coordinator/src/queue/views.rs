//! The read-only views, from the reader pool (never holding the write lock): status with rate
//! and ETA, one job with its attempts, the workers, failures grouped by error, the Fig. 5
//! histograms over accepted results and example waveforms.

use protocol::farm::{
    AcceptanceSummary, AttemptView, Example, ExampleSite, Examples, FailureGroup, Histogram, Histograms, JobCounts,
    JobInfo, JobView, StatusView, StudySummary, Waveforms, WorkerState, WorkerView, WorkersSummary,
};
use sqlx::FromRow;

use super::study::{load_study, StudyKind};
use super::{waveform_codec, Millis, QueueError, Store};

/// The window over which throughput is measured.
const RATE_WINDOW_MS: i64 = 3_600_000;

pub async fn job_counts(store: &Store) -> Result<JobCounts, QueueError> {
    let rows: Vec<(String, i64)> =
        sqlx::query_as("SELECT state, COUNT(*) FROM jobs GROUP BY state").fetch_all(&store.reader).await?;
    let mut counts = JobCounts::default();
    for (state, n) in rows {
        let n = n as u64;
        match state.as_str() {
            "queued" => counts.queued = n,
            "leased" => counts.leased = n,
            "succeeded" => counts.succeeded = n,
            "failed" => counts.failed = n,
            _ => counts.cancelled = n,
        }
    }
    Ok(counts)
}

fn study_summary(kind: Option<StudyKind>, created_ms: i64) -> StudySummary {
    let created_at = Millis(created_ms).rfc3339();
    match kind {
        Some(StudyKind::Simulate(s)) => StudySummary {
            name: s.name,
            seed: s.seed,
            train_subjects: s.train_subjects,
            test_subjects: s.test_subjects,
            created_at,
        },
        Some(StudyKind::Noop(t)) => {
            StudySummary { name: "test-jobs".into(), seed: 0, train_subjects: t.jobs, test_subjects: 0, created_at }
        }
        Some(StudyKind::Fit(config)) => StudySummary {
            name: config["name"].as_str().unwrap_or("analysis").to_string(),
            seed: config["seed"].as_u64().unwrap_or(0),
            train_subjects: 0,
            test_subjects: 0,
            created_at,
        },
        None => StudySummary { name: String::new(), seed: 0, train_subjects: 0, test_subjects: 0, created_at },
    }
}

/// `GET /api/v1/status`.
pub async fn status(store: &Store, now: Millis) -> Result<StatusView, QueueError> {
    let created_ms: Option<i64> =
        sqlx::query_scalar("SELECT created_ms FROM study WHERE id = 1").fetch_optional(&store.reader).await?;
    let study = study_summary(load_study(store).await?, created_ms.unwrap_or(0));
    let counts = job_counts(store).await?;
    let delayed: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND not_before_ms > ?")
        .bind(now.0)
        .fetch_one(&store.reader)
        .await?;
    // The window is the last hour, or less when the work began (or resumed) within it: its start
    // is the first attempt started in the hour, so a farm resumed after a pause is not measured
    // over the idle time before it.
    let window_start = now.0 - RATE_WINDOW_MS;
    let (finished, succeeded, first_start): (i64, i64, Option<i64>) = sqlx::query_as(
        "SELECT (SELECT COUNT(*) FROM jobs WHERE finished_ms > ?1 AND state IN ('succeeded', 'failed')), \
                (SELECT COUNT(*) FROM jobs WHERE finished_ms > ?1 AND state = 'succeeded'), \
                (SELECT MIN(started_ms) FROM attempts WHERE started_ms > ?1)",
    )
    .bind(window_start)
    .fetch_one(&store.reader)
    .await?;
    // No attempt started in the hour (every running job is older than it): the whole hour.
    let window_s = (now.0 - first_start.unwrap_or(window_start)) as f64 / 1000.0;
    let per_s = |jobs: i64| if window_s > 0.0 { jobs as f64 / window_s } else { 0.0 };
    let workers = workers_summary(store).await?;
    let remaining = (counts.queued + counts.leased) as f64;
    // The queue empties at the rate jobs end (failures included), but only while someone works.
    let eta_s = if remaining == 0.0 {
        Some(0.0)
    } else if workers.active > 0 && per_s(finished) > 0.0 {
        Some(remaining / per_s(finished))
    } else {
        None
    };
    Ok(StatusView {
        study,
        counts,
        delayed: delayed as u64,
        throughput_per_hour: per_s(succeeded) * 3600.0,
        eta_s,
        acceptance: acceptance(store).await?,
        workers,
        generated_at: now.rfc3339(),
    })
}

async fn acceptance(store: &Store) -> Result<AcceptanceSummary, QueueError> {
    let (results, accepted): (i64, i64) =
        sqlx::query_as("SELECT COUNT(*), COALESCE(SUM(accepted = 1), 0) FROM results WHERE accepted IS NOT NULL")
            .fetch_one(&store.reader)
            .await?;
    let rejected: Vec<(String, i64)> =
        sqlx::query_as("SELECT criterion, COUNT(*) FROM result_rejections GROUP BY criterion")
            .fetch_all(&store.reader)
            .await?;
    Ok(AcceptanceSummary {
        results: results as u64,
        accepted: accepted as u64,
        rejected_by_criterion: rejected.into_iter().map(|(c, n)| (c, n as u64)).collect(),
    })
}

async fn workers_summary(store: &Store) -> Result<WorkersSummary, QueueError> {
    let (active, quarantined): (i64, i64) = sqlx::query_as(
        "SELECT (SELECT COUNT(DISTINCT lease_worker) FROM jobs WHERE state = 'leased'), \
                (SELECT COUNT(*) FROM workers WHERE quarantined_ms IS NOT NULL)",
    )
    .fetch_one(&store.reader)
    .await?;
    Ok(WorkersSummary { active: active as u64, quarantined: quarantined as u64 })
}

#[derive(FromRow)]
struct JobRow {
    id: i64,
    state: String,
    kind: String,
    attempts: i64,
    max_attempts: i64,
    split: Option<String>,
    subject_index: i64,
    created_ms: i64,
    updated_ms: i64,
    not_before_ms: i64,
    lease_expires_ms: Option<i64>,
    last_error: Option<String>,
}

#[derive(FromRow)]
struct AttemptRow {
    attempt: i64,
    worker_id: String,
    outcome: String,
    error: Option<String>,
    log_tail: Option<String>,
    started_ms: i64,
    ended_ms: Option<i64>,
}

/// `GET /api/v1/jobs/{id}`.
pub async fn job(store: &Store, job_id: i64, now: Millis) -> Result<JobView, QueueError> {
    let row: Option<JobRow> = sqlx::query_as(
        "SELECT id, state, kind, attempts, max_attempts, split, subject_index, created_ms, updated_ms, not_before_ms, \
         lease_expires_ms, last_error FROM jobs WHERE id = ?",
    )
    .bind(job_id)
    .fetch_optional(&store.reader)
    .await?;
    let row = row.ok_or(QueueError::NoSuchJob(job_id))?;
    let attempts: Vec<AttemptRow> = sqlx::query_as(
        "SELECT attempt, worker_id, outcome, error, log_tail, started_ms, ended_ms FROM attempts \
         WHERE job_id = ? ORDER BY started_ms, id",
    )
    .bind(job_id)
    .fetch_all(&store.reader)
    .await?;
    let result: Option<String> = sqlx::query_scalar("SELECT result_json FROM results WHERE job_id = ?")
        .bind(job_id)
        .fetch_optional(&store.reader)
        .await?;
    let result = result
        .map(|text| {
            serde_json::from_str(&text).map_err(|e| QueueError::Corrupt(format!("result of job {job_id}: {e}")))
        })
        .transpose()?;
    let queued_waiting = row.state == "queued" && row.not_before_ms > now.0;
    Ok(JobView {
        job: JobInfo {
            id: row.id,
            state: row.state,
            kind: row.kind,
            attempts: row.attempts as u32,
            max_attempts: row.max_attempts as u32,
            split: row.split,
            subject_index: row.subject_index as u64,
            created_at: Millis(row.created_ms).rfc3339(),
            updated_at: Millis(row.updated_ms).rfc3339(),
            not_before_in_s: queued_waiting.then(|| now.seconds_until(Millis(row.not_before_ms))),
            lease_expires_in_s: row.lease_expires_ms.map(|ms| now.seconds_until(Millis(ms))),
            last_error: row.last_error,
        },
        attempts: attempts
            .into_iter()
            .map(|a| AttemptView {
                attempt: a.attempt as u32,
                worker_id: a.worker_id,
                outcome: a.outcome,
                error: a.error,
                log_tail: a.log_tail,
                started_at: Millis(a.started_ms).rfc3339(),
                ended_at: a.ended_ms.map(|ms| Millis(ms).rfc3339()),
            })
            .collect(),
        result,
    })
}

/// `GET /api/v1/jobs/{id}/waveforms`.
pub async fn waveforms(store: &Store, job_id: i64) -> Result<Waveforms, QueueError> {
    let row: Option<(f64, i64, String, Vec<u8>)> =
        sqlx::query_as("SELECT sample_interval_s, samples, site_names_json, data FROM waveforms WHERE job_id = ?")
            .bind(job_id)
            .fetch_optional(&store.reader)
            .await?;
    let (interval, samples, names, data) = row.ok_or(QueueError::NoSuchJob(job_id))?;
    let corrupt = |e: String| QueueError::Corrupt(format!("waveforms of job {job_id}: {e}"));
    let names: Vec<String> = serde_json::from_str(&names).map_err(|e| corrupt(e.to_string()))?;
    waveform_codec::decode(&data, interval, samples as usize, &names).map_err(corrupt)
}

#[derive(FromRow)]
struct WorkerRow {
    worker_id: String,
    host: String,
    version: String,
    slots: i64,
    last_seen_ms: i64,
    succeeded: i64,
    failed: i64,
    consecutive_failures: i64,
    quarantined_ms: Option<i64>,
    leased_jobs: Option<String>,
    /// `job:beat` of each leased job whose heartbeats said its beat.
    beats: Option<String>,
}

/// `GET /api/v1/workers`; a worker unseen for three lease TTLs is `gone`.
pub async fn workers(store: &Store, now: Millis) -> Result<Vec<WorkerView>, QueueError> {
    let rows: Vec<WorkerRow> = sqlx::query_as(
        "SELECT w.worker_id, w.host, w.version, w.slots, w.last_seen_ms, w.succeeded, w.failed, w.consecutive_failures, \
         w.quarantined_ms, (SELECT GROUP_CONCAT(id) FROM jobs WHERE state = 'leased' AND lease_worker = w.worker_id) \
         AS leased_jobs, (SELECT GROUP_CONCAT(j.id || ':' || a.beat) FROM jobs j JOIN attempts a \
         ON a.token = j.lease_token WHERE j.state = 'leased' AND j.lease_worker = w.worker_id \
         AND a.beat IS NOT NULL) AS beats FROM workers w ORDER BY w.worker_id",
    )
    .fetch_all(&store.reader)
    .await?;
    let gone_after_s = 3.0 * store.settings.lease_ttl_s;
    Ok(rows
        .into_iter()
        .map(|w| {
            let leased_jobs: Vec<i64> =
                w.leased_jobs.unwrap_or_default().split(',').filter_map(|id| id.parse().ok()).collect();
            let beats = w
                .beats
                .unwrap_or_default()
                .split(',')
                .filter_map(|pair| pair.split_once(':'))
                .filter_map(|(job, beat)| Some((job.parse().ok()?, beat.parse().ok()?)))
                .collect();
            let ago = Millis(w.last_seen_ms).seconds_until(now).max(0.0);
            let state = if w.quarantined_ms.is_some() {
                WorkerState::Quarantined
            } else if !leased_jobs.is_empty() {
                WorkerState::Active
            } else if ago <= gone_after_s {
                WorkerState::Idle
            } else {
                WorkerState::Gone
            };
            WorkerView {
                worker_id: w.worker_id,
                host: w.host,
                version: w.version,
                slots: w.slots as u32,
                last_seen_ago_s: ago,
                state,
                succeeded: w.succeeded as u64,
                failed: w.failed as u64,
                consecutive_failures: w.consecutive_failures as u32,
                leased_jobs,
                beats,
            }
        })
        .collect())
}

/// `GET /api/v1/failures`: failed and expired attempts grouped by error text, largest first.
pub async fn failures(store: &Store) -> Result<Vec<FailureGroup>, QueueError> {
    let rows: Vec<(String, i64, String, Option<String>)> = sqlx::query_as(
        "SELECT a.error, COUNT(*), GROUP_CONCAT(DISTINCT a.job_id), \
         (SELECT b.log_tail FROM attempts b WHERE b.error = a.error ORDER BY b.ended_ms DESC LIMIT 1) \
         FROM attempts a WHERE a.outcome IN ('failed', 'expired') AND a.error IS NOT NULL \
         GROUP BY a.error ORDER BY COUNT(*) DESC LIMIT 100",
    )
    .fetch_all(&store.reader)
    .await?;
    Ok(rows
        .into_iter()
        .map(|(error, count, ids, log_tail)| FailureGroup {
            error,
            count: count as u64,
            job_ids: ids.split(',').filter_map(|id| id.parse().ok()).collect(),
            log_tail: log_tail.unwrap_or_default(),
        })
        .collect())
}

/// Equal-width bins over the data's range (one bin of width 1 around a constant).
pub fn histogram(values: &[f64], bins: usize) -> Histogram {
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if values.is_empty() {
        return Histogram { edges: Vec::new(), counts: Vec::new() };
    }
    let (low, high) = if high > low { (low, high) } else { (low - 0.5, low + 0.5) };
    let width = (high - low) / bins as f64;
    let edges = (0..=bins).map(|i| low + width * i as f64).collect();
    let mut counts = vec![0u64; bins];
    for v in values {
        counts[(((v - low) / width) as usize).min(bins - 1)] += 1;
    }
    Histogram { edges, counts }
}

/// `GET /api/v1/histograms`: HR, SV, CO = HR·SV, aPWV, MBP, PP = SBP − DBP, DBP, SBP.
pub async fn histograms(store: &Store) -> Result<Histograms, QueueError> {
    let rows: Vec<(f64, f64, f64, f64, f64, f64)> = sqlx::query_as(
        "SELECT hr_bpm, sv_ml, apwv_m_s, dbp_mmhg, sbp_mmhg, mbp_mmhg FROM results \
         WHERE accepted = 1 AND hr_bpm IS NOT NULL",
    )
    .fetch_all(&store.reader)
    .await?;
    let column = |f: &dyn Fn(&(f64, f64, f64, f64, f64, f64)) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let variables: [(&str, Vec<f64>); 8] = [
        ("hr_bpm", column(&|r| r.0)),
        ("sv_ml", column(&|r| r.1)),
        ("co_l_min", column(&|r| r.0 * r.1 / 1000.0)),
        ("apwv_m_s", column(&|r| r.2)),
        ("mbp_mmhg", column(&|r| r.5)),
        ("pp_mmhg", column(&|r| r.4 - r.3)),
        ("dbp_mmhg", column(&|r| r.3)),
        ("sbp_mmhg", column(&|r| r.4)),
    ];
    let bins = (rows.len() as f64).sqrt().ceil().clamp(1.0, 30.0) as usize;
    Ok(Histograms {
        accepted: rows.len() as u64,
        variables: variables.into_iter().map(|(name, values)| (name.to_string(), histogram(&values, bins))).collect(),
    })
}

/// `GET /api/v1/examples?n=N`: the latest `n` results with waveforms, pressures only.
pub async fn examples(store: &Store, n: u32) -> Result<Examples, QueueError> {
    let rows: Vec<(i64, i64, Option<bool>)> = sqlx::query_as(
        "SELECT r.job_id, j.subject_index, r.accepted FROM results r JOIN jobs j ON j.id = r.job_id \
         JOIN waveforms w ON w.job_id = r.job_id ORDER BY r.received_ms DESC LIMIT ?",
    )
    .bind(n.min(20) as i64)
    .fetch_all(&store.reader)
    .await?;
    let mut examples = Vec::new();
    for (job_id, subject_index, accepted) in rows {
        let waveforms = waveforms(store, job_id).await?;
        examples.push(Example {
            job_id,
            subject_index: subject_index as u64,
            accepted: accepted.unwrap_or(false),
            sample_interval_s: waveforms.sample_interval_s,
            sites: waveforms
                .sites
                .into_iter()
                .map(|site| ExampleSite { name: site.name, pressure_pa: site.pressure_pa })
                .collect(),
        });
    }
    Ok(Examples { examples })
}
