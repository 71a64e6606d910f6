//! `POST /api/v1/lease`.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::State;
use axum::routing::post;
use axum::{Json, Router};
use protocol::farm::{text, Lease, LeaseRequest, LeaseResponse, MAX_IDENTIFIER_CHARS, MAX_JOBS_PER_LEASE};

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
    if !(1..=MAX_JOBS_PER_LEASE).contains(&request.jobs) {
        problems.push(format!("jobs: 1 to {MAX_JOBS_PER_LEASE} (a lockstep batch's lanes), got {}", request.jobs));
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
    let leases: &[Lease] = match &response {
        Ok(LeaseResponse::Leased(lease)) => std::slice::from_ref(lease),
        Ok(LeaseResponse::LeasedBatch { leases }) => leases,
        _ => &[],
    };
    for Lease { job_id, attempt, .. } in leases {
        state.metrics.count("pulsefarm_leases_total", "leased");
        tracing::info!(job = *job_id, worker = %worker, attempt = *attempt, batch = leases.len(), "leased");
    }
    let label = match &response {
        Ok(LeaseResponse::Leased(_) | LeaseResponse::LeasedBatch { .. }) => None,
        Ok(LeaseResponse::Wait { .. }) => Some("wait"),
        Ok(LeaseResponse::Done) => Some("done"),
        Err(queue::QueueError::WorkerQuarantined { .. }) => {
            tracing::warn!(worker = %worker, "lease refused: quarantined");
            Some("quarantined")
        }
        Err(_) => Some("error"),
    };
    if let Some(label) = label {
        state.metrics.count("pulsefarm_leases_total", label);
    }
    Ok(Json(response?))
}
