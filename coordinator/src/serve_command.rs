//! `coordinator serve`: its command line lowered into the library's options (every flag also
//! readable from a `PULSEFARM_*` environment variable), and the exit codes of a refused start.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, ValueEnum};
use coordinator::queue::{Fault, QueueSettings, TestStudy};
use coordinator::serve::{ServeError, ServeOptions};
use protocol::farm::NoopFailure;

/// The exit status when another coordinator holds the database.
const EXIT_ALREADY_RUNNING: u8 = 3;
/// The exit status of a study that cannot be served as configured (sysexits' EX_CONFIG, as the
/// worker's): a study file with problems, one that conflicts with the database's, or none at all.
/// A supervisor should not restart on it: the same configuration fails the same way.
const EXIT_STUDY_CONFIGURATION: u8 = 78;

#[derive(Args)]
pub struct ServeArgs {
    /// The SQLite database (created if missing; `<db>.token`, `<db>.lock` and `<db>.url` beside it)
    #[arg(long, env = "PULSEFARM_DB")]
    db: PathBuf,
    /// The address to listen on (port 0 picks a free port, written to `<db>.url`)
    #[arg(long, env = "PULSEFARM_LISTEN", default_value = "127.0.0.1:8080")]
    listen: SocketAddr,
    /// The study file (TOML) to create, or to check against the database's study
    #[arg(long, env = "PULSEFARM_STUDY", conflicts_with = "test_jobs")]
    study: Option<PathBuf>,
    /// Test-only: a study of N noop jobs (no physics), for load and reliability tests
    #[arg(long)]
    test_jobs: Option<u64>,
    /// Test-only: the length of each noop job's result payload
    #[arg(long, default_value_t = 0, requires = "test_jobs")]
    test_payload_bytes: u64,
    /// Test-only: milliseconds each noop job takes, heartbeating (a soak's leases in flight)
    #[arg(long, default_value_t = 0, requires = "test_jobs")]
    test_job_ms: u64,
    /// Test-only: noop jobs that fail, as KIND:INDEX[,INDEX…] (KIND retryable, permanent or crash)
    #[arg(long, requires = "test_jobs")]
    test_fail: Vec<String>,
    /// Seconds a lease lasts without a heartbeat
    #[arg(long, env = "PULSEFARM_LEASE_TTL_S", default_value_t = 60.0)]
    lease_ttl_s: f64,
    /// Seconds between a worker's heartbeats (sent to workers with each lease)
    #[arg(long, env = "PULSEFARM_HEARTBEAT_INTERVAL_S", default_value_t = 15.0)]
    heartbeat_interval_s: f64,
    /// Seconds between reaper passes over expired leases
    #[arg(long, env = "PULSEFARM_REAPER_INTERVAL_S", default_value_t = 5.0)]
    reaper_interval_s: f64,
    /// The retry backoff's base in seconds (attempt n waits base·2^(n−1), jittered, ≤ 10 min)
    #[arg(long, env = "PULSEFARM_RETRY_BACKOFF_S", default_value_t = 30.0)]
    retry_backoff_s: f64,
    /// Attempts per job (overrides the study file's max_attempts; default 3)
    #[arg(long, env = "PULSEFARM_MAX_ATTEMPTS")]
    max_attempts: Option<u32>,
    /// Consecutive failures on different jobs after which a worker is quarantined
    #[arg(long, env = "PULSEFARM_QUARANTINE_AFTER", default_value_t = 5)]
    quarantine_after: u32,
    /// Seconds a connection may take to send a request's head (method, path, headers); slower
    /// or idle connections are closed
    #[arg(long, env = "PULSEFARM_HEADER_READ_TIMEOUT_S", default_value_t = 30.0)]
    header_read_timeout_s: f64,
    /// Seconds a request may take (its body included) before its response begins; past it, 408
    #[arg(long, env = "PULSEFARM_REQUEST_TIMEOUT_S", default_value_t = 120.0)]
    request_timeout_s: f64,
    /// Open connections at most; more wait in the listen backlog until one closes
    #[arg(long, env = "PULSEFARM_MAX_CONNECTIONS", default_value_t = 1024)]
    max_connections: usize,
    /// Test-only: break the queue on purpose to show the reliability suite has teeth
    #[arg(long, hide = true, value_enum)]
    test_fault: Option<TestFault>,
}

#[derive(Clone, Copy, ValueEnum)]
enum TestFault {
    RacyClaim,
    UnfencedHeartbeat,
}

