//! Cancelling (admin): a queued job is cancelled at once; a leased one is marked, learns it on
//! its next heartbeat and ends `cancelled` when released or when its lease expires.

use protocol::farm::CancelOutcome;

use super::{Clock, QueueError, Store};

pub async fn cancel(store: &Store, job_id: i64, clock: &dyn Clock) -> Result<CancelOutcome, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let state: Option<String> =
        sqlx::query_scalar("SELECT state FROM jobs WHERE id = ?").bind(job_id).fetch_optional(&mut *tx).await?;
    match state.as_deref() {
        None => return Err(QueueError::NoSuchJob(job_id)),
        Some("queued") => {
            sqlx::query("UPDATE jobs SET state = 'cancelled', cancel_requested = 1, updated_ms = ?1, finished_ms = ?1 WHERE id = ?2")
                .bind(now.0)
                .bind(job_id)
                .execute(&mut *tx)
                .await?;
        }
        Some("leased") => {
            sqlx::query("UPDATE jobs SET cancel_requested = 1, updated_ms = ? WHERE id = ?")
                .bind(now.0)
                .bind(job_id)
                .execute(&mut *tx)
                .await?;
        }
        Some("cancelled") => {}
        Some(finished) => return Err(QueueError::Conflict(format!("job {job_id} is already {finished}"))),
    }
    tx.commit().await?;
    Ok(CancelOutcome::Cancelled)
}
