//! One worker session: start-up (allocation, spool resend), the lease loop, the signal handlers,
//! the unreachable-budget watchdog and the end (drain or exit).

use std::sync::Arc;
use std::time::Duration;

use protocol::farm::{LeaseRequest, LeaseResponse};
use tokio::sync::{watch, Semaphore};
use tokio::task::JoinSet;

use super::allocation::{detect_allocation, AllocationInputs};
use super::backoff::Backoff;
use super::batch::run_batch;
use super::client::{Coordinator, RequestError};
use super::compute::ComputePool;
use super::fit::DatasetCache;
use super::job::{run_lease, upload_result};
use super::log::{log_error, log_line};
use super::spool::Spool;
use super::work::Identity;
use super::FarmConfig;

/// Why the worker ends, and its exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExitReason {
    /// The coordinator said the study is done.
    StudyDone,
    /// SIGTERM/SIGINT.
    Drained,
    Unreachable,
    /// Bad configuration, a refused token or a quarantined worker.
    BadConfiguration,
}

impl ExitReason {
    pub fn code(self) -> u8 {
        match self {
            ExitReason::StudyDone | ExitReason::Drained => 0,
            ExitReason::Unreachable => 75,
            ExitReason::BadConfiguration => 78,
        }
    }
}

/// Where the session stands; it only ever moves forward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stop {
    Running,
    /// Stop leasing, release unfinished jobs, let finished results go up within the grace.
    Draining,
    /// End now: nothing more is sent (the spool keeps what is unacknowledged).
    Exit,
}

/// What every job task shares.
pub struct JobContext {
    pub coordinator: Coordinator,
    pub spool: Spool,
    pub pool: ComputePool,
    pub identity: Identity,
    /// The fit jobs' datasets, fetched once per fingerprint.
    pub datasets: DatasetCache,
    stop: watch::Sender<Stop>,
    reason: std::sync::Mutex<Option<ExitReason>>,
}

impl JobContext {
    /// A session's shared state without a session (no signal handlers, no watchdog), for tests
    /// that drive job tasks against a fake coordinator.
    #[cfg(test)]
    pub fn for_tests(coordinator: Coordinator, spool: Spool, slots: usize, identity: Identity) -> Arc<JobContext> {
        let (stop, _) = watch::channel(Stop::Running);
        Arc::new(JobContext {
            coordinator,
            spool,
            pool: ComputePool::new(slots),
            identity,
            datasets: DatasetCache::default(),
            stop,
            reason: std::sync::Mutex::new(None),
        })
    }

    /// Moves the session forward (never back) and remembers the first reason given.
    pub fn stop(&self, stop: Stop, reason: ExitReason) {
        self.reason.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(reason);
        self.stop.send_if_modified(|current| {
            let forward = stop > *current;
            if forward {
                *current = stop;
            }
            forward
        });
    }

    pub fn subscribe(&self) -> watch::Receiver<Stop> {
        self.stop.subscribe()
    }

    pub fn stopping(&self) -> Stop {
        *self.stop.borrow()
    }

    fn reason(&self) -> ExitReason {
        self.reason.lock().unwrap_or_else(|p| p.into_inner()).unwrap_or(ExitReason::Drained)
    }
}

/// Returns once the session reaches `at_least` (never, if it is dropped first).
pub async fn reached(stop: &mut watch::Receiver<Stop>, at_least: Stop) {
    if stop.wait_for(|s| *s >= at_least).await.is_err() {
        std::future::pending::<()>().await;
    }
}

/// Sleeps, or returns early once the session reaches `at_least`.
pub async fn sleep_unless(farm: &JobContext, duration: Duration, at_least: Stop) {
    let mut stop = farm.subscribe();
    let _ = tokio::time::timeout(duration, reached(&mut stop, at_least)).await;
}

