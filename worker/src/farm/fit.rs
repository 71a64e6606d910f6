//! Fit jobs (`protocol::farm::fit`): the final stage's Gaussian-process fits, a batch of
//! `analysis` work items against one dataset.
//!
//! The dataset is fetched once per worker process and fingerprint ([`DatasetCache`]): every slot
//! that leases a fit job on it waits for the same download, and it stays in memory for the
//! worker's life (the analysis of a study uses one dataset). The items then run one after another
//! on the job's compute slot, each fit sequential inside (`FitOptions::threads` = 1), with the
//! job's cancel flag checked between them. A failed fit is a record with an `error`, as in-process;
//! the job fails only when the batch cannot run at all (see [`DatasetUnavailable`]) or its result
//! would not be a valid answer to the job (a worker bug, never posted).

use std::collections::HashMap;
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use analysis::work::execute;
use analysis::Dataset;
use protocol::farm::{
    FitOutput, FitResult, FitSpec, JobResult, Provenance, ValidationProblem, FIT_DISCRETIZATION, MAX_BODY_BYTES,
};
use tokio::sync::OnceCell;

use super::compute::CancelFlag;
use super::log::JobLog;
use super::work::{Identity, WorkOutcome};

/// Why a fit job could not get its dataset: a job failure, with whether another try could help.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetUnavailable {
    /// An unparsable CSV or one with another fingerprint: the coordinator would send the same
    /// bytes to any worker.
    pub permanent: bool,
    /// One line, for the failure report.
    pub error: String,
}

impl DatasetUnavailable {
    pub fn permanent(error: String) -> DatasetUnavailable {
        DatasetUnavailable { permanent: true, error }
    }

    pub fn retryable(error: String) -> DatasetUnavailable {
        DatasetUnavailable { permanent: false, error }
    }
}

/// The datasets this worker has, by fingerprint, shared by every job task.
///
/// Only a checked dataset is kept: a failed download or a refused CSV leaves the entry empty, so
/// the next job on that fingerprint tries again.
#[derive(Debug, Default)]
pub struct DatasetCache {
    cells: Mutex<HashMap<String, Arc<OnceCell<Arc<Dataset>>>>>,
}

impl DatasetCache {
    /// The dataset `fingerprint` names: the one already here, or what `download` gives, checked
    /// against the fingerprint. Callers that ask while a download is in flight wait for it; if the
    /// one downloading gives up (its job stopped), the next waiter downloads.
    pub async fn get<F, Download>(&self, fingerprint: &str, download: F) -> Result<Arc<Dataset>, DatasetUnavailable>
    where
        F: FnOnce() -> Download,
        Download: Future<Output = Result<String, DatasetUnavailable>>,
    {
        let cell = {
            let mut cells = self.cells.lock().unwrap_or_else(|p| p.into_inner());
            Arc::clone(cells.entry(fingerprint.to_string()).or_default())
        };
        let dataset = cell
            .get_or_try_init(|| async {
                let text = download().await?;
                // Parsing and fingerprinting megabytes is CPU work: off the threads that heartbeat.
                let fingerprint = fingerprint.to_string();
                let checked = tokio::task::spawn_blocking(move || checked_dataset(&fingerprint, &text)).await;
                checked
                    .unwrap_or_else(|e| Err(DatasetUnavailable::retryable(format!("checking the dataset: {e}"))))
                    .map(Arc::new)
            })
            .await?;
        Ok(Arc::clone(dataset))
    }
}

/// Parses the CSV the coordinator sent for `fingerprint` and checks that it is that dataset.
pub fn checked_dataset(fingerprint: &str, text: &str) -> Result<Dataset, DatasetUnavailable> {
    let dataset = Dataset::from_csv(text).map_err(|e| {
        let problems: Vec<String> = e.problems.iter().take(5).map(|p| p.to_string()).collect();
        let more = if e.problems.len() > 5 { format!("; and {} more", e.problems.len() - 5) } else { String::new() };
        DatasetUnavailable::permanent(format!(
            "the dataset {fingerprint} from the coordinator does not parse ({} problem(s)): {}{more}",
            e.problems.len(),
            problems.join("; ")
        ))
    })?;
    let actual = dataset.fingerprint();
    if actual != fingerprint {
        return Err(DatasetUnavailable::permanent(format!(
            "the coordinator's dataset for fingerprint {fingerprint} has fingerprint {actual} ({} rows, {} bytes): \
             not the dataset the job's items were planned on",
            dataset.rows(),
            text.len()
        )));
    }
    Ok(dataset)
}

