//! The final stage's fits on the farm (`coordinator analyze --farm`): the fit study with its
//! dataset, jobs added phase by phase while the study is open, and what the analysis reads back
//! (the records of succeeded jobs, the items still in flight, the jobs that failed).

use std::collections::HashSet;

use analysis::work::WorkKind;
use protocol::farm::{FitResult, FitSpec, JobResult, JobSpec};
use serde_json::{json, Value};

use super::study::{insert_job, insert_study, stored_config, NewJob};
use super::{Clock, Created, QueueError, Store};

/// The final stage's study: created open (more jobs to come) with its dataset, or, when the
/// database already holds it, checked to be the same analysis (the same dataset and options).
pub async fn create_fit_study(
    store: &Store,
    name: &str,
    config: &Value,
    dataset_fingerprint: &str,
    dataset_csv: &str,
    dataset_rows: usize,
    clock: &dyn Clock,
) -> Result<Created, QueueError> {
    let mut tx = store.begin_write().await?;
    if let Some((kind, stored)) = stored_config(&mut tx).await? {
        if kind != "fit" {
            return Err(QueueError::Study(format!(
                "{} holds a {kind} study, not the fits of an analysis: use another --out",
                store.path().display()
            )));
        }
        let keys: std::collections::BTreeSet<&String> = stored
            .as_object()
            .into_iter()
            .flat_map(|o| o.keys())
            .chain(config.as_object().into_iter().flat_map(|o| o.keys()))
            .collect();
        let differing: Vec<&str> = keys
            .into_iter()
            .filter(|key| stored.get(key.as_str()) != config.get(key.as_str()))
            .map(|k| k.as_str())
            .collect();
        return if differing.is_empty() {
            Ok(Created::AlreadyThere)
        } else {
            Err(QueueError::Study(format!(
                "{} holds the fits of another analysis (differing in: {}): use another --out or delete it",
                store.path().display(),
                differing.join(", ")
            )))
        };
    }
    let now = clock.now();
    insert_study(&mut tx, name, "fit", &config.to_string(), now).await?;
    sqlx::query("UPDATE study SET open = 1 WHERE id = 1").execute(&mut *tx).await?;
    sqlx::query("INSERT INTO datasets (fingerprint, csv, rows, created_ms) VALUES (?, ?, ?, ?)")
        .bind(dataset_fingerprint)
        .bind(dataset_csv)
        .bind(dataset_rows as i64)
        .bind(now.0)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(Created::New { jobs: 0 })
}

/// Adds fit jobs to the open fit study in one transaction; with `close`, also says that no more
/// will come (so leases answer done once they are finished). Returns the new jobs' ids.
pub async fn enqueue_fit_jobs(
    store: &Store,
    specs: &[FitSpec],
    max_attempts: u32,
    close: bool,
    clock: &dyn Clock,
) -> Result<Vec<i64>, QueueError> {
    let mut tx = store.begin_write().await?;
    let (kind, open): (String, i64) = sqlx::query_as("SELECT kind, open FROM study WHERE id = 1")
        .fetch_optional(&mut *tx)
        .await?
        .ok_or_else(|| QueueError::Study("the database holds no study".into()))?;
    if kind != "fit" {
        return Err(QueueError::Study(format!("fit jobs can only be added to a fit study, not a {kind} study")));
    }
    if open == 0 {
        return Err(QueueError::Study("the fit study is closed: reopen it before adding jobs".into()));
    }
    let next: i64 =
        sqlx::query_scalar("SELECT COALESCE(MAX(subject_index) + 1, 0) FROM jobs").fetch_one(&mut *tx).await?;
    let now = clock.now();
    let mut ids = Vec::with_capacity(specs.len());
    for (offset, spec) in specs.iter().enumerate() {
        let spec = JobSpec::Fit(spec.clone());
        let job = NewJob {
            index: (next as u64) + offset as u64,
            split: None,
            kind: "fit",
            spec: &spec,
            variables: json!({}),
        };
        insert_job(&mut tx, &job, max_attempts, now).await?;
        ids.push(sqlx::query_scalar("SELECT last_insert_rowid()").fetch_one(&mut *tx).await?);
    }
    if close {
        sqlx::query("UPDATE study SET open = 0 WHERE id = 1").execute(&mut *tx).await?;
    }
    tx.commit().await?;
    Ok(ids)
}

