//! The final stage on the farm (`coordinator analyze --farm`): the same work items as the
//! in-process runner (`analysis::runner`), handed to `worker --url …` processes as fit jobs of a
//! study of their own, in a database beside the analysis's output (`DIR/fits.sqlite`, never the
//! simulations' database).
//!
//! The analysis serves that database itself — the same queue, API, token file, url file, reaper
//! and single-instance lock as `coordinator serve` — and plans it in two phases as the runner
//! does: the point fits (one per job: each result carries its model file), then, warm-started
//! from them, the bootstrap and jackknife reps (`fits_per_job` to a job). The study stays open
//! between the phases, so workers that find nothing to do wait rather than leave. Finished
//! records are imported from the database into the caller's handler as they arrive (the results
//! log stays the one durable record of the analysis; the database is its work in flight). A rerun
//! resumes from both: items in the log are done, items of queued or leased jobs are in flight,
//! and the items of jobs that failed (after their attempts) are put back as new jobs.

use std::collections::HashSet;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use analysis::runner::{
    planned_keys, point_items, replicate_items, total_items, EvaluationOptions, PlannedModel, ReplicateFits,
};
use analysis::work::{CompletedWork, ResultRecord, WorkItem, WorkKind};
use analysis::Dataset;
use protocol::farm::{FitSettings, FitSpec};
use serde_json::json;

use crate::log;
use crate::queue::{self, QueueSettings, Store, SystemClock};
use crate::serve::{beside, lock_database};

/// How the fits are served.
#[derive(Clone, Debug)]
pub struct FitFarmOptions {
    /// The fit study's database (created if missing).
    pub db: PathBuf,
    pub listen: SocketAddr,
    /// Bootstrap and jackknife reps per job (point fits go one to a job).
    pub fits_per_job: usize,
    pub max_attempts: u32,
    pub settings: QueueSettings,
    pub reaper_interval_s: f64,
    /// How often the database is read for finished jobs.
    pub poll_interval: Duration,
    /// How long the server stays up after the last job, so waiting workers hear `done`.
    pub linger: Duration,
}

impl FitFarmOptions {
    pub fn new(db: PathBuf, listen: SocketAddr) -> FitFarmOptions {
        FitFarmOptions {
            db,
            listen,
            fits_per_job: 20,
            max_attempts: 3,
            settings: QueueSettings::default(),
            reaper_interval_s: 5.0,
            poll_interval: Duration::from_millis(500),
            linger: Duration::from_secs(6),
        }
    }
}

/// Where the fits are served, once they are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Serving {
    pub url: String,
    pub token_file: PathBuf,
}

/// The study configuration: what decides the numbers (a fit database of another analysis is
/// refused, naming the differing fields).
fn study_config(fingerprint: &str, options: &EvaluationOptions) -> serde_json::Value {
    json!({
        "name": "analysis",
        "dataset": fingerprint,
        "seed": options.study_seed,
        "bootstrap_reps": options.bootstrap_reps,
        "jackknife": options.jackknife.label(),
        "warm_start_replicates": options.warm_start_replicates,
        "replicate_fits": options.replicate_fits.label(),
        "fit": FitSettings::from_options(&options.fit),
    })
}

fn keys(records: &[ResultRecord]) -> HashSet<(String, WorkKind)> {
    records.iter().map(|r| (r.model.clone(), r.kind)).collect()
}

/// The final stage's fits on the farm in progress: the queue they go to, the plan, and what is
/// done.
struct FitQueue<'a> {
    store: Store,
    fingerprint: String,
    options: &'a EvaluationOptions,
    farm: &'a FitFarmOptions,
    records: Vec<ResultRecord>,
    /// Items of the plan that are done (in the log or imported).
    done: HashSet<(String, WorkKind)>,
    /// The plan's items, to count progress and ignore records of other plans.
    planned: HashSet<(String, WorkKind)>,
    /// Fit jobs whose results were read.
    imported_jobs: HashSet<i64>,
}

