//! Creating the study: every subject sampled with `population::Sampler` and stored with its job
//! (the stored parameters are the truth). Idempotent: the same study again is a no-op; a
//! different one is refused, naming the fields that differ.

use population::{FieldMut, PopulationSpec, RelativeNormal, SampledVariables, Sampler, Uniform};
use protocol::farm::{JobSpec, NoopFailure, NoopSpec, PopulationOverride, SimulateSpec, Split, StudyFile};
use serde_json::{json, Value};
use sqlx::{Sqlite, Transaction};

use super::{Clock, Millis, QueueError, Store};

/// The test-only noop study of `coordinator serve --test-jobs N`.
#[derive(Clone, Debug, PartialEq)]
pub struct TestStudy {
    pub jobs: u64,
    pub payload_bytes: u64,
    /// Milliseconds each job's worker spends on it (0: instant).
    pub work_ms: u64,
    pub max_attempts: u32,
    /// Subject indices whose noop job misbehaves, and how.
    pub failures: Vec<(u64, NoopFailure)>,
}

/// What a database holds.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyKind {
    Simulate(StudyFile),
    Noop(TestStudy),
    /// The final stage's fits (`coordinator analyze --farm`): its configuration as stored.
    Fit(Value),
}

/// Whether creation wrote anything.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Created {
    New { jobs: u64 },
    AlreadyThere,
}

fn test_study_json(study: &TestStudy) -> Value {
    let failures: Vec<Value> =
        study.failures.iter().map(|(index, failure)| json!({"subject": index, "fail": failure.as_str()})).collect();
    json!({"name": "test-jobs", "jobs": study.jobs, "payload_bytes": study.payload_bytes,
           "work_ms": study.work_ms, "max_attempts": study.max_attempts, "failures": failures})
}

fn hash(text: &str) -> String {
    crate::sha256_hex(text.as_bytes())
}

/// The population id of a study (the dataset's `population_id` column): the first 16 hex digits
/// of the SHA-256 of [`StudyFile::population_identity`]. Chunks of one database share it.
pub fn population_id(study: &StudyFile) -> String {
    hash(&study.population_identity())[..16].to_string()
}

/// The sampler of a study: its population spec around its baseline (the `[model]` knobs).
pub fn study_sampler(study: &StudyFile) -> Result<Sampler, QueueError> {
    let spec = population_spec(study)?;
    let baseline = study
        .baseline()
        .map_err(|problems| QueueError::Study(format!("the study's model is invalid: {}", problems.join("; "))))?;
    let tables = anatomy::Tables::shared().map_err(|e| QueueError::Study(format!("the network tables: {e}")))?;
    Sampler::with_baseline(spec, tables, baseline).map_err(|e| QueueError::Study(format!("the population: {e}")))
}

/// A study file read, parsed and checked for everything the farm will sample from it: its
/// `[population]` overrides and its `[model]` knobs (`study_sampler` builds them). The one door of
/// every command that takes a study file, so that a bad one is refused, naming the file and the
/// field, before any process starts or any database is created.
pub fn read_study_file(path: &std::path::Path) -> Result<StudyFile, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let study = StudyFile::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    check_study(&study).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(study)
}

/// Whether a study can be sampled: its population spec and its baseline with the knobs.
pub fn check_study(study: &StudyFile) -> Result<(), String> {
    study_sampler(study).map(|_| ()).map_err(|e| e.to_string())
}

/// The population spec with the study's overrides and beat count applied.
pub fn population_spec(study: &StudyFile) -> Result<PopulationSpec, QueueError> {
    let mut spec = PopulationSpec { beats: study.beats as usize, ..PopulationSpec::default() };
    let mut problems = Vec::new();
    for (field, value) in &study.population {
        if let Err(problem) = apply_override(&mut spec, field, *value) {
            problems.push(format!("population.{field}: {problem}"));
        }
    }
    problems.extend(spec.problems().into_iter().map(|p| format!("population: {p}")));
    if problems.is_empty() {
        Ok(spec)
    } else {
        Err(QueueError::Study(format!("the study's population is invalid: {}", problems.join("; "))))
    }
}

fn apply_override(spec: &mut PopulationSpec, field: &str, value: PopulationOverride) -> Result<(), String> {
    let Some((_, target)) = spec.fields_mut().into_iter().find(|(name, _)| *name == field) else {
        return Err("not a field of population::PopulationSpec".into());
    };
    match (target, value) {
        (FieldMut::Normal(d), PopulationOverride::RelativeNormal { mean, percent }) => {
            *d = RelativeNormal { mean, percent }
        }
        (FieldMut::Normal(_), _) => return Err("expected { mean = …, percent = … } (a relative normal)".into()),
        (FieldMut::Uniform { distribution, .. }, PopulationOverride::Uniform { low, high }) => {
            *distribution = Uniform { low, high }
        }
        (FieldMut::Uniform { .. }, _) => return Err("expected { low = …, high = … } (a uniform)".into()),
        (FieldMut::Number(n), PopulationOverride::Number(v)) => *n = v,
        (FieldMut::Number(_), _) => return Err("expected a number".into()),
    }
    Ok(())
}

