//! The unit of work: one fit of one model — the point estimate, one bootstrap rep or one
//! jackknife rep — as a serialisable [`WorkItem`], so that a farm worker holding the dataset can
//! run any of them and return a [`ResultRecord`].
//!
//! A point fit trains on the model's whole training set and predicts its test set. Bootstrap rep
//! b refits on training resample b and scores test resample b (the paper's appendix: both sets
//! resampled with replacement); the resamples are `learn::bootstrap::resample_indices` of the
//! model's own streams ([`crate::seeds`]). Jackknife rep i leaves one training row out and scores
//! the whole test set. Every fit's active set has its own keyed seed.

use crate::dataset::Dataset;
use crate::grid::ModelKey;
use crate::model_data::ModelData;
use crate::seeds::{mix, model_seed, SeedPurpose};
use learn::{FitOptions, Hyperparameters, ModelFile};
use serde::{Deserialize, Serialize};

/// Which fit of a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WorkKind {
    Point,
    Bootstrap {
        rep: u64,
    },
    /// `left_out` indexes the model's training rows (dataset order among the rows it uses).
    Jackknife {
        rep: u64,
        left_out: usize,
    },
}

/// One job: enough, with the dataset, to reproduce the fit anywhere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkItem {
    /// [`ModelKey::name`], e.g. `PTT_LCA/ff+p/aPWV`.
    pub model: String,
    #[serde(flatten)]
    pub kind: WorkKind,
    pub study_seed: u64,
    /// Where the optimiser starts (the point estimate's θ̂ for reps, when enabled).
    pub warm_start: Option<Hyperparameters>,
    /// Keep `warm_start` as the fit's hyperparameters instead of estimating them: only β is
    /// fitted again ([`crate::runner::ReplicateFits::FixedHyperparameters`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fixed_hyperparameters: bool,
}

/// What a point fit adds to its record: enough to draw its figure and warm-start its reps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointDetails {
    pub hyperparameters: Hyperparameters,
    pub beta: Vec<f64>,
    /// Predictive means on the model's test rows, in dataset order.
    pub test_predictions: Vec<f64>,
}

/// The result of one work item, one line of the results log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultRecord {
    pub model: String,
    #[serde(flatten)]
    pub kind: WorkKind,
    /// Pearson r on the (resampled) test set; `None` when the fit failed.
    pub r: Option<f64>,
    pub error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub point: Option<PointDetails>,
    /// The inputs (columns of the model's input list) whose fitted length scale ended below
    /// [`VANISHING_LENGTH_SCALE`] of that input's SD over the fit's rows: a degenerate fit, as
    /// the refits of a bootstrap resample can be when its duplicated rows let the likelihood
    /// collapse onto them. Empty (and absent from the log) for a sound fit and for fixed-θ reps.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub vanishing_length_scales: Vec<usize>,
}

/// A fitted length scale below this fraction of its input's SD counts as vanished: the kernel
/// then correlates no two distinct rows, and the GP fits only the rows it has seen twice.
pub const VANISHING_LENGTH_SCALE: f64 = 1e-3;

/// The inputs whose length scale in `hyperparameters` is below [`VANISHING_LENGTH_SCALE`] of
/// the sample SD of that column of `x` (the SD the fit starts the length scale from; columns
/// without spread are never flagged).
pub fn vanishing_length_scales(hyperparameters: &Hyperparameters, x: &learn::Inputs) -> Vec<usize> {
    (0..x.columns().min(hyperparameters.length_scales.len()))
        .filter(|&j| {
            let sd = learn::sample_standard_deviation(&x.column(j));
            sd > 0.0 && hyperparameters.length_scales[j] < VANISHING_LENGTH_SCALE * sd
        })
        .collect()
}

/// A finished item as the runner hands it to its caller: the record, and the model file of a
/// point fit (too big for the log; the caller writes it under `models/`).
#[derive(Clone, Debug)]
pub struct CompletedWork {
    pub record: ResultRecord,
    pub model_file: Option<ModelFile>,
}

