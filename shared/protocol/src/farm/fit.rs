//! The final stage's fits as farm jobs (`coordinator analyze --farm`): a [`FitSpec`] names the
//! dataset by its fingerprint and carries a batch of `analysis` work items (point fits, bootstrap
//! reps, jackknife reps); the worker fetches the dataset once (`GET /api/v1/datasets/{fingerprint}`,
//! the canonical CSV of `analysis::Dataset::to_csv`), runs each item with
//! `analysis::work::execute`, and posts a [`FitResult`]: one [`FitOutput`] per item, in order.
//!
//! A failed fit is not a failed job: it is a record with an `error` (as in-process), so the
//! interval of that model lists it under Problems. A failed job is a worker that could not run
//! the batch at all (the dataset unavailable or not matching its fingerprint).

use analysis::work::{ResultRecord, WorkItem, WorkKind};
use learn::{FitOptions, ModelFile};
use serde::{Deserialize, Serialize};

use super::result::{Provenance, ValidationProblems};

/// The `discretization` a fit result's provenance carries (its `time_step_s` and `beats` are 0,
/// its `elements` the number of fits).
pub const FIT_DISCRETIZATION: &str = "fit";

/// A batch of fits against one dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    pub study: String,
    /// `analysis::Dataset::fingerprint` of the dataset the items refer to.
    pub dataset: String,
    pub settings: FitSettings,
    pub items: Vec<WorkItem>,
}

/// The fit options that are the same for every item (seeds and warm starts are per item).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSettings {
    pub active_set_size: usize,
    pub exact_prediction_limit: usize,
    pub max_iterations: usize,
}

impl FitSettings {
    pub fn from_options(options: &FitOptions) -> FitSettings {
        FitSettings {
            active_set_size: options.active_set_size,
            exact_prediction_limit: options.exact_prediction_limit,
            max_iterations: options.max_iterations,
        }
    }

    /// The options a worker fits with: sequential inside the fit (one fit per compute slot).
    pub fn to_options(self) -> FitOptions {
        FitOptions {
            active_set_size: self.active_set_size,
            exact_prediction_limit: self.exact_prediction_limit,
            max_iterations: self.max_iterations,
            ..FitOptions::default()
        }
    }
}

/// What a fit job sends back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitResult {
    pub provenance: Provenance,
    /// One per item of the spec, in the spec's order.
    pub fits: Vec<FitOutput>,
}

/// One item's record, and the model file of a successful point fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitOutput {
    pub record: ResultRecord,
    pub model_file: Option<ModelFile>,
}

