//! Unit tests of the queue operations on a real SQLite file, with explicit instants.

use protocol::farm::{
    CompleteOutcome, FailOutcome, FailRequest, JobResult, JobSpec, LeaseRequest, LeaseResponse, NoopFailure,
    NoopResult, Provenance,
};

use super::*;

pub(crate) struct TestQueue {
    pub store: Store,
    _dir: tempfile::TempDir,
}

pub(crate) async fn noop_queue(jobs: u64, settings: QueueSettings, failures: Vec<(u64, NoopFailure)>) -> TestQueue {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("farm.sqlite"), settings).await.unwrap();
    let study = TestStudy { jobs, payload_bytes: 4, work_ms: 0, max_attempts: 3, failures };
    assert_eq!(create_test_study(&store, &study, &Millis(0)).await.unwrap(), Created::New { jobs });
    TestQueue { store, _dir: dir }
}

fn request(worker: &str) -> LeaseRequest {
    LeaseRequest { worker_id: worker.into(), host: "h".into(), version: "0.1.0".into(), slots: 1, jobs: 1 }
}

pub(crate) fn noop_result(worker: &str) -> JobResult {
    JobResult::Noop(NoopResult {
        provenance: Provenance {
            code_version: "0.1.0".into(),
            host: "h".into(),
            worker_id: worker.into(),
            wall_time_s: 0.0,
            discretization: "noop".into(),
            time_step_s: 0.0,
            beats: 0,
            elements: 0,
            stability_retries: 0,
        },
        payload: "xxxx".into(),
    })
}

async fn lease_one(store: &Store, worker: &str, now: i64) -> (i64, String, u32) {
    match lease(store, &request(worker), &Millis(now)).await.unwrap() {
        LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, attempt, spec, .. }) => {
            assert!(matches!(spec, JobSpec::Noop(_)));
            assert_eq!(lease_token.len(), 32);
            (job_id, lease_token, attempt)
        }
        other => panic!("expected a lease, got {other:?}"),
    }
}

fn failure(token: &str, permanent: bool) -> FailRequest {
    FailRequest { lease_token: token.into(), permanent, error: "boom\nsecond line".into(), log_tail: "log".into() }
}

async fn violations(store: &Store, finished: bool) -> Vec<String> {
    check_invariants(store, finished).await.unwrap().iter().map(|v| v.to_string()).collect()
}

#[tokio::test]
async fn lease_complete_and_done_with_replay_and_duplicate() {
    let q = noop_queue(1, QueueSettings::default(), vec![]).await;
    let (job, token, attempt) = lease_one(&q.store, "w1", 1000).await;
    assert_eq!(attempt, 1);
    assert!(matches!(lease(&q.store, &request("w2"), &Millis(1000)).await.unwrap(), LeaseResponse::Wait { .. }));
    let result = PreparedResult::new(&noop_result("w1"));
    assert_eq!(complete(&q.store, job, &token, &result, &Millis(2000)).await.unwrap(), CompleteOutcome::Recorded);
    assert_eq!(complete(&q.store, job, &token, &result, &Millis(3000)).await.unwrap(), CompleteOutcome::Replay);
    assert!(matches!(
        complete(&q.store, job, &new_token(), &result, &Millis(3000)).await,
        Err(QueueError::LeaseLost { .. })
    ));
    assert_eq!(lease(&q.store, &request("w2"), &Millis(4000)).await.unwrap(), LeaseResponse::Done);
    assert!(violations(&q.store, true).await.is_empty());
}