impl FitQueue<'_> {
    /// Hands every newly finished record to `handle` (point records with their model files).
    async fn import(&mut self, handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>) -> Result<(), String> {
        // By id, not by a watermark: a job that was retried finishes after jobs with higher ids.
        let mut ids = queue::fit_result_ids(&self.store).await.map_err(|e| e.to_string())?;
        ids.retain(|id| !self.imported_jobs.contains(id));
        for job_id in ids {
            let result = queue::fit_result(&self.store, job_id).await.map_err(|e| e.to_string())?;
            for fit in result.fits {
                let key = (fit.record.model.clone(), fit.record.kind);
                if self.done.contains(&key) {
                    continue;
                }
                let completed = CompletedWork { record: fit.record, model_file: fit.model_file };
                handle(&completed)?;
                self.done.insert(key);
                self.records.push(completed.record);
            }
            self.imported_jobs.insert(job_id);
        }
        Ok(())
    }

    fn finished(&self) -> usize {
        self.planned.iter().filter(|k| self.done.contains(k)).count()
    }

    /// Adds the jobs for `items` that are neither done nor in flight (items of jobs that failed
    /// are put back); `close` says these are the last.
    async fn enqueue(&self, items: Vec<WorkItem>, per_job: usize, close: bool) -> Result<usize, String> {
        let backlog = queue::fit_backlog(&self.store).await.map_err(|e| e.to_string())?;
        let wanted: HashSet<(String, WorkKind)> = items.iter().map(|item| (item.model.clone(), item.kind)).collect();
        for ended in &backlog.ended_without_result {
            let again = ended.items.iter().filter(|k| wanted.contains(*k) && !self.done.contains(*k)).count();
            if again > 0 {
                log(&format!(
                    "fit job {} ended without a result ({}); its {again} fits are queued again",
                    ended.job_id, ended.error
                ));
            }
        }
        let items: Vec<WorkItem> = items
            .into_iter()
            .filter(|item| !backlog.in_flight.contains(&(item.model.clone(), item.kind)))
            .filter(|item| !self.done.contains(&(item.model.clone(), item.kind)))
            .collect();
        let specs: Vec<FitSpec> = items
            .chunks(per_job.max(1))
            .map(|chunk| FitSpec {
                study: "analysis".into(),
                dataset: self.fingerprint.clone(),
                settings: FitSettings::from_options(&self.options.fit),
                items: chunk.to_vec(),
            })
            .collect();
        // Large plans go in a few transactions, so the queue keeps answering leases meanwhile.
        let batches: Vec<&[FitSpec]> = specs.chunks(2000).collect();
        for (i, batch) in batches.iter().enumerate() {
            let last = i + 1 == batches.len();
            queue::enqueue_fit_jobs(&self.store, batch, self.farm.max_attempts, close && last, &SystemClock)
                .await
                .map_err(|e| e.to_string())?;
        }
        if specs.is_empty() && close {
            queue::close_fit_study(&self.store).await.map_err(|e| e.to_string())?;
        }
        Ok(specs.len())
    }

    /// Imports until no job is queued or leased.
    async fn drain(
        &mut self,
        total: usize,
        progress: &mut dyn FnMut(usize, usize),
        handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
    ) -> Result<(), String> {
        loop {
            self.import(handle).await?;
            progress(self.finished(), total);
            let counts = queue::views::job_counts(&self.store).await.map_err(|e| e.to_string())?;
            if counts.queued + counts.leased == 0 {
                // One more import: a job may have succeeded between the two reads.
                self.import(handle).await?;
                progress(self.finished(), total);
                return Ok(());
            }
            tokio::select! {
                _ = tokio::time::sleep(self.farm.poll_interval) => {}
                _ = tokio::signal::ctrl_c() => {
                    return Err("interrupted: the finished fits are in the results log; run the same command again \
                                to resume".into());
                }
            }
        }
    }
}

/// The records of this phase's items that no job answered (their jobs failed after every
/// attempt), as error records for the report. They are not handed to the log, so a rerun tries
/// them again.
async fn unanswered(
    store: &Store,
    items: &[WorkItem],
    done: &HashSet<(String, WorkKind)>,
) -> Result<Vec<ResultRecord>, String> {
    let backlog = queue::fit_backlog(store).await.map_err(|e| e.to_string())?;
    let mut records = Vec::new();
    for item in items.iter().filter(|item| !done.contains(&(item.model.clone(), item.kind))) {
        let key = (item.model.clone(), item.kind);
        let error = backlog
            .ended_without_result
            .iter()
            .rev()
            .find(|ended| ended.items.contains(&key))
            .map(|ended| format!("fit job {} failed on the farm: {}", ended.job_id, ended.error))
            .unwrap_or_else(|| "no fit job answered this item".to_string());
        records.push(ResultRecord {
            model: item.model.clone(),
            kind: item.kind,
            r: None,
            error: Some(error),
            point: None,
            vanishing_length_scales: Vec::new(),
        });
    }
    Ok(records)
}

