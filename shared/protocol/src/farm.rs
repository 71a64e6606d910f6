//! The farm's wire types: every request and response body of `docs/farm-api.md` (the contract
//! between `coordinator serve`, `worker --url` and the dashboard), and the study file.
//!
//! The lifecycle messages (lease, heartbeat, complete, fail, release) live here; the job result
//! and its [`JobResult::validate`] in [`result`]; the read-only views in [`views`]; the study file
//! (TOML) and its validation in [`study`]. Serde does the shape; `validate` does what serde
//! cannot (finite numbers, equal lengths, the doc's bounds) and lists every problem with its
//! JSON path, so a worker bug shows up as one clear 400 rather than a corrupt database row.

pub mod fit;
pub mod result;
pub mod study;
pub mod text;
pub mod views;

use serde::{Deserialize, Serialize};

pub use fit::{FitOutput, FitResult, FitSettings, FitSpec, FIT_DISCRETIZATION};
pub use result::{
    Acceptance, AcceptanceReason, BrachialProbe, Differences, JobResult, NoopResult, Provenance, SimulateResult,
    SiteTimings, SiteWaveform, Targets, Timing, ValidationProblem, Waveforms, MAX_SAMPLES, MAX_SITES, MIN_SAMPLES,
};
use simulate::Preset;
pub use study::{PopulationOverride, StudyFile, StudyFileError};
pub use views::{
    AcceptanceSummary, AttemptView, Example, ExampleSite, Examples, FailureGroup, Histogram, Histograms, JobCounts,
    JobInfo, JobView, StatusView, StudySummary, WorkerState, WorkerView, WorkersSummary,
};

/// The split a subject belongs to: the analysis's own type, on the wire as `train` or `test`.
pub use analysis::Split;

/// The longest `worker_id`, `host` or `version` a worker may send (characters).
pub const MAX_IDENTIFIER_CHARS: usize = 200;

/// The most jobs one lease request may ask for: a lockstep batch's widest ([`simulate::MAX_LANES`]).
pub const MAX_JOBS_PER_LEASE: u32 = simulate::MAX_LANES as u32;

/// `POST /api/v1/lease`: one call per free worker slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaseRequest {
    pub worker_id: String,
    pub host: String,
    pub version: String,
    pub slots: u32,
    /// How many jobs this slot takes at once (1 … [`MAX_JOBS_PER_LEASE`]; 1 when absent):
    /// simulations of a lockstep preset come up to this many in one answer, to run as one batch
    /// ([`LeaseResponse::LeasedBatch`]); every other job comes alone.
    #[serde(default = "one_job", skip_serializing_if = "is_one_job")]
    pub jobs: u32,
}

fn one_job() -> u32 {
    1
}

fn is_one_job(jobs: &u32) -> bool {
    *jobs == 1
}

/// A granted lease: the job, the token its later requests carry, the lease's terms and what to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lease {
    pub job_id: i64,
    pub lease_token: String,
    pub lease_expires_in_s: f64,
    pub heartbeat_interval_s: f64,
    pub attempt: u32,
    pub spec: JobSpec,
}

/// The answer to a lease request (`{"status": "leased", "job_id": …}`: a lease's fields beside
/// the status).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum LeaseResponse {
    Leased(Lease),
    /// Two or more jobs for one slot (asked for with `jobs` > 1): simulations of one lockstep
    /// preset, in the queue's order, to run as one batch. Each is its own lease, exactly as if
    /// leased alone: its token, heartbeats, cancellation, result or failure.
    LeasedBatch {
        leases: Vec<Lease>,
    },
    /// Nothing runnable now (queue empty or every queued job backing off).
    Wait {
        retry_after_s: f64,
    },
    /// No job is queued or leased: the study is finished.
    Done,
}

/// What a leased job asks the worker to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobSpec {
    Simulate(SimulateSpec),
    /// A batch of the final stage's fits (`coordinator analyze --farm`).
    Fit(FitSpec),
    Noop(NoopSpec),
}

