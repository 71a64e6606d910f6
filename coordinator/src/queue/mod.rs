//! The job queue on SQLite: one function per queue operation (create the study, lease,
//! heartbeat, complete, fail, release, cancel, reap), each one `BEGIN IMMEDIATE` write
//! transaction that reads the clock only after the write lock is held, plus the read-only views
//! and the invariant checker.
//!
//! Durability: WAL with `synchronous=NORMAL`. A committed transaction survives a crash of the
//! coordinator process (kill −9); a power loss or kernel crash may roll back the last commits
//! before the WAL's next checkpoint. Workers spool results and resend until acknowledged, so a
//! rolled-back result is sent again; a rolled-back lease is re-leased (at-least-once execution,
//! exactly-once recording either way).
//!
//! Writes go through a pool of one connection, so in-process writers queue in tokio rather than
//! spin in SQLite's busy handler; `BEGIN IMMEDIATE` and `busy_timeout` still guard against other
//! processes (`coordinator check` and `export` read the same file through WAL).

mod cancel;
mod check;
mod complete;
mod fail;
mod fit;
mod heartbeat;
mod lease;
mod reap;
mod release;
mod store;
mod study;
pub mod views;
pub mod waveform_codec;

use std::time::{Duration, SystemTime, UNIX_EPOCH};

pub use cancel::cancel;
pub use check::{check_invariants, history, History, Violation};
pub use complete::{complete, PreparedResult};
pub use fail::fail;
pub use fit::{
    close_fit_study, create_fit_study, dataset_csv, enqueue_fit_jobs, fit_backlog, fit_result, fit_result_ids,
    reopen_fit_study, EndedJob, FitBacklog,
};
pub use heartbeat::heartbeat;
pub use lease::lease;
pub use reap::{grant_grace, reap, Reaped, EXPIRED_ERROR};
pub use release::release;
pub use store::{Store, MIGRATOR};
pub use study::{
    check_study, create_study, create_test_study, load_study, population_id, population_spec, read_study_file,
    study_sampler, variables_json, Created, StudyKind, TestStudy,
};

/// An instant: milliseconds since the Unix epoch (UTC).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Millis(pub i64);

impl Millis {
    pub fn plus_seconds(self, seconds: f64) -> Millis {
        Millis(self.0 + (seconds * 1000.0).round() as i64)
    }

    /// Seconds from `self` until `later` (negative if `later` is earlier).
    pub fn seconds_until(self, later: Millis) -> f64 {
        (later.0 - self.0) as f64 / 1000.0
    }

    /// RFC 3339 UTC with milliseconds.
    pub fn rfc3339(self) -> String {
        let time = UNIX_EPOCH + Duration::from_millis(self.0.max(0) as u64);
        humantime::format_rfc3339_millis(time).to_string()
    }
}

/// Where an operation reads the time, after it holds the write lock.
pub trait Clock: Send + Sync {
    fn now(&self) -> Millis;
}

/// A fixed instant is a clock (what the tests pass).
impl Clock for Millis {
    fn now(&self) -> Millis {
        *self
    }
}

/// The system's wall clock.
#[derive(Clone, Copy, Debug, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> Millis {
        let since = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
        Millis(since.as_millis() as i64)
    }
}

/// Test-only faults that break the queue on purpose, to show the reliability suite has teeth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Fault {
    #[default]
    None,
    /// The claim reads the next job in one transaction and leases it in another.
    RacyClaim,
    /// Heartbeats extend the lease without checking the token.
    UnfencedHeartbeat,
}

/// The queue's timing and retry policy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueueSettings {
    pub lease_ttl_s: f64,
    pub heartbeat_interval_s: f64,
    /// The retry backoff's base: attempt n waits base·2^(n−1), jittered, capped at 10 min.
    pub retry_backoff_s: f64,
    /// Consecutive failures on different jobs after which a worker is quarantined.
    pub quarantine_after: u32,
    pub fault: Fault,
}

impl Default for QueueSettings {
    fn default() -> Self {
        QueueSettings {
            lease_ttl_s: 60.0,
            heartbeat_interval_s: 15.0,
            retry_backoff_s: 30.0,
            quarantine_after: 5,
            fault: Fault::None,
        }
    }
}

/// The longest retry backoff.
pub const MAX_BACKOFF_S: f64 = 600.0;

/// Why a queue operation did not happen.
#[derive(Debug)]
pub enum QueueError {
    /// The job does not exist.
    NoSuchJob(i64),
    /// The token is not the job's live lease (or, for complete, never belonged to the job).
    LeaseLost {
        job_id: i64,
    },
    WorkerQuarantined {
        worker_id: String,
    },
    /// The request conflicts with the job's state (cancelling a finished job, a result for a
    /// cancelled job).
    Conflict(String),
    /// A result of another kind than its job's, or a fit result that does not answer its job's items.
    WrongKind(String),
    /// The study file or the stored study is wrong.
    Study(String),
    /// The database failed.
    Database(sqlx::Error),
    /// The database's disk is full (SQLITE_FULL, or ENOSPC): the write was rolled back, and the
    /// same request succeeds once space is freed.
    DiskFull {
        database: std::path::PathBuf,
        detail: String,
    },
    /// Stored data that does not read back (a bug or a damaged database).
    Corrupt(String),
}

impl std::fmt::Display for QueueError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QueueError::NoSuchJob(id) => write!(f, "there is no job {id}"),
            QueueError::LeaseLost { job_id } => write!(f, "the token is not the live lease of job {job_id}"),
            QueueError::WorkerQuarantined { worker_id } => {
                write!(f, "worker {worker_id} is quarantined after consecutive failures on different jobs")
            }
            QueueError::Conflict(message) | QueueError::Study(message) | QueueError::WrongKind(message) => {
                write!(f, "{message}")
            }
            QueueError::Database(e) => write!(f, "the database: {e}"),
            QueueError::DiskFull { database, detail } => write!(
                f,
                "the disk of the database {} is full ({detail}): nothing was written, and the request succeeds once space is freed",
                database.display()
            ),
            QueueError::Corrupt(message) => write!(f, "stored data does not read back: {message}"),
        }
    }
}

impl std::error::Error for QueueError {}

impl From<sqlx::Error> for QueueError {
    fn from(e: sqlx::Error) -> Self {
        QueueError::Database(e)
    }
}

/// A fresh lease token: 128 random bits as 32 hex digits.
pub fn new_token() -> String {
    let bits: u128 = rand::random();
    format!("{bits:032x}")
}

/// The backoff before retry `failures` + 1: base·2^(failures−1), jittered by ±25 %, capped.
pub fn retry_backoff_s(base_s: f64, failures: u32) -> f64 {
    let exponent = failures.saturating_sub(1).min(30) as i32;
    let jitter = 0.75 + 0.5 * rand::random::<f64>();
    (base_s * 2f64.powi(exponent) * jitter).min(MAX_BACKOFF_S)
}

#[cfg(test)]
mod fit_tests;
#[cfg(test)]
mod tests;
