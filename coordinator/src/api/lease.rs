//! `POST /api/v1/lease`.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::State;
use axum::routing::post;
use axum::{Json, Router};
use protocol::farm::{text, LeaseRequest, LeaseResponse, MAX_IDENTIFIER_CHARS};

use super::{body, ApiError, AppState};
use crate::queue;

pub fn router() -> Router<AppState> {
    Router::new().route("/api/v1/lease", post(lease))
}

fn check(request: &LeaseRequest) -> Result<(), ApiError> {
    let mut problems = Vec::new();
    for (field, value) in [("worker_id", &request.worker_id), ("host", &request.host), ("version", &request.version)] {
        if let Some(problem) = text::identifier_problem(value, MAX_IDENTIFIER_CHARS) {
            problems.push(format!("{field}: {problem}"));
        }
    }
    if request.slots == 0 {
        problems.push("slots: at least 1".to_string());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(ApiError::InvalidRequest(problems.join("; ")))
    }
}

async fn lease(
    State(state): State<AppState>,
    bytes: Result<Bytes, BytesRejection>,
) -> Result<Json<LeaseResponse>, ApiError> {
    let request: LeaseRequest = body::json(&body::bytes(bytes)?)?;
    check(&request)?;
    let worker = request.worker_id.clone();
    let response =
        state.write(move |store, clock| async move { queue::lease(&store, &request, clock.as_ref()).await }).await;
    let label = match &response {
        Ok(LeaseResponse::Leased(protocol::farm::Lease { .. })) => "leased",
        Ok(LeaseResponse::Wait { .. }) => "wait",
        Ok(LeaseResponse::Done) => "done",
        Err(queue::QueueError::WorkerQuarantined { .. }) => "quarantined",
        Err(_) => "error",
    };
    state.metrics.count("pulsefarm_leases_total", label);
    match &response {
        Ok(LeaseResponse::Leased(protocol::farm::Lease { job_id, attempt, .. })) => {
            tracing::info!(job = *job_id, worker = %worker, attempt = *attempt, "leased")
        }
        Err(queue::QueueError::WorkerQuarantined { .. }) => {
            tracing::warn!(worker = %worker, "lease refused: quarantined")
        }
        Ok(_) | Err(_) => {}
    }
    Ok(Json(response?))
}
