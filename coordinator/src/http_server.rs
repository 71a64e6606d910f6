//! The coordinator's HTTP server: the API's router on hyper's HTTP/1 connections, with the limits
//! a server reachable beyond loopback needs (`docs/farm-api.md`, "Limits"):
//! - a **header-read timeout** (hyper's): a connection that has not sent a whole request head
//!   within it is closed — slow or stalled clients, and idle keep-alive connections;
//! - a **request timeout** (tower-http's, a layer of the router: [`crate::app`] reads it from the
//!   state): a request whose response has not begun within it (a body sent too slowly included)
//!   gets 408;
//! - a **connection limit**: beyond it, new connections wait in the listen backlog until one
//!   ends, so a flood of idle sockets cannot exhaust the process's file descriptors.
//!
//! A shutdown signal stops accepting, lets the requests in flight finish (each within the
//! request timeout) and returns.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// The server's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HttpLimits {
    pub header_read_timeout: Duration,
    pub request_timeout: Duration,
    pub max_connections: usize,
}

impl Default for HttpLimits {
    /// 30 s for a request head (hyper's own default, far above what a worker needs), 120 s for a
    /// response to begin (a result upload of the largest body over a slow link), 1024 connections.
    fn default() -> Self {
        HttpLimits {
            header_read_timeout: Duration::from_secs(30),
            request_timeout: Duration::from_secs(120),
            max_connections: 1024,
        }
    }
}

/// Serves `app` on `listener` until `shutdown` resolves, then drains the connections in flight
/// (waiting at most `limits.request_timeout` and a margin).
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: HttpLimits,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let slots = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder.timer(TokioTimer::new()).header_read_timeout(limits.header_read_timeout);
    tokio::pin!(shutdown);
    loop {
        let slot = tokio::select! {
            slot = Arc::clone(&slots).acquire_owned() => slot.expect("the semaphore is never closed"),
            () = &mut shutdown => break,
        };
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(error) => {
                    // Out of descriptors or a connection reset before it was accepted: the
                    // listener itself is fine; wait a moment rather than spin.
                    crate::log(&format!("accepting a connection: {error}"));
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let _ = stream.set_nodelay(true);
        let service = TowerToHyperService::new(app.clone());
        let connection = graceful.watch(builder.serve_connection(TokioIo::new(stream), service));
        tokio::spawn(async move {
            let _ = connection.await;
            drop(slot);
        });
    }
    drop(listener);
    // The requests in flight end within the request timeout; idle connections close at once.
    tokio::select! {
        () = graceful.shutdown() => {}
        () = tokio::time::sleep(limits.request_timeout + Duration::from_secs(5)) => {
            crate::log("shutdown: connections still open after the request timeout are dropped");
        }
    }
    Ok(())
}