#[tokio::test]
async fn heartbeat_is_fenced_and_late_results_count_if_first() {
    let q = noop_queue(1, QueueSettings::default(), vec![]).await;
    let (job, old, _) = lease_one(&q.store, "w1", 0).await;
    assert!(!heartbeat(&q.store, job, &old, None, &Millis(30_000)).await.unwrap().cancel);
    assert!(matches!(
        heartbeat(&q.store, job, &new_token(), None, &Millis(30_000)).await,
        Err(QueueError::LeaseLost { .. })
    ));
    // The lease runs to 90 s after the heartbeat; past it, the reaper requeues the job.
    assert_eq!(reap(&q.store, &Millis(89_000)).await.unwrap(), Reaped::default());
    assert_eq!(reap(&q.store, &Millis(90_000)).await.unwrap().requeued, 1);
    assert!(matches!(heartbeat(&q.store, job, &old, None, &Millis(91_000)).await, Err(QueueError::LeaseLost { .. })));
    let (again, new, attempt) = lease_one(&q.store, "w2", 92_000).await;
    assert_eq!((again, attempt), (job, 2));
    // The paused first worker posts late: first result wins, the live lease is superseded.
    let result = PreparedResult::new(&noop_result("w1"));
    assert_eq!(complete(&q.store, job, &old, &result, &Millis(93_000)).await.unwrap(), CompleteOutcome::Recorded);
    assert!(matches!(heartbeat(&q.store, job, &new, None, &Millis(94_000)).await, Err(QueueError::LeaseLost { .. })));
    let outcome = complete(&q.store, job, &new, &PreparedResult::new(&noop_result("w2")), &Millis(95_000)).await;
    assert_eq!(outcome.unwrap(), CompleteOutcome::Duplicate { checksum_matches: true });
    assert!(violations(&q.store, true).await.is_empty(), "{:?}", violations(&q.store, true).await);
    let outcomes: Vec<String> =
        views::job(&q.store, job, Millis(96_000)).await.unwrap().attempts.into_iter().map(|a| a.outcome).collect();
    assert_eq!(outcomes, ["succeeded", "duplicate"]);
}

#[tokio::test]
async fn retryable_failures_back_off_then_fail_after_max_attempts() {
    let settings = QueueSettings { retry_backoff_s: 30.0, ..QueueSettings::default() };
    let q = noop_queue(1, settings, vec![(0, NoopFailure::Retryable)]).await;
    let (job, token, _) = lease_one(&q.store, "w1", 0).await;
    let FailOutcome::RetryScheduled { not_before_in_s } =
        fail(&q.store, job, &failure(&token, false), &Millis(1000)).await.unwrap()
    else {
        panic!()
    };
    assert!((22.5..=37.5).contains(&not_before_in_s), "{not_before_in_s}");
    assert!(matches!(lease(&q.store, &request("w1"), &Millis(2000)).await.unwrap(), LeaseResponse::Wait { .. }));
    let (_, token, _) = lease_one(&q.store, "w1", 40_000).await;
    let FailOutcome::RetryScheduled { not_before_in_s } =
        fail(&q.store, job, &failure(&token, false), &Millis(41_000)).await.unwrap()
    else {
        panic!()
    };
    assert!((45.0..=75.0).contains(&not_before_in_s), "{not_before_in_s}");
    let (_, token, attempt) = lease_one(&q.store, "w1", 200_000).await;
    assert_eq!(attempt, 3);
    assert_eq!(fail(&q.store, job, &failure(&token, false), &Millis(201_000)).await.unwrap(), FailOutcome::Failed);
    assert_eq!(lease(&q.store, &request("w1"), &Millis(202_000)).await.unwrap(), LeaseResponse::Done);
    let view = views::job(&q.store, job, Millis(0)).await.unwrap();
    assert_eq!(view.job.state, "failed");
    assert_eq!(view.attempts[0].error.as_deref(), Some("boom"));
    let groups = views::failures(&q.store).await.unwrap();
    assert_eq!((groups[0].error.as_str(), groups[0].count, groups[0].job_ids.as_slice()), ("boom", 3, &[job][..]));
    assert!(violations(&q.store, true).await.is_empty());
}

#[tokio::test]
async fn permanent_failures_are_never_retried() {
    let q = noop_queue(2, QueueSettings::default(), vec![(0, NoopFailure::Permanent)]).await;
    let (job, token, _) = lease_one(&q.store, "w1", 0).await;
    assert_eq!(fail(&q.store, job, &failure(&token, true), &Millis(10)).await.unwrap(), FailOutcome::Failed);
    assert!(matches!(
        fail(&q.store, job, &failure(&token, true), &Millis(11)).await,
        Err(QueueError::LeaseLost { .. })
    ));
    let (other, _, _) = lease_one(&q.store, "w1", 20).await;
    assert_ne!(other, job);
    assert!(violations(&q.store, false).await.is_empty());
}

