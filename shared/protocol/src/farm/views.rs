//! The read-only views of the farm (`/api/v1/status`, `/jobs/{id}`, `/workers`, `/failures`,
//! `/histograms`, `/examples`): what the dashboard and scripts read.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// `GET /api/v1/status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatusView {
    pub study: StudySummary,
    pub counts: JobCounts,
    /// Queued jobs backing off (`not_before` in the future).
    pub delayed: u64,
    /// Jobs succeeded per hour over the last hour, or since the first attempt started in it if
    /// that is later (a resumed farm is measured from its resumption). Failures are not counted.
    pub throughput_per_hour: f64,
    /// Seconds until the queue is empty at the rate jobs end over the same window (failures
    /// included); 0 when nothing remains, null before any job ended or while no worker holds a
    /// lease.
    pub eta_s: Option<f64>,
    pub acceptance: AcceptanceSummary,
    pub workers: WorkersSummary,
    pub generated_at: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    pub name: String,
    pub seed: u64,
    pub train_subjects: u64,
    pub test_subjects: u64,
    pub created_at: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JobCounts {
    pub queued: u64,
    pub leased: u64,
    pub succeeded: u64,
    pub failed: u64,
    pub cancelled: u64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AcceptanceSummary {
    pub results: u64,
    pub accepted: u64,
    pub rejected_by_criterion: BTreeMap<String, u64>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WorkersSummary {
    pub active: u64,
    pub quarantined: u64,
}

/// `GET /api/v1/jobs/{id}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobView {
    pub job: JobInfo,
    pub attempts: Vec<AttemptView>,
    /// The stored result without its waveforms, when the job succeeded.
    pub result: Option<serde_json::Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobInfo {
    pub id: i64,
    /// `queued`, `leased`, `succeeded`, `failed` or `cancelled`.
    pub state: String,
    pub kind: String,
    pub attempts: u32,
    pub max_attempts: u32,
    /// `train` or `test`; null for a fit job.
    pub split: Option<String>,
    /// The subject's index, or a fit job's ordinal.
    pub subject_index: u64,
    pub created_at: String,
    pub updated_at: String,
    /// A queued job backing off: seconds until it may run.
    pub not_before_in_s: Option<f64>,
    /// A leased job: seconds until its lease expires.
    pub lease_expires_in_s: Option<f64>,
    pub last_error: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptView {
    pub attempt: u32,
    pub worker_id: String,
    /// `running`, `succeeded`, `failed`, `expired`, `released`, `duplicate` or `superseded`.
    pub outcome: String,
    pub error: Option<String>,
    pub log_tail: Option<String>,
    pub started_at: String,
    pub ended_at: Option<String>,
}

/// How a worker looks from the coordinator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorkerState {
    /// Holds at least one lease.
    Active,
    /// Seen recently, holds nothing.
    Idle,
    Quarantined,
    /// Not seen for several lease TTLs.
    Gone,
}

/// One row of `GET /api/v1/workers`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkerView {
    pub worker_id: String,
    pub host: String,
    pub version: String,
    pub slots: u32,
    pub last_seen_ago_s: f64,
    pub state: WorkerState,
    pub succeeded: u64,
    pub failed: u64,
    pub consecutive_failures: u32,
    pub leased_jobs: Vec<i64>,
    /// The beat each leased simulation is in, by job id, as its last heartbeat said (a job whose
    /// heartbeats carried none is absent).
    #[serde(default)]
    pub beats: BTreeMap<i64, u32>,
}

/// One row of `GET /api/v1/failures`: failures grouped by their error text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureGroup {
    pub error: String,
    pub count: u64,
    pub job_ids: Vec<i64>,
    /// The log tail of the most recent failure of the group.
    pub log_tail: String,
}

/// `GET /api/v1/histograms`: the paper's Fig. 5 over accepted results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histograms {
    pub accepted: u64,
    /// `hr_bpm`, `sv_ml`, `co_l_min`, `apwv_m_s`, `mbp_mmhg`, `pp_mmhg`, `dbp_mmhg`, `sbp_mmhg`.
    pub variables: BTreeMap<String, Histogram>,
}

/// k bins: k + 1 edges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    pub edges: Vec<f64>,
    pub counts: Vec<u64>,
}

/// `GET /api/v1/examples?n=3`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Examples {
    pub examples: Vec<Example>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Example {
    pub job_id: i64,
    pub subject_index: u64,
    pub accepted: bool,
    pub sample_interval_s: f64,
    pub sites: Vec<ExampleSite>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExampleSite {
    pub name: String,
    pub pressure_pa: Vec<f64>,
}
