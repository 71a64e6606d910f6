//! The final stage on the farm, in process: `fit_farm::run_on_farm` serves the grid's fits over
//! real HTTP and a real SQLite file to stand-in workers (threads speaking the documented API and
//! running `analysis::work::execute`, as `worker --url` does), and must give exactly the records
//! the in-process runner gives — through an abandoned lease, a worker bug's wrong answer, a job
//! that fails on every attempt, and a rerun that resumes.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use analysis::grid::{grid, Setup};
use analysis::runner::{plan, run, EvaluationOptions, JackknifeChoice, PlannedModel};
use analysis::work::{execute, ResultRecord, WorkKind};
use analysis::Dataset;
use coordinator::fit_farm::{run_on_farm, FitFarmOptions, Serving};
use protocol::farm::{
    CompleteRequest, FailRequest, FitOutput, FitResult, JobResult, JobSpec, LeaseRequest, LeaseResponse, Provenance,
    FIT_DISCRETIZATION,
};

mod common;

/// How a stand-in worker misbehaves on its first fit job.
#[derive(Clone, Copy, PartialEq)]
enum Quirk {
    None,
    /// Takes a lease and never answers (a worker killed mid-job).
    Vanish,
    /// Posts the records in reverse order (must be refused), then the right ones.
    WrongAnswerFirst,
    /// Reports every job holding `model` as a permanent failure.
    FailModel(&'static str),
}

struct StandIn {
    url: String,
    token: String,
    quirk: Quirk,
    jobs_done: Arc<AtomicUsize>,
    dataset_fetches: Arc<AtomicUsize>,
}

fn stand_in_worker(worker: StandIn, name: String) {
    let client = reqwest::blocking::Client::new();
    let auth = format!("Bearer {}", worker.token);
    let mut datasets: HashMap<String, Dataset> = HashMap::new();
    let mut first = true;
    loop {
        let request =
            LeaseRequest { worker_id: name.clone(), host: "h".into(), version: "test".into(), slots: 1, jobs: 1 };
        let response =
            client.post(format!("{}/api/v1/lease", worker.url)).header("Authorization", &auth).json(&request).send();
        let Ok(response) = response else { return };
        let lease: LeaseResponse = response.json().expect("a lease answer");
        let (job_id, token, spec) = match lease {
            LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, spec: JobSpec::Fit(spec), .. }) => {
                (job_id, lease_token, spec)
            }
            LeaseResponse::Leased(protocol::farm::Lease { spec, .. }) => panic!("a fit study leased {spec:?}"),
            LeaseResponse::LeasedBatch { leases } => panic!("a one-job request was answered with a batch: {leases:?}"),
            LeaseResponse::Wait { retry_after_s } => {
                std::thread::sleep(Duration::from_secs_f64(retry_after_s.min(0.2)));
                continue;
            }
            LeaseResponse::Done => return,
        };
        if first && worker.quirk == Quirk::Vanish {
            first = false;
            continue;
        }
        if let Quirk::FailModel(model) = worker.quirk {
            if spec.items.iter().any(|item| item.model == model) {
                let failure = FailRequest {
                    lease_token: token,
                    permanent: true,
                    error: "stand-in refuses".into(),
                    log_tail: String::new(),
                };
                let sent = client
                    .post(format!("{}/api/v1/jobs/{job_id}/fail", worker.url))
                    .header("Authorization", &auth)
                    .json(&failure)
                    .send();
                assert!(sent.unwrap().status().is_success());
                continue;
            }
        }
        let dataset = datasets.entry(spec.dataset.clone()).or_insert_with(|| {
            worker.dataset_fetches.fetch_add(1, Ordering::SeqCst);
            let csv = client
                .get(format!("{}/api/v1/datasets/{}", worker.url, spec.dataset))
                .header("Authorization", &auth)
                .send()
                .unwrap()
                .error_for_status()
                .unwrap()
                .text()
                .unwrap();
            Dataset::from_csv(&csv).unwrap()
        });
        assert_eq!(dataset.fingerprint(), spec.dataset);
        let options = spec.settings.to_options();
        let fits: Vec<FitOutput> = spec
            .items
            .iter()
            .map(|item| {
                let done = execute(dataset, item, &options);
                FitOutput { record: done.record, model_file: done.model_file }
            })
            .collect();
        let provenance = Provenance {
            code_version: "test".into(),
            host: "h".into(),
            worker_id: name.clone(),
            wall_time_s: 0.1,
            discretization: FIT_DISCRETIZATION.into(),
            time_step_s: 0.0,
            beats: 0,
            elements: fits.len() as u64,
            stability_retries: 0,
        };
        let post = |fits: Vec<FitOutput>| {
            let result = JobResult::Fit(FitResult { provenance: provenance.clone(), fits });
            let body = CompleteRequest { lease_token: token.clone(), result };
            client
                .post(format!("{}/api/v1/jobs/{job_id}/complete", worker.url))
                .header("Authorization", &auth)
                .json(&body)
                .send()
                .unwrap()
        };
        if first && worker.quirk == Quirk::WrongAnswerFirst && fits.len() > 1 {
            first = false;
            let reversed: Vec<FitOutput> = fits.iter().rev().cloned().collect();
            let refused = post(reversed);
            assert_eq!(refused.status().as_u16(), 400);
            let message = refused.text().unwrap();
            assert!(message.contains("does not answer job"), "{message}");
        }
        assert!(post(fits).status().is_success());
        worker.jobs_done.fetch_add(1, Ordering::SeqCst);
    }
}

