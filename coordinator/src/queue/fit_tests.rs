//! Fit studies (the final stage on the farm) and migration 0005 on a database made before it.

use analysis::work::{ResultRecord, WorkItem, WorkKind};
use protocol::farm::{
    CompleteOutcome, FitOutput, FitResult, FitSettings, FitSpec, JobResult, JobSpec, LeaseRequest, LeaseResponse,
    Provenance, FIT_DISCRETIZATION,
};
use serde_json::json;
use sqlx::Connection;

use super::*;

fn request() -> LeaseRequest {
    LeaseRequest { worker_id: "w".into(), host: "h".into(), version: "0.1.0".into(), slots: 1, jobs: 1 }
}

fn spec(reps: std::ops::Range<u64>) -> FitSpec {
    FitSpec {
        study: "analysis".into(),
        dataset: "00000000000000aa".into(),
        settings: FitSettings::from_options(&learn::FitOptions::default()),
        items: reps
            .map(|rep| WorkItem {
                model: "PTT_LCA/ff/aPWV".into(),
                kind: WorkKind::Bootstrap { rep },
                study_seed: 0,
                warm_start: None,
                fixed_hyperparameters: false,
            })
            .collect(),
    }
}

fn answer(spec: &FitSpec) -> JobResult {
    JobResult::Fit(FitResult {
        provenance: Provenance {
            code_version: "0.1.0".into(),
            host: "h".into(),
            worker_id: "w".into(),
            wall_time_s: 1.0,
            discretization: FIT_DISCRETIZATION.into(),
            time_step_s: 0.0,
            beats: 0,
            elements: spec.items.len() as u64,
            stability_retries: 0,
        },
        fits: spec
            .items
            .iter()
            .map(|item| FitOutput {
                record: ResultRecord {
                    model: item.model.clone(),
                    kind: item.kind,
                    r: Some(0.5),
                    error: None,
                    point: None,
                    vanishing_length_scales: Vec::new(),
                },
                model_file: None,
            })
            .collect(),
    })
}

async fn lease_fit(store: &Store, now: i64) -> (i64, String, FitSpec) {
    match lease(store, &request(), &Millis(now)).await.unwrap() {
        LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, spec: JobSpec::Fit(spec), .. }) => {
            (job_id, lease_token, spec)
        }
        other => panic!("expected a fit lease, got {other:?}"),
    }
}

#[tokio::test]
async fn an_open_fit_study_keeps_workers_waiting_between_phases_and_is_done_once_closed() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("fits.sqlite"), QueueSettings::default()).await.unwrap();
    let config = json!({"name": "analysis", "dataset": "00000000000000aa", "seed": 7, "bootstrap_reps": 4});
    let created = create_fit_study(&store, "analysis", &config, "00000000000000aa", "subject,split\n", 0, &Millis(0));
    assert_eq!(created.await.unwrap(), Created::New { jobs: 0 });
    assert_eq!(dataset_csv(&store, "00000000000000aa").await.unwrap().as_deref(), Some("subject,split\n"));
    assert_eq!(dataset_csv(&store, "ffffffffffffffff").await.unwrap(), None);
    // Open with nothing queued: wait, not done.
    assert!(matches!(lease(&store, &request(), &Millis(10)).await.unwrap(), LeaseResponse::Wait { .. }));

    let ids = enqueue_fit_jobs(&store, &[spec(0..2)], 3, false, &Millis(20)).await.unwrap();
    assert_eq!(ids.len(), 1);
    let (job, token, leased) = lease_fit(&store, 30).await;
    assert_eq!((job, leased.clone()), (ids[0], spec(0..2)));
    // A result that does not answer the job's items is refused and changes nothing.
    let wrong = answer(&spec(5..7));
    let refused = complete(&store, job, &token, &PreparedResult::new(&wrong), &Millis(40)).await;
    assert!(matches!(&refused, Err(QueueError::WrongKind(m)) if m.contains("result.fits[0].record")), "{refused:?}");
    let good = PreparedResult::new(&answer(&leased));
    assert_eq!(complete(&store, job, &token, &good, &Millis(50)).await.unwrap(), CompleteOutcome::Recorded);
    // Phase one finished, the study still open: wait.
    assert!(matches!(lease(&store, &request(), &Millis(60)).await.unwrap(), LeaseResponse::Wait { .. }));

    let ids = enqueue_fit_jobs(&store, &[spec(2..3), spec(3..4)], 3, true, &Millis(70)).await.unwrap();
    assert_eq!(ids.len(), 2);
    for _ in 0..2 {
        let (job, token, leased) = lease_fit(&store, 80).await;
        let prepared = PreparedResult::new(&answer(&leased));
        assert_eq!(complete(&store, job, &token, &prepared, &Millis(90)).await.unwrap(), CompleteOutcome::Recorded);
    }
    assert_eq!(lease(&store, &request(), &Millis(100)).await.unwrap(), LeaseResponse::Done);
    let closed = enqueue_fit_jobs(&store, &[spec(9..10)], 3, true, &Millis(110)).await;
    assert!(matches!(closed, Err(QueueError::Study(_))), "a closed study takes no more jobs");
    assert!(check_invariants(&store, true).await.unwrap().is_empty());
    let ordinals: Vec<(i64, Option<String>)> =
        sqlx::query_as("SELECT subject_index, split FROM jobs ORDER BY id").fetch_all(&store.reader).await.unwrap();
    assert_eq!(ordinals, vec![(0, None), (1, None), (2, None)]);

    // The same analysis again is the same study; another one is refused, naming what differs.
    let again = create_fit_study(&store, "analysis", &config, "00000000000000aa", "subject,split\n", 0, &Millis(0));
    assert_eq!(again.await.unwrap(), Created::AlreadyThere);
    let other = json!({"name": "analysis", "dataset": "00000000000000bb", "seed": 7, "bootstrap_reps": 4});
    let Err(QueueError::Study(message)) =
        create_fit_study(&store, "analysis", &other, "00000000000000bb", "", 0, &Millis(0)).await
    else {
        panic!("another analysis was accepted")
    };
    assert!(message.contains("differing in: dataset"), "{message}");
}