/// The training and test index streams of bootstrap rep `rep` (indices into the model's rows).
pub fn bootstrap_indices(
    study_seed: u64,
    model: &str,
    rep: u64,
    n_train: usize,
    n_test: usize,
) -> (Vec<usize>, Vec<usize>) {
    let train =
        learn::bootstrap::resample_indices(n_train, model_seed(study_seed, model, SeedPurpose::TrainingResample), rep);
    let test =
        learn::bootstrap::resample_indices(n_test, model_seed(study_seed, model, SeedPurpose::TestResample), rep);
    (train, test)
}

/// The active-set seed of a fit. A jackknife refit reuses the point fit's seed so that, as far as
/// the draw allows, the one left-out row and not a fresh active set makes the difference.
pub fn active_set_seed(study_seed: u64, model: &str, kind: WorkKind) -> u64 {
    match kind {
        WorkKind::Point | WorkKind::Jackknife { .. } => model_seed(study_seed, model, SeedPurpose::PointActiveSet),
        WorkKind::Bootstrap { rep } => mix(model_seed(study_seed, model, SeedPurpose::ReplicateActiveSet) ^ mix(rep)),
    }
}

/// Runs one item against the dataset. A failed fit or a degenerate r is a record with `error`.
pub fn execute(dataset: &Dataset, item: &WorkItem, base: &FitOptions) -> CompletedWork {
    match try_execute(dataset, item, base) {
        Ok(done) => done,
        Err(error) => CompletedWork {
            record: ResultRecord {
                model: item.model.clone(),
                kind: item.kind,
                r: None,
                error: Some(error),
                point: None,
                vanishing_length_scales: Vec::new(),
            },
            model_file: None,
        },
    }
}

