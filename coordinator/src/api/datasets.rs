//! `GET /api/v1/datasets/{fingerprint}`: the dataset of a fit study, as its canonical CSV, for
//! the workers that run its fits (behind the token: it holds every subject's parameters).

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::header::CONTENT_TYPE;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::Router;

use super::{ApiError, AppState};
use crate::queue;

pub fn router() -> Router<AppState> {
    Router::new().route("/api/v1/datasets/{fingerprint}", get(dataset))
}

async fn dataset(
    State(state): State<AppState>,
    path: Result<Path<String>, PathRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let Path(fingerprint) = path.map_err(|e| ApiError::InvalidRequest(format!("the dataset fingerprint: {e}")))?;
    match queue::dataset_csv(&state.store, &fingerprint).await? {
        Some(csv) => Ok(([(CONTENT_TYPE, "text/csv; charset=utf-8")], csv)),
        None => Err(ApiError::NotFound(format!("this study holds no dataset with fingerprint {fingerprint:?}"))),
    }
}
