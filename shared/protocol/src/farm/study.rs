//! The study file (TOML): seed, numbers of subjects per split, their discretizations, beats per
//! run and overrides of the sampling distributions. [`StudyFile::from_toml`] reads one and lists
//! every problem at once; [`StudyFile::differing_fields`] names what differs from a stored study,
//! so a conflicting file is refused with the fields that conflict.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The solver settings of a split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Discretization {
    PaperTrain,
    PaperTest,
}

impl Discretization {
    pub fn as_str(self) -> &'static str {
        match self {
            Discretization::PaperTrain => "paper-train",
            Discretization::PaperTest => "paper-test",
        }
    }
}

/// An override of one `population::PopulationSpec` field: a relative normal 𝒩(mean, percent %),
/// a uniform 𝒰(low, high), or a plain number (`minimum_heart_rate_per_min`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PopulationOverride {
    RelativeNormal { mean: f64, percent: f64 },
    Uniform { low: f64, high: f64 },
    Number(f64),
}

impl PopulationOverride {
    fn numbers(&self) -> Vec<f64> {
        match *self {
            PopulationOverride::RelativeNormal { mean, percent } => vec![mean, percent],
            PopulationOverride::Uniform { low, high } => vec![low, high],
            PopulationOverride::Number(value) => vec![value],
        }
    }
}

fn default_max_attempts() -> u32 {
    3
}

/// A study: what `coordinator serve --study FILE` samples into the database.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    pub name: String,
    pub seed: u64,
    pub train_subjects: u64,
    pub test_subjects: u64,
    /// Beats per subject (≥ 2; the last is analysed).
    pub beats: u32,
    pub train_discretization: Discretization,
    pub test_discretization: Discretization,
    #[serde(default = "default_max_attempts")]
    pub max_attempts: u32,
    /// An override of both discretizations' Δt (smoke runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_s: Option<f64>,
    /// Field name of `population::PopulationSpec` → its override.
    #[serde(default)]
    pub population: BTreeMap<String, PopulationOverride>,
}

/// Why a study file was not read.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyFileError {
    /// Not TOML of the study's shape (the TOML reader's message names line and key).
    Parse(String),
    /// Well-formed but wrong: every problem, each naming its field.
    Invalid(Vec<String>),
}

impl std::fmt::Display for StudyFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StudyFileError::Parse(message) => write!(f, "the study file is not valid: {message}"),
            StudyFileError::Invalid(problems) => write!(f, "the study file is invalid: {}", problems.join("; ")),
        }
    }
}

impl std::error::Error for StudyFileError {}

impl StudyFile {
    /// Reads and validates a study file.
    pub fn from_toml(text: &str) -> Result<StudyFile, StudyFileError> {
        let study: StudyFile = toml::from_str(text).map_err(|e| StudyFileError::Parse(e.to_string()))?;
        let problems = study.problems();
        if problems.is_empty() {
            Ok(study)
        } else {
            Err(StudyFileError::Invalid(problems))
        }
    }

    /// The study as TOML (what `from_toml` reads back to an equal study).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a study file serialises to TOML")
    }

    pub fn total_subjects(&self) -> u64 {
        self.train_subjects + self.test_subjects
    }

    /// Every problem with the study, each naming its field; empty when valid.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let name_ok = (1..=64).contains(&self.name.len())
            && self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !name_ok {
            problems.push(format!("name: {:?} must be 1 to 64 characters of A-Z, a-z, 0-9, _ and -", self.name));
        }
        if self.total_subjects() == 0 {
            problems.push("train_subjects + test_subjects: the study has no subjects".to_string());
        }
        if self.train_subjects.checked_add(self.test_subjects).is_none_or(|n| n > 10_000_000) {
            problems.push("train_subjects + test_subjects: more than 10 000 000 subjects".to_string());
        }
        if self.beats < 2 {
            problems
                .push(format!("beats: {} — at least 2 (the last beat is analysed after a settling beat)", self.beats));
        }
        if !(1..=100).contains(&self.max_attempts) {
            problems.push(format!("max_attempts: {} — expected 1 to 100", self.max_attempts));
        }
        if let Some(dt) = self.time_step_s {
            if !(dt.is_finite() && dt > 0.0 && dt <= 1e-2) {
                problems.push(format!("time_step_s: {dt} — expected a positive time step of at most 0.01 s"));
            }
        }
        for (field, value) in &self.population {
            if value.numbers().iter().any(|v| !v.is_finite()) {
                problems.push(format!("population.{field}: non-finite number"));
            }
        }
        problems
    }

    /// The fields in which `other` differs from this study (`population.<field>` for overrides).
    pub fn differing_fields(&self, other: &StudyFile) -> Vec<String> {
        let mut fields = Vec::new();
        let mut differs = |name: &str, same: bool| {
            if !same {
                fields.push(name.to_string());
            }
        };
        differs("name", self.name == other.name);
        differs("seed", self.seed == other.seed);
        differs("train_subjects", self.train_subjects == other.train_subjects);
        differs("test_subjects", self.test_subjects == other.test_subjects);
        differs("beats", self.beats == other.beats);
        differs("train_discretization", self.train_discretization == other.train_discretization);
        differs("test_discretization", self.test_discretization == other.test_discretization);
        differs("max_attempts", self.max_attempts == other.max_attempts);
        differs("time_step_s", self.time_step_s.map(f64::to_bits) == other.time_step_s.map(f64::to_bits));
        let keys: std::collections::BTreeSet<&String> = self.population.keys().chain(other.population.keys()).collect();
        for key in keys {
            differs(&format!("population.{key}"), self.population.get(key) == other.population.get(key));
        }
        fields
    }
}