#[tokio::test]
async fn a_simulate_or_noop_database_takes_no_fit_jobs() {
    let q = super::tests::noop_queue(1, QueueSettings::default(), vec![]).await;
    assert!(matches!(enqueue_fit_jobs(&q.store, &[spec(0..1)], 3, true, &Millis(0)).await, Err(QueueError::Study(_))));
    let config = json!({"name": "analysis"});
    assert!(matches!(
        create_fit_study(&q.store, "analysis", &config, "00000000000000aa", "", 0, &Millis(0)).await,
        Err(QueueError::Study(_))
    ));
}

/// A database made by migrations 0001–0004 (rows written with that schema's SQL) keeps every job,
/// attempt, result and waveform through migration 0005, with its foreign keys intact.
#[tokio::test]
async fn migration_0005_keeps_a_database_made_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("old.sqlite");
    {
        let options =
            sqlx::sqlite::SqliteConnectOptions::new().filename(&path).create_if_missing(true).foreign_keys(true);
        let mut connection = sqlx::SqliteConnection::connect_with(&options).await.unwrap();
        let before = sqlx::migrate::Migrator {
            migrations: std::borrow::Cow::Owned(MIGRATOR.migrations[..4].to_vec()),
            ..sqlx::migrate::Migrator::DEFAULT
        };
        before.run(&mut connection).await.unwrap();
        for statement in [
            "INSERT INTO study (id, name, kind, config_json, config_hash, created_ms) VALUES (1, 'test-jobs', 'noop', '{}', 'h', 0)",
            "INSERT INTO jobs (id, subject_index, split, kind, spec_json, state, max_attempts, created_ms, updated_ms, finished_ms) \
             VALUES (1, 0, 'train', 'noop', '{\"kind\":\"noop\",\"payload_bytes\":0,\"fail\":null}', 'succeeded', 3, 0, 5, 5)",
            "INSERT INTO jobs (id, subject_index, split, kind, spec_json, state, max_attempts, created_ms, updated_ms) \
             VALUES (2, 1, 'test', 'noop', '{\"kind\":\"noop\",\"payload_bytes\":0,\"fail\":null}', 'queued', 3, 0, 0)",
            "UPDATE jobs SET attempts = 1 WHERE id = 1",
            "INSERT INTO attempts (id, job_id, attempt, token, worker_id, outcome, started_ms, ended_ms) \
             VALUES (1, 1, 1, 'aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa', 'w', 'succeeded', 1, 5)",
            "INSERT INTO results (job_id, token, checksum, result_json, code_version, host, worker_id, wall_time_s, \
             discretization, time_step_s, beats, elements, received_ms) \
             VALUES (1, 'aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa', 'c', '{}', 'v', 'h', 'w', 0.0, 'noop', 0.0, 0, 0, 5)",
        ] {
            sqlx::query(statement).execute(&mut connection).await.unwrap();
        }
        connection.close().await.unwrap();
    }
    let store = Store::open(&path, QueueSettings::default()).await.unwrap();
    store.ready().await.unwrap();
    let jobs: Vec<(i64, i64, Option<String>, String, String)> =
        sqlx::query_as("SELECT id, subject_index, split, kind, state FROM jobs ORDER BY id")
            .fetch_all(&store.reader)
            .await
            .unwrap();
    assert_eq!(
        jobs,
        vec![
            (1, 0, Some("train".into()), "noop".into(), "succeeded".into()),
            (2, 1, Some("test".into()), "noop".into(), "queued".into())
        ]
    );
    let (results, attempts): (i64, i64) =
        sqlx::query_as("SELECT (SELECT COUNT(*) FROM results), (SELECT COUNT(*) FROM attempts)")
            .fetch_one(&store.reader)
            .await
            .unwrap();
    assert_eq!((results, attempts), (1, 1));
    let open: i64 = sqlx::query_scalar("SELECT open FROM study").fetch_one(&store.reader).await.unwrap();
    assert_eq!(open, 0, "an old study is not open");
    // The foreign keys are enforced again and point at the rebuilt table.
    let orphan = sqlx::query(
        "INSERT INTO attempts (job_id, attempt, token, worker_id, outcome, started_ms) VALUES (99, 1, 'b', 'w', 'running', 0)",
    )
    .execute(&store.writer)
    .await;
    assert!(orphan.is_err(), "an attempt of a job that does not exist was accepted");
    // The queue works on the migrated database: the queued job leases, completes, and the study is done.
    let LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, .. }) =
        lease(&store, &request(), &Millis(10)).await.unwrap()
    else {
        panic!("the migrated queued job did not lease")
    };
    assert_eq!(job_id, 2);
    let result = PreparedResult::new(&super::tests::noop_result("w"));
    complete(&store, job_id, &lease_token, &result, &Millis(20)).await.unwrap();
    assert_eq!(lease(&store, &request(), &Millis(30)).await.unwrap(), LeaseResponse::Done);
}
