//! The read-only views (no token): status, one job, its waveforms, workers, failures,
//! histograms, examples and `/metrics`.

use std::collections::HashMap;

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, Query, State};
use axum::http::header::CONTENT_TYPE;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::{Json, Router};
use protocol::farm::{Examples, FailureGroup, Histograms, JobView, StatusView, Waveforms, WorkerView};

use super::{body, metrics, ApiError, AppState};
use crate::queue::views;

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/v1/status", get(status))
        .route("/api/v1/jobs/{id}", get(job))
        .route("/api/v1/jobs/{id}/waveforms", get(waveforms))
        .route("/api/v1/workers", get(workers))
        .route("/api/v1/failures", get(failures))
        .route("/api/v1/histograms", get(histograms))
        .route("/api/v1/examples", get(examples))
        .route("/metrics", get(prometheus))
}

async fn status(State(state): State<AppState>) -> Result<Json<StatusView>, ApiError> {
    Ok(Json(views::status(&state.store, state.clock.now()).await?))
}

async fn job(State(state): State<AppState>, path: Result<Path<i64>, PathRejection>) -> Result<Json<JobView>, ApiError> {
    Ok(Json(views::job(&state.store, body::job_id(path)?, state.clock.now()).await?))
}

async fn waveforms(
    State(state): State<AppState>,
    path: Result<Path<i64>, PathRejection>,
) -> Result<Json<Waveforms>, ApiError> {
    let job_id = body::job_id(path)?;
    views::waveforms(&state.store, job_id).await.map(Json).map_err(|e| match e {
        crate::queue::QueueError::NoSuchJob(_) => ApiError::NotFound(format!("job {job_id} has no stored waveforms")),
        other => other.into(),
    })
}

async fn workers(State(state): State<AppState>) -> Result<Json<Vec<WorkerView>>, ApiError> {
    Ok(Json(views::workers(&state.store, state.clock.now()).await?))
}

async fn failures(State(state): State<AppState>) -> Result<Json<Vec<FailureGroup>>, ApiError> {
    Ok(Json(views::failures(&state.store).await?))
}

async fn histograms(State(state): State<AppState>) -> Result<Json<Histograms>, ApiError> {
    Ok(Json(views::histograms(&state.store).await?))
}

async fn examples(
    State(state): State<AppState>,
    Query(query): Query<HashMap<String, String>>,
) -> Result<Json<Examples>, ApiError> {
    let n = match query.get("n") {
        None => 3,
        Some(text) => text.parse().map_err(|_| ApiError::InvalidRequest(format!("n: {text:?} is not a count")))?,
    };
    Ok(Json(views::examples(&state.store, n).await?))
}

async fn prometheus(State(state): State<AppState>) -> Result<impl IntoResponse, ApiError> {
    let text = metrics::render(&state.metrics, &state.store, state.clock.now()).await?;
    Ok(([(CONTENT_TYPE, "text/plain; version=0.0.4")], text))
}
