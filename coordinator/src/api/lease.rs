//! `POST /api/v1/lease`.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::State;
use axum::routing::post;
use axum::{Json, Router};
use protocol::farm::{LeaseRequest, LeaseResponse};

use super::{body, ApiError, AppState};
use crate::queue;

pub fn router() -> Router<AppState> {
    Router::new().route("/api/v1/lease", post(lease))
}

fn check(request: &LeaseRequest) -> Result<(), ApiError> {
    let mut problems = Vec::new();
    if request.worker_id.is_empty() || request.worker_id.len() > 200 {
        problems.push("worker_id: 1 to 200 characters");
    }
    if request.slots == 0 {
        problems.push("slots: at least 1");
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
    let response =
        state.write(move |store, clock| async move { queue::lease(&store, &request, clock.as_ref()).await }).await;
    let label = match &response {
        Ok(LeaseResponse::Leased { .. }) => "leased",
        Ok(LeaseResponse::Wait { .. }) => "wait",
        Ok(LeaseResponse::Done) => "done",
        Err(queue::QueueError::WorkerQuarantined { .. }) => "quarantined",
        Err(_) => "error",
    };
    state.metrics.count("pulsefarm_leases_total", label);
    Ok(Json(response?))
}
