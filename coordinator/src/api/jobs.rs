//! The worker endpoints on one job (heartbeat, complete, fail, release) and the admin cancel.

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection};
use axum::extract::{Path, State};
use axum::routing::post;
use axum::{Json, Router};
use protocol::farm::{
    CancelOutcome, CompleteOutcome, CompleteRequest, FailOutcome, FailRequest, HeartbeatRequest, HeartbeatResponse,
    ReleaseOutcome, ReleaseRequest, MAX_LOG_TAIL_BYTES,
};

use super::{body, ApiError, AppState};
use crate::queue::{self, PreparedResult};

/// At most this many problems are listed in a 400 answer to a bad result.
const LISTED_PROBLEMS: usize = 20;

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/v1/jobs/{id}/heartbeat", post(heartbeat))
        .route("/api/v1/jobs/{id}/complete", post(complete))
        .route("/api/v1/jobs/{id}/fail", post(fail))
        .route("/api/v1/jobs/{id}/release", post(release))
        .route("/api/v1/jobs/{id}/cancel", post(cancel))
}

type JobPath = Result<Path<i64>, PathRejection>;
type Body = Result<Bytes, BytesRejection>;

async fn heartbeat(
    State(state): State<AppState>,
    path: JobPath,
    bytes: Body,
) -> Result<Json<HeartbeatResponse>, ApiError> {
    let job_id = body::job_id(path)?;
    let request: HeartbeatRequest = body::json(&body::bytes(bytes)?)?;
    if let Some(problem) = request.problem() {
        return Err(ApiError::InvalidRequest(problem));
    }
    let answer = state
        .write(move |store, clock| async move {
            queue::heartbeat(&store, job_id, &request.lease_token, request.beat, clock.as_ref()).await
        })
        .await;
    state.metrics.count("pulsefarm_heartbeats_total", if answer.is_ok() { "accepted" } else { "refused" });
    Ok(Json(answer?))
}

/// Parses, validates and compresses a result (CPU work, off the async threads): the lease token,
/// the result ready to store, and the worker that made it.
fn prepare(bytes: &[u8]) -> Result<(String, PreparedResult, String), ApiError> {
    let request: CompleteRequest = body::json(bytes)?;
    let problems = request.result.validate();
    if !problems.is_empty() {
        let listed: Vec<String> = problems.iter().take(LISTED_PROBLEMS).map(|p| p.to_string()).collect();
        let more = problems.len().saturating_sub(LISTED_PROBLEMS);
        let more = if more > 0 { format!(" (and {more} more)") } else { String::new() };
        return Err(ApiError::InvalidRequest(format!("the result is invalid: {}{more}", listed.join("; "))));
    }
    let worker = request.result.provenance().worker_id.clone();
    Ok((request.lease_token, PreparedResult::new(&request.result), worker))
}

async fn complete(
    State(state): State<AppState>,
    path: JobPath,
    bytes: Body,
) -> Result<Json<CompleteOutcome>, ApiError> {
    let job_id = body::job_id(path)?;
    let bytes = body::bytes(bytes)?;
    let prepared = tokio::task::spawn_blocking(move || prepare(&bytes))
        .await
        .map_err(|e| ApiError::Internal(format!("the result's preparation stopped: {e}")))?;
    let (token, prepared, worker) = prepared?;
    let outcome = state
        .write(
            move |store, clock| async move { queue::complete(&store, job_id, &token, &prepared, clock.as_ref()).await },
        )
        .await;
    let label = match &outcome {
        Ok(CompleteOutcome::Recorded) => "recorded",
        Ok(CompleteOutcome::Replay) => "replay",
        Ok(CompleteOutcome::Duplicate { checksum_matches: true }) => "duplicate",
        Ok(CompleteOutcome::Duplicate { checksum_matches: false }) => "duplicate_mismatch",
        Err(_) => "refused",
    };
    state.metrics.count("pulsefarm_completions_total", label);
    match &outcome {
        Ok(_) => tracing::info!(job = job_id, worker = %worker, outcome = label, "result"),
        Err(error) => tracing::warn!(job = job_id, worker = %worker, %error, "result refused"),
    }
    Ok(Json(outcome?))
}

async fn fail(State(state): State<AppState>, path: JobPath, bytes: Body) -> Result<Json<FailOutcome>, ApiError> {
    let job_id = body::job_id(path)?;
    let mut request: FailRequest = body::json(&body::bytes(bytes)?)?;
    if request.log_tail.len() > 4 * MAX_LOG_TAIL_BYTES {
        return Err(ApiError::InvalidRequest(format!("log_tail: more than {} bytes", 4 * MAX_LOG_TAIL_BYTES)));
    }
    // Stored as sent, but with terminal escapes, NULs and bidirectional overrides made visible.
    request.error = protocol::farm::text::escape_disguising(&request.error);
    request.log_tail = protocol::farm::text::escape_disguising(&request.log_tail);
    let (permanent, first_line) = (request.permanent, request.error.lines().next().unwrap_or("").to_string());
    let outcome = state
        .write(move |store, clock| async move { queue::fail(&store, job_id, &request, clock.as_ref()).await })
        .await;
    let label = match &outcome {
        Ok(FailOutcome::RetryScheduled { .. }) => "retry_scheduled",
        Ok(FailOutcome::Failed) => "failed",
        Err(_) => "refused",
    };
    state.metrics.count("pulsefarm_failures_total", label);
    tracing::warn!(job = job_id, outcome = label, permanent, error = %first_line, "failure reported");
    Ok(Json(outcome?))
}

async fn release(State(state): State<AppState>, path: JobPath, bytes: Body) -> Result<Json<ReleaseOutcome>, ApiError> {
    let job_id = body::job_id(path)?;
    let request: ReleaseRequest = body::json(&body::bytes(bytes)?)?;
    let outcome =
        state
            .write(move |store, clock| async move {
                queue::release(&store, job_id, &request.lease_token, clock.as_ref()).await
            })
            .await;
    state.metrics.count("pulsefarm_releases_total", if outcome.is_ok() { "released" } else { "refused" });
    if outcome.is_ok() {
        tracing::info!(job = job_id, "released");
    }
    Ok(Json(outcome?))
}

async fn cancel(State(state): State<AppState>, path: JobPath) -> Result<Json<CancelOutcome>, ApiError> {
    let job_id = body::job_id(path)?;
    Ok(Json(state.write(move |store, clock| async move { queue::cancel(&store, job_id, clock.as_ref()).await }).await?))
}
