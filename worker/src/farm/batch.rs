//! A lockstep batch: several leases on one slot, computed as one `simulate::run_subjects_as_they_end`
//! on one compute thread, and everything else per job.
//!
//! The coordinator hands a slot that asked for `--lanes` jobs a batch of simulations of one
//! lockstep preset (docs/farm-api.md). Each job keeps what a job leased alone has: its own
//! heartbeats (with the beat its lane is in), cancellation, lease loss, drain and release, its
//! result spooled and uploaded as soon as its lane ends, its failure reported with its own error
//! and log. A job that stops (cancelled, lease lost, drained) drops its lane where it is; the
//! other lanes run on, with the numbers they have alone. The slot stays taken until the batch's
//! computation has ended.

use std::cell::RefCell;
use std::sync::Arc;
use std::time::{Duration, Instant};

use protocol::farm::{JobSpec, SimulateSpec};
use simulate::{run_subjects_as_they_end, SubjectEvents};
use tokio::sync::{oneshot, watch, OwnedSemaphorePermit};
use tokio::task::JoinSet;

use super::compute::{BeatCounter, CancelFlag, TaskEnd};
use super::job::{compute_with_heartbeats, deliver, keep_alive, release, Lease};
use super::log::JobLog;
use super::session::JobContext;
use super::work::{prepare_simulation, simulation_outcome, ProgressReport, WorkOutcome};

/// One job of a batch, as the async side holds it.
struct Member {
    lease: Lease,
    log: JobLog,
    cancel: CancelFlag,
    beat: BeatCounter,
}

/// One job of a batch, as the computation holds it.
struct Lane {
    spec: SimulateSpec,
    log: JobLog,
    cancel: CancelFlag,
    beat: BeatCounter,
    outcome: Option<oneshot::Sender<WorkOutcome>>,
}

pub async fn run_batch(farm: Arc<JobContext>, leases: Vec<Lease>, slot: OwnedSemaphorePermit) {
    let count = leases.len();
    let ids: Vec<String> = leases.iter().map(|lease| lease.job_id.to_string()).collect();
    let mut members = Vec::new();
    let mut lanes = Vec::new();
    let mut outcomes = Vec::new();
    let mut jobs = JoinSet::new();
    for lease in leases {
        let log = JobLog::for_job(lease.job_id, &farm.identity.worker_id);
        let spec = match &lease.spec {
            JobSpec::Simulate(spec)
                if spec.runs_in_lockstep_with(lanes.first().map_or(spec, |first: &Lane| &first.spec)) =>
            {
                spec.clone()
            }
            // Not the coordinator's contract (docs/farm-api.md): handed back unrun.
            other => {
                let kind = match other {
                    JobSpec::Simulate(spec) => format!("a {} simulation", spec.discretization),
                    JobSpec::Fit(_) => "a fit job".to_string(),
                    JobSpec::Noop(_) => "a noop job".to_string(),
                };
                log.line(&format!("job {}: {kind} cannot run in this batch; releasing", lease.job_id));
                // Beside the batch's start, so that the others' heartbeats do not wait for it.
                let farm = Arc::clone(&farm);
                jobs.spawn(async move { release(&farm, &lease, &log).await });
                continue;
            }
        };
        log.line(&format!(
            "leased job {} attempt {}: simulate subject {} ({}) in a lockstep batch of {count} (jobs {}); lease {:.1} s, heartbeat every {:.1} s",
            lease.job_id,
            lease.attempt,
            spec.subject_index,
            spec.split.label(),
            ids.join(", "),
            lease.lease_expires_in_s,
            lease.heartbeat_interval_s
        ));
        let (cancel, beat) = (CancelFlag::default(), BeatCounter::default());
        let (sender, receiver) = oneshot::channel();
        lanes.push(Lane { spec, log: log.clone(), cancel: cancel.clone(), beat: beat.clone(), outcome: Some(sender) });
        members.push(Member { lease, log, cancel, beat });
        outcomes.push(receiver);
    }
    if lanes.is_empty() {
        while jobs.join_next().await.is_some() {}
        return;
    }
    // How the batch's computation ended, for the jobs it ended without an outcome for.
    let (ended, batch_end) = watch::channel(None::<BatchEnd>);
    let identity = farm.identity.clone();
    let computation = farm.pool.submit(move || compute_batch(lanes, &identity));
    for (member, outcome) in members.into_iter().zip(outcomes) {
        jobs.spawn(follow_job(Arc::clone(&farm), member, outcome, batch_end.clone()));
    }
    let end = match computation.await {
        Ok(TaskEnd::Panicked(message)) => BatchEnd::Panicked(message),
        Ok(TaskEnd::Finished(()) | TaskEnd::Cancelled) | Err(_) => BatchEnd::Ended,
    };
    // The slot is free once the computation is (uploads go on without it), unless its
    // unfinished jobs now run alone, each on this slot in turn.
    let held = matches!(end, BatchEnd::Panicked(_)).then_some(slot);
    let _ = ended.send(Some(end));
    while jobs.join_next().await.is_some() {}
    drop(held);
}

