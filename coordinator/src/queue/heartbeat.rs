//! Heartbeats: fenced by the lease token. No matching live lease (expired, re-leased,
//! cancelled, finished) means the worker lost the job and must stop it; a cancellation travels
//! back on the answer.

use protocol::farm::HeartbeatResponse;

use super::{Clock, Fault, QueueError, Store};

/// Extends the lease of `job_id` held by `token` by one TTL, and records the beat its
/// simulation is in when the heartbeat says (a heartbeat without one keeps the last).
pub async fn heartbeat(
    store: &Store,
    job_id: i64,
    token: &str,
    beat: Option<u32>,
    clock: &dyn Clock,
) -> Result<HeartbeatResponse, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let expires = now.plus_seconds(store.settings.lease_ttl_s);
    let extended: Option<i64> = if store.settings.fault == Fault::UnfencedHeartbeat {
        // The deliberately broken heartbeat of `--test-fault unfenced-heartbeat`: any token of
        // the job is believed, even one whose lease ended long ago.
        sqlx::query_scalar(
            "SELECT j.cancel_requested FROM jobs j JOIN attempts a ON a.job_id = j.id WHERE j.id = ? AND a.token = ?",
        )
        .bind(job_id)
        .bind(token)
        .fetch_optional(&mut *tx)
        .await?
    } else {
        sqlx::query_scalar(
            "UPDATE jobs SET lease_expires_ms = ?, updated_ms = ? \
             WHERE id = ? AND state = 'leased' AND lease_token = ? AND lease_expires_ms > ? RETURNING cancel_requested",
        )
        .bind(expires.0)
        .bind(now.0)
        .bind(job_id)
        .bind(token)
        .bind(now.0)
        .fetch_optional(&mut *tx)
        .await?
    };
    let Some(cancel) = extended else {
        return Err(QueueError::LeaseLost { job_id });
    };
    sqlx::query("UPDATE attempts SET last_heartbeat_ms = ?, beat = COALESCE(?, beat) WHERE token = ?")
        .bind(now.0)
        .bind(beat.map(i64::from))
        .bind(token)
        .execute(&mut *tx)
        .await?;
    sqlx::query(
        "UPDATE workers SET last_seen_ms = ? WHERE worker_id = (SELECT worker_id FROM attempts WHERE token = ?)",
    )
    .bind(now.0)
    .bind(token)
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(HeartbeatResponse { lease_expires_in_s: store.settings.lease_ttl_s, cancel: cancel != 0 })
}
