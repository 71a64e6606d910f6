//! Running the grid: the work items of every model (point fits first, then the bootstrap and
//! jackknife reps that warm-start from them), a pool of worker threads — one fit per thread,
//! each fit sequential inside — and restart: items whose records the caller already holds are
//! skipped. The caller receives every finished item on its own thread (to append to its log and
//! write model files) and a (done, total) progress count.

use crate::dataset::Dataset;
use crate::grid::ModelKey;
use crate::model_data::{MissingColumn, ModelData};
use crate::seeds::{distinct_indices, model_seed, SeedPurpose};
use crate::work::{execute, CompletedWork, ResultRecord, WorkItem, WorkKind};
use learn::bootstrap::QuantileRule;
use learn::FitOptions;
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

/// Where the acceleration's jackknife values come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JackknifeChoice {
    /// Every leave-one-out fit (n per model; exact, and n times the cost of a point fit).
    Full,
    /// `reps` random distinct leave-one-out fits, as the paper ("partial jackknife", 500). With
    /// `corrected`, a is scaled by √(k/n) to estimate the full jackknife's a; without, the raw
    /// formula is used on the k values, as the paper's MATLAB code would (a inflated ≈ √(n/k)).
    Partial { reps: usize, corrected: bool },
}

impl JackknifeChoice {
    /// `full` or `partial:<k>`: what decides the fits (the correction is applied when intervals
    /// are formed, not to the fits, so it is not part of the label).
    pub fn label(&self) -> String {
        match self {
            JackknifeChoice::Full => "full".to_string(),
            JackknifeChoice::Partial { reps, .. } => format!("partial:{reps}"),
        }
    }
}

/// How a bootstrap or jackknife rep is fitted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReplicateFits {
    /// The paper's: every rep estimates its own hyperparameters (a full fit per rep).
    #[default]
    Refit,
    /// Every rep keeps its point fit's θ̂ and fits only β again: one likelihood evaluation instead
    /// of an optimisation, so the intervals leave out the hyperparameters' own variability
    /// (measured against `Refit` in docs/results.md before use).
    FixedHyperparameters,
}

impl ReplicateFits {
    /// `refit` or `fixed-hyperparameters` (the command line's and the log's name).
    pub fn label(self) -> &'static str {
        match self {
            ReplicateFits::Refit => "refit",
            ReplicateFits::FixedHyperparameters => "fixed-hyperparameters",
        }
    }
}

/// Everything that decides the numbers (the results log's header records it).
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationOptions {
    /// B; 0 gives point estimates only (no intervals).
    pub bootstrap_reps: usize,
    pub jackknife: JackknifeChoice,
    pub quantile_rule: QuantileRule,
    /// Confidence level of the intervals (0.95).
    pub level: f64,
    pub study_seed: u64,
    /// Start each rep's optimiser at its point fit's θ̂ (about half the evaluations of a cold start).
    pub warm_start_replicates: bool,
    /// Whether reps estimate their own hyperparameters (the paper) or keep the point fit's.
    pub replicate_fits: ReplicateFits,
    /// fitrgp's defaults; `seed` and `warm_start` are set per item.
    pub fit: FitOptions,
}

impl Default for EvaluationOptions {
    fn default() -> Self {
        EvaluationOptions {
            bootstrap_reps: 500,
            jackknife: JackknifeChoice::Partial { reps: 500, corrected: false },
            quantile_rule: QuantileRule::MatlabType5,
            level: 0.95,
            study_seed: 0,
            warm_start_replicates: true,
            replicate_fits: ReplicateFits::Refit,
            fit: FitOptions::default(),
        }
    }
}

/// A model of the grid with its rows.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedModel {
    pub key: ModelKey,
    pub data: ModelData,
}

/// Selects every model's rows; a model whose column is absent refuses the whole plan, listing
/// every absent column.
pub fn plan(dataset: &Dataset, models: &[ModelKey]) -> Result<Vec<PlannedModel>, Vec<MissingColumn>> {
    let mut planned = Vec::new();
    let mut missing = Vec::new();
    for key in models {
        match ModelData::select(dataset, key) {
            Ok(data) => planned.push(PlannedModel { key: key.clone(), data }),
            Err(problem) if !missing.iter().any(|m: &MissingColumn| m.column == problem.column) => {
                missing.push(problem)
            }
            Err(_) => {}
        }
    }
    if missing.is_empty() {
        Ok(planned)
    } else {
        Err(missing)
    }
}

/// The replicate items of one model: B bootstrap reps, then the jackknife reps.
pub fn replicate_kinds(model: &PlannedModel, options: &EvaluationOptions) -> Vec<WorkKind> {
    if options.bootstrap_reps == 0 {
        return Vec::new();
    }
    let mut kinds: Vec<WorkKind> = (0..options.bootstrap_reps as u64).map(|rep| WorkKind::Bootstrap { rep }).collect();
    let n = model.data.train_rows.len();
    let left_out = match options.jackknife {
        JackknifeChoice::Full => (0..n).collect(),
        JackknifeChoice::Partial { reps, .. } => {
            distinct_indices(n, reps, model_seed(options.study_seed, &model.key.name(), SeedPurpose::JackknifeChoice))
        }
    };
    kinds.extend(
        left_out.into_iter().enumerate().map(|(rep, left_out)| WorkKind::Jackknife { rep: rep as u64, left_out }),
    );
    kinds
}