/// How a batch's computation ended.
#[derive(Clone, Debug)]
enum BatchEnd {
    /// Finished (or gone without a panic).
    Ended,
    /// A bug in one of its subjects' runs or in the batch: which one is not known.
    Panicked(String),
}

/// One job of the batch: heartbeats until its lane's outcome comes, then delivers it; or stops
/// its lane (cancelled, lease lost, drained: released as a job alone is).
async fn follow_job(
    farm: Arc<JobContext>,
    member: Member,
    mut outcome: oneshot::Receiver<WorkOutcome>,
    mut batch_end: watch::Receiver<Option<BatchEnd>>,
) {
    let Member { lease, log, cancel, beat } = member;
    let interval = Duration::from_secs_f64(lease.heartbeat_interval_s.clamp(0.05, 3600.0));
    let mut heartbeat = tokio::time::interval_at(tokio::time::Instant::now() + interval, interval);
    let outcome = match keep_alive(&farm, &lease, &log, (&cancel, &beat), &mut heartbeat, &mut outcome).await {
        Some(Ok(outcome)) => outcome,
        Some(Err(_)) => {
            let end = batch_end.wait_for(Option::is_some).await.map(|end| end.clone());
            match end.ok().flatten() {
                // Which lane panicked is not known: each unfinished job runs again alone (the
                // same numbers), so that a panic is charged to its own job only.
                Some(BatchEnd::Panicked(message)) => {
                    log.line(&format!(
                        "job {}: the lockstep batch's computation panicked ({message}); running it alone",
                        lease.job_id
                    ));
                    match compute_with_heartbeats(&farm, &lease, &log).await {
                        Some(outcome) => outcome,
                        None => return,
                    }
                }
                _ => WorkOutcome::Failed {
                    permanent: false,
                    error: "the lockstep batch's computation ended without this job's outcome".into(),
                },
            }
        }
        None => return,
    };
    deliver(&farm, &lease, outcome, None, &log).await;
}