#[tokio::test]
async fn release_returns_the_job_without_using_an_attempt() {
    let q = noop_queue(1, QueueSettings::default(), vec![]).await;
    let (job, token, _) = lease_one(&q.store, "w1", 0).await;
    release(&q.store, job, &token, &Millis(5)).await.unwrap();
    assert!(matches!(release(&q.store, job, &token, &Millis(6)).await, Err(QueueError::LeaseLost { .. })));
    let (_, _, attempt) = lease_one(&q.store, "w2", 7).await;
    assert_eq!(attempt, 1);
    assert!(violations(&q.store, false).await.is_empty());
}

#[tokio::test]
async fn expiring_every_attempt_ends_failed_not_in_a_loop() {
    let q = noop_queue(1, QueueSettings::default(), vec![(0, NoopFailure::Crash)]).await;
    for round in 0..3 {
        lease_one(&q.store, "w", round * 100_000).await;
        reap(&q.store, &Millis(round * 100_000 + 60_000)).await.unwrap();
    }
    assert_eq!(views::job_counts(&q.store).await.unwrap().failed, 1);
    assert_eq!(lease(&q.store, &request("w"), &Millis(400_000)).await.unwrap(), LeaseResponse::Done);
    assert!(violations(&q.store, true).await.is_empty());
}

#[tokio::test]
async fn start_up_grace_extends_open_leases() {
    let q = noop_queue(1, QueueSettings::default(), vec![]).await;
    let (job, token, _) = lease_one(&q.store, "w", 0).await;
    assert_eq!(grant_grace(&q.store, &Millis(500_000)).await.unwrap(), 1);
    assert_eq!(reap(&q.store, &Millis(500_000)).await.unwrap(), Reaped::default());
    heartbeat(&q.store, job, &token, None, &Millis(550_000)).await.unwrap();
}

#[tokio::test]
async fn cancellation_travels_on_heartbeats() {
    let q = noop_queue(2, QueueSettings::default(), vec![]).await;
    let (job, token, _) = lease_one(&q.store, "w", 0).await;
    cancel(&q.store, job, &Millis(1)).await.unwrap();
    assert!(heartbeat(&q.store, job, &token, None, &Millis(2)).await.unwrap().cancel);
    release(&q.store, job, &token, &Millis(3)).await.unwrap();
    cancel(&q.store, 2, &Millis(4)).await.unwrap();
    let counts = views::job_counts(&q.store).await.unwrap();
    assert_eq!(counts.cancelled, 2);
    assert!(matches!(cancel(&q.store, 99, &Millis(5)).await, Err(QueueError::NoSuchJob(99))));
    assert!(violations(&q.store, true).await.is_empty());
}

#[tokio::test]
async fn a_worker_failing_on_different_jobs_is_quarantined() {
    let settings = QueueSettings { retry_backoff_s: 30.0, quarantine_after: 3, ..QueueSettings::default() };
    let q = noop_queue(5, settings, vec![]).await;
    for i in 0..3 {
        let (job, token, _) = lease_one(&q.store, "bad", i * 10).await;
        fail(&q.store, job, &failure(&token, false), &Millis(i * 10 + 1)).await.unwrap();
    }
    let refused = lease(&q.store, &request("bad"), &Millis(100)).await;
    assert!(matches!(refused, Err(QueueError::WorkerQuarantined { .. })), "{refused:?}");
    lease_one(&q.store, "good", 101).await;
    assert_eq!(views::status(&q.store, Millis(102)).await.unwrap().workers.quarantined, 1);
}