pub(super) fn validate_fit(problems: &mut ValidationProblems, result: &FitResult) {
    super::result::validate_provenance(problems, &result.provenance);
    if result.fits.is_empty() {
        problems.push("result.fits", "no fits");
    }
    for (i, fit) in result.fits.iter().enumerate() {
        let path = format!("result.fits[{i}]");
        let record = &fit.record;
        match (record.r, &record.error) {
            (Some(r), None) if !(r.is_finite() && (-1.0..=1.0).contains(&r)) => {
                problems.push(format!("{path}.record.r"), format!("{r} is not a correlation"))
            }
            (Some(_), Some(_)) => problems.push(format!("{path}.record"), "both an r and an error"),
            (None, None) => problems.push(format!("{path}.record"), "neither an r nor an error"),
            (None, Some(error)) if error.is_empty() => problems.push(format!("{path}.record.error"), "empty"),
            _ => {}
        }
        let succeeded_point = record.kind == WorkKind::Point && record.r.is_some();
        match (&record.point, succeeded_point) {
            (None, true) => problems.push(format!("{path}.record.point"), "a successful point fit without its details"),
            (Some(_), false) => {
                problems.push(format!("{path}.record.point"), "details on a fit that is not a successful point fit")
            }
            (Some(point), true) => {
                let h = &point.hyperparameters;
                // A length scale may reach 0: the optimum's limit when duplicated inputs make a
                // white-noise kernel the likeliest (learn's kernel takes the limit there).
                for (j, v) in h.length_scales.iter().enumerate() {
                    if !(v.is_finite() && *v >= 0.0) {
                        let path = format!("{path}.record.point.hyperparameters.length_scales[{j}]");
                        problems.push(path, format!("{v} is not a finite length scale ≥ 0"));
                    }
                }
                problems.positive(|| format!("{path}.record.point.hyperparameters.signal_sd"), h.signal_sd);
                problems.positive(|| format!("{path}.record.point.hyperparameters.noise_sd"), h.noise_sd);
                for (j, v) in point.beta.iter().enumerate() {
                    problems.finite(|| format!("{path}.record.point.beta[{j}]"), *v);
                }
                if let Some(j) = point.test_predictions.iter().position(|v| !v.is_finite()) {
                    problems.push(format!("{path}.record.point.test_predictions[{j}]"), "not a finite number");
                }
            }
            (None, false) => {}
        }
        match (&fit.model_file, succeeded_point) {
            (None, true) => {
                problems.push(format!("{path}.model_file"), "a successful point fit without its model file")
            }
            (Some(_), false) => {
                problems.push(format!("{path}.model_file"), "a model file on a fit that is not a successful point fit")
            }
            (Some(file), true) => validate_model_file(problems, &format!("{path}.model_file"), file),
            (None, false) => {}
        }
    }
}

/// Shape and finiteness; the file's own consistency check (α recomputed) runs where it is read.
fn validate_model_file(problems: &mut ValidationProblems, path: &str, file: &ModelFile) {
    let d = file.input_names.len();
    if file.training_inputs.len() != file.training_targets.len() || file.training_inputs.len() != file.alpha.len() {
        problems.push(
            path,
            format!(
                "{} training rows, {} targets and {} α values",
                file.training_inputs.len(),
                file.training_targets.len(),
                file.alpha.len()
            ),
        );
    }
    if let Some(j) = file.training_inputs.iter().position(|row| row.len() != d) {
        problems.push(format!("{path}.training_inputs[{j}]"), format!("not {d} values"));
    }
    let numbers =
        file.training_inputs.iter().flatten().chain(&file.training_targets).chain(&file.alpha).chain(&file.beta);
    if numbers.into_iter().any(|v| !v.is_finite()) {
        problems.push(path, "a non-finite number");
    }
}

impl FitResult {
    /// Every problem of the result on its own (what [`super::JobResult::validate`] lists for a fit
    /// result), each with its JSON path.
    pub fn problems(&self) -> Vec<super::ValidationProblem> {
        let mut problems = ValidationProblems::default();
        validate_fit(&mut problems, self);
        problems.0
    }

