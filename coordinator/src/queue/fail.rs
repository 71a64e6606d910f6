//! Failing: a retryable failure goes back to the queue with exponential backoff until the job's
//! attempts are used up; a permanent one (divergence, invalid parameters) fails the job at once.
//! A worker that fails on several different jobs in a row is quarantined, so a black-hole
//! worker cannot drain the queue into `failed`.

use protocol::farm::{FailOutcome, FailRequest, MAX_LOG_TAIL_BYTES};
use sqlx::{Sqlite, Transaction};

use super::{retry_backoff_s, Clock, Millis, QueueError, Store};

/// The last `max` bytes of `text`, cut at a character boundary.
fn tail(text: &str, max: usize) -> &str {
    if text.len() <= max {
        return text;
    }
    let mut start = text.len() - max;
    while !text.is_char_boundary(start) {
        start += 1;
    }
    &text[start..]
}

/// Records the failure of the live lease `request.lease_token` on `job_id`.
pub async fn fail(
    store: &Store,
    job_id: i64,
    request: &FailRequest,
    clock: &dyn Clock,
) -> Result<FailOutcome, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let live: Option<(i64, i64, String)> = sqlx::query_as(
        "SELECT attempts, max_attempts, lease_worker FROM jobs WHERE id = ? AND state = 'leased' AND lease_token = ?",
    )
    .bind(job_id)
    .bind(&request.lease_token)
    .fetch_optional(&mut *tx)
    .await?;
    let Some((attempts, max_attempts, worker_id)) = live else {
        return Err(QueueError::LeaseLost { job_id });
    };
    let error = tail(request.error.lines().next().unwrap_or(""), 1024);
    let error = if error.is_empty() { "(no error message)" } else { error };
    sqlx::query("UPDATE attempts SET outcome = 'failed', error = ?, log_tail = ?, ended_ms = ? WHERE token = ?")
        .bind(error)
        .bind(tail(&request.log_tail, MAX_LOG_TAIL_BYTES))
        .bind(now.0)
        .bind(&request.lease_token)
        .execute(&mut *tx)
        .await?;
    let outcome = if request.permanent || attempts >= max_attempts {
        finish_failed(&mut tx, job_id, error, request.permanent, now).await?;
        FailOutcome::Failed
    } else {
        let backoff_s = retry_backoff_s(store.settings.retry_backoff_s, attempts as u32);
        requeue_after(&mut tx, job_id, error, now, now.plus_seconds(backoff_s)).await?;
        FailOutcome::RetryScheduled { not_before_in_s: backoff_s }
    };
    charge_worker(&mut tx, &worker_id, job_id, store.settings.quarantine_after, now).await?;
    tx.commit().await?;
    Ok(outcome)
}

async fn finish_failed(
    tx: &mut Transaction<'static, Sqlite>,
    job_id: i64,
    error: &str,
    permanent: bool,
    now: Millis,
) -> Result<(), QueueError> {
    sqlx::query(
        "UPDATE jobs SET state = 'failed', lease_token = NULL, lease_expires_ms = NULL, lease_worker = NULL, \
         failed_permanently = ?, last_error = ?, updated_ms = ?, finished_ms = ? WHERE id = ?",
    )
    .bind(permanent)
    .bind(error)
    .bind(now.0)
    .bind(now.0)
    .bind(job_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

async fn requeue_after(
    tx: &mut Transaction<'static, Sqlite>,
    job_id: i64,
    error: &str,
    now: Millis,
    not_before: Millis,
) -> Result<(), QueueError> {
    sqlx::query(
        "UPDATE jobs SET state = 'queued', lease_token = NULL, lease_expires_ms = NULL, lease_worker = NULL, \
         not_before_ms = ?, last_error = ?, updated_ms = ? WHERE id = ?",
    )
    .bind(not_before.0)
    .bind(error)
    .bind(now.0)
    .bind(job_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

/// Counts a failure against the worker: consecutive failures on *different* jobs quarantine it.
async fn charge_worker(
    tx: &mut Transaction<'static, Sqlite>,
    worker_id: &str,
    job_id: i64,
    quarantine_after: u32,
    now: Millis,
) -> Result<(), QueueError> {
    sqlx::query(
        "UPDATE workers SET failed = failed + 1, last_seen_ms = MAX(last_seen_ms, ?3), \
         consecutive_failures = consecutive_failures + (CASE WHEN last_failed_job IS ?1 THEN 0 ELSE 1 END), \
         last_failed_job = ?1 WHERE worker_id = ?2",
    )
    .bind(job_id)
    .bind(worker_id)
    .bind(now.0)
    .execute(&mut **tx)
    .await?;
    sqlx::query(
        "UPDATE workers SET quarantined_ms = ? WHERE worker_id = ? AND quarantined_ms IS NULL AND consecutive_failures >= ?",
    )
    .bind(now.0)
    .bind(worker_id)
    .bind(quarantine_after as i64)
    .execute(&mut **tx)
    .await?;
    Ok(())
}