fn try_execute(dataset: &Dataset, item: &WorkItem, base: &FitOptions) -> Result<CompletedWork, String> {
    let key = ModelKey::parse(&item.model).ok_or_else(|| format!("`{}` is not a model of the grid", item.model))?;
    let data = ModelData::select(dataset, &key).map_err(|e| e.to_string())?;
    let (x_train, y_train) = data.matrices(dataset, &data.train_rows).map_err(|e| format!("training set: {e}"))?;
    let (x_test, y_test) = data.matrices(dataset, &data.test_rows).map_err(|e| format!("test set: {e}"))?;
    if item.fixed_hyperparameters && item.warm_start.is_none() {
        return Err("the rep keeps its point fit's hyperparameters, but the item carries none".into());
    }
    let options = FitOptions {
        seed: active_set_seed(item.study_seed, &item.model, item.kind),
        warm_start: item.warm_start.clone(),
        // No optimiser step: the likelihood is evaluated at the kept θ̂, and β̂ is its GLS estimate.
        max_iterations: if item.fixed_hyperparameters { 0 } else { base.max_iterations },
        ..base.clone()
    };
    let (fit_rows, score_rows): (Vec<usize>, Vec<usize>) = match item.kind {
        WorkKind::Point => ((0..x_train.rows()).collect(), (0..x_test.rows()).collect()),
        WorkKind::Bootstrap { rep } => {
            bootstrap_indices(item.study_seed, &item.model, rep, x_train.rows(), x_test.rows())
        }
        WorkKind::Jackknife { left_out, .. } => {
            if left_out >= x_train.rows() {
                return Err(format!("jackknife row {left_out} is outside the {} training rows", x_train.rows()));
            }
            ((0..x_train.rows()).filter(|&i| i != left_out).collect(), (0..x_test.rows()).collect())
        }
    };
    let x_fit = x_train.select_rows(&fit_rows);
    let y_fit: Vec<f64> = fit_rows.iter().map(|&i| y_train[i]).collect();
    let model = learn::fit(&x_fit, &y_fit, &options).map_err(|e| format!("fit: {e}"))?;
    let predictions = model.predict_mean(&x_test).map_err(|e| format!("prediction: {e}"))?;
    if let Some(row) = predictions.iter().position(|p| !p.is_finite()) {
        return Err(format!("prediction: the fitted model gave a non-finite mean at test row {row}"));
    }
    let predicted: Vec<f64> = score_rows.iter().map(|&i| predictions[i]).collect();
    let truth: Vec<f64> = score_rows.iter().map(|&i| y_test[i]).collect();
    let r = learn::pearson(&predicted, &truth).map_err(|e| format!("Pearson r: {e}"))?;
    let (point, model_file) = if item.kind == WorkKind::Point {
        let file = model
            .to_model_file()
            .with_names(data.input_columns.clone(), data.target_column.clone())
            .map_err(|e| format!("model file: {e}"))?;
        let details = PointDetails {
            hyperparameters: model.hyperparameters().clone(),
            beta: model.beta().to_vec(),
            test_predictions: predictions,
        };
        (Some(details), Some(file))
    } else {
        (None, None)
    };
    // A fixed-θ rep keeps the point fit's θ̂, already judged by the point fit's own record.
    let vanishing_length_scales =
        if item.fixed_hyperparameters { Vec::new() } else { vanishing_length_scales(model.hyperparameters(), &x_fit) };
    let record = ResultRecord {
        model: item.model.clone(),
        kind: item.kind,
        r: Some(r),
        error: None,
        point,
        vanishing_length_scales,
    };
    Ok(CompletedWork { record, model_file })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_work_item_is_plain_json_for_a_farm_job() {
        let item = WorkItem {
            model: "PTT_LCA/ff+p/aPWV".into(),
            kind: WorkKind::Jackknife { rep: 3, left_out: 17 },
            study_seed: 9,
            warm_start: Some(Hyperparameters { length_scales: vec![12.5, 30.0], signal_sd: 1.5, noise_sd: 0.25 }),
            fixed_hyperparameters: false,
        };
        let json = serde_json::to_string(&item).unwrap();
        assert_eq!(
            json,
            r#"{"model":"PTT_LCA/ff+p/aPWV","kind":"jackknife","rep":3,"left_out":17,"study_seed":9,"warm_start":{"length_scales":[12.5,30.0],"signal_sd":1.5,"noise_sd":0.25}}"#
        );
        assert_eq!(serde_json::from_str::<WorkItem>(&json).unwrap(), item);
        let (train, test) = bootstrap_indices(9, &item.model, 4, 50, 20);
        assert_eq!((train.len(), test.len()), (50, 20));
        assert_eq!((train.clone(), test.clone()), bootstrap_indices(9, &item.model, 4, 50, 20), "keyed, not stateful");
        assert_ne!(train, bootstrap_indices(9, &item.model, 5, 50, 20).0);
    }

    #[test]
    fn a_length_scale_far_below_its_inputs_spread_is_flagged_and_a_sound_one_is_not() {
        // Column 0 has sample SD 0.53 (values 0 and 1), column 1 SD 52.7, column 2 no spread.
        let rows: Vec<Vec<f64>> = (0..10).map(|i| vec![(i % 2) as f64, 100.0 * (i % 2) as f64, 3.0]).collect();
        let x = learn::Inputs::from_rows(&rows).unwrap();
        let theta = |l: [f64; 3]| Hyperparameters { length_scales: l.to_vec(), signal_sd: 1.0, noise_sd: 0.1 };
        assert_eq!(vanishing_length_scales(&theta([0.4, 60.0, 1e-9]), &x), Vec::<usize>::new());
        // 0.0004 < 10⁻³ · 0.53; 0.06 is above 10⁻³ · 52.7; the constant column is never flagged.
        assert_eq!(vanishing_length_scales(&theta([4e-4, 0.06, 1e-9]), &x), vec![0]);
        assert_eq!(vanishing_length_scales(&theta([4e-17, 8e-5, 1e-9]), &x), vec![0, 1]);
        // A record without the field (every log written before it) reads as sound.
        let old = r#"{"model":"PTT_LCA/ff/aPWV","kind":"bootstrap","rep":0,"r":0.77,"error":null}"#;
        let record: ResultRecord = serde_json::from_str(old).unwrap();
        assert!(record.vanishing_length_scales.is_empty());
        assert_eq!(serde_json::to_string(&record).unwrap(), old, "a sound record's line is unchanged");
    }
}