/// A fingerprint is what `Dataset::fingerprint` writes: hex digits (it goes into a URL path).
pub fn fingerprint_problem(fingerprint: &str) -> Option<String> {
    let plausible =
        !fingerprint.is_empty() && fingerprint.len() <= 64 && fingerprint.bytes().all(|b| b.is_ascii_hexdigit());
    (!plausible)
        .then(|| format!("the job's dataset fingerprint {fingerprint:?} is not a dataset fingerprint (hex digits)"))
}

/// Runs the job's items in order on this thread; `cancel` is checked before each item.
pub fn fit_job(
    job_id: i64,
    spec: &FitSpec,
    dataset: &Dataset,
    identity: &Identity,
    log: &JobLog,
    cancel: &CancelFlag,
) -> WorkOutcome {
    if spec.items.is_empty() {
        return WorkOutcome::Failed { permanent: true, error: "the fit job has no items".into() };
    }
    let mut options = spec.settings.to_options();
    // One fit per compute slot: the slots are the allocation's CPUs.
    options.threads = 1;
    let started = Instant::now();
    let mut next_report = 0.25;
    let mut fits = Vec::with_capacity(spec.items.len());
    for item in &spec.items {
        cancel.stop_if_cancelled();
        let done = execute(dataset, item, &options);
        fits.push(FitOutput { record: done.record, model_file: done.model_file });
        let fraction = fits.len() as f64 / spec.items.len() as f64;
        if fraction >= next_report && fraction < 1.0 {
            log.line(&format!(
                "job {job_id}: {} of {} fits after {:.0} s",
                fits.len(),
                spec.items.len(),
                started.elapsed().as_secs_f64()
            ));
            while next_report <= fraction {
                next_report += 0.25;
            }
        }
    }
    let failed = fits.iter().filter(|fit| fit.record.error.is_some()).count();
    log.line(&format!(
        "job {job_id}: {} fits ({failed} failed) in {:.1} s",
        fits.len(),
        started.elapsed().as_secs_f64()
    ));
    let provenance = Provenance {
        code_version: identity.code_version.clone(),
        host: identity.host.clone(),
        worker_id: identity.worker_id.clone(),
        wall_time_s: started.elapsed().as_secs_f64(),
        discretization: FIT_DISCRETIZATION.to_string(),
        time_step_s: 0.0,
        beats: 0,
        elements: spec.items.len() as u64,
        stability_retries: 0,
    };
    let result = FitResult { provenance, fits };
    match postable_problems(spec, &result) {
        None => WorkOutcome::Finished(Box::new(JobResult::Fit(result))),
        Some(error) => WorkOutcome::Failed { permanent: true, error },
    }
}

/// What would make the coordinator refuse the result, as one line; `None` when it can be posted.
/// Anything here is a bug of this worker (or of `analysis`), reported rather than posted.
fn postable_problems(spec: &FitSpec, result: &FitResult) -> Option<String> {
    let problems: Vec<ValidationProblem> = result.problems().into_iter().chain(result.problems_against(spec)).collect();
    if !problems.is_empty() {
        let list: Vec<String> = problems.iter().take(10).map(|p| p.to_string()).collect();
        return Some(format!("the fit result is not valid ({} problem(s)): {}", problems.len(), list.join("; ")));
    }
    // The request wraps the result with its kind tag and lease token: leave room for those.
    let bytes = serde_json::to_vec(result).map_or(usize::MAX, |json| json.len());
    (bytes > MAX_BODY_BYTES - 4096).then(|| {
        format!(
            "the fit result is {bytes} bytes of JSON, over the coordinator's {MAX_BODY_BYTES}-byte limit on a request \
             body: the job holds too many point fits (each carries its model file)"
        )
    })
}

#[cfg(test)]
mod tests;
