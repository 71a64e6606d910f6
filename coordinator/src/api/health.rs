//! `/healthz` (the process answers), `/readyz` (the database answers and its migrations are
//! applied) and `/` (the dashboard: one self-contained HTML page compiled into the binary).

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Html;
use axum::routing::get;
use axum::{Json, Router};
use serde_json::{json, Value};

use super::{ApiError, AppState};

const DASHBOARD: &str = include_str!("../../assets/dashboard.html");

pub fn router() -> Router<AppState> {
    Router::new().route("/", get(dashboard)).route("/healthz", get(healthz)).route("/readyz", get(readyz))
}

async fn dashboard() -> Html<&'static str> {
    Html(DASHBOARD)
}

async fn healthz() -> Json<Value> {
    Json(json!({"status": "ok"}))
}

async fn readyz(State(state): State<AppState>) -> Result<(StatusCode, Json<Value>), ApiError> {
    match state.store.ready().await {
        Ok(()) => Ok((StatusCode::OK, Json(json!({"status": "ready"})))),
        Err(e) => {
            crate::log(&format!("not ready: {e}"));
            Ok((StatusCode::SERVICE_UNAVAILABLE, Json(json!({"status": "not_ready"}))))
        }
    }
}
