//! The job result a worker posts to `complete`, and [`JobResult::validate`]: every problem
//! serde cannot see (non-finite numbers, unequal waveform lengths, unknown sites, the doc's
//! bounds), each with its JSON path, so nothing malformed reaches the database.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use ppg_sensors::{PAIR_NAMES, SENSOR_KEYS};
/// The database row's parts are `pulse`'s (its one owner); the wire carries them as they are.
pub use pulse::row::{Acceptance, AcceptanceReason, BrachialProbe, Differences, SiteTimings, Targets, Timing};

/// Bounds on a stored waveform: samples per site and number of sites.
pub const MIN_SAMPLES: usize = 10;
pub const MAX_SAMPLES: usize = 5000;
pub const MAX_SITES: usize = 32;

/// A finished job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobResult {
    Simulate(SimulateResult),
    Fit(super::fit::FitResult),
    Noop(NoopResult),
}

/// The result of a noop job: text of the requested length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoopResult {
    pub provenance: Provenance,
    pub payload: String,
}

/// One subject's database row and the waveforms of its analysed beat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateResult {
    pub provenance: Provenance,
    /// The haemodynamic summary of the last beat (`<name>` → number), as summary.json has it.
    pub summary: BTreeMap<String, f64>,
    /// PTT and PAT per sensor (the keys of `ppg_sensors::SENSOR_KEYS`).
    pub timings: BTreeMap<String, SiteTimings>,
    /// Differences between sensors (the keys of `ppg_sensors::PAIR_NAMES`).
    pub differences: BTreeMap<String, Differences>,
    pub targets: Targets,
    pub acceptance: Acceptance,
    pub path_length_cm: BTreeMap<String, f64>,
    pub hr_bpm: f64,
    /// Required of a posted result; the database keeps them apart (its waveforms table), so a
    /// stored result has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waveforms: Option<Waveforms>,
}

/// Where and how a result was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `0.1.0 (git abc1234)`.
    pub code_version: String,
    pub host: String,
    pub worker_id: String,
    pub wall_time_s: f64,
    /// The preset: `paper-train`, `paper-test`, `fast-train`, `fast-test` (or `noop` and `fit` for
    /// the other kinds).
    pub discretization: String,
    /// The (network) time step the finished run took, s.
    pub time_step_s: f64,
    pub beats: u32,
    pub elements: u64,
    /// Runs of this subject that failed before, each at twice the step of the next (per-subject
    /// time stepping retries at half the step); 0 for results from before it existed.
    #[serde(default)]
    pub stability_retries: u32,
}

/// The analysed beat at the recorded sites, resampled to `sample_interval_s` for storage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waveforms {
    pub sample_interval_s: f64,
    pub samples: usize,
    pub sites: Vec<SiteWaveform>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteWaveform {
    /// A name from `simulate::SITES`.
    pub name: String,
    pub pressure_pa: Vec<f64>,
    pub flow_m3_s: Vec<f64>,
    pub area_m2: Vec<f64>,
}

/// One thing wrong with a result: where (a JSON path) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ValidationProblem {
    pub path: String,
    pub problem: String,
}

impl std::fmt::Display for ValidationProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.problem)
    }
}

/// Collects problems as a validation walks the result.
#[derive(Default)]
pub(super) struct ValidationProblems(pub(super) Vec<ValidationProblem>);

impl ValidationProblems {
    pub(super) fn push(&mut self, path: impl Into<String>, problem: impl Into<String>) {
        self.0.push(ValidationProblem { path: path.into(), problem: problem.into() });
    }

    pub(super) fn finite(&mut self, path: impl FnOnce() -> String, value: f64) {
        if !value.is_finite() {
            self.push(path(), format!("{value} is not a finite number"));
        }
    }

    pub(super) fn positive(&mut self, path: impl FnOnce() -> String, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.push(path(), format!("{value} is not a positive finite number"));
        }
    }

    fn timing(&mut self, path: String, timing: &Timing) {
        match timing {
            Timing::Value(v) => self.finite(|| path, *v),
            Timing::Missing { missing } if missing.is_empty() => self.push(path, "an empty missing-reason code"),
            Timing::Missing { .. } => {}
        }
    }

    fn keys<V>(&mut self, path: &str, map: &BTreeMap<String, V>, allowed: &[&str]) {
        for key in map.keys().filter(|k| !allowed.contains(&k.as_str())) {
            self.push(format!("{path}.{key}"), format!("unknown key; expected one of {}", allowed.join(", ")));
        }
    }
}

impl JobResult {
    pub fn provenance(&self) -> &Provenance {
        match self {
            JobResult::Simulate(result) => &result.provenance,
            JobResult::Fit(result) => &result.provenance,
            JobResult::Noop(result) => &result.provenance,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            JobResult::Simulate(_) => "simulate",
            JobResult::Fit(_) => "fit",
            JobResult::Noop(_) => "noop",
        }
    }

    /// Every problem of the result, each with its JSON path under `result`; empty when valid.
    pub fn validate(&self) -> Vec<ValidationProblem> {
        let mut problems = ValidationProblems::default();
        match self {
            JobResult::Noop(result) => validate_provenance(&mut problems, &result.provenance),
            JobResult::Simulate(result) => validate_simulate(&mut problems, result),
            JobResult::Fit(result) => super::fit::validate_fit(&mut problems, result),
        }
        problems.0
    }
}

