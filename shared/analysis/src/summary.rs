//! From the records of a run to one summary per model: the point estimate r, its BCa interval
//! from the bootstrap replicates and jackknife values (`learn::bootstrap::bca_interval`), and what
//! went wrong on the way (failed fits, an interval that could not be formed).

use crate::grid::ModelKey;
use crate::model_data::LeftOut;
use crate::runner::{EvaluationOptions, JackknifeChoice, PlannedModel};
use crate::work::{PointDetails, ResultRecord, WorkKind, VANISHING_LENGTH_SCALE};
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
    // Per kind of rep (bootstrap, jackknife): fits that failed, and fits that ended with a
    // vanishing length scale.
    let mut failed = [0usize; 2];
    let mut vanished = [0usize; 2];
    for record in records {
        let slot = match record.kind {
            WorkKind::Point => None,
            WorkKind::Bootstrap { .. } => Some(0),
            WorkKind::Jackknife { .. } => Some(1),
        };
        if !record.vanishing_length_scales.is_empty() {
            match slot {
                Some(k) => vanished[k] += 1,
                None => {
                    let names: Vec<&str> = record
                        .vanishing_length_scales
                        .iter()
                        .map(|&j| model.data.input_columns.get(j).map_or("?", String::as_str))
                        .collect();
                    summary.problems.push(format!(
                        "point fit with a vanishing length scale: {} ended below {} of its SD",
                        names.join(", "),
                        VANISHING_LENGTH_SCALE
                    ))
                }
            }
        }
        if let Some(error) = &record.error {
            match slot {
                None => summary.problems.push(format!("point fit failed: {error}")),
                Some(k) => failed[k] += 1,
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
    for ((count, of), what) in vanished.iter().zip([replicates.len(), jackknife.len()]).zip(["bootstrap", "jackknife"])
    {
        if *count > 0 {
            summary.problems.push(format!(
                "{what} refits with a vanishing length scale: {count} of {of} ended with a length scale below {} of \
                 its input's SD (a resample's duplicated rows let the likelihood collapse onto them; their r are in the \
                 interval, which they pull down: --replicate-fits fixed-hyperparameters avoids it; docs/model.md)",
                VANISHING_LENGTH_SCALE
            ));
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
    bca_interval(estimate, replicates, jackknife, options.level, options.quantile_rule, scale).map_err(|e| {
        match one_sided(estimate, replicates, options) {
            Some(fallback) => format!("interval: {e}; {fallback}"),
            None => format!("interval: {e}"),
        }
    })
}

/// When every replicate lies on one side of the estimate, BCa's bias correction z₀ = Φ⁻¹(0 or 1)
/// is infinite and the interval undefined: scipy.stats.bootstrap returns NaN with a warning, and
/// MATLAB's bootci NaN or an end of the replicates, depending on the acceleration's sign. We
/// report no interval (the tables leave it empty) and say, for the reader, where the replicates
/// lie and their percentile interval, which is not a BCa interval and is not put in the tables.
/// It happens to near-perfect predictors: every refit on a resampled training set scores below
/// the point fit.
fn one_sided(estimate: f64, replicates: &[f64], options: &EvaluationOptions) -> Option<String> {
    let side = if replicates.iter().all(|&t| t < estimate) {
        "below"
    } else if replicates.iter().all(|&t| t > estimate) {
        "above"
    } else {
        return None;
    };
    let mut sorted = replicates.to_vec();
    sorted.sort_by(f64::total_cmp);
    let tail = (1.0 - options.level) / 2.0;
    let low = learn::bootstrap::quantile(&sorted, tail, options.quantile_rule);
    let high = learn::bootstrap::quantile(&sorted, 1.0 - tail, options.quantile_rule);
    Some(format!(
        "BCa is undefined when every replicate lies {side} the estimate (reported as no interval, as \
         scipy does); for information, the replicates' {:.0} % percentile interval is [{low:.4}, {high:.4}]",
        100.0 * options.level
    ))
}