/// The batch on this compute thread: each job's subject prepared (a job whose subject cannot
/// run fails alone, at once), then every subject in lockstep, each outcome sent as its lane
/// ends. A job whose flag is set is no longer wanted: its lane is dropped.
fn compute_batch(mut lanes: Vec<Lane>, identity: &super::work::Identity) {
    let started = Instant::now();
    // The prepared jobs: (their lane, subject); the batch's subjects are these, in this order.
    let mut prepared = Vec::new();
    let mut settings = None;
    for (index, lane) in lanes.iter_mut().enumerate() {
        match prepare_simulation(&lane.spec) {
            Ok((subject, lane_settings)) => {
                settings.get_or_insert(lane_settings);
                prepared.push((index, subject));
            }
            Err(error) => send(lane, WorkOutcome::permanent(error)),
        }
    }
    // One preset for all (the coordinator's contract, checked when the batch was formed).
    let Some(settings) = settings else { return };
    let subjects: Vec<anatomy::Subject> = prepared.iter().map(|(_, subject)| subject.clone()).collect();
    let mut reports: Vec<ProgressReport> =
        prepared.iter().map(|(index, subject)| ProgressReport::new(&lanes[*index].spec, subject, started)).collect();
    let (cancels, beats_and_logs): (Vec<CancelFlag>, Vec<(BeatCounter, JobLog)>) = prepared
        .iter()
        .map(|(index, _)| {
            let lane = &lanes[*index];
            (lane.cancel.clone(), (lane.beat.clone(), lane.log.clone()))
        })
        .unzip();
    let shares = RefCell::new(Shares::new(started, subjects.len()));
    let wanted = |i: usize| {
        let wanted = !cancels[i].is_cancelled();
        if !wanted {
            shares.borrow_mut().stop(i);
        }
        wanted
    };
    let mut progress = |i: usize, fraction: f64| {
        let (beat, log) = &beats_and_logs[i];
        reports[i].report(fraction, beat, log);
    };
    let mut ended = |i: usize, run| {
        let (index, subject) = &prepared[i];
        let lane = &mut lanes[*index];
        let wall_time_s = shares.borrow_mut().stop(i);
        let outcome = simulation_outcome(run, &lane.spec, subject, &settings, identity, wall_time_s);
        send(lane, outcome);
    };
    run_subjects_as_they_end(
        &subjects,
        &settings,
        subjects.len(),
        SubjectEvents { wanted: &wanted, progress: &mut progress, ended: &mut ended },
    );
}

/// What each subject of a batch cost, as nearly as one thread's time can say: every interval
/// divided equally among the subjects not yet ended (stepping, or waiting for a stage or for a
/// lane running on alone), so that a batch's shares add up to its time (the cost a job alone
/// records), the shares of cancelled lanes included.
struct Shares {
    last: Instant,
    running: Vec<bool>,
    seconds: Vec<f64>,
}

impl Shares {
    fn new(started: Instant, subjects: usize) -> Shares {
        Shares { last: started, running: vec![true; subjects], seconds: vec![0.0; subjects] }
    }

    /// Subject i stops (it ended, or is no longer wanted); its share so far.
    fn stop(&mut self, i: usize) -> f64 {
        self.stop_at(i, Instant::now())
    }

    fn stop_at(&mut self, i: usize, now: Instant) -> f64 {
        let interval = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        let running = self.running.iter().filter(|&&r| r).count();
        if running > 0 {
            for (seconds, _) in self.seconds.iter_mut().zip(&self.running).filter(|(_, &r)| r) {
                *seconds += interval / running as f64;
            }
        }
        self.running[i] = false;
        self.seconds[i]
    }
}