#[tokio::test]
async fn the_checker_catches_the_racy_claim() {
    let settings = QueueSettings { fault: Fault::RacyClaim, ..QueueSettings::default() };
    let q = noop_queue(1, settings, vec![]).await;
    let (first, second) = (request("a"), request("b"));
    let (a, b) = tokio::join!(lease(&q.store, &first, &Millis(0)), lease(&q.store, &second, &Millis(0)));
    assert!(matches!(
        (a.unwrap(), b.unwrap()),
        (LeaseResponse::Leased(protocol::farm::Lease { .. }), LeaseResponse::Leased(protocol::farm::Lease { .. }))
    ));
    let found = violations(&q.store, false).await;
    assert!(found.iter().any(|v| v.contains("while the previous one")), "{found:?}");
}

#[tokio::test]
async fn the_checker_catches_an_unfenced_heartbeat() {
    let settings = QueueSettings { fault: Fault::UnfencedHeartbeat, ..QueueSettings::default() };
    let q = noop_queue(1, settings, vec![]).await;
    let (job, token, _) = lease_one(&q.store, "w", 0).await;
    reap(&q.store, &Millis(60_000)).await.unwrap();
    heartbeat(&q.store, job, &token, None, &Millis(70_000)).await.unwrap();
    let found = violations(&q.store, false).await;
    assert!(found.iter().any(|v| v.contains("heartbeat was accepted")), "{found:?}");
}

#[tokio::test]
async fn creating_the_test_study_again_is_idempotent_and_a_different_one_refused() {
    let q = noop_queue(3, QueueSettings::default(), vec![]).await;
    let same = TestStudy { jobs: 3, payload_bytes: 4, work_ms: 0, max_attempts: 3, failures: vec![] };
    assert_eq!(create_test_study(&q.store, &same, &Millis(1)).await.unwrap(), Created::AlreadyThere);
    let other = TestStudy { jobs: 4, ..same };
    let Err(QueueError::Study(message)) = create_test_study(&q.store, &other, &Millis(1)).await else { panic!() };
    assert!(message.contains("jobs"), "{message}");
}

#[test]
fn backoff_doubles_and_is_capped() {
    for failures in 1..=3 {
        let expected = 30.0 * 2f64.powi(failures - 1);
        let backoff = retry_backoff_s(30.0, failures as u32);
        assert!((0.75 * expected..=1.25 * expected).contains(&backoff), "{failures}: {backoff}");
    }
    assert_eq!(retry_backoff_s(30.0, 20), MAX_BACKOFF_S);
    assert_eq!(retry_backoff_s(0.0, 3), 0.0);
}

