//! `worker --url URL --token-file F`: the farm worker (docs/farm-api.md is the contract).
//!
//! One lease per free compute slot, no prefetch; heartbeats from the async runtime while the
//! job — a simulation, or a batch of fits (`fit.rs`, the dataset fetched once per process) —
//! runs on the compute pool; the result spooled to disk before it is uploaded and resent with
//! the same token until acknowledged; SIGTERM/SIGINT drain.
//!
//! Drain policy: on the first signal the worker stops leasing, cancels the simulations that have
//! not finished and releases their jobs at once (back to the queue without using an attempt:
//! a subject takes minutes, longer than any scheduler's grace, so finishing it would be lost
//! work anyway), and gives results that are already finished `--drain-grace-s` to be
//! acknowledged. Whatever is still unacknowledged stays in the spool for the next start. A second
//! signal ends the grace at once.
//!
//! Exit codes: 0 drained or the study is done; 75 the coordinator was unreachable for longer
//! than `--unreachable-budget-s`; 78 bad configuration, a refused token (401) or a quarantined
//! worker (403).

mod allocation;
mod backoff;
mod batch;
mod client;
mod compute;
#[cfg(test)]
mod fake_coordinator;
mod fit;
mod job;
mod log;
mod session;
mod spool;
mod work;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use protocol::farm::MAX_JOBS_PER_LEASE;

pub use session::ExitReason;

#[derive(Args, Clone, Debug)]
pub struct FarmArgs {
    /// The coordinator's base URL, e.g. http://127.0.0.1:8080 (plain HTTP)
    #[arg(long, env = "PULSEFARM_URL")]
    pub url: Option<String>,
    /// The file holding the study's bearer token (`<db>.token` next to the coordinator's database)
    #[arg(long, env = "PULSEFARM_TOKEN_FILE")]
    pub token_file: Option<PathBuf>,
    /// Simulations at once; default: the allocation (Slurm, cgroup CPU quota, then the CPUs)
    #[arg(long, env = "PULSEFARM_SLOTS")]
    pub slots: Option<usize>,
    /// Jobs a slot takes at once where they can step in lockstep (a lockstep preset's
    /// simulations, run as one batch on the slot's thread; every other job comes alone);
    /// default 8 where the processor has AVX-512, else 4 (one AVX2 vector)
    #[arg(long, env = "PULSEFARM_LANES")]
    pub lanes: Option<u32>,
    /// Directory of results waiting for their acknowledgement (kept across restarts)
    #[arg(long, env = "PULSEFARM_SPOOL", default_value = "pulsefarm-spool")]
    pub spool: PathBuf,
    /// This worker's name at the coordinator; default `<host>-<pid>-<8 hex>`
    #[arg(long, env = "PULSEFARM_WORKER_ID")]
    pub worker_id: Option<String>,
    /// Exit 75 after the coordinator has not answered for this long (s)
    #[arg(long, env = "PULSEFARM_UNREACHABLE_BUDGET_S", default_value_t = 300.0)]
    pub unreachable_budget_s: f64,
    /// After SIGTERM, how long finished results may take to be acknowledged (s)
    #[arg(long, env = "PULSEFARM_DRAIN_GRACE_S", default_value_t = 10.0)]
    pub drain_grace_s: f64,
}

/// Checked configuration.
#[derive(Clone, Debug)]
pub struct FarmConfig {
    pub url: String,
    pub token: String,
    pub slots_flag: Option<usize>,
    /// Jobs per lease request (`--lanes`).
    pub lanes: u32,
    pub spool: PathBuf,
    pub worker_id: Option<String>,
    pub unreachable_budget: Duration,
    pub drain_grace: Duration,
}

