//! # coordinator — the farm's job queue and HTTP API
//!
//! Brief overview. [`queue`] is the job queue on SQLite: a [`queue::Store`] (WAL, one writer
//! connection, migrations from `migrations/`) and one function per operation — create the study,
//! lease, heartbeat, complete, fail, release, cancel, reap — each taking a [`queue::Clock`] read
//! after the write lock is held, so tests pass a fixed instant and never sleep; the read-only
//! views and the invariant checker read beside it. [`api`] is the HTTP API of
//! `docs/farm-api.md`: [`app`] builds the router over an [`AppState`]. [`serve`] runs it: the
//! single-instance lock, the token file, the reaper task and graceful shutdown. [`export`]
//! writes the dataset (one row per subject, the layout the final stage reads) and the waveforms;
//! [`database`] publishes chunks of exports as one database with its manifest; [`calibration`]
//! the population's history matching over a design of calibration knobs.
//!
//! The coordinator never runs physics: it samples parameter sets and stores what workers send.

pub mod acceptance;
pub mod api;
pub mod bench;
pub mod calibration;
pub mod database;
pub mod durable;
pub mod export;
pub mod fit_farm;
pub mod http_server;
pub mod progress;
pub mod queue;
pub mod serve;

pub use api::{app, AppState};

/// The SHA-256 of `bytes` as lowercase hex (checksums, study and population ids, file digests).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// One event of the coordinator's log (`tracing`, set up by `farm-log`: text or JSON lines on
/// standard error, above any live progress bar).
pub fn log(message: &str) {
    tracing::info!("{message}");
}
