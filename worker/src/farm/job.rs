//! One lease, start to finish: compute (heartbeating meanwhile), spool, upload; or fail, or
//! release. Every coordinator answer is handled here by what it means for this job.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use protocol::farm::{CompleteOutcome, FailRequest, JobSpec, NoopFailure};
use serde_json::Value;
use tokio::sync::OwnedSemaphorePermit;

use super::backoff::Backoff;
use super::client::RequestError;
use super::compute::{BeatCounter, CancelFlag, TaskEnd};
use super::fit::{self, DatasetUnavailable};
use super::log::JobLog;
use super::session::{reached, sleep_unless, ExitReason, JobContext, Stop};
use super::spool::SpooledResult;
use super::work::{noop_result, noop_work, simulate_job, WorkOutcome};

pub use protocol::farm::Lease;

pub async fn run_lease(farm: Arc<JobContext>, lease: Lease, slot: OwnedSemaphorePermit) {
    let log = JobLog::for_job(lease.job_id, &farm.identity.worker_id);
    let kind = match &lease.spec {
        JobSpec::Simulate(spec) => format!("simulate subject {} ({})", spec.subject_index, spec.split.label()),
        JobSpec::Fit(spec) => {
            format!("fit {} item(s) of study {} on dataset {}", spec.items.len(), spec.study, spec.dataset)
        }
        JobSpec::Noop(_) => "noop".to_string(),
    };
    log.line(&format!(
        "leased job {} attempt {}: {kind}; lease {:.1} s, heartbeat every {:.1} s",
        lease.job_id, lease.attempt, lease.lease_expires_in_s, lease.heartbeat_interval_s
    ));
    let outcome = match &lease.spec {
        JobSpec::Noop(spec) => match spec.fail {
            Some(NoopFailure::Crash) => {
                log.line(&format!("job {}: a noop told to crash its worker; aborting", lease.job_id));
                std::process::abort();
            }
            Some(NoopFailure::Retryable) => {
                WorkOutcome::Failed { permanent: false, error: "noop job told to fail (retryable)".into() }
            }
            Some(NoopFailure::Permanent) => {
                WorkOutcome::Failed { permanent: true, error: "noop job told to fail (permanent)".into() }
            }
            None if spec.work_ms == 0 => noop_result(spec, &farm.identity),
            None => match compute_with_heartbeats(&farm, &lease, &log).await {
                Some(outcome) => outcome,
                None => return,
            },
        },
        JobSpec::Simulate(_) | JobSpec::Fit(_) => match compute_with_heartbeats(&farm, &lease, &log).await {
            Some(outcome) => outcome,
            None => return,
        },
    };
    deliver(&farm, &lease, outcome, Some(slot), &log).await;
}

/// A job's outcome to the coordinator: a result spooled to disk, then uploaded until
/// acknowledged; a failure reported. `slot`, where the job holds one alone, is freed once the
/// outcome is safe (the result on disk, the failure reported): uploading does not hold it.
pub async fn deliver(
    farm: &JobContext,
    lease: &Lease,
    outcome: WorkOutcome,
    slot: Option<OwnedSemaphorePermit>,
    log: &JobLog,
) {
    match outcome {
        WorkOutcome::Finished(result) => {
            let value = serde_json::to_value(&*result).expect("a job result serialises");
            // An fsync can take a while on a busy disk: off the async threads that heartbeat.
            let (spool, job_id, token, copy) =
                (farm.spool.clone(), lease.job_id as u64, lease.lease_token.clone(), value.clone());
            let written = tokio::task::spawn_blocking(move || spool.write(job_id, &token, &copy)).await;
            let entry = match written.expect("the spool write does not panic") {
                Ok(entry) => Some(entry),
                Err(e) => {
                    log.line(&format!("job {}: {e}; uploading without a spool copy", lease.job_id));
                    None
                }
            };
            drop(slot);
            upload_result(farm, lease.job_id, &lease.lease_token, &value, entry.as_ref(), log).await;
        }
        WorkOutcome::Failed { permanent, error } => {
            log.line(&format!(
                "job {} failed ({}): {error}",
                lease.job_id,
                if permanent { "permanent" } else { "retryable" }
            ));
            report_failure(farm, lease, permanent, &error, log).await;
            drop(slot);
        }
    }
}