    /// Whether the result answers `spec`: one output per item, each for that item's model and fit.
    /// Every mismatch, by JSON path.
    pub fn problems_against(&self, spec: &FitSpec) -> Vec<super::ValidationProblem> {
        let mut problems = ValidationProblems::default();
        if self.fits.len() != spec.items.len() {
            problems.push("result.fits", format!("{} fits for the job's {} items", self.fits.len(), spec.items.len()));
        }
        for (i, (fit, item)) in self.fits.iter().zip(&spec.items).enumerate() {
            if fit.record.model != item.model || fit.record.kind != item.kind {
                problems.push(
                    format!("result.fits[{i}].record"),
                    format!(
                        "is for {} {:?}; the job's item {i} is {} {:?}",
                        fit.record.model, fit.record.kind, item.model, item.kind
                    ),
                );
            }
        }
        problems.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::farm::JobResult;
    use analysis::work::PointDetails;
    use learn::Hyperparameters;

    fn provenance() -> Provenance {
        Provenance {
            code_version: "test".into(),
            host: "h".into(),
            worker_id: "w".into(),
            wall_time_s: 1.0,
            discretization: FIT_DISCRETIZATION.into(),
            time_step_s: 0.0,
            beats: 0,
            elements: 1,
            stability_retries: 0,
        }
    }

    fn rep(model: &str, rep: u64, r: Option<f64>, error: Option<&str>) -> FitOutput {
        FitOutput {
            record: ResultRecord {
                model: model.into(),
                kind: WorkKind::Bootstrap { rep },
                r,
                error: error.map(str::to_string),
                point: None,
                vanishing_length_scales: Vec::new(),
            },
            model_file: None,
        }
    }

    #[test]
    fn a_fit_result_lists_every_problem_by_path() {
        let mut point = rep("PTT_LCA/ff/aPWV", 0, Some(0.9), None);
        point.record.kind = WorkKind::Point;
        point.record.point = Some(PointDetails {
            hyperparameters: Hyperparameters { length_scales: vec![-1.0], signal_sd: 1.0, noise_sd: 0.1 },
            beta: vec![1.0, f64::INFINITY],
            test_predictions: vec![1.0, f64::NAN],
        });
        let result = JobResult::Fit(FitResult {
            provenance: provenance(),
            fits: vec![
                rep("PTT_LCA/ff/aPWV", 1, Some(1.5), None),
                rep("PTT_LCA/ff/aPWV", 2, None, None),
                rep("PTT_LCA/ff/aPWV", 3, Some(0.5), Some("both")),
                point,
                rep("PTT_LCA/ff/aPWV", 4, None, Some("fit: the Cholesky factor failed")),
            ],
        });
        let problems: Vec<String> = result.validate().iter().map(|p| p.to_string()).collect();
        for expected in [
            "result.fits[0].record.r: 1.5 is not a correlation",
            "result.fits[1].record: neither an r nor an error",
            "result.fits[2].record: both an r and an error",
            "result.fits[3].record.point.hyperparameters.length_scales[0]",
            "result.fits[3].record.point.beta[1]",
            "result.fits[3].record.point.test_predictions[1]",
            "result.fits[3].model_file: a successful point fit without its model file",
        ] {
            assert!(problems.iter().any(|p| p.starts_with(expected)), "missing {expected:?} in {problems:#?}");
        }
        assert_eq!(problems.len(), 7, "the failed rep with an error is valid: {problems:#?}");
    }

    #[test]
    fn a_fit_result_must_answer_its_job_item_by_item() {
        let item = |rep| WorkItem {
            model: "PTT_LCA/ff/SBP".into(),
            kind: WorkKind::Bootstrap { rep },
            study_seed: 0,
            warm_start: None,
            fixed_hyperparameters: false,
        };
        let spec = FitSpec {
            study: "s".into(),
            dataset: "0123456789abcdef".into(),
            settings: FitSettings::from_options(&FitOptions::default()),
            items: vec![item(0), item(1)],
        };
        let good = FitResult {
            provenance: provenance(),
            fits: vec![rep("PTT_LCA/ff/SBP", 0, Some(0.5), None), rep("PTT_LCA/ff/SBP", 1, Some(0.6), None)],
        };
        assert!(good.problems_against(&spec).is_empty());
        let swapped = FitResult { fits: vec![good.fits[1].clone(), good.fits[0].clone()], ..good.clone() };
        assert_eq!(swapped.problems_against(&spec).len(), 2);
        let short = FitResult { fits: vec![good.fits[0].clone()], ..good };
        assert_eq!(short.problems_against(&spec)[0].path, "result.fits");
        let json = serde_json::to_string(&crate::farm::JobSpec::Fit(spec.clone())).unwrap();
        assert!(json.starts_with(r#"{"kind":"fit","study":"s","dataset":"0123456789abcdef""#), "{json}");
        assert_eq!(serde_json::from_str::<crate::farm::JobSpec>(&json).unwrap(), crate::farm::JobSpec::Fit(spec));
        assert_eq!(
            FitSettings::from_options(&FitSettings::from_options(&FitOptions::default()).to_options()).max_iterations,
            400
        );
    }
}
