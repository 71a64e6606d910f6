//! The reaper: expired leases go back to the queue, or to `failed` once their attempts are used
//! up (so a job that crashes its worker every time ends failed rather than looping), or to
//! `cancelled` when a cancellation was waiting. At start-up every open lease first gets one TTL
//! of grace, since the coordinator cannot know how long it was down or whether the clock jumped.

use super::{Clock, QueueError, Store};

/// The error recorded on an expired attempt.
pub const EXPIRED_ERROR: &str = "lease expired: no heartbeat (worker lost, killed or paused)";

/// What one reaper pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reaped {
    pub requeued: u64,
    pub failed: u64,
    pub cancelled: u64,
}

/// Reclaims every lease that expired at or before now.
pub async fn reap(store: &Store, clock: &dyn Clock) -> Result<Reaped, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let expired: Vec<(i64, String, i64)> = sqlx::query_as(
        "SELECT id, lease_token, lease_expires_ms FROM jobs INDEXED BY jobs_leased \
         WHERE state = 'leased' AND lease_expires_ms <= ?",
    )
    .bind(now.0)
    .fetch_all(&mut *tx)
    .await?;
    let mut reaped = Reaped::default();
    for (job_id, token, expires_ms) in expired {
        sqlx::query(
            "UPDATE attempts SET outcome = 'expired', error = ?, ended_ms = ? WHERE token = ? AND outcome = 'running'",
        )
        .bind(EXPIRED_ERROR)
        .bind(expires_ms)
        .bind(&token)
        .execute(&mut *tx)
        .await?;
        let state: String = sqlx::query_scalar(
            "UPDATE jobs SET state = CASE WHEN cancel_requested = 1 THEN 'cancelled' \
                                          WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END, \
             lease_token = NULL, lease_expires_ms = NULL, lease_worker = NULL, last_error = ?1, \
             not_before_ms = ?2, updated_ms = ?2, \
             finished_ms = CASE WHEN cancel_requested = 1 OR attempts >= max_attempts THEN ?2 ELSE NULL END \
             WHERE id = ?3 RETURNING state",
        )
        .bind(EXPIRED_ERROR)
        .bind(now.0)
        .bind(job_id)
        .fetch_one(&mut *tx)
        .await?;
        match state.as_str() {
            "failed" => reaped.failed += 1,
            "cancelled" => reaped.cancelled += 1,
            _ => reaped.requeued += 1,
        }
    }
    tx.commit().await?;
    Ok(reaped)
}

/// Gives every open lease one TTL of grace from now (at start-up, before the first reap).
pub async fn grant_grace(store: &Store, clock: &dyn Clock) -> Result<u64, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let grace = now.plus_seconds(store.settings.lease_ttl_s);
    let extended = sqlx::query("UPDATE jobs SET lease_expires_ms = MAX(lease_expires_ms, ?) WHERE state = 'leased'")
        .bind(grace.0)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(extended.rows_affected())
}