/// Runs the job's computation on the pool (a fit job first gets its dataset) and heartbeats
/// until it ends. `None`: the job was stopped (lease lost, cancelled, drain) and there is nothing
/// to report.
pub async fn compute_with_heartbeats(farm: &Arc<JobContext>, lease: &Lease, log: &JobLog) -> Option<WorkOutcome> {
    let cancel = CancelFlag::default();
    let beat = BeatCounter::default();
    let interval = Duration::from_secs_f64(lease.heartbeat_interval_s.clamp(0.05, 3600.0));
    let mut heartbeat = tokio::time::interval_at(tokio::time::Instant::now() + interval, interval);
    let (identity, task_log, task_cancel, task_beat) =
        (farm.identity.clone(), log.clone(), cancel.clone(), beat.clone());
    let mut answer = match lease.spec.clone() {
        JobSpec::Simulate(spec) => {
            farm.pool.submit(move || simulate_job(&spec, &identity, &task_log, &task_cancel, &task_beat))
        }
        JobSpec::Fit(spec) => {
            if let Some(problem) = fit::fingerprint_problem(&spec.dataset) {
                return Some(WorkOutcome::Failed { permanent: true, error: problem });
            }
            let fetched = {
                // A stopped job drops its download (another job waiting on it takes over).
                let fingerprint = spec.dataset.as_str();
                let mut download =
                    Box::pin(farm.datasets.get(fingerprint, || download_dataset(farm, fingerprint, log)));
                keep_alive(farm, lease, log, (&cancel, &beat), &mut heartbeat, &mut download).await?
            };
            let dataset = match fetched {
                Ok(dataset) => dataset,
                Err(DatasetUnavailable { permanent, error }) => return Some(WorkOutcome::Failed { permanent, error }),
            };
            let id = lease.job_id;
            farm.pool.submit(move || fit::fit_job(id, &spec, &dataset, &identity, &task_log, &task_cancel))
        }
        JobSpec::Noop(spec) => farm.pool.submit(move || {
            noop_work(spec.work_ms, &task_cancel);
            noop_result(&spec, &identity)
        }),
    };
    match keep_alive(farm, lease, log, (&cancel, &beat), &mut heartbeat, &mut answer).await {
        Some(Ok(TaskEnd::Finished(outcome))) => Some(outcome),
        Some(Ok(TaskEnd::Panicked(message))) => {
            Some(WorkOutcome::Failed { permanent: false, error: format!("the worker panicked: {message}") })
        }
        Some(Ok(TaskEnd::Cancelled) | Err(_)) => {
            Some(WorkOutcome::Failed { permanent: false, error: "the compute task vanished".into() })
        }
        // Stopped: the slot stays taken until the computation has unwound (within one progress
        // report of a simulation, or the fit in progress).
        None => {
            let _ = answer.await;
            None
        }
    }
}