pub async fn run_session(config: FarmConfig) -> ExitReason {
    let allocation = detect_allocation(&AllocationInputs::from_environment(config.slots_flag));
    let host = host_name();
    let worker_id =
        config.worker_id.clone().unwrap_or_else(|| format!("{host}-{}-{:08x}", std::process::id(), fastrand::u32(..)));
    let identity = Identity { worker_id, host, code_version: code_version() };
    let spool = match Spool::open(&config.spool) {
        Ok(spool) => spool,
        Err(e) => {
            log_error(&format!("bad configuration: {e}"));
            return ExitReason::BadConfiguration;
        }
    };
    let coordinator = match Coordinator::new(&config.url, &config.token) {
        Ok(coordinator) => coordinator,
        Err(e) => {
            log_error(&format!("bad configuration: {e}"));
            return ExitReason::BadConfiguration;
        }
    };
    log_line(&format!(
        "{} ({}) starting: {} slot(s) from {}, {} lane(s) per slot for lockstep jobs, coordinator {}, spool {}",
        identity.worker_id,
        identity.code_version,
        allocation.slots,
        allocation.source,
        config.lanes,
        config.url,
        spool.dir().display()
    ));
    let (stop, _) = watch::channel(Stop::Running);
    let farm = Arc::new(JobContext {
        coordinator,
        spool,
        pool: ComputePool::new(allocation.slots),
        identity,
        datasets: DatasetCache::default(),
        stop,
        reason: std::sync::Mutex::new(None),
    });
    tokio::spawn(watch_signals(Arc::clone(&farm), config.drain_grace));
    tokio::spawn(watch_reachability(Arc::clone(&farm), config.unreachable_budget));
    resend_spool(&farm).await;
    let mut tasks = JoinSet::new();
    if farm.stopping() == Stop::Running {
        lease_loop(&farm, allocation.slots, config.lanes, &mut tasks).await;
    }
    finish(&farm, tasks, config.drain_grace).await
}

/// Results left by an earlier run go up first, with the tokens they were computed under.
async fn resend_spool(farm: &JobContext) {
    let (pending, problems) = match farm.spool.pending() {
        Ok(found) => found,
        Err(e) => {
            log_line(&format!("{e}; not resending"));
            return;
        }
    };
    for problem in problems {
        log_line(&format!(
            "spool: {} cannot be read ({}); set aside as {}",
            problem.path.display(),
            problem.reason,
            problem.set_aside.display()
        ));
    }
    if !pending.is_empty() {
        log_line(&format!("spool: resending {} result(s) from an earlier run", pending.len()));
    }
    for entry in pending {
        if farm.stopping() >= Stop::Exit {
            return;
        }
        let log = super::log::JobLog::for_job(entry.job_id as i64, &farm.identity.worker_id);
        upload_result(farm, entry.job_id as i64, &entry.lease_token, &entry.result, Some(&entry), &log).await;
    }
}

async fn lease_loop(farm: &Arc<JobContext>, slots: usize, lanes: u32, tasks: &mut JoinSet<()>) {
    let free_slots = Arc::new(Semaphore::new(slots));
    let mut backoff = Backoff::for_coordinator();
    let mut stop = farm.subscribe();
    let request = LeaseRequest {
        worker_id: farm.identity.worker_id.clone(),
        host: farm.identity.host.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        slots: slots as u32,
        jobs: lanes,
    };
    while farm.stopping() == Stop::Running {
        let permit = tokio::select! {
            permit = Arc::clone(&free_slots).acquire_owned() => permit.expect("the semaphore is never closed"),
            _ = reached(&mut stop, Stop::Draining) => break,
        };
        while tasks.try_join_next().is_some() {}
        // Not cancelled by a drain: a lease granted while the request was in flight must be
        // heard of, to be released, rather than left to expire and cost an attempt.
        let answer = tokio::select! {
            answer = farm.coordinator.lease(&request) => answer,
            _ = reached(&mut stop, Stop::Exit) => break,
        };
        match answer {
            Ok(LeaseResponse::Leased(lease)) => {
                backoff.reset();
                tasks.spawn(run_lease(Arc::clone(farm), lease, permit));
            }
            Ok(LeaseResponse::LeasedBatch { leases }) => {
                backoff.reset();
                tasks.spawn(run_batch(Arc::clone(farm), leases, permit));
            }
            Ok(LeaseResponse::Wait { retry_after_s }) => {
                backoff.reset();
                drop(permit);
                let wait = if retry_after_s.is_finite() { retry_after_s.clamp(0.05, 60.0) } else { 5.0 };
                sleep_unless(farm, Duration::from_secs_f64(wait), Stop::Draining).await;
            }
            Ok(LeaseResponse::Done) => {
                log_line("the coordinator says the study is done: no job queued or leased");
                farm.stop(Stop::Draining, ExitReason::StudyDone);
            }
            Err(RequestError::Unauthorized(message)) => {
                log_line(&format!("lease refused, the token is wrong (401): {message}"));
                farm.stop(Stop::Exit, ExitReason::BadConfiguration);
            }
            // The token still works: release what is running rather than let it expire.
            Err(refused @ RequestError::Quarantined(_)) => {
                log_line(&format!("lease refused: {refused}; draining"));
                farm.stop(Stop::Draining, ExitReason::BadConfiguration);
            }
            Err(RequestError::Unreachable(message)) => {
                drop(permit);
                let delay = backoff.next_delay();
                log_line(&format!("lease failed, retrying in {:.1} s: {message}", delay.as_secs_f64()));
                sleep_unless(farm, delay, Stop::Draining).await;
            }
            Err(error @ (RequestError::LeaseLost(_) | RequestError::Rejected { .. })) => {
                log_line(&format!("the coordinator refuses this worker's lease requests: {error}"));
                farm.stop(Stop::Exit, ExitReason::BadConfiguration);
            }
        }
    }
}

