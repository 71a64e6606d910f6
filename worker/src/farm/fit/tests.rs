//! Fit jobs: the records equal the in-process runner's bit for bit, a wrong dataset is refused
//! for good, and through the job task against a fake coordinator: one download for two jobs,
//! the failures' permanence, and a job cancelled while its dataset downloads is released.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use analysis::work::{WorkItem, WorkKind};
use analysis::{Split, SubjectRecord};
use protocol::farm::{FitSettings, JobSpec};
use serde_json::json;
use tokio::sync::Semaphore;

use super::*;
use crate::farm::client::Coordinator;
use crate::farm::compute::{ComputePool, TaskEnd};
use crate::farm::fake_coordinator::{Answer, FakeCoordinator, Request};
use crate::farm::job::{run_lease, Lease};
use crate::farm::session::JobContext;
use crate::farm::spool::Spool;

/// A SplitMix64 stream on [0, 1), for test data.
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// 30 training and 15 test subjects of the PTT_LCA setup: the foot PTT carries aPWV, HR carries
/// SV; the other timings are noise.
fn synthetic_dataset(seed: u64) -> Dataset {
    let mut state = seed;
    let mut between = |low: f64, high: f64| low + (high - low) * uniform(&mut state);
    let records: Vec<SubjectRecord> = (0..45)
        .map(|i| {
            let (ptt_ff, hr) = (between(40.0, 120.0), between(55.0, 110.0));
            let values = BTreeMap::from([
                ("LCA_ptt_ff_ms".to_string(), ptt_ff),
                ("LCA_ptt_p_ms".to_string(), between(100.0, 200.0)),
                ("LCA_ptt_d_ms".to_string(), between(50.0, 130.0)),
                ("LCA_ptt_dat_ms".to_string(), between(250.0, 350.0)),
                ("hr_bpm".to_string(), hr),
                ("apwv_m_s".to_string(), 12.0 - 0.05 * ptt_ff + between(-0.1, 0.1)),
                ("sv_ml".to_string(), 130.0 - 0.8 * hr + between(-2.0, 2.0)),
                ("dbp_mmhg".to_string(), 50.0 + 0.4 * hr + between(-3.0, 3.0)),
                ("sbp_mmhg".to_string(), between(100.0, 140.0)),
            ]);
            SubjectRecord {
                subject: format!("{}", 1000 + i),
                split: if i < 30 { Split::Train } else { Split::Test },
                accepted: true,
                values,
            }
        })
        .collect();
    Dataset::from_records(&records).expect("a valid synthetic dataset")
}

fn item(model: &str, kind: WorkKind) -> WorkItem {
    WorkItem { model: model.into(), kind, study_seed: 2019, warm_start: None, fixed_hyperparameters: false }
}

/// A point fit, a bootstrap rep, a jackknife rep, and a model without data (its RCA columns are empty).
fn items() -> Vec<WorkItem> {
    vec![
        item("PTT_LCA/ff/aPWV", WorkKind::Point),
        item("PTT_LCA/ff/aPWV", WorkKind::Bootstrap { rep: 3 }),
        item("PTT_LCA/ff+HR/SV", WorkKind::Jackknife { rep: 0, left_out: 4 }),
        item("PTT_RCA/ff/aPWV", WorkKind::Point),
    ]
}

fn spec(dataset: &Dataset, items: Vec<WorkItem>) -> FitSpec {
    FitSpec {
        study: "unit".into(),
        dataset: dataset.fingerprint(),
        settings: FitSettings { active_set_size: 2000, exact_prediction_limit: 10_000, max_iterations: 400 },
        items,
    }
}

fn identity() -> Identity {
    Identity { worker_id: "w-1".into(), host: "h".into(), code_version: "0.1.0".into() }
}

fn finished_fit(outcome: WorkOutcome) -> FitResult {
    match outcome {
        WorkOutcome::Finished(result) => match *result {
            JobResult::Fit(result) => result,
            other => panic!("a fit result, not {}", other.kind()),
        },
        failed => panic!("the fit job finishes: {failed:?}"),
    }
}

