//! The HTTP API of `docs/farm-api.md` (axum): [`app`] builds the router over an [`AppState`],
//! so tests drive it with `oneshot` and `serve` binds it to a socket. One file per resource;
//! one [`ApiError`] maps every failure to its status code and JSON body.

mod auth;
mod body;
mod datasets;
mod error;
mod health;
mod jobs;
mod lease;
pub mod metrics;
mod views;

use std::sync::Arc;

use axum::extract::DefaultBodyLimit;
use axum::Router;

pub use error::ApiError;
pub use metrics::Metrics;

use crate::queue::{Clock, Store};

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    /// The per-study bearer token of worker and admin endpoints.
    pub token: Arc<String>,
    pub clock: Arc<dyn Clock>,
    pub metrics: Arc<Metrics>,
}

impl AppState {
    pub fn new(store: Store, token: String, clock: Arc<dyn Clock>) -> AppState {
        AppState { store, token: Arc::new(token), clock, metrics: Arc::new(Metrics::default()) }
    }
}

/// The whole API: worker and admin endpoints behind the token, read-only views open.
pub fn app(state: AppState) -> Router {
    let protected = Router::new()
        .merge(lease::router())
        .merge(jobs::router())
        .merge(datasets::router())
        .route_layer(axum::middleware::from_fn_with_state(state.clone(), auth::require_token));
    Router::new()
        .merge(protected)
        .merge(views::router())
        .merge(health::router())
        .fallback(|| async { ApiError::NotFound("no such endpoint".into()) })
        .layer(DefaultBodyLimit::max(protocol::farm::MAX_BODY_BYTES))
        .with_state(state)
}