#[test]
fn histograms_have_one_more_edge_than_bins_and_count_everything() {
    let histogram = views::histogram(&[1.0, 2.0, 2.5, 4.0], 3);
    assert_eq!(histogram.edges, [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(histogram.counts, [1, 2, 1]);
    let constant = views::histogram(&[5.0, 5.0], 2);
    assert_eq!(constant.counts.iter().sum::<u64>(), 2);
    assert!(views::histogram(&[], 3).counts.is_empty());
}

const STUDY: &str = r#"
name = "pair"
seed = 5
train_subjects = 1
test_subjects = 1
beats = 3
train_discretization = "paper-train"
test_discretization = "paper-test"
[population]
heart_rate_per_min = { mean = 60.0, percent = 10.0 }
"#;

#[tokio::test]
async fn a_study_is_sampled_once_stored_and_a_conflicting_file_is_refused_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    let study = protocol::farm::StudyFile::from_toml(STUDY).unwrap();
    assert_eq!(create_study(&store, &study, &Millis(0)).await.unwrap(), Created::New { jobs: 2 });
    assert_eq!(create_study(&store, &study, &Millis(1)).await.unwrap(), Created::AlreadyThere);
    let mut other = study.clone();
    other.seed = 6;
    other.beats = 4;
    let Err(QueueError::Study(message)) = create_study(&store, &other, &Millis(2)).await else { panic!() };
    assert!(message.ends_with("differs from the study file in: seed, beats"), "{message}");
    let LeaseResponse::Leased(protocol::farm::Lease { spec: JobSpec::Simulate(spec), .. }) =
        lease(&store, &request("w"), &Millis(3)).await.unwrap()
    else {
        panic!()
    };
    assert_eq!((spec.subject_index, spec.beats, spec.split), (0, 3, protocol::farm::Split::Train));
    // The stored parameters are the sampler's for (seed, index), with the override applied.
    let sampler = population::Sampler::new(population_spec(&study).unwrap()).unwrap();
    let expected = protocol::subject_to_json(&sampler.sample(5, 0).unwrap().subject);
    assert_eq!(spec.subject, expected);
    let hr: f64 = sqlx::query_scalar(
        "SELECT json_extract(variables_json, '$.heart_rate_per_min') FROM jobs WHERE subject_index = 0",
    )
    .fetch_one(&store.reader)
    .await
    .unwrap();
    assert!((30.0..90.0).contains(&hr), "{hr}");
}

#[tokio::test]
async fn a_study_s_model_knobs_are_the_baseline_its_subjects_are_drawn_around() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    let text = format!("{STUDY}[model]\nresistance_scale = 0.6\nbed_arterial_compliance_scale = 2.0\n");
    let study = protocol::farm::StudyFile::from_toml(&text).unwrap();
    create_study(&store, &study, &Millis(0)).await.unwrap();
    let LeaseResponse::Leased(protocol::farm::Lease { spec: JobSpec::Simulate(spec), .. }) =
        lease(&store, &request("w"), &Millis(1)).await.unwrap()
    else {
        panic!()
    };
    let subject = protocol::subject_from_json(&spec.subject.to_string()).unwrap();
    assert_eq!(subject.resistance_scale, 0.6);
    // Each bed's compliance is the knob's times its own draw, 𝒩(1, 5 %).
    let factors: Vec<f64> = subject.beds.values().map(|b| b.arterial_compliance / 2.0).collect();
    assert_eq!(factors.len(), 49);
    assert!(factors.iter().all(|f| (0.7..1.3).contains(f)), "{factors:?}");
    // The same draws as without knobs, around the other baseline (whose own C_art factor is
    // the calibration's).
    let plain = population::Sampler::new(population_spec(&study).unwrap()).unwrap().sample(5, 0).unwrap().subject;
    let baseline = anatomy::Subject::baseline();
    for (terminal, bed) in &plain.beds {
        let draw = bed.arterial_compliance / baseline.bed_scaling(terminal).arterial_compliance;
        let with_knob = subject.beds[terminal].arterial_compliance / 2.0;
        assert!((with_knob - draw).abs() <= 1e-12 * draw, "{terminal}: {with_knob} against {draw}");
        assert_eq!(subject.beds[terminal].resistance, bed.resistance, "{terminal}");
    }
    let mut bad = study.clone();
    bad.model.insert("lv_emax".into(), 3.0);
    let Err(QueueError::Study(message)) = study_sampler(&bad) else { panic!() };
    assert!(message.contains("model.lv_emax: unknown knob"), "{message}");
}

#[test]
fn unknown_or_mistyped_population_overrides_are_named() {
    let mut study = protocol::farm::StudyFile::from_toml(STUDY).unwrap();
    study.population.insert("heart_rate".into(), protocol::farm::PopulationOverride::Number(1.0));
    study.population.insert("aortic_stiffening".into(), protocol::farm::PopulationOverride::Number(1.0));
    let Err(QueueError::Study(message)) = population_spec(&study) else { panic!() };
    assert!(message.contains("population.heart_rate: not a field"), "{message}");
    assert!(message.contains("population.aortic_stiffening: expected { low"), "{message}");
}

#[tokio::test]
async fn a_result_from_a_released_lease_still_counts_once() {
    let q = noop_queue(1, QueueSettings::default(), vec![]).await;
    let (job, released, _) = lease_one(&q.store, "w1", 0).await;
    release(&q.store, job, &released, &Millis(10)).await.unwrap();
    let (_, live, attempt) = lease_one(&q.store, "w2", 20).await;
    assert_eq!(attempt, 1);
    // The drained worker's spool resends the result it finished after all.
    let result = PreparedResult::new(&noop_result("w1"));
    assert_eq!(complete(&q.store, job, &released, &result, &Millis(30)).await.unwrap(), CompleteOutcome::Recorded);
    let duplicate = complete(&q.store, job, &live, &result, &Millis(40)).await.unwrap();
    assert_eq!(duplicate, CompleteOutcome::Duplicate { checksum_matches: true });
    assert!(violations(&q.store, true).await.is_empty(), "{:?}", violations(&q.store, true).await);
}

