//! From the records of a run to one summary per model: the point estimate r, its BCa interval
//! from the bootstrap replicates and jackknife values (`learn::bootstrap::bca_interval`), and what
//! went wrong on the way (failed fits, an interval that could not be formed).

use crate::grid::ModelKey;
use crate::model_data::LeftOut;
use crate::runner::{EvaluationOptions, JackknifeChoice, PlannedModel};
use crate::work::{PointDetails, ResultRecord, WorkKind};
use learn::bootstrap::{bca_interval, Interval, JackknifeScale};
use std::collections::{HashMap, HashSet};

/// One model's line of the tables, and what the report says about it.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSummary {
    pub key: ModelKey,
    pub train_rows: usize,
    pub test_rows: usize,
    pub left_out: LeftOut,
    /// Pearson r of the point fit on the test set.
    pub r: Option<f64>,
    pub interval: Option<Interval>,
    pub point: Option<PointDetails>,
    /// Replicates and jackknife values that entered the interval.
    pub bootstrap_used: usize,
    pub jackknife_used: usize,
    /// Failed fits (point or reps) and interval problems, in words.
    pub problems: Vec<String>,
}

/// The summaries of `models`, in their order, from whatever records exist (a partial run gives
/// point estimates without intervals).
pub fn summarise(models: &[PlannedModel], records: &[ResultRecord], options: &EvaluationOptions) -> Vec<ModelSummary> {
    // An item reported twice (a farm job that completed on two workers) counts once.
    let mut seen = HashSet::new();
    let mut by_model: HashMap<&str, Vec<&ResultRecord>> = HashMap::new();
    for record in records.iter().filter(|r| seen.insert((r.model.as_str(), r.kind))) {
        by_model.entry(record.model.as_str()).or_default().push(record);
    }
    models
        .iter()
        .map(|model| {
            let name = model.key.name();
            summarise_one(model, by_model.get(name.as_str()).map_or(&[][..], Vec::as_slice), options)
        })
        .collect()
}

fn summarise_one(model: &PlannedModel, records: &[&ResultRecord], options: &EvaluationOptions) -> ModelSummary {
    let mut summary = ModelSummary {
        key: model.key.clone(),
        train_rows: model.data.train_rows.len(),
        test_rows: model.data.test_rows.len(),
        left_out: model.data.left_out,
        r: None,
        interval: None,
        point: None,
        bootstrap_used: 0,
        jackknife_used: 0,
        problems: Vec::new(),
    };
    let mut replicates = Vec::new();
    let mut jackknife = Vec::new();
    let mut failed = [0usize; 2];
    for record in records {
        if let Some(error) = &record.error {
            match record.kind {
                WorkKind::Point => summary.problems.push(format!("point fit failed: {error}")),
                WorkKind::Bootstrap { .. } => failed[0] += 1,
                WorkKind::Jackknife { .. } => failed[1] += 1,
            }
        }
        match (record.kind, record.r) {
            (WorkKind::Point, Some(r)) => {
                summary.r = Some(r);
                summary.point = record.point.clone();
            }
            (WorkKind::Bootstrap { .. }, Some(r)) => replicates.push(r),
            (WorkKind::Jackknife { .. }, Some(r)) => jackknife.push(r),
            (_, None) => {}
        }
    }
    for (count, what) in failed.iter().zip(["bootstrap", "jackknife"]) {
        if *count > 0 {
            summary.problems.push(format!("{count} {what} fit(s) failed and were left out of the interval"));
        }
    }
    summary.bootstrap_used = replicates.len();
    summary.jackknife_used = jackknife.len();
    if options.bootstrap_reps > 0 {
        if let Some(r) = summary.r {
            match interval(r, &replicates, &jackknife, summary.train_rows, options) {
                Ok(found) => summary.interval = Some(found),
                Err(problem) => summary.problems.push(problem),
            }
        }
    }
    summary
}

fn interval(
    estimate: f64,
    replicates: &[f64],
    jackknife: &[f64],
    train_rows: usize,
    options: &EvaluationOptions,
) -> Result<Interval, String> {
    if replicates.is_empty() || jackknife.is_empty() {
        return Err(format!(
            "no interval yet: {} bootstrap and {} jackknife values done",
            replicates.len(),
            jackknife.len()
        ));
    }
    let scale = match options.jackknife {
        JackknifeChoice::Partial { corrected: true, .. } => {
            JackknifeScale::PartialCorrected { sample_size: train_rows }
        }
        _ => JackknifeScale::Raw,
    };
    bca_interval(estimate, replicates, jackknife, options.level, options.quantile_rule, scale)
        .map_err(|e| format!("interval: {e}"))
}