impl FarmArgs {
    /// Every problem with the configuration at once.
    pub fn check(&self) -> Result<FarmConfig, String> {
        let mut problems = Vec::new();
        let url = match self.url.as_deref().map(str::trim) {
            None | Some("") => {
                problems.push("--url (or PULSEFARM_URL) is required: the coordinator's address (or give a subcommand: verify, simulate, subject)".to_string());
                String::new()
            }
            Some(url) if url.starts_with("https://") => {
                problems.push(format!("--url {url}: this worker speaks plain HTTP only (no TLS built in); put it on a trusted network or behind a TLS proxy"));
                String::new()
            }
            Some(url) if !url.starts_with("http://") || reqwest::Url::parse(url).is_err() => {
                problems.push(format!("--url {url:?} is not an http:// URL"));
                String::new()
            }
            Some(url) => url.to_string(),
        };
        let token = match &self.token_file {
            None => {
                problems.push("--token-file (or PULSEFARM_TOKEN_FILE) is required".to_string());
                String::new()
            }
            Some(path) => match std::fs::read_to_string(path) {
                Ok(text) if text.trim().is_empty() => {
                    problems.push(format!("--token-file {}: the file is empty", path.display()));
                    String::new()
                }
                Ok(text) => text.trim().to_string(),
                Err(e) => {
                    problems.push(format!("--token-file {}: {e}", path.display()));
                    String::new()
                }
            },
        };
        if self.slots == Some(0) {
            problems.push("--slots must be at least 1".to_string());
        }
        let lanes = self.lanes.unwrap_or_else(default_lanes);
        if !(1..=MAX_JOBS_PER_LEASE).contains(&lanes) {
            problems.push(format!("--lanes must be 1 to {MAX_JOBS_PER_LEASE}, got {lanes}"));
        }
        let seconds = |name: &str, value: f64, problems: &mut Vec<String>| {
            if !(value.is_finite() && value >= 0.0) {
                problems.push(format!("{name} must be a non-negative number of seconds, got {value}"));
                return Duration::ZERO;
            }
            Duration::from_secs_f64(value)
        };
        let unreachable_budget = seconds("--unreachable-budget-s", self.unreachable_budget_s, &mut problems);
        let drain_grace = seconds("--drain-grace-s", self.drain_grace_s, &mut problems);
        if let Some(id) = &self.worker_id {
            if id.is_empty() || id.len() > 128 || id.chars().any(|c| c.is_control()) {
                problems.push("--worker-id must be 1 to 128 printable characters".to_string());
            }
        }
        if !problems.is_empty() {
            return Err(problems.join("\n  "));
        }
        Ok(FarmConfig {
            url,
            token,
            slots_flag: self.slots,
            lanes,
            spool: self.spool.clone(),
            worker_id: self.worker_id.clone(),
            unreachable_budget,
            drain_grace,
        })
    }
}

/// Lanes of a lockstep batch on this processor: one AVX-512 vector of f64 (8) where it has
/// them, else one AVX2 vector (4: `circulation`'s batch kernels fill 4 lanes per 256-bit vector).
fn default_lanes() -> u32 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        return 8;
    }
    4
}

/// Runs the worker until the study is done, it is told to stop, or it cannot go on.
pub fn run(args: FarmArgs) -> ExitCode {
    let config = match args.check() {
        Ok(config) => config,
        Err(problems) => {
            log::log_error(&format!("bad configuration:\n  {problems}"));
            return ExitCode::from(ExitReason::BadConfiguration.code());
        }
    };
    let runtime = match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
        Ok(runtime) => runtime,
        Err(e) => {
            log::log_line(&format!("cannot start the async runtime: {e}"));
            return ExitCode::from(1);
        }
    };
    let reason = runtime.block_on(session::run_session(config));
    // Compute threads may still be unwinding a cancelled run; they hold nothing worth waiting for.
    runtime.shutdown_timeout(Duration::from_millis(200));
    ExitCode::from(reason.code())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> FarmArgs {
        FarmArgs {
            url: Some("http://127.0.0.1:8080".into()),
            token_file: None,
            slots: None,
            lanes: None,
            spool: PathBuf::from("spool"),
            worker_id: None,
            unreachable_budget_s: 300.0,
            drain_grace_s: 10.0,
        }
    }

    #[test]
    fn every_configuration_problem_is_reported_at_once() {
        let given = FarmArgs {
            url: Some("https://farm.example:8443".into()),
            slots: Some(0),
            lanes: Some(0),
            drain_grace_s: f64::NAN,
            ..args()
        };
        let problems = given.check().unwrap_err();
        for part in [
            "plain HTTP only",
            "--token-file (or PULSEFARM_TOKEN_FILE) is required",
            "--slots",
            "--lanes must be 1 to",
            "--drain-grace-s",
        ] {
            assert!(problems.contains(part), "{part}: {problems}");
        }
        let problems = FarmArgs { url: Some("127.0.0.1:8080".into()), ..args() }.check().unwrap_err();
        assert!(problems.contains("is not an http:// URL"), "{problems}");
    }

    #[test]
    fn the_token_is_read_and_trimmed_and_an_empty_file_is_refused() {
        let dir = std::env::temp_dir().join(format!("pulsefarm-farm-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let token = dir.join("token");
        std::fs::write(&token, "  abc123\n").unwrap();
        let config = FarmArgs { token_file: Some(token.clone()), ..args() }.check().unwrap();
        assert_eq!(config.token, "abc123");
        assert_eq!(config.unreachable_budget, Duration::from_secs(300));
        std::fs::write(&token, "\n").unwrap();
        let problems = FarmArgs { token_file: Some(token), ..args() }.check().unwrap_err();
        assert!(problems.contains("the file is empty"), "{problems}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