/// The database holds the study's results and its workers' names: its owner alone reads it, as
/// its token (issue 15), and its WAL and shared-memory files follow it.
#[cfg(unix)]
#[tokio::test]
async fn a_new_database_is_readable_by_its_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("farm.sqlite");
    let store = Store::open(&path, QueueSettings::default()).await.unwrap();
    let study = protocol::farm::StudyFile::from_toml(
        "name = \"m\"\nseed = 1\ntrain_subjects = 1\ntest_subjects = 0\nbeats = 2\ntrain_discretization = \"fast-train\"\ntest_discretization = \"fast-test\"\n",
    )
    .unwrap();
    create_study(&store, &study, &Millis(0)).await.unwrap();
    for file in ["farm.sqlite", "farm.sqlite-wal", "farm.sqlite-shm"] {
        let mode = std::fs::metadata(dir.path().join(file)).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600, "{file}");
    }
    drop(store);
    // An existing database keeps its mode (the operator's choice) and opens as before.
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
    Store::open(&path, QueueSettings::default()).await.unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o640);
}

#[tokio::test]
async fn throughput_counts_successes_since_the_work_resumed_and_no_eta_without_workers() {
    let q = noop_queue(7, QueueSettings::default(), vec![]).await;
    let hour = 3_600_000;
    // Two jobs done in the first session, long ago.
    for t in [1_000, 2_000] {
        let (job, token, _) = lease_one(&q.store, "w1", t).await;
        complete(&q.store, job, &token, &PreparedResult::new(&noop_result("w1")), &Millis(t + 500)).await.unwrap();
    }
    // Resumed 10 hours later: 2 successes and 1 permanent failure in 60 s, one job running.
    let resumed = 10 * hour;
    for i in 0..3 {
        let t = resumed + i * 20_000;
        let (job, token, _) = lease_one(&q.store, "w2", t).await;
        if i == 1 {
            fail(&q.store, job, &failure(&token, true), &Millis(t + 20_000)).await.unwrap();
        } else {
            complete(&q.store, job, &token, &PreparedResult::new(&noop_result("w2")), &Millis(t + 20_000))
                .await
                .unwrap();
        }
    }
    let (_running, _, _) = lease_one(&q.store, "w2", resumed + 60_000).await;
    let status = views::status(&q.store, Millis(resumed + 60_000)).await.unwrap();
    // Measured from the resumption (60 s), not over the idle hour before it.
    assert!((status.throughput_per_hour - 2.0 * 60.0).abs() < 1e-9, "{}", status.throughput_per_hour);
    // 2 jobs left (1 queued, 1 leased) at 3 ended per 60 s.
    assert_eq!(status.workers.active, 1);
    assert!((status.eta_s.unwrap() - 40.0).abs() < 1e-9, "{:?}", status.eta_s);

    // The running worker's lease released: nobody works, so no ETA.
    let counts = views::job_counts(&q.store).await.unwrap();
    assert_eq!((counts.queued, counts.leased), (1, 1));
    reap(&q.store, &Millis(resumed + 10 * hour)).await.unwrap();
    let status = views::status(&q.store, Millis(resumed + 60_000 + 1)).await.unwrap();
    assert_eq!(status.workers.active, 0);
    assert_eq!(status.eta_s, None);
}

/// A study of `train` lockstep-train and `test` lockstep-test subjects.
async fn lockstep_queue(train: u64, test: u64) -> (Store, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    let text = format!(
        "name = \"lockstep\"\nseed = 3\ntrain_subjects = {train}\ntest_subjects = {test}\nbeats = 3\n\
         train_discretization = \"lockstep-train\"\ntest_discretization = \"lockstep-test\"\n"
    );
    let study = protocol::farm::StudyFile::from_toml(&text).unwrap();
    create_study(&store, &study, &Millis(0)).await.unwrap();
    (store, dir)
}