fn options() -> EvaluationOptions {
    EvaluationOptions {
        bootstrap_reps: 3,
        jackknife: JackknifeChoice::Partial { reps: 2, corrected: false },
        study_seed: 11,
        ..EvaluationOptions::default()
    }
}

fn farm_options(db: std::path::PathBuf) -> FitFarmOptions {
    let mut farm = FitFarmOptions::new(db, "127.0.0.1:0".parse::<SocketAddr>().unwrap());
    farm.fits_per_job = 5;
    farm.settings.lease_ttl_s = 1.0;
    farm.settings.heartbeat_interval_s = 0.3;
    farm.settings.retry_backoff_s = 0.05;
    farm.reaper_interval_s = 0.1;
    farm.poll_interval = Duration::from_millis(50);
    farm.linger = Duration::from_millis(400);
    farm
}

/// Runs the plan on the farm with the given stand-ins; returns (records, records handed to the log).
fn run_farm(
    farm: &FitFarmOptions,
    dataset: &Dataset,
    models: &[PlannedModel],
    previous: Vec<ResultRecord>,
    quirks: &[Quirk],
) -> (Vec<ResultRecord>, Vec<ResultRecord>, usize, usize) {
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let jobs_done = Arc::new(AtomicUsize::new(0));
    let fetches = Arc::new(AtomicUsize::new(0));
    let mut threads = Vec::new();
    let mut serving = |serving: &Serving| -> Result<(), String> {
        let token = std::fs::read_to_string(&serving.token_file).unwrap().trim().to_string();
        for (i, quirk) in quirks.iter().enumerate() {
            let worker = StandIn {
                url: serving.url.clone(),
                token: token.clone(),
                quirk: *quirk,
                jobs_done: jobs_done.clone(),
                dataset_fetches: fetches.clone(),
            };
            threads.push(std::thread::spawn(move || stand_in_worker(worker, format!("stand-in-{i}"))));
        }
        Ok(())
    };
    let mut logged = Vec::new();
    let records = runtime
        .block_on(run_on_farm(farm, dataset, models, &options(), previous, &mut serving, &mut |_, _| {}, &mut |done| {
            logged.push(done.record.clone());
            Ok(())
        }))
        .unwrap();
    for thread in threads {
        thread.join().unwrap();
    }
    (records, logged, jobs_done.load(Ordering::SeqCst), fetches.load(Ordering::SeqCst))
}

fn by_key(records: &[ResultRecord]) -> HashMap<(String, WorkKind), ResultRecord> {
    records.iter().map(|r| ((r.model.clone(), r.kind), r.clone())).collect()
}

#[test]
fn the_farm_gives_the_in_process_records_through_lost_leases_wrong_answers_and_failures() {
    let dataset = Dataset::from_csv(&common::synthetic_csv(36, 18)).unwrap();
    let setup = Setup::parse("PTT_LCA").unwrap();
    // A slice of the grid keeps the test short: 6 models × (1 point + 3 bootstrap + 2 jackknife).
    let models: Vec<PlannedModel> = plan(&dataset, &grid(&[setup])).unwrap().into_iter().take(6).collect();
    let expected = run(&dataset, &models, &options(), 2, Vec::new(), &mut |_, _| {}, &mut |_| Ok(())).unwrap();
    assert_eq!(expected.len(), 36);

    let dir = tempfile::tempdir().unwrap();
    let farm = farm_options(dir.path().join("fits.sqlite"));
    let failing = models[1].key.name();
    let failing: &'static str = Box::leak(failing.into_boxed_str());
    let (records, logged, _, fetches) = run_farm(
        &farm,
        &dataset,
        &models,
        Vec::new(),
        &[Quirk::Vanish, Quirk::WrongAnswerFirst, Quirk::FailModel(failing)],
    );
    // At most once each: the stand-in that refuses its model's jobs fetches it only if it also
    // leased a job without that model, which depends on the race for jobs (under load, not always).
    assert!((1..=3).contains(&fetches), "each stand-in fetched the dataset at most once: {fetches} fetches");
    let got = by_key(&records);
    assert_eq!(got.len(), 36);
    let mut failed = 0;
    for want in &expected {
        let key = (want.model.clone(), want.kind);
        let have = &got[&key];
        if want.model == failing && have.r.is_none() {
            // Failing jobs may also have been taken by the honest workers; those fits are exact.
            let error = have.error.as_deref().unwrap();
            assert!(
                error.contains("failed on the farm: stand-in refuses") || error.starts_with("held back"),
                "{have:?}"
            );
            failed += 1;
            continue;
        }
        assert_eq!(have, want, "{key:?}: the farm's record differs from the in-process one");
    }
    assert_eq!(logged.len() + failed, 36, "every answered fit was handed to the log once, the failed ones not");

    // The rerun starts from the log: it adds jobs only for the failed fits, and honest workers
    // answer them exactly.
    let (records, logged_again, jobs, _) = run_farm(&farm, &dataset, &models, logged, &[Quirk::None, Quirk::None]);
    assert_eq!(logged_again.len(), failed, "only the failed fits ran again");
    assert!(failed == 0 || jobs > 0);
    let got = by_key(&records);
    for want in &expected {
        assert_eq!(&got[&(want.model.clone(), want.kind)], want);
    }
    let store = tokio::runtime::Runtime::new()
        .unwrap()
        .block_on(coordinator::queue::Store::open_for_reading(&farm.db))
        .unwrap();
    let violations =
        tokio::runtime::Runtime::new().unwrap().block_on(coordinator::queue::check_invariants(&store, true)).unwrap();
    assert!(violations.is_empty(), "{violations:?}");
}
