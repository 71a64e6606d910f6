//! Releasing (SIGTERM drain): the live lease goes back to the queue without using an attempt,
//! or to `cancelled` when a cancellation was waiting for it.

use protocol::farm::ReleaseOutcome;

use super::{Clock, QueueError, Store};

/// Releases the live lease `token` of `job_id`.
pub async fn release(store: &Store, job_id: i64, token: &str, clock: &dyn Clock) -> Result<ReleaseOutcome, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let released = sqlx::query(
        "UPDATE jobs SET state = CASE WHEN cancel_requested = 1 THEN 'cancelled' ELSE 'queued' END, \
         attempts = attempts - 1, lease_token = NULL, lease_expires_ms = NULL, lease_worker = NULL, \
         not_before_ms = ?1, updated_ms = ?1, \
         finished_ms = CASE WHEN cancel_requested = 1 THEN ?1 ELSE NULL END \
         WHERE id = ?2 AND state = 'leased' AND lease_token = ?3",
    )
    .bind(now.0)
    .bind(job_id)
    .bind(token)
    .execute(&mut *tx)
    .await?;
    if released.rows_affected() == 0 {
        return Err(QueueError::LeaseLost { job_id });
    }
    sqlx::query("UPDATE attempts SET outcome = 'released', released = 1, ended_ms = ? WHERE token = ?")
        .bind(now.0)
        .bind(token)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(ReleaseOutcome::Released)
}
