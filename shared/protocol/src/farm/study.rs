//! The study file (TOML): seed, numbers of subjects per split, their discretizations, beats per
//! run and overrides of the sampling distributions. [`StudyFile::from_toml`] reads one and lists
//! every problem at once; [`StudyFile::differing_fields`] names what differs from a stored study,
//! so a conflicting file is refused with the fields that conflict.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use simulate::Preset;

/// Serde for a split's discretization, a [`simulate::Preset`], as the preset's name
/// (`paper-train`, …, `lockstep-test`: `simulate::Preset::name`).
pub(crate) mod preset_name {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(preset: &simulate::Preset, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(preset.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<simulate::Preset, D::Error> {
        let name = String::deserialize(deserializer)?;
        simulate::Preset::from_name(&name).ok_or_else(|| {
            let known: Vec<&str> = simulate::Preset::ALL.iter().map(|p| p.name()).collect();
            serde::de::Error::custom(format!("unknown discretization {name:?}, expected one of {}", known.join(", ")))
        })
    }
}

/// A fixed time step against the stability limit of the baseline subject's network (sampled
/// subjects are mostly stiffer, so a step above it fails many of them).
fn baseline_stability(settings: &simulate::RunSettings, baseline: &anatomy::Subject) -> Result<(), String> {
    let tables = anatomy::Tables::shared()?;
    let network = anatomy::adult_circulation(tables, baseline, &settings.mesh)
        .map_err(|e| format!("the baseline subject's network: {e}"))?;
    settings.check_stability(&network).map_err(|e| e.replace("for this subject", "for the baseline subject"))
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

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// The largest subject index a study may reach (SQLite stores it as a signed 64-bit integer, and
/// the datasets write it as text; 10¹² leaves both exact).
pub const MAX_SUBJECT_INDEX: u64 = 1_000_000_000_000;

/// A study: what `coordinator serve --study FILE` samples into the database.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    pub name: String,
    pub seed: u64,
    pub train_subjects: u64,
    pub test_subjects: u64,
    /// The seed's index of the study's first subject (0 unless the study is one chunk of a larger
    /// database): its subjects are `first_index ..`, the first `train_subjects` of them training.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub first_index: u64,
    /// Beats per subject (≥ 2; the last is analysed).
    pub beats: u32,
    #[serde(with = "preset_name")]
    pub train_discretization: Preset,
    #[serde(with = "preset_name")]
    pub test_discretization: Preset,
    #[serde(default = "default_max_attempts")]
    pub max_attempts: u32,
    /// An override of both discretizations' Δt (smoke runs; fixed-step presets only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_s: Option<f64>,
    /// Field name of `population::PopulationSpec` → its override.
    #[serde(default)]
    pub population: BTreeMap<String, PopulationOverride>,
    /// Calibration knobs (`anatomy::KNOBS`, name → value in its unit): the baseline subject the
    /// population perturbs. Empty: `anatomy::Subject::baseline`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub model: BTreeMap<String, f64>,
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

    /// The seed's indices of the study's subjects.
    pub fn subject_indices(&self) -> std::ops::Range<u64> {
        self.first_index..self.first_index + self.total_subjects()
    }

    /// The split of the subject with the seed's index `index` (one of [`Self::subject_indices`]).
    pub fn split_of(&self, index: u64) -> super::Split {
        if index - self.first_index < self.train_subjects {
            super::Split::Train
        } else {
            super::Split::Test
        }
    }

    /// What makes two studies' subjects one population (and so the chunks of one database): the
    /// seed, beats, both discretizations, the time step, the population's overrides and the
    /// model's knobs, as canonical JSON. Name, counts, `first_index` and `max_attempts` are not
    /// part of it.
    pub fn population_identity(&self) -> String {
        let model: BTreeMap<&String, u64> = self.model.iter().map(|(k, v)| (k, v.to_bits())).collect();
        serde_json::json!({
            "seed": self.seed,
            "beats": self.beats,
            "train_discretization": self.train_discretization.name(),
            "test_discretization": self.test_discretization.name(),
            "time_step_s_bits": self.time_step_s.map(f64::to_bits),
            "population": self.population,
            "model_bits": model,
        })
        .to_string()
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
        } else if self.first_index > MAX_SUBJECT_INDEX - self.total_subjects() {
            problems.push(format!(
                "first_index: {} — the study's last subject would pass index {MAX_SUBJECT_INDEX}",
                self.first_index
            ));
        }
        if self.beats < 2 {
            problems
                .push(format!("beats: {} — at least 2 (the last beat is analysed after a settling beat)", self.beats));
        } else if self.beats as usize > anatomy::MAX_BEATS {
            problems.push(format!("beats: {} — at most {} (the paper runs 11)", self.beats, anatomy::MAX_BEATS));
        }
        if !(1..=100).contains(&self.max_attempts) {
            problems.push(format!("max_attempts: {} — expected 1 to 100", self.max_attempts));
        }
        let baseline = match self.baseline() {
            Ok(baseline) => baseline,
            Err(knob_problems) => {
                problems.extend(knob_problems);
                anatomy::Subject::baseline()
            }
        };
        // The time step against each split's preset: each problem once, naming the splits it
        // concerns.
        let mut time_step_problems: Vec<(String, Vec<String>)> = Vec::new();
        for (field, preset) in
            [("train_discretization", self.train_discretization), ("test_discretization", self.test_discretization)]
        {
            let problem = match self.run_settings(preset) {
                Err(problem) => Some(problem),
                Ok(settings) => baseline_stability(&settings, &baseline).err().map(|p| format!("time_step_s: {p}")),
            };
            if let Some(problem) = problem {
                let split = format!("{field} = \"{preset}\"");
                match time_step_problems.iter_mut().find(|(p, _)| *p == problem) {
                    Some((_, splits)) => splits.push(split),
                    None => time_step_problems.push((problem, vec![split])),
                }
            }
        }
        for (problem, splits) in time_step_problems {
            problems.push(format!("{problem} (with {})", splits.join(" and ")));
        }
        for (field, value) in &self.population {
            if value.numbers().iter().any(|v| !v.is_finite()) {
                problems.push(format!("population.{field}: non-finite number"));
            }
        }
        problems
    }

    /// The baseline subject of the study's population: [`anatomy::Subject::baseline`] with the
    /// `[model]` knobs set; every knob's problem otherwise.
    pub fn baseline(&self) -> Result<anatomy::Subject, Vec<String>> {
        if self.model.is_empty() {
            return Ok(anatomy::Subject::baseline());
        }
        let tables = anatomy::Tables::shared().map_err(|e| vec![format!("model: the network tables: {e}")])?;
        anatomy::Subject::baseline_with(tables, &self.model)
    }

    /// The run settings of a split's preset, with the study's time step if it has one: the
    /// problem otherwise (one check for study files, the command line and farm jobs:
    /// [`simulate::RunSettings::with_time_step`]).
    pub fn run_settings(&self, preset: Preset) -> Result<simulate::RunSettings, String> {
        let settings = preset.settings();
        match self.time_step_s {
            Some(dt) => settings.with_time_step(dt).map_err(|e| format!("time_step_s: {e}")),
            None => Ok(settings),
        }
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
        differs("first_index", self.first_index == other.first_index);
        differs("beats", self.beats == other.beats);
        differs("train_discretization", self.train_discretization == other.train_discretization);
        differs("test_discretization", self.test_discretization == other.test_discretization);
        differs("max_attempts", self.max_attempts == other.max_attempts);
        differs("time_step_s", self.time_step_s.map(f64::to_bits) == other.time_step_s.map(f64::to_bits));
        let keys: std::collections::BTreeSet<&String> = self.population.keys().chain(other.population.keys()).collect();
        for key in keys {
            differs(&format!("population.{key}"), self.population.get(key) == other.population.get(key));
        }
        let knobs: std::collections::BTreeSet<&String> = self.model.keys().chain(other.model.keys()).collect();
        for key in knobs {
            let bits = |study: &StudyFile| study.model.get(key).map(|v| v.to_bits());
            differs(&format!("model.{key}"), bits(self) == bits(other));
        }
        fields
    }
}