/// What `analysis` gives in-process for these items, with the job's options.
fn in_process(dataset: &Dataset, spec: &FitSpec) -> Vec<FitOutput> {
    spec.items
        .iter()
        .map(|item| {
            let done = execute(dataset, item, &spec.settings.to_options());
            FitOutput { record: done.record, model_file: done.model_file }
        })
        .collect()
}

#[test]
fn a_fit_job_gives_the_in_process_records_bit_for_bit() {
    let dataset = Arc::new(synthetic_dataset(7));
    let spec = spec(&dataset, items());
    let pool = ComputePool::new(1);
    let answer = {
        let (spec, dataset) = (spec.clone(), Arc::clone(&dataset));
        pool.submit(move || fit_job(5, &spec, &dataset, &identity(), &JobLog::default(), &CancelFlag::default()))
    };
    let TaskEnd::Finished(outcome) = answer.blocking_recv().unwrap() else { panic!("the task finishes") };
    let result = finished_fit(outcome);
    let expected = in_process(&dataset, &spec);
    assert_eq!(result.fits, expected);
    for (got, want) in result.fits.iter().zip(&expected) {
        assert_eq!(got.record.r.map(f64::to_bits), want.record.r.map(f64::to_bits), "{}", want.record.model);
        assert_eq!(serde_json::to_string(got).unwrap(), serde_json::to_string(want).unwrap());
    }
    // The point fit succeeded and carries its model file; reps carry none; the missing model is
    // a record with its error, not a failed job.
    assert!(result.fits[0].record.r.is_some_and(|r| r > 0.9), "{:?}", result.fits[0].record);
    let file = result.fits[0].model_file.as_ref().expect("a point fit's model file");
    assert_eq!((file.training_inputs.len(), file.input_names.clone()), (30, vec!["LCA_ptt_ff_ms".to_string()]));
    assert!(result.fits[1].record.r.is_some() && result.fits[1].model_file.is_none());
    assert!(result.fits[2].record.r.is_some() && result.fits[2].model_file.is_none());
    // The export layout has every timing column; this dataset's RCA ones are all empty.
    let missing = result.fits[3].record.error.as_deref().unwrap_or_default();
    assert!(result.fits[3].record.r.is_none() && missing.contains("training set"), "{missing}");
    let provenance = &result.provenance;
    assert_eq!((provenance.discretization.as_str(), provenance.time_step_s), (FIT_DISCRETIZATION, 0.0));
    assert_eq!((provenance.beats, provenance.elements, provenance.worker_id.as_str()), (0, 4, "w-1"));
    // The wire keeps every bit: what the coordinator parses is what was computed.
    let wire = serde_json::to_string(&JobResult::Fit(result.clone())).unwrap();
    assert_eq!(serde_json::from_str::<JobResult>(&wire).unwrap(), JobResult::Fit(result));
}

#[test]
fn a_dataset_that_is_not_the_jobs_is_refused_for_good() {
    let (ours, theirs) = (synthetic_dataset(7), synthetic_dataset(8));
    let csv = ours.to_csv();
    assert_eq!(checked_dataset(&ours.fingerprint(), &csv).unwrap(), ours);
    let refused = checked_dataset(&theirs.fingerprint(), &csv).unwrap_err();
    assert!(refused.permanent);
    assert!(
        refused.error.contains(&theirs.fingerprint()) && refused.error.contains(&ours.fingerprint()),
        "names both fingerprints: {}",
        refused.error
    );
    let garbled = checked_dataset(&ours.fingerprint(), "subject,split,accepted,hr_bpm\n1,train,maybe,x\n").unwrap_err();
    assert!(garbled.permanent && garbled.error.contains("does not parse"), "{}", garbled.error);
    assert!(!garbled.error.contains('\n'), "one line for the failure report: {}", garbled.error);
    assert_eq!(fingerprint_problem(&ours.fingerprint()), None);
    assert!(fingerprint_problem("../../lease").is_some() && fingerprint_problem("").is_some());
}