/// Waits up to the grace for the job tasks (unfinished simulations stop within one progress
/// report and are released; finished results are uploaded); not at all on `Exit`.
async fn finish(farm: &JobContext, mut tasks: JoinSet<()>, grace: Duration) -> ExitReason {
    let all_done = async { while tasks.join_next().await.is_some() {} };
    let mut stop = farm.subscribe();
    tokio::select! {
        _ = all_done => {}
        _ = tokio::time::sleep(grace) => {
            log_line(&format!("drain grace of {:.0} s over; what is unacknowledged stays in the spool", grace.as_secs_f64()));
        }
        _ = reached(&mut stop, Stop::Exit) => {}
    }
    let reason = farm.reason();
    let left = farm.spool.pending().map(|(pending, _)| pending.len()).unwrap_or(0);
    log_line(&format!("exiting ({reason:?}, code {}); {left} result(s) in the spool", reason.code()));
    reason
}

/// The first signal drains, and ends the session once the grace is over whatever is still
/// being sent (a start-up resend included); a second signal ends it at once.
async fn watch_signals(farm: Arc<JobContext>, grace: Duration) {
    use tokio::signal::unix::{signal, SignalKind};
    let (Ok(mut terminate), Ok(mut interrupt)) = (signal(SignalKind::terminate()), signal(SignalKind::interrupt()))
    else {
        log_line("cannot install the SIGTERM/SIGINT handlers; the worker cannot drain on a signal");
        return;
    };
    for count in 1.. {
        let name = tokio::select! {
            _ = terminate.recv() => "SIGTERM",
            _ = interrupt.recv() => "SIGINT",
        };
        if count == 1 {
            log_line(&format!("{name}: draining (no new leases; unfinished jobs released)"));
            farm.stop(Stop::Draining, ExitReason::Drained);
            let farm = Arc::clone(&farm);
            tokio::spawn(async move {
                tokio::time::sleep(grace).await;
                farm.stop(Stop::Exit, ExitReason::Drained);
            });
        } else {
            log_line(&format!("{name} again: exiting now"));
            farm.stop(Stop::Exit, ExitReason::Drained);
        }
    }
}

async fn watch_reachability(farm: Arc<JobContext>, budget: Duration) {
    loop {
        tokio::time::sleep(Duration::from_millis(200)).await;
        let silent = farm.coordinator.reachability.unreachable_for();
        if silent > budget {
            log_line(&format!(
                "the coordinator has not answered for {:.1} s (budget {:.1} s): giving up",
                silent.as_secs_f64(),
                budget.as_secs_f64()
            ));
            farm.stop(Stop::Exit, ExitReason::Unreachable);
            return;
        }
    }
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|name| name.trim().to_string())
        .filter(|name| !name.is_empty())
        .unwrap_or_else(|| "localhost".to_string())
}

/// `0.1.0 (git abc1234)`, the revision recorded by build.rs.
pub fn code_version() -> String {
    format!("{} (git {})", env!("CARGO_PKG_VERSION"), env!("PULSEFARM_GIT_REVISION"))
}