/// One subject's simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateSpec {
    pub study: String,
    pub subject_index: u64,
    pub split: Split,
    #[serde(with = "study::preset_name")]
    pub discretization: Preset,
    pub beats: u32,
    /// An override of the discretization's Δt (smoke runs), else null.
    pub time_step_s: Option<f64>,
    /// The subject file (format `pulsefarm-subject/1`), read with [`crate::subject_from_json`].
    pub subject: serde_json::Value,
}

impl SimulateSpec {
    /// Whether this job and `other` may run in one lockstep batch: one lockstep preset, no Δt
    /// override (the lockstep presets take none).
    pub fn runs_in_lockstep_with(&self, other: &SimulateSpec) -> bool {
        self.discretization.steps_in_lockstep()
            && self.discretization == other.discretization
            && self.time_step_s.is_none()
            && other.time_step_s.is_none()
    }
}

/// The test-only job kind: no physics, for load and reliability tests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoopSpec {
    /// The length of the text the worker sends back.
    pub payload_bytes: u64,
    pub fail: Option<NoopFailure>,
    /// Milliseconds the worker spends on the job before answering, heartbeating as for a real
    /// job, so that a soak's faults find leases in flight. Absent (0) for an instant job.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub work_ms: u64,
}

fn is_zero(value: &u64) -> bool {
    *value == 0
}

/// How a noop job misbehaves, on purpose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoopFailure {
    /// The worker reports a retryable failure.
    Retryable,
    /// The worker reports a permanent failure.
    Permanent,
    /// The worker aborts its own process.
    Crash,
}

impl NoopFailure {
    pub fn as_str(self) -> &'static str {
        match self {
            NoopFailure::Retryable => "retryable",
            NoopFailure::Permanent => "permanent",
            NoopFailure::Crash => "crash",
        }
    }
}

/// `POST /api/v1/jobs/{id}/heartbeat`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeartbeatRequest {
    pub lease_token: String,
    /// The beat a simulation is in (1-based), for the dashboard; absent for other jobs and from
    /// workers before 2026-12-18.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beat: Option<u32>,
}

impl HeartbeatRequest {
    /// What is wrong with the request beyond its shape: a beat outside 1–`anatomy::MAX_BEATS`.
    pub fn problem(&self) -> Option<String> {
        let beat = self.beat?;
        (!(1..=anatomy::MAX_BEATS as u32).contains(&beat))
            .then(|| format!("beat: {beat} is not a beat of a run (1 to {})", anatomy::MAX_BEATS))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeartbeatResponse {
    pub lease_expires_in_s: f64,
    /// The job was cancelled: stop it and release.
    pub cancel: bool,
}

/// `POST /api/v1/jobs/{id}/complete`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompleteRequest {
    pub lease_token: String,
    pub result: JobResult,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum CompleteOutcome {
    /// The first valid result: stored, the job succeeded.
    Recorded,
    /// The same token again: acknowledged, nothing written.
    Replay,
    /// Another token after success: recorded as a duplicate attempt, its checksum compared.
    Duplicate { checksum_matches: bool },
}

/// `POST /api/v1/jobs/{id}/fail`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailRequest {
    pub lease_token: String,
    /// Divergence or invalid parameters: never retried.
    pub permanent: bool,
    pub error: String,
    #[serde(default)]
    pub log_tail: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum FailOutcome {
    RetryScheduled { not_before_in_s: f64 },
    Failed,
}

/// `POST /api/v1/jobs/{id}/release`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseRequest {
    pub lease_token: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum ReleaseOutcome {
    Released,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum CancelOutcome {
    Cancelled,
}

/// Every 4xx/5xx body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApiErrorBody {
    /// `unauthorized`, `not_found`, `invalid_request`, `payload_too_large`, `lease_lost`,
    /// `worker_quarantined`, `conflict` or `internal`.
    pub code: String,
    pub message: String,
}

/// The byte limit of a request body (a result with its waveforms fits in a fraction of it).
pub const MAX_BODY_BYTES: usize = 16 * 1024 * 1024;
/// The byte limit of a failure's log tail.
pub const MAX_LOG_TAIL_BYTES: usize = 8 * 1024;

#[cfg(test)]
mod tests;