/// (model, fit) of every item of the plan.
pub fn planned_keys(models: &[PlannedModel], options: &EvaluationOptions) -> Vec<(String, WorkKind)> {
    models
        .iter()
        .flat_map(|m| {
            let name = m.key.name();
            std::iter::once(WorkKind::Point).chain(replicate_kinds(m, options)).map(move |k| (name.clone(), k))
        })
        .collect()
}

/// How many items the whole plan holds.
pub fn total_items(models: &[PlannedModel], options: &EvaluationOptions) -> usize {
    models.iter().map(|m| 1 + replicate_kinds(m, options).len()).sum()
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum FitRunError {
    /// The caller's handler refused a finished item (e.g. its log could not be written).
    Handler(String),
    /// The thread pool could not be started.
    Pool(String),
}

impl std::fmt::Display for FitRunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitRunError::Handler(message) => write!(f, "stopped: {message}"),
            FitRunError::Pool(message) => write!(f, "the fits' thread pool did not start: {message}"),
        }
    }
}

impl std::error::Error for FitRunError {}

/// Runs every item not in `previous` on `threads` workers, in two phases (point fits, then the
/// reps, which may warm-start from them). Returns all records, previous ones included.
pub fn run(
    dataset: &Dataset,
    models: &[PlannedModel],
    options: &EvaluationOptions,
    threads: usize,
    previous: Vec<ResultRecord>,
    progress: &mut dyn FnMut(usize, usize),
    handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
) -> Result<Vec<ResultRecord>, FitRunError> {
    let done: HashSet<(String, WorkKind)> = previous.iter().map(|r| (r.model.clone(), r.kind)).collect();
    let mut records = previous;
    let total = total_items(models, options);
    let mut finished = planned_keys(models, options).iter().filter(|key| done.contains(*key)).count();
    progress(finished, total);
    let point_items = point_items(models, options, &done);
    run_phase(dataset, &point_items, options, threads, &mut records, &mut finished, total, progress, handle)?;
    let replicate_items = replicate_items(models, options, &records, &done);
    run_phase(dataset, &replicate_items, options, threads, &mut records, &mut finished, total, progress, handle)?;
    Ok(records)
}

/// The point fits not yet `done`, one per model (phase one).
pub fn point_items(
    models: &[PlannedModel],
    options: &EvaluationOptions,
    done: &HashSet<(String, WorkKind)>,
) -> Vec<WorkItem> {
    models
        .iter()
        .filter(|m| !done.contains(&(m.key.name(), WorkKind::Point)))
        .map(|m| WorkItem {
            model: m.key.name(),
            kind: WorkKind::Point,
            study_seed: options.study_seed,
            warm_start: None,
            fixed_hyperparameters: false,
        })
        .collect()
}

/// The bootstrap and jackknife reps not yet `done` (phase two), each warm-started from its
/// model's point fit among `records` when the options say so, or holding that fit's θ̂ fixed.
pub fn replicate_items(
    models: &[PlannedModel],
    options: &EvaluationOptions,
    records: &[ResultRecord],
    done: &HashSet<(String, WorkKind)>,
) -> Vec<WorkItem> {
    let fixed = options.replicate_fits == ReplicateFits::FixedHyperparameters;
    let warm_starts: HashMap<&str, _> = records
        .iter()
        .filter_map(|r| Some((r.model.as_str(), r.point.as_ref()?.hyperparameters.clone())))
        .filter(|_| options.warm_start_replicates || fixed)
        .collect();
    models
        .iter()
        .flat_map(|m| {
            let name = m.key.name();
            let warm_start = warm_starts.get(name.as_str()).cloned();
            replicate_kinds(m, options).into_iter().filter(move |k| !done.contains(&(m.key.name(), *k))).map(
                move |kind| WorkItem {
                    model: name.clone(),
                    kind,
                    study_seed: options.study_seed,
                    warm_start: warm_start.clone(),
                    fixed_hyperparameters: fixed,
                },
            )
        })
        .collect()
}

/// One phase: a rayon pool of `threads` fits the items (taken in order) and sends each result
/// back to this thread, which hands it on; a handler's error stops the items not yet started.
#[allow(clippy::too_many_arguments)]
fn run_phase(
    dataset: &Dataset,
    items: &[WorkItem],
    options: &EvaluationOptions,
    threads: usize,
    records: &mut Vec<ResultRecord>,
    finished: &mut usize,
    total: usize,
    progress: &mut dyn FnMut(usize, usize),
    handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
) -> Result<(), FitRunError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1).min(items.len().max(1)))
        .thread_name(|i| format!("fit-{i}"))
        .build()
        .map_err(|e| FitRunError::Pool(e.to_string()))?;
    let stop = AtomicBool::new(false);
    let (sender, receiver) = mpsc::channel::<CompletedWork>();
    pool.in_place_scope(|scope| {
        for item in items {
            let (sender, stop) = (sender.clone(), &stop);
            scope.spawn(move |_| {
                if !stop.load(Ordering::Relaxed) {
                    // The receiver is gone only once this phase has stopped.
                    let _ = sender.send(execute(dataset, item, &options.fit));
                }
            });
        }
        drop(sender);
        for completed in receiver {
            if let Err(message) = handle(&completed) {
                stop.store(true, Ordering::Relaxed);
                return Err(FitRunError::Handler(message));
            }
            records.push(completed.record);
            *finished += 1;
            progress(*finished, total);
        }
        Ok(())
    })
}