pub(super) fn validate_provenance(problems: &mut ValidationProblems, provenance: &Provenance) {
    problems.finite(|| "result.provenance.wall_time_s".into(), provenance.wall_time_s);
    problems.finite(|| "result.provenance.time_step_s".into(), provenance.time_step_s);
    if provenance.wall_time_s < 0.0 {
        problems.push("result.provenance.wall_time_s", "a negative wall time");
    }
    for (field, value) in
        [("worker_id", &provenance.worker_id), ("host", &provenance.host), ("code_version", &provenance.code_version)]
    {
        if let Some(problem) = super::text::identifier_problem(value, super::MAX_IDENTIFIER_CHARS) {
            problems.push(format!("result.provenance.{field}"), problem);
        }
    }
}

fn validate_simulate(problems: &mut ValidationProblems, result: &SimulateResult) {
    validate_provenance(problems, &result.provenance);
    for (name, value) in &result.summary {
        problems.finite(|| format!("result.summary.{name}"), *value);
    }
    problems.keys("result.timings", &result.timings, &SENSOR_KEYS);
    for (site, timings) in &result.timings {
        for (field, timing) in timings.fields() {
            problems.timing(format!("result.timings.{site}.{field}"), timing);
        }
    }
    problems.keys("result.differences", &result.differences, &PAIR_NAMES);
    for (pair, differences) in &result.differences {
        for (field, timing) in differences.fields() {
            problems.timing(format!("result.differences.{pair}.{field}"), timing);
        }
    }
    let targets = &result.targets;
    for (name, value) in [
        ("apwv_m_s", targets.apwv_m_s),
        ("dbp_mmhg", targets.dbp_mmhg),
        ("sbp_mmhg", targets.sbp_mmhg),
        ("sv_ml", targets.sv_ml),
    ] {
        problems.finite(|| format!("result.targets.{name}"), value);
    }
    if let Some(coefficient) = result.acceptance.reflection_coefficient {
        problems.finite(|| "result.acceptance.reflection_coefficient".into(), coefficient);
    }
    for (i, probe) in result.acceptance.brachial_probes.iter().enumerate() {
        for (name, value) in [
            ("position", probe.position),
            ("left_sbp_mmhg", probe.left_sbp_mmhg),
            ("left_dbp_mmhg", probe.left_dbp_mmhg),
            ("right_sbp_mmhg", probe.right_sbp_mmhg),
            ("right_dbp_mmhg", probe.right_dbp_mmhg),
        ] {
            problems.finite(|| format!("result.acceptance.brachial_probes.{i}.{name}"), value);
        }
    }
    problems.keys("result.path_length_cm", &result.path_length_cm, &SENSOR_KEYS);
    for (site, length) in &result.path_length_cm {
        problems.finite(|| format!("result.path_length_cm.{site}"), *length);
    }
    problems.finite(|| "result.hr_bpm".into(), result.hr_bpm);
    match &result.waveforms {
        Some(waveforms) => validate_waveforms(problems, waveforms),
        None => problems.push("result.waveforms", "missing: a simulate result carries its waveforms"),
    }
}

fn validate_waveforms(problems: &mut ValidationProblems, waveforms: &Waveforms) {
    let interval = waveforms.sample_interval_s;
    if !(interval.is_finite() && interval > 0.0) {
        problems.push("result.waveforms.sample_interval_s", format!("{interval} is not a positive finite interval"));
    }
    let samples = waveforms.samples;
    if !(MIN_SAMPLES..=MAX_SAMPLES).contains(&samples) {
        problems
            .push("result.waveforms.samples", format!("{samples} samples; expected {MIN_SAMPLES} to {MAX_SAMPLES}"));
    }
    if waveforms.sites.is_empty() || waveforms.sites.len() > MAX_SITES {
        problems.push("result.waveforms.sites", format!("{} sites; expected 1 to {MAX_SITES}", waveforms.sites.len()));
    }
    let known: Vec<&str> = simulate::SITES.iter().map(|site| site.name).collect();
    for (i, site) in waveforms.sites.iter().enumerate() {
        let path = format!("result.waveforms.sites[{i}]");
        if !known.contains(&site.name.as_str()) {
            problems
                .push(format!("{path}.name"), format!("unknown site {:?}; expected one of simulate::SITES", site.name));
        }
        if waveforms.sites[..i].iter().any(|earlier| earlier.name == site.name) {
            problems.push(format!("{path}.name"), format!("site {:?} appears twice", site.name));
        }
        for (quantity, values) in
            [("pressure_pa", &site.pressure_pa), ("flow_m3_s", &site.flow_m3_s), ("area_m2", &site.area_m2)]
        {
            if values.len() != samples {
                problems
                    .push(format!("{path}.{quantity}"), format!("{} values; `samples` says {samples}", values.len()));
            }
            if let Some(j) = values.iter().position(|v| !v.is_finite()) {
                problems.push(format!("{path}.{quantity}[{j}]"), format!("{} is not a finite number", values[j]));
            }
        }
    }
}