/// Runs every item not in `previous` on the farm's workers. `serving` is called once the fits
/// are served (to start local workers, print the URL). Returns all records, previous ones
/// included, and those of items no job answered (not handed to `handle`).
#[allow(clippy::too_many_arguments)]
pub async fn run_on_farm(
    farm: &FitFarmOptions,
    dataset: &Dataset,
    models: &[PlannedModel],
    options: &EvaluationOptions,
    previous: Vec<ResultRecord>,
    serving: &mut dyn FnMut(&Serving) -> Result<(), String>,
    progress: &mut dyn FnMut(usize, usize),
    handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
) -> Result<Vec<ResultRecord>, String> {
    let _lock = lock_database(&farm.db).map_err(|e| e.to_string())?;
    let store = Store::open(&farm.db, farm.settings).await.map_err(|e| e.to_string())?;
    let fingerprint = dataset.fingerprint();
    let csv = dataset.to_csv();
    queue::create_fit_study(
        &store,
        "analysis",
        &study_config(&fingerprint, options),
        &fingerprint,
        &csv,
        dataset.rows(),
        &SystemClock,
    )
    .await
    .map_err(|e| e.to_string())?;
    queue::reopen_fit_study(&store).await.map_err(|e| e.to_string())?;
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let served = crate::serve::start_serving(
        &store,
        &farm.db,
        farm.listen,
        crate::http_server::HttpLimits::default(),
        farm.reaper_interval_s,
        async {
            let _ = stopped.await;
        },
    )
    .await
    .map_err(|e| e.to_string())?;
    let url = served.url.clone();
    let token_file = beside(&farm.db, ".token");
    log(&format!("serving the analysis's fits on {url} (token in {})", token_file.display()));

    let planned: HashSet<(String, WorkKind)> = planned_keys(models, options).into_iter().collect();
    let mut state = FitQueue {
        store: store.clone(),
        fingerprint,
        options,
        farm,
        done: keys(&previous),
        records: previous,
        planned,
        imported_jobs: HashSet::new(),
    };
    let outcome = async {
        serving(&Serving { url: url.clone(), token_file: token_file.clone() })?;
        state.run_phases(models, progress, handle).await
    }
    .await;
    if outcome.is_ok() {
        // Waiting workers ask again within the lease's wait cap: let them hear `done`.
        tokio::time::sleep(farm.linger).await;
    }
    let _ = stop.send(());
    if let Err(e) = served.finish().await {
        // Every answer is stored already; a failed drain loses nothing.
        log(&format!("the fits' server stopped with an error: {e}"));
    }
    store.close().await;
    let missing = outcome?;
    if !missing.is_empty() {
        log(&format!(
            "{} fits were not answered by any job (see the report's Problems); a rerun retries them",
            missing.len()
        ));
    }
    let mut records = state.records;
    records.extend(missing);
    Ok(records)
}

impl FitQueue<'_> {
    /// Phase 1, the point fits of every model not done; phase 2, their bootstrap and jackknife
    /// reps (held back for a model whose point fit no job answered, when the reps start from
    /// it). Returns the records of the items no job answered.
    async fn run_phases(
        &mut self,
        models: &[PlannedModel],
        progress: &mut dyn FnMut(usize, usize),
        handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
    ) -> Result<Vec<ResultRecord>, String> {
        let (options, farm) = (self.options, self.farm);
        let total = total_items(models, options);
        self.import(handle).await?;
        let points = point_items(models, options, &self.done);
        let no_reps = options.bootstrap_reps == 0;
        let jobs = self.enqueue(points.clone(), 1, no_reps).await?;
        log(&format!("phase 1: {jobs} point-fit jobs queued"));
        self.drain(total, progress, handle).await?;
        let mut missing = unanswered(&self.store, &points, &self.done).await?;
        if !no_reps {
            let mut reps = replicate_items(models, options, &self.records, &self.done);
            if options.warm_start_replicates || options.replicate_fits == ReplicateFits::FixedHyperparameters {
                // A model whose point fit no job answered keeps its reps for the rerun, which
                // warm-starts them from that point fit as the in-process runner would.
                let (held, ready): (Vec<WorkItem>, Vec<WorkItem>) =
                    reps.into_iter().partition(|item| !self.done.contains(&(item.model.clone(), WorkKind::Point)));
                missing.extend(held.iter().map(|item| ResultRecord {
                    model: item.model.clone(),
                    kind: item.kind,
                    r: None,
                    error: Some("held back: no job answered this model's point fit, which the rep starts from".into()),
                    point: None,
                    vanishing_length_scales: Vec::new(),
                }));
                reps = ready;
            }
            let jobs = self.enqueue(reps.clone(), farm.fits_per_job, true).await?;
            log(&format!("phase 2: {} bootstrap and jackknife fits in {jobs} jobs", reps.len()));
            self.drain(total, progress, handle).await?;
            missing.extend(unanswered(&self.store, &reps, &self.done).await?);
        }
        Ok(missing)
    }
}

/// The fit database of an analysis output folder.
pub fn fit_database(out: &Path) -> PathBuf {
    out.join("fits.sqlite")
}