/// The canonical CSV of a fit study's dataset, if the database holds that fingerprint.
pub async fn dataset_csv(store: &Store, fingerprint: &str) -> Result<Option<String>, QueueError> {
    Ok(sqlx::query_scalar("SELECT csv FROM datasets WHERE fingerprint = ?")
        .bind(fingerprint)
        .fetch_optional(&store.reader)
        .await?)
}

/// Opens (or reopens) the fit study for more jobs.
pub async fn reopen_fit_study(store: &Store) -> Result<(), QueueError> {
    let mut tx = store.begin_write().await?;
    let updated = sqlx::query("UPDATE study SET open = 1 WHERE id = 1 AND kind = 'fit'").execute(&mut *tx).await?;
    if updated.rows_affected() != 1 {
        return Err(QueueError::Study("the database holds no fit study".into()));
    }
    tx.commit().await?;
    Ok(())
}

/// Says that no more jobs will come: leases answer done once every job has ended.
pub async fn close_fit_study(store: &Store) -> Result<(), QueueError> {
    let mut tx = store.begin_write().await?;
    sqlx::query("UPDATE study SET open = 0 WHERE id = 1").execute(&mut *tx).await?;
    tx.commit().await?;
    Ok(())
}

/// The ids of every fit job with a result, in id order.
pub async fn fit_result_ids(store: &Store) -> Result<Vec<i64>, QueueError> {
    Ok(sqlx::query_scalar(
        "SELECT r.job_id FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.kind = 'fit' ORDER BY r.job_id",
    )
    .fetch_all(&store.reader)
    .await?)
}

/// The result of a succeeded fit job.
pub async fn fit_result(store: &Store, job_id: i64) -> Result<FitResult, QueueError> {
    let json: Option<String> = sqlx::query_scalar("SELECT result_json FROM results WHERE job_id = ?")
        .bind(job_id)
        .fetch_optional(&store.reader)
        .await?;
    let json = json.ok_or(QueueError::NoSuchJob(job_id))?;
    match serde_json::from_str(&json) {
        Ok(JobResult::Fit(result)) => Ok(result),
        Ok(_) => Err(QueueError::Corrupt(format!("job {job_id} is a fit job with another kind of result"))),
        Err(e) => Err(QueueError::Corrupt(format!("the result of job {job_id}: {e}"))),
    }
}

/// What the fit jobs hold that has not succeeded.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitBacklog {
    /// (model, fit) of every item of a queued or leased job.
    pub in_flight: HashSet<(String, WorkKind)>,
    /// Jobs that ended without a result (failed or cancelled).
    pub ended_without_result: Vec<EndedJob>,
}

/// A fit job that ended without a result.
#[derive(Clone, Debug, PartialEq)]
pub struct EndedJob {
    pub job_id: i64,
    /// Its last error, or how it ended.
    pub error: String,
    /// (model, fit) of its items.
    pub items: Vec<(String, WorkKind)>,
}

pub async fn fit_backlog(store: &Store) -> Result<FitBacklog, QueueError> {
    let rows: Vec<(i64, String, String, Option<String>)> = sqlx::query_as(
        "SELECT id, state, spec_json, last_error FROM jobs \
         WHERE kind = 'fit' AND state IN ('queued', 'leased', 'failed', 'cancelled') ORDER BY id",
    )
    .fetch_all(&store.reader)
    .await?;
    let mut backlog = FitBacklog::default();
    for (job_id, state, spec, error) in rows {
        let JobSpec::Fit(spec) =
            serde_json::from_str(&spec).map_err(|e| QueueError::Corrupt(format!("the spec of job {job_id}: {e}")))?
        else {
            return Err(QueueError::Corrupt(format!("job {job_id} is a fit job without a fit spec")));
        };
        let items = spec.items.into_iter().map(|item| (item.model, item.kind));
        if state == "queued" || state == "leased" {
            backlog.in_flight.extend(items);
        } else {
            let error = error.unwrap_or_else(|| format!("the job was {state}"));
            backlog.ended_without_result.push(EndedJob { job_id, error, items: items.collect() });
        }
    }
    Ok(backlog)
}