/// Heartbeats (with the beat the computation is in, when it says) until `work` ends and gives
/// its output; `None` when the job was stopped meanwhile (`cancel` is then set, and a cancelled
/// or drained job released). `work` is not awaited after a stop: the caller decides whether to
/// wait for it.
pub async fn keep_alive<W: Future + Unpin>(
    farm: &Arc<JobContext>,
    lease: &Lease,
    log: &JobLog,
    (cancel, beat): (&CancelFlag, &BeatCounter),
    heartbeat: &mut tokio::time::Interval,
    work: &mut W,
) -> Option<W::Output> {
    let mut stop = farm.subscribe();
    let id = lease.job_id;
    loop {
        tokio::select! {
            end = &mut *work => return Some(end),
            _ = heartbeat.tick() => match farm.coordinator.heartbeat(id, &lease.lease_token, beat.get()).await {
                Ok(reply) if reply.cancel => {
                    log.line(&format!("job {id}: cancelled by the coordinator; stopping and releasing"));
                    cancel.cancel();
                    release(farm, lease, log).await;
                    return None;
                }
                Ok(_) => {}
                Err(RequestError::LeaseLost(message)) => {
                    log.line(&format!("job {id}: lease lost, stopping; the result will not be used ({message})"));
                    cancel.cancel();
                    return None;
                }
                Err(refused @ (RequestError::Unauthorized(_) | RequestError::Quarantined(_))) => {
                    log.line(&format!("job {id}: heartbeat refused: {refused}"));
                    farm.stop(Stop::Exit, ExitReason::BadConfiguration);
                }
                // The lease runs on; the coordinator decides when it has expired.
                Err(error) => log.line(&format!("job {id}: heartbeat failed: {error}")),
            },
            _ = reached(&mut stop, Stop::Draining) => {
                // Released first, so that the job is back in the queue while the computation
                // unwinds rather than after.
                cancel.cancel();
                if farm.stopping() == Stop::Draining {
                    log.line(&format!("job {id}: draining; stopping the computation and releasing"));
                    release(farm, lease, log).await;
                }
                return None;
            }
        }
    }
}

/// The dataset's CSV text, asking again while the coordinator is unreachable (as every call does).
/// A 404 is retryable: that coordinator does not serve this dataset now, but the job's attempts
/// decide, not this worker.
async fn download_dataset(farm: &JobContext, fingerprint: &str, log: &JobLog) -> Result<String, DatasetUnavailable> {
    let mut backoff = Backoff::for_coordinator();
    loop {
        let started = std::time::Instant::now();
        match farm.coordinator.dataset(fingerprint).await {
            Ok(text) => {
                log.line(&format!(
                    "dataset {fingerprint}: {:.1} MB fetched in {:.1} s",
                    text.len() as f64 / 1e6,
                    started.elapsed().as_secs_f64()
                ));
                return Ok(text);
            }
            Err(RequestError::Unreachable(message)) if farm.stopping() < Stop::Exit => {
                let delay = backoff.next_delay();
                log.line(&format!(
                    "dataset {fingerprint}: fetch failed, retrying in {:.1} s: {message}",
                    delay.as_secs_f64()
                ));
                sleep_unless(farm, delay, Stop::Exit).await;
            }
            Err(error) => {
                if matches!(error, RequestError::Unauthorized(_) | RequestError::Quarantined(_)) {
                    farm.stop(Stop::Exit, ExitReason::BadConfiguration);
                }
                let what = match &error {
                    RequestError::Rejected { status: 404, .. } => "the coordinator does not know the dataset",
                    _ => "cannot fetch the dataset",
                };
                return Err(DatasetUnavailable::retryable(format!("{what} {fingerprint}: {error}")));
            }
        }
    }
}