fn leases_of(response: LeaseResponse) -> Vec<protocol::farm::Lease> {
    match response {
        LeaseResponse::Leased(lease) => vec![lease],
        LeaseResponse::LeasedBatch { leases } => leases,
        other => panic!("expected leases, got {other:?}"),
    }
}

#[tokio::test]
async fn a_slot_asking_for_a_batch_gets_lockstep_jobs_of_one_preset_each_with_its_own_lease() {
    let (store, _dir) = lockstep_queue(3, 3).await;
    let batch = LeaseRequest { jobs: 4, ..request("w") };
    // Three training jobs, not the test job behind them (another preset).
    let response = lease(&store, &batch, &Millis(10)).await.unwrap();
    assert!(matches!(response, LeaseResponse::LeasedBatch { .. }), "{response:?}");
    let first = leases_of(response);
    let ids: Vec<i64> = first.iter().map(|l| l.job_id).collect();
    assert_eq!(ids, [1, 2, 3]);
    let tokens: std::collections::BTreeSet<&str> = first.iter().map(|l| l.lease_token.as_str()).collect();
    assert_eq!(tokens.len(), 3, "a token per job");
    assert!(first
        .iter()
        .all(|l| l.attempt == 1 && matches!(&l.spec, JobSpec::Simulate(s) if s.split == protocol::farm::Split::Train)));
    // Then the test jobs, two at most as asked.
    let second = leases_of(lease(&store, &LeaseRequest { jobs: 2, ..request("w") }, &Millis(20)).await.unwrap());
    assert_eq!(second.iter().map(|l| l.job_id).collect::<Vec<_>>(), [4, 5]);
    // One left: a batch of one is a plain lease.
    let last = lease(&store, &batch, &Millis(30)).await.unwrap();
    assert!(matches!(&last, LeaseResponse::Leased(l) if l.job_id == 6), "{last:?}");
    // Each lease lives alone: one fails, one is released, one completes — the others are untouched.
    let fail = failure(&first[1].lease_token, true);
    assert!(matches!(super::fail(&store, 2, &fail, &Millis(40)).await.unwrap(), FailOutcome::Failed));
    release(&store, 3, &first[2].lease_token, &Millis(41)).await.unwrap();
    heartbeat(&store, 1, &first[0].lease_token, None, &Millis(42)).await.unwrap();
    let again = leases_of(lease(&store, &batch, &Millis(50)).await.unwrap());
    assert_eq!(
        again.iter().map(|l| (l.job_id, l.attempt)).collect::<Vec<_>>(),
        [(3, 1)],
        "the released job alone, its attempt given back"
    );
    assert!(violations(&store, false).await.is_empty(), "{:?}", violations(&store, false).await);
}

#[tokio::test]
async fn jobs_that_do_not_step_in_lockstep_come_alone_whatever_the_slot_asks() {
    let q = noop_queue(3, QueueSettings::default(), vec![]).await;
    let response = lease(&q.store, &LeaseRequest { jobs: 8, ..request("w") }, &Millis(0)).await.unwrap();
    assert!(matches!(response, LeaseResponse::Leased(_)), "{response:?}");
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("farm.sqlite"), QueueSettings::default()).await.unwrap();
    let study = protocol::farm::StudyFile::from_toml(
        "name = \"f\"\nseed = 1\ntrain_subjects = 3\ntest_subjects = 0\nbeats = 2\ntrain_discretization = \"fast-train\"\ntest_discretization = \"fast-test\"\n",
    )
    .unwrap();
    create_study(&store, &study, &Millis(0)).await.unwrap();
    let response = lease(&store, &LeaseRequest { jobs: 8, ..request("w") }, &Millis(1)).await.unwrap();
    assert!(matches!(response, LeaseResponse::Leased(_)), "fast-train subjects run alone: {response:?}");
}