#[test]
fn a_cancelled_fit_job_stops_before_its_next_item() {
    let dataset = Arc::new(synthetic_dataset(7));
    let spec = spec(&dataset, items());
    let (pool, cancel) = (ComputePool::new(1), CancelFlag::default());
    cancel.cancel();
    let answer = pool.submit(move || fit_job(5, &spec, &dataset, &identity(), &JobLog::default(), &cancel));
    assert_eq!(answer.blocking_recv().unwrap(), TaskEnd::Cancelled);
}

#[test]
fn a_result_that_does_not_answer_its_job_is_never_posted() {
    let dataset = synthetic_dataset(7);
    let spec = spec(&dataset, items());
    let mut result = finished_fit(fit_job(5, &spec, &dataset, &identity(), &JobLog::default(), &CancelFlag::default()));
    assert_eq!(postable_problems(&spec, &result), None);
    result.fits.swap(0, 1);
    let problem = postable_problems(&spec, &result).expect("a swapped result is refused");
    assert!(problem.contains("result.fits[0]") && problem.contains("not valid"), "{problem}");
    let empty = FitSpec { items: Vec::new(), ..spec };
    assert!(matches!(
        fit_job(5, &empty, &dataset, &identity(), &JobLog::default(), &CancelFlag::default()),
        WorkOutcome::Failed { permanent: true, .. }
    ));
}

// ---- Through the job task, against a fake coordinator ----

fn spool_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsefarm-fit-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn lease(job_id: i64, heartbeat_interval_s: f64, spec: FitSpec) -> Lease {
    Lease {
        job_id,
        lease_token: format!("{job_id:032x}"),
        lease_expires_in_s: 60.0,
        heartbeat_interval_s,
        attempt: 1,
        spec: JobSpec::Fit(spec),
    }
}

/// The answers of a coordinator that knows nothing but these datasets (CSV text by path).
fn coordinator_answer(request: &Request, datasets: &BTreeMap<String, String>) -> Answer {
    if let Some(text) = datasets.get(&request.path) {
        return Answer::csv(text);
    }
    match request.path.rsplit('/').next().unwrap_or_default() {
        "heartbeat" => Answer::json(200, json!({ "lease_expires_in_s": 60.0, "cancel": false })),
        "complete" => Answer::json(200, json!({ "outcome": "recorded" })),
        "fail" => Answer::json(200, json!({ "outcome": "failed" })),
        "release" => Answer::json(200, json!({ "outcome": "released" })),
        _ => Answer::json(404, json!({ "code": "not_found", "message": format!("no {}", request.path) })),
    }
}

/// Runs the leases as the lease loop would, each on a slot of its own.
async fn run_leases(farm: &Arc<JobContext>, leases: Vec<Lease>) {
    let slots = Arc::new(Semaphore::new(leases.len()));
    let mut tasks = tokio::task::JoinSet::new();
    for lease in leases {
        let permit = Arc::clone(&slots).acquire_owned().await.unwrap();
        tasks.spawn(run_lease(Arc::clone(farm), lease, permit));
    }
    let all = async { while tasks.join_next().await.is_some() {} };
    tokio::time::timeout(Duration::from_secs(60), all).await.expect("the jobs end");
}

