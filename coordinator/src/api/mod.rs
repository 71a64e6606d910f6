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

/// Runs a queue write to its end even if the client goes away. axum drops a handler's future
/// when its connection closes; a write transaction dropped between two of its statements leaves
/// the single writer connection at a non-zero transaction depth in sqlx, and every later write
/// would then fail ("begin_with at non-zero transaction depth": seen once in the reliability
/// suite, when a worker aborted itself while its upload was in flight).
pub(crate) async fn to_completion<T, F>(work: F) -> Result<T, crate::queue::QueueError>
where
    F: std::future::Future<Output = Result<T, crate::queue::QueueError>> + Send + 'static,
    T: Send + 'static,
{
    match tokio::spawn(work).await {
        Ok(result) => result,
        Err(e) => Err(crate::queue::QueueError::Corrupt(format!("a queue operation stopped: {e}"))),
    }
}

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    /// The per-study bearer token of worker and admin endpoints.
    pub token: Arc<String>,
    pub clock: Arc<dyn Clock>,
    pub metrics: Arc<Metrics>,
    /// How long a request may take before its response begins (408 past it).
    pub request_timeout: std::time::Duration,
}

impl AppState {
    /// A queue write on this state's store and clock, run to its end (see [`to_completion`]).
    pub(crate) async fn write<T, F, Fut>(&self, work: F) -> Result<T, crate::queue::QueueError>
    where
        F: FnOnce(Store, Arc<dyn Clock>) -> Fut,
        Fut: std::future::Future<Output = Result<T, crate::queue::QueueError>> + Send + 'static,
        T: Send + 'static,
    {
        to_completion(work(self.store.clone(), self.clock.clone())).await.map_err(|e| self.store.name_full_disk(e))
    }

    pub fn new(store: Store, token: String, clock: Arc<dyn Clock>) -> AppState {
        AppState {
            store,
            token: Arc::new(token),
            clock,
            metrics: Arc::new(Metrics::default()),
            request_timeout: crate::http_server::HttpLimits::default().request_timeout,
        }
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
        .layer(tower_http::timeout::TimeoutLayer::with_status_code(
            axum::http::StatusCode::REQUEST_TIMEOUT,
            state.request_timeout,
        ))
        .layer(axum::middleware::from_fn_with_state(Arc::clone(&state.metrics), metrics::count_errors))
        // Every request as a debug span and event (method, path, status, latency): `RUST_LOG=debug`.
        .layer(tower_http::trace::TraceLayer::new_for_http())
        .with_state(state)
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;

    /// A handler dropped mid-request (its client gone) must not stop the queue write it started.
    #[tokio::test]
    async fn a_queue_write_runs_to_its_end_when_its_caller_is_dropped() {
        let (release, released) = tokio::sync::oneshot::channel::<()>();
        let finished = Arc::new(AtomicBool::new(false));
        let marker = finished.clone();
        let caller = tokio::spawn(super::to_completion(async move {
            let _ = released.await;
            marker.store(true, Ordering::SeqCst);
            Ok::<_, crate::queue::QueueError>(())
        }));
        tokio::task::yield_now().await;
        caller.abort(); // the handler's future, dropped as axum drops it on a closed connection
        let _ = caller.await;
        release.send(()).unwrap();
        for _ in 0..100 {
            if finished.load(Ordering::SeqCst) {
                return;
            }
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
        panic!("the write stopped with its caller");
    }
}