#[test]
fn every_field_of_the_population_spec_can_be_overridden_from_a_study_file_and_a_wrong_kind_is_named() {
    // The spec's own list of fields, so that a field added there is covered here without an edit.
    let mut names = Vec::new();
    let mut lines = String::new();
    for (name, field) in population::PopulationSpec::default().fields_mut() {
        let value = match field {
            population::FieldMut::Normal(_) => "{ mean = 1.5, percent = 2.0 }",
            population::FieldMut::Uniform { .. } => "{ low = 1.5, high = 2.0 }",
            population::FieldMut::Number(_) => "1.5",
        };
        lines += &format!("{name} = {value}\n");
        names.push(name);
    }
    assert!(names.contains(&"k2"), "{names:?}");
    let text = STUDY.replace("heart_rate_per_min = { mean = 60.0, percent = 10.0 }\n", &lines);
    let study = protocol::farm::StudyFile::from_toml(&text).unwrap();
    let mut spec = population_spec(&study).unwrap_or_else(|e| panic!("{e}"));
    for (name, field) in spec.fields_mut() {
        let got = match field {
            population::FieldMut::Normal(d) => (d.mean, d.percent),
            population::FieldMut::Uniform { distribution, .. } => (distribution.low, distribution.high),
            population::FieldMut::Number(n) => (*n, 2.0),
        };
        assert_eq!(got, (1.5, 2.0), "{name}");
    }
    // A wrong kind, and a name that is not a field, are refused with the field named.
    let text = STUDY
        .replace("heart_rate_per_min = { mean = 60.0, percent = 10.0 }", "k2 = { low = 1.0, high = 2.0 }\nk3 = 1.0");
    let study = protocol::farm::StudyFile::from_toml(&text).unwrap();
    let Err(QueueError::Study(message)) = population_spec(&study) else { panic!("accepted") };
    assert!(message.contains("population.k2: expected { mean = …, percent = … } (a relative normal)"), "{message}");
    assert!(message.contains("population.k3: not a field of population::PopulationSpec"), "{message}");
}

/// A full disk (here SQLite's page limit, `max_page_count`, which fails writes with SQLITE_FULL
/// as ENOSPC does) refuses the write as `DiskFull`, naming the database; once space is back the
/// same writer takes the next write. (The soak found the writer connection stuck after a failed
/// commit: SQLite had rolled the transaction back itself, sqlx's ROLLBACK then failed and left
/// the connection counting an open transaction, so every later BEGIN was refused.)
#[tokio::test]
async fn a_full_disk_refuses_writes_by_name_and_the_writer_recovers_when_space_is_back() {
    let q = noop_queue(400, QueueSettings::default(), vec![]).await;
    let pages: i64 = sqlx::query_scalar("PRAGMA page_count").fetch_one(&q.store.writer).await.unwrap();
    sqlx::query(&format!("PRAGMA max_page_count = {pages}")).execute(&q.store.writer).await.unwrap();
    let mut big = noop_result("w1");
    if let JobResult::Noop(noop) = &mut big {
        noop.payload = "x".repeat(20_000);
    }
    let big = PreparedResult::new(&big);
    let mut refused = None;
    for i in 0..400 {
        let (job, token, _) = lease_one(&q.store, "w1", 1000 + i).await;
        let error = match complete(&q.store, job, &token, &big, &Millis(1000 + i)).await {
            Ok(_) => continue,
            Err(e) => q.store.name_full_disk(e),
        };
        refused = Some((job, token, error));
        break;
    }
    let (job, token, error) = refused.expect("the page limit refused a result");
    let message = error.to_string();
    assert!(matches!(error, QueueError::DiskFull { .. }), "{message}");
    assert!(message.contains(&q.store.path().display().to_string()), "{message}");
    // Space is back (the limit lifted); the refused result and the next lease go through.
    sqlx::query("PRAGMA max_page_count = 1073741823").execute(&q.store.writer).await.unwrap();
    assert_eq!(complete(&q.store, job, &token, &big, &Millis(5000)).await.unwrap(), CompleteOutcome::Recorded);
    let (job, token, _) = lease_one(&q.store, "w1", 6000).await;
    assert_eq!(complete(&q.store, job, &token, &big, &Millis(6000)).await.unwrap(), CompleteOutcome::Recorded);
    assert!(violations(&q.store, false).await.is_empty());
}