/// The subject-level variables as the export's parameter columns.
pub fn variables_json(variables: &SampledVariables) -> Value {
    json!({
        "length_common": variables.length_common,
        "aortic_diameter_common": variables.aortic_diameter_common,
        "diameter_common": variables.diameter_common,
        "arterial_stiffness": variables.arterial_stiffness,
        "aortic_stiffening": variables.aortic_stiffening,
        "other_stiffness": variables.other_stiffness,
        "k2": variables.k2,
        "heart_rate_per_min": variables.heart_rate_per_min,
        "beat_duration_sd_s": variables.beat_duration_sd_s,
        "contractility_percent": variables.contractility_percent,
    })
}

/// Creates the study of a study file, or checks that the stored one is the same.
pub async fn create_study(store: &Store, study: &StudyFile, clock: &dyn Clock) -> Result<Created, QueueError> {
    let config = serde_json::to_string(study).map_err(|e| QueueError::Study(e.to_string()))?;
    let mut tx = store.begin_write().await?;
    if let Some(stored) = stored_study(&mut tx).await? {
        return match stored {
            StudyKind::Simulate(stored) if stored == *study => Ok(Created::AlreadyThere),
            StudyKind::Simulate(stored) => Err(QueueError::Study(format!(
                "the database holds study {:?}, which differs from the study file in: {}",
                stored.name,
                stored.differing_fields(study).join(", ")
            ))),
            StudyKind::Noop(_) => {
                Err(QueueError::Study("the database holds a noop test study, not a study file".into()))
            }
            StudyKind::Fit(_) => {
                Err(QueueError::Study("the database holds the fits of an analysis, not a study file".into()))
            }
        };
    }
    let sampler = study_sampler(study)?;
    let now = clock.now();
    insert_study(&mut tx, &study.name, "simulate", &config, now).await?;
    for index in study.subject_indices() {
        let drawn = sampler
            .sample(study.seed, index)
            .map_err(|e| QueueError::Study(format!("subject {index} of seed {}: {e}", study.seed)))?;
        let split = study.split_of(index);
        let discretization = match split {
            Split::Train => study.train_discretization,
            Split::Test => study.test_discretization,
        };
        let spec = JobSpec::Simulate(SimulateSpec {
            study: study.name.clone(),
            subject_index: index,
            split,
            discretization,
            beats: study.beats,
            time_step_s: study.time_step_s,
            subject: protocol::subject_to_json(&drawn.subject),
        });
        let job = NewJob {
            index,
            split: Some(split),
            kind: "simulate",
            spec: &spec,
            variables: variables_json(&drawn.variables),
        };
        insert_job(&mut tx, &job, study.max_attempts, now).await?;
    }
    tx.commit().await?;
    Ok(Created::New { jobs: study.total_subjects() })
}

/// Creates the noop test study, or checks that the stored one is the same.
pub async fn create_test_study(store: &Store, study: &TestStudy, clock: &dyn Clock) -> Result<Created, QueueError> {
    let config = test_study_json(study);
    let mut tx = store.begin_write().await?;
    if let Some((kind, stored)) = stored_config(&mut tx).await? {
        if kind != "noop" {
            return Err(QueueError::Study("the database holds a simulate study, not a noop test study".into()));
        }
        let differing: Vec<&str> = ["jobs", "payload_bytes", "work_ms", "max_attempts", "failures"]
            .into_iter()
            .filter(|key| stored.get(*key) != config.get(*key))
            .collect();
        return if differing.is_empty() {
            Ok(Created::AlreadyThere)
        } else {
            Err(QueueError::Study(format!("the database's noop test study differs in: {}", differing.join(", "))))
        };
    }
    let now = clock.now();
    insert_study(&mut tx, "test-jobs", "noop", &config.to_string(), now).await?;
    for index in 0..study.jobs {
        let fail = study.failures.iter().find(|(i, _)| *i == index).map(|(_, f)| *f);
        let spec = JobSpec::Noop(NoopSpec { payload_bytes: study.payload_bytes, fail, work_ms: study.work_ms });
        let job = NewJob { index, split: Some(Split::Train), kind: "noop", spec: &spec, variables: json!({}) };
        insert_job(&mut tx, &job, study.max_attempts, now).await?;
    }
    tx.commit().await?;
    Ok(Created::New { jobs: study.jobs })
}