fn send(lane: &mut Lane, outcome: WorkOutcome) {
    if let Some(sender) = lane.outcome.take() {
        // The job may have stopped meanwhile (its task is gone): nothing to tell.
        let _ = sender.send(outcome);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::farm::client::Coordinator;
    use crate::farm::fake_coordinator::{Answer, FakeCoordinator};
    use crate::farm::spool::Spool;
    use crate::farm::work::Identity;
    use protocol::farm::Split;
    use serde_json::json;
    use simulate::Preset;

    fn fake() -> FakeCoordinator {
        FakeCoordinator::start(|request| match request.path.rsplit('/').next().unwrap_or_default() {
            "heartbeat" => Answer::json(200, json!({ "lease_expires_in_s": 60.0, "cancel": false })),
            "fail" => Answer::json(200, json!({ "outcome": "failed" })),
            "release" => Answer::json(200, json!({ "outcome": "released" })),
            _ => Answer::json(404, json!({ "code": "not_found", "message": "no such thing" })),
        })
    }

    fn farm(fake: &FakeCoordinator, test: &str) -> Arc<JobContext> {
        let dir = std::env::temp_dir().join(format!("pulsefarm-batch-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let identity = Identity { worker_id: "w-1".into(), host: "h".into(), code_version: "0.1.0".into() };
        JobContext::for_tests(Coordinator::new(&fake.url, "secret").unwrap(), Spool::open(&dir).unwrap(), 1, identity)
    }

    /// A simulation job whose subject file is not one: it fails as soon as it is prepared.
    fn lease(job_id: i64, discretization: Preset) -> Lease {
        let spec = SimulateSpec {
            study: "unit".into(),
            subject_index: job_id as u64,
            split: Split::Train,
            discretization,
            beats: 11,
            time_step_s: None,
            subject: json!({ "format": "not a subject" }),
        };
        Lease {
            job_id,
            lease_token: format!("{job_id:032x}"),
            lease_expires_in_s: 60.0,
            heartbeat_interval_s: 5.0,
            attempt: 1,
            spec: JobSpec::Simulate(spec),
        }
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_job_that_cannot_join_the_batch_is_released_and_one_that_cannot_run_fails_alone() {
        let fake = fake();
        let farm = farm(&fake, "mixed");
        let slot = Arc::new(tokio::sync::Semaphore::new(1)).acquire_owned().await.unwrap();
        run_batch(Arc::clone(&farm), vec![lease(1, Preset::LockstepTrain), lease(2, Preset::FastTrain)], slot).await;
        assert_eq!(fake.requests_to("POST", "/api/v1/jobs/2/release").len(), 1, "the fast-train job is handed back");
        assert!(fake.requests_to("POST", "/api/v1/jobs/2/fail").is_empty());
        let failed = fake.requests_to("POST", "/api/v1/jobs/1/fail");
        assert_eq!(failed.len(), 1);
        let report = failed[0].json();
        assert_eq!(report["permanent"], true, "{report}");
        assert!(report["error"].as_str().unwrap().contains("subject file is invalid"), "{report}");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn after_a_batch_panicked_its_unfinished_job_runs_alone_and_reports_its_own_end() {
        let fake = fake();
        let farm = farm(&fake, "panicked");
        let lease = lease(7, Preset::LockstepTrain);
        let log = JobLog::for_job(lease.job_id, "w-1");
        let member = Member { lease, log, cancel: CancelFlag::default(), beat: BeatCounter::default() };
        // The lane's outcome never comes (its sender went with the panicking computation).
        let (sender, outcome) = oneshot::channel();
        drop(sender);
        let (_ended, batch_end) = watch::channel(Some(BatchEnd::Panicked("index out of bounds".into())));
        follow_job(Arc::clone(&farm), member, outcome, batch_end).await;
        let failed = fake.requests_to("POST", "/api/v1/jobs/7/fail");
        assert_eq!(failed.len(), 1);
        let report = failed[0].json();
        // Its own failure (run alone), not the batch's panic.
        assert_eq!(report["permanent"], true, "{report}");
        assert!(report["error"].as_str().unwrap().contains("subject file is invalid"), "{report}");
        assert!(report["log_tail"].as_str().unwrap().contains("panicked (index out of bounds); running it alone"));
    }

    #[test]
    fn a_batch_s_time_is_shared_among_the_subjects_running_and_adds_up_to_it() {
        let start = Instant::now();
        let at = |s: u64| start + Duration::from_secs(s);
        let mut shares = Shares::new(start, 3);
        // 0–3 s three running (1 s each), 3–5 s two (1 s each), 5–9 s one.
        assert_eq!(shares.stop_at(0, at(3)), 1.0);
        assert_eq!(shares.stop_at(1, at(5)), 2.0);
        // A subject stopped again (dropped after its end) takes nothing more.
        assert_eq!(shares.stop_at(0, at(6)), 1.0);
        assert_eq!(shares.stop_at(2, at(9)), 6.0);
        assert_eq!(shares.seconds.iter().sum::<f64>(), 9.0, "the batch's 9 s, shared out");
    }
}