/// Sends a finished result until the coordinator acknowledges it (any 2xx outcome), then drops
/// its spool file. A 4xx other than 401 is a bug in this worker or the coordinator: reported as
/// a permanent failure with the message, the spool file set aside, never resent.
pub async fn upload_result(
    farm: &JobContext,
    job_id: i64,
    lease_token: &str,
    result: &Value,
    entry: Option<&SpooledResult>,
    log: &JobLog,
) {
    let mut backoff = Backoff::for_coordinator();
    loop {
        match farm.coordinator.complete(job_id, lease_token, result).await {
            Ok(outcome) => {
                let said = match outcome {
                    CompleteOutcome::Recorded => "recorded".to_string(),
                    CompleteOutcome::Replay => "already recorded (replay)".to_string(),
                    CompleteOutcome::Duplicate { checksum_matches } => {
                        format!("a duplicate of an earlier result (checksum matches: {checksum_matches})")
                    }
                };
                log.line(&format!("job {job_id} complete: {said}"));
                if let Some(Err(e)) = entry.map(|entry| farm.spool.remove(entry)) {
                    log.line(&format!("job {job_id}: {e}"));
                }
                return;
            }
            Err(refused @ (RequestError::Unauthorized(_) | RequestError::Quarantined(_))) => {
                log.line(&format!("job {job_id}: result refused, kept in the spool: {refused}"));
                farm.stop(Stop::Exit, ExitReason::BadConfiguration);
                return;
            }
            Err(RequestError::Unreachable(message)) => {
                if farm.stopping() >= Stop::Exit {
                    return;
                }
                let delay = backoff.next_delay();
                log.line(&format!("job {job_id}: upload failed, resending in {:.1} s: {message}", delay.as_secs_f64()));
                sleep_unless(farm, delay, Stop::Exit).await;
            }
            Err(refused @ (RequestError::LeaseLost(_) | RequestError::Rejected { .. })) => {
                log.line(&format!("job {job_id}: result refused for good: {refused}"));
                // 400/413: the result itself is wrong, a bug worth a failure report. 409: the job
                // moved on (cancelled, or the token is unknown): nothing to report.
                if matches!(refused, RequestError::Rejected { status, .. } if status != 409) {
                    let error = format!("the coordinator rejected the result: {refused}");
                    let request = fail_request(lease_token, true, &error, log);
                    send_failure(farm, job_id, &request, log).await;
                }
                if let Some(entry) = entry {
                    match farm.spool.reject(entry, refused.to_string()) {
                        Ok(problem) => {
                            log.line(&format!("job {job_id}: spool file kept as {}", problem.set_aside.display()))
                        }
                        Err(e) => log.line(&format!("job {job_id}: {e}")),
                    }
                }
                return;
            }
        }
    }
}

fn fail_request(lease_token: &str, permanent: bool, error: &str, log: &JobLog) -> FailRequest {
    let error = error.lines().next().unwrap_or_default().chars().take(1000).collect();
    FailRequest { lease_token: lease_token.to_string(), permanent, error, log_tail: log.tail() }
}

async fn report_failure(farm: &JobContext, lease: &Lease, permanent: bool, error: &str, log: &JobLog) {
    let request = fail_request(&lease.lease_token, permanent, error, log);
    send_failure(farm, lease.job_id, &request, log).await;
}

/// Sends a failure report until the coordinator answers it.
async fn send_failure(farm: &JobContext, job_id: i64, request: &FailRequest, log: &JobLog) {
    let mut backoff = Backoff::for_coordinator();
    loop {
        match farm.coordinator.fail(job_id, request).await {
            Ok(outcome) => {
                log.line(&format!("job {job_id}: failure reported, {outcome:?}"));
                return;
            }
            Err(RequestError::Unreachable(message)) if farm.stopping() < Stop::Exit => {
                let delay = backoff.next_delay();
                log.line(&format!(
                    "job {job_id}: failure report failed, resending in {:.1} s: {message}",
                    delay.as_secs_f64()
                ));
                sleep_unless(farm, delay, Stop::Exit).await;
            }
            Err(error) => {
                log.line(&format!("job {job_id}: failure report not taken: {error}"));
                if matches!(error, RequestError::Unauthorized(_) | RequestError::Quarantined(_)) {
                    farm.stop(Stop::Exit, ExitReason::BadConfiguration);
                }
                return;
            }
        }
    }
}

/// Hands the job back without using an attempt; a few quick tries, then the lease expires.
pub async fn release(farm: &JobContext, lease: &Lease, log: &JobLog) {
    let id = lease.job_id;
    let mut backoff = Backoff::new(Duration::from_millis(100), Duration::from_secs(1));
    for _ in 0..3 {
        match farm.coordinator.release(id, &lease.lease_token).await {
            Ok(_) => {
                log.line(&format!("job {id} released"));
                return;
            }
            Err(RequestError::Unreachable(message)) => {
                log.line(&format!("job {id}: release failed: {message}"));
                sleep_unless(farm, backoff.next_delay(), Stop::Exit).await;
            }
            Err(error) => {
                log.line(&format!("job {id}: release not taken: {error}"));
                return;
            }
        }
    }
}