fn farm(fake: &FakeCoordinator, test: &str) -> Arc<JobContext> {
    let spool = Spool::open(&spool_dir(test)).unwrap();
    JobContext::for_tests(Coordinator::new(&fake.url, "secret").unwrap(), spool, 2, identity())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_fit_jobs_download_the_dataset_once_and_post_the_in_process_records() {
    let dataset = synthetic_dataset(7);
    let path = format!("/api/v1/datasets/{}", dataset.fingerprint());
    let served = BTreeMap::from([(path.clone(), dataset.to_csv())]);
    let fake = FakeCoordinator::start(move |request| {
        if request.method == "GET" {
            // Long enough that the second job asks while the first download is in flight.
            std::thread::sleep(Duration::from_millis(300));
        }
        coordinator_answer(request, &served)
    });
    let farm = farm(&fake, "once");
    let (first, second) = (spec(&dataset, items()[..2].to_vec()), spec(&dataset, items()[2..].to_vec()));
    run_leases(&farm, vec![lease(1, 5.0, first.clone()), lease(2, 5.0, second.clone())]).await;

    let downloads = fake.requests_to("GET", &path);
    assert_eq!(downloads.len(), 1, "one download for both jobs");
    assert_eq!(downloads[0].authorization.as_deref(), Some("Bearer secret"));
    for (job, spec) in [(1, &first), (2, &second)] {
        let posted = fake.requests_to("POST", &format!("/api/v1/jobs/{job}/complete"));
        assert_eq!(posted.len(), 1, "job {job} completes once");
        let body = posted[0].json();
        assert_eq!(body["lease_token"], format!("{job:032x}"));
        let JobResult::Fit(result) = serde_json::from_value(body["result"].clone()).unwrap() else {
            panic!("a fit result")
        };
        assert_eq!(result.fits, in_process(&dataset, spec), "job {job}");
        assert_eq!(result.provenance.elements, 2);
    }
    assert!(fake.requests_to("POST", "/api/v1/jobs/1/fail").is_empty());
    assert!(farm.spool.pending().unwrap().0.is_empty(), "acknowledged results leave the spool");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_dataset_is_a_retryable_failure_and_a_wrong_one_a_permanent_one() {
    let (dataset, other) = (synthetic_dataset(7), synthetic_dataset(8));
    let wrong_path = format!("/api/v1/datasets/{}", dataset.fingerprint());
    // The coordinator serves another dataset under this one's fingerprint, and knows no other.
    let served = BTreeMap::from([(wrong_path, other.to_csv())]);
    let fake = FakeCoordinator::start(move |request| coordinator_answer(request, &served));
    let farm = farm(&fake, "failures");
    let unknown = FitSpec { dataset: "00000000deadbeef".into(), ..spec(&dataset, items()) };
    run_leases(&farm, vec![lease(1, 5.0, spec(&dataset, items())), lease(2, 5.0, unknown)]).await;

    let failure = |job: i64| {
        let reports = fake.requests_to("POST", &format!("/api/v1/jobs/{job}/fail"));
        assert_eq!(reports.len(), 1, "job {job} is failed once");
        reports[0].json()
    };
    let wrong = failure(1);
    assert_eq!(wrong["permanent"], true);
    let error = wrong["error"].as_str().unwrap();
    assert!(error.contains(&format!("has fingerprint {}", other.fingerprint())), "{error}");
    let missing = failure(2);
    assert_eq!(missing["permanent"], false);
    let error = missing["error"].as_str().unwrap();
    assert!(error.contains("does not know the dataset 00000000deadbeef") && error.contains("404"), "{error}");
    assert!(missing["log_tail"].as_str().unwrap().contains("leased job 2"));
    for job in [1, 2] {
        assert!(fake.requests_to("POST", &format!("/api/v1/jobs/{job}/complete")).is_empty());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fit_job_cancelled_while_its_dataset_downloads_is_released_not_completed() {
    let dataset = synthetic_dataset(7);
    let path = format!("/api/v1/datasets/{}", dataset.fingerprint());
    let served = BTreeMap::from([(path.clone(), dataset.to_csv())]);
    let fake = FakeCoordinator::start(move |request| {
        if request.method == "GET" {
            std::thread::sleep(Duration::from_secs(2));
        }
        match request.path.ends_with("/heartbeat") {
            true => Answer::json(200, json!({ "lease_expires_in_s": 60.0, "cancel": true })),
            false => coordinator_answer(request, &served),
        }
    });
    let farm = farm(&fake, "cancel");
    let started = std::time::Instant::now();
    run_leases(&farm, vec![lease(1, 0.1, spec(&dataset, items()))]).await;
    assert!(started.elapsed() < Duration::from_millis(1500), "it does not wait for the download");
    assert_eq!(fake.requests_to("POST", "/api/v1/jobs/1/release").len(), 1);
    assert!(fake.requests_to("POST", "/api/v1/jobs/1/complete").is_empty());
    assert!(fake.requests_to("POST", "/api/v1/jobs/1/fail").is_empty());
}