fn parse_test_failures(specs: &[String]) -> Result<Vec<(u64, NoopFailure)>, String> {
    let mut failures = Vec::new();
    for spec in specs {
        let (kind, indices) =
            spec.split_once(':').ok_or_else(|| format!("--test-fail {spec:?}: expected KIND:INDEX[,INDEX…]"))?;
        let failure = match kind {
            "retryable" => NoopFailure::Retryable,
            "permanent" => NoopFailure::Permanent,
            "crash" => NoopFailure::Crash,
            _ => return Err(format!("--test-fail {spec:?}: KIND must be retryable, permanent or crash")),
        };
        for index in indices.split(',') {
            let index = index.trim().parse().map_err(|_| format!("--test-fail {spec:?}: {index:?} is not an index"))?;
            failures.push((index, failure));
        }
    }
    Ok(failures)
}

fn check_positive(name: &str, value: f64, allow_zero: bool) -> Result<(), String> {
    if value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0)) {
        Ok(())
    } else {
        Err(format!(
            "{name} must be a {} finite number of seconds, got {value}",
            if allow_zero { "non-negative" } else { "positive" }
        ))
    }
}

fn serve_options(args: ServeArgs) -> Result<ServeOptions, String> {
    check_positive("--lease-ttl-s", args.lease_ttl_s, false)?;
    check_positive("--heartbeat-interval-s", args.heartbeat_interval_s, false)?;
    check_positive("--reaper-interval-s", args.reaper_interval_s, false)?;
    check_positive("--retry-backoff-s", args.retry_backoff_s, true)?;
    if args.heartbeat_interval_s >= args.lease_ttl_s {
        return Err(format!(
            "--heartbeat-interval-s ({}) must be shorter than --lease-ttl-s ({})",
            args.heartbeat_interval_s, args.lease_ttl_s
        ));
    }
    check_positive("--header-read-timeout-s", args.header_read_timeout_s, false)?;
    check_positive("--request-timeout-s", args.request_timeout_s, false)?;
    if args.max_connections == 0 {
        return Err("--max-connections must be at least 1".into());
    }
    if args.max_attempts == Some(0) || args.quarantine_after == 0 {
        return Err("--max-attempts and --quarantine-after must be at least 1".into());
    }
    let test_study = match args.test_jobs {
        Some(jobs) => Some(TestStudy {
            jobs,
            payload_bytes: args.test_payload_bytes,
            work_ms: args.test_job_ms,
            max_attempts: args.max_attempts.unwrap_or(3),
            failures: parse_test_failures(&args.test_fail)?,
        }),
        None => None,
    };
    let fault = match args.test_fault {
        None => Fault::None,
        Some(TestFault::RacyClaim) => Fault::RacyClaim,
        Some(TestFault::UnfencedHeartbeat) => Fault::UnfencedHeartbeat,
    };
    let settings = QueueSettings {
        lease_ttl_s: args.lease_ttl_s,
        heartbeat_interval_s: args.heartbeat_interval_s,
        retry_backoff_s: args.retry_backoff_s,
        quarantine_after: args.quarantine_after,
        fault,
    };
    Ok(ServeOptions {
        db: args.db,
        listen: args.listen,
        study: args.study,
        test_study,
        max_attempts: args.max_attempts,
        settings,
        reaper_interval_s: args.reaper_interval_s,
        limits: coordinator::http_server::HttpLimits {
            header_read_timeout: Duration::from_secs_f64(args.header_read_timeout_s),
            request_timeout: Duration::from_secs_f64(args.request_timeout_s),
            max_connections: args.max_connections,
        },
    })
}

pub fn serve(args: ServeArgs) -> ExitCode {
    let options = match serve_options(args) {
        Ok(options) => options,
        Err(message) => {
            eprintln!("coordinator: error: {message}");
            return ExitCode::from(2);
        }
    };
    if let Some(fault) = Some(options.settings.fault).filter(|f| *f != Fault::None) {
        coordinator::log(&format!("TEST FAULT ENABLED: {fault:?} — this queue is deliberately broken"));
    }
    let served = match crate::block_on(coordinator::serve::serve(options)) {
        Ok(served) => served,
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            return ExitCode::from(1);
        }
    };
    match served {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ ServeError::AlreadyRunning { .. }) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(EXIT_ALREADY_RUNNING)
        }
        Err(e @ ServeError::Study(_)) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(EXIT_STUDY_CONFIGURATION)
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