/// The stored study, if any.
pub async fn load_study(store: &Store) -> Result<Option<StudyKind>, QueueError> {
    let mut connection = store.reader.acquire().await?;
    let row: Option<(String, String)> =
        sqlx::query_as("SELECT kind, config_json FROM study WHERE id = 1").fetch_optional(&mut *connection).await?;
    row.map(|(kind, config)| parse_study(&kind, &config)).transpose()
}

pub(super) async fn stored_config(
    tx: &mut Transaction<'static, Sqlite>,
) -> Result<Option<(String, Value)>, QueueError> {
    let row: Option<(String, String)> =
        sqlx::query_as("SELECT kind, config_json FROM study WHERE id = 1").fetch_optional(&mut **tx).await?;
    match row {
        None => Ok(None),
        Some((kind, config)) => {
            let value = serde_json::from_str(&config).map_err(|e| QueueError::Corrupt(format!("study config: {e}")))?;
            Ok(Some((kind, value)))
        }
    }
}

async fn stored_study(tx: &mut Transaction<'static, Sqlite>) -> Result<Option<StudyKind>, QueueError> {
    let row: Option<(String, String)> =
        sqlx::query_as("SELECT kind, config_json FROM study WHERE id = 1").fetch_optional(&mut **tx).await?;
    row.map(|(kind, config)| parse_study(&kind, &config)).transpose()
}

fn parse_study(kind: &str, config: &str) -> Result<StudyKind, QueueError> {
    let corrupt = |e: serde_json::Error| QueueError::Corrupt(format!("study config: {e}"));
    if kind == "simulate" {
        return Ok(StudyKind::Simulate(serde_json::from_str(config).map_err(corrupt)?));
    }
    let value: Value = serde_json::from_str(config).map_err(corrupt)?;
    if kind == "fit" {
        return Ok(StudyKind::Fit(value));
    }
    let number = |key: &str| value.get(key).and_then(Value::as_u64).unwrap_or(0);
    let failures = value["failures"]
        .as_array()
        .map(|entries| entries.iter().filter_map(parse_failure).collect())
        .unwrap_or_default();
    Ok(StudyKind::Noop(TestStudy {
        jobs: number("jobs"),
        payload_bytes: number("payload_bytes"),
        work_ms: number("work_ms"),
        max_attempts: number("max_attempts") as u32,
        failures,
    }))
}

fn parse_failure(entry: &Value) -> Option<(u64, NoopFailure)> {
    let failure = match entry["fail"].as_str()? {
        "retryable" => NoopFailure::Retryable,
        "permanent" => NoopFailure::Permanent,
        "crash" => NoopFailure::Crash,
        _ => return None,
    };
    Some((entry["subject"].as_u64()?, failure))
}

pub(super) async fn insert_study(
    tx: &mut Transaction<'static, Sqlite>,
    name: &str,
    kind: &str,
    config: &str,
    now: Millis,
) -> Result<(), QueueError> {
    sqlx::query("INSERT INTO study (id, name, kind, config_json, config_hash, created_ms) VALUES (1, ?, ?, ?, ?, ?)")
        .bind(name)
        .bind(kind)
        .bind(config)
        .bind(hash(config))
        .bind(now.0)
        .execute(&mut **tx)
        .await?;
    Ok(())
}

pub(super) struct NewJob<'a> {
    pub(super) index: u64,
    /// None for a fit job.
    pub(super) split: Option<Split>,
    pub(super) kind: &'static str,
    pub(super) spec: &'a JobSpec,
    pub(super) variables: Value,
}

pub(super) async fn insert_job(
    tx: &mut Transaction<'static, Sqlite>,
    job: &NewJob<'_>,
    max_attempts: u32,
    now: Millis,
) -> Result<(), QueueError> {
    let spec = serde_json::to_string(job.spec).map_err(|e| QueueError::Study(e.to_string()))?;
    sqlx::query(
        "INSERT INTO jobs (subject_index, split, kind, spec_json, variables_json, state, max_attempts, created_ms, \
         updated_ms) VALUES (?, ?, ?, ?, ?, 'queued', ?, ?, ?)",
    )
    .bind(job.index as i64)
    .bind(job.split.map(Split::label))
    .bind(job.kind)
    .bind(spec)
    .bind(job.variables.to_string())
    .bind(max_attempts as i64)
    .bind(now.0)
    .bind(now.0)
    .execute(&mut **tx)
    .await?;
    Ok(())
}
