//! Completing: the first valid result wins (the results table is keyed by job id). The same
//! token again is a replay (acknowledged, nothing written); another token after success is a
//! duplicate (recorded on its attempt, its checksum compared); a late result from an expired
//! lease still counts if it is first, since the simulation is deterministic.

use protocol::farm::{CompleteOutcome, FitResult, FitSpec, JobResult, JobSpec};
use serde_json::Value;
use sqlx::{Sqlite, Transaction};

use super::{waveform_codec, Clock, Millis, QueueError, Store};

/// A validated result, serialised once outside the write lock.
pub struct PreparedResult {
    result_json: String,
    checksum: String,
    accepted: Option<bool>,
    rejections: Vec<String>,
    waveforms: Option<EncodedWaveforms>,
    provenance: protocol::farm::Provenance,
    kind: &'static str,
    /// The histograms' columns of a simulate result.
    measures: Option<Fig5Measures>,
    /// A fit result's records (model files left out), to check them against the job's items.
    fit: Option<FitResult>,
}

/// What the paper's Fig. 5 histograms show of a subject, kept in the results table's columns
/// of the same names.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fig5Measures {
    hr_bpm: f64,
    sv_ml: f64,
    apwv_m_s: f64,
    dbp_mmhg: f64,
    sbp_mmhg: f64,
    /// The summary's aortic mean pressure, or the one-third rule if a worker did not send it.
    mbp_mmhg: f64,
}

impl Fig5Measures {
    fn of(result: &protocol::farm::SimulateResult) -> Fig5Measures {
        let t = &result.targets;
        let mbp_mmhg = result
            .summary
            .get(pulse::haemodynamics::keys::AORTIC_MBP_MMHG)
            .copied()
            .unwrap_or(t.dbp_mmhg + (t.sbp_mmhg - t.dbp_mmhg) / 3.0);
        Fig5Measures {
            hr_bpm: result.hr_bpm,
            sv_ml: t.sv_ml,
            apwv_m_s: t.apwv_m_s,
            dbp_mmhg: t.dbp_mmhg,
            sbp_mmhg: t.sbp_mmhg,
            mbp_mmhg,
        }
    }
}

struct EncodedWaveforms {
    sample_interval_s: f64,
    samples: usize,
    site_names: String,
    data: Vec<u8>,
}

/// SHA-256 of the result without its provenance (host and wall time differ between runs of the
/// same subject; nothing else may).
fn checksum(json: &Value) -> String {
    let mut without = json.clone();
    if let Some(object) = without.as_object_mut() {
        object.remove("provenance");
    }
    crate::sha256_hex(without.to_string().as_bytes())
}

impl PreparedResult {
    /// Serialises and compresses a result that passed [`JobResult::validate`].
    pub fn new(result: &JobResult) -> PreparedResult {
        let mut json = serde_json::to_value(result).expect("a validated result serialises");
        let checksum = checksum(&json);
        if let Some(object) = json.as_object_mut() {
            object.remove("waveforms");
        }
        let (accepted, rejections, waveforms) = match result {
            JobResult::Noop(_) | JobResult::Fit(_) => (None, Vec::new(), None),
            JobResult::Simulate(simulate) => {
                let encoded = simulate.waveforms.as_ref().map(|waveforms| {
                    let names: Vec<&str> = waveforms.sites.iter().map(|s| s.name.as_str()).collect();
                    EncodedWaveforms {
                        sample_interval_s: waveforms.sample_interval_s,
                        samples: waveforms.samples,
                        site_names: serde_json::to_string(&names).expect("names serialise"),
                        data: waveform_codec::encode(waveforms),
                    }
                });
                let mut criteria: Vec<String> =
                    simulate.acceptance.reasons.iter().map(|r| r.criterion.clone()).collect();
                criteria.sort();
                criteria.dedup();
                (Some(simulate.acceptance.accepted), criteria, encoded)
            }
        };
        PreparedResult {
            result_json: json.to_string(),
            checksum,
            accepted,
            rejections,
            waveforms,
            provenance: result.provenance().clone(),
            kind: result.kind(),
            measures: match result {
                JobResult::Simulate(simulate) => Some(Fig5Measures::of(simulate)),
                JobResult::Noop(_) | JobResult::Fit(_) => None,
            },
            fit: match result {
                JobResult::Fit(fit) => Some(FitResult {
                    provenance: fit.provenance.clone(),
                    fits: fit
                        .fits
                        .iter()
                        .map(|f| protocol::farm::FitOutput { record: f.record.clone(), model_file: None })
                        .collect(),
                }),
                _ => None,
            },
        }
    }

    /// The size of the compressed waveforms in bytes (0 for a noop result).
    pub fn waveform_bytes(&self) -> usize {
        self.waveforms.as_ref().map_or(0, |w| w.data.len())
    }
}

/// Records the result of `job_id` posted with `token`.
pub async fn complete(
    store: &Store,
    job_id: i64,
    token: &str,
    result: &PreparedResult,
    clock: &dyn Clock,
) -> Result<CompleteOutcome, QueueError> {
    let mut tx = store.begin_write().await?;
    let now = clock.now();
    let attempt: Option<(i64, String)> =
        sqlx::query_as("SELECT id, worker_id FROM attempts WHERE job_id = ? AND token = ?")
            .bind(job_id)
            .bind(token)
            .fetch_optional(&mut *tx)
            .await?;
    let Some((attempt_id, worker_id)) = attempt else {
        return Err(QueueError::LeaseLost { job_id });
    };
    let recorded: Option<(String, String)> = sqlx::query_as("SELECT token, checksum FROM results WHERE job_id = ?")
        .bind(job_id)
        .fetch_optional(&mut *tx)
        .await?;
    let outcome = match recorded {
        Some((recorded_token, _)) if recorded_token == token => CompleteOutcome::Replay,
        Some((_, recorded_checksum)) => {
            sqlx::query(
                "UPDATE attempts SET outcome = 'duplicate', checksum = ?, ended_ms = COALESCE(ended_ms, ?) WHERE id = ?",
            )
            .bind(&result.checksum)
            .bind(now.0)
            .bind(attempt_id)
            .execute(&mut *tx)
            .await?;
            CompleteOutcome::Duplicate { checksum_matches: recorded_checksum == result.checksum }
        }
        None => {
            record_first(&mut tx, job_id, attempt_id, token, result, now).await?;
            credit_worker(&mut tx, &worker_id, now).await?;
            CompleteOutcome::Recorded
        }
    };
    tx.commit().await?;
    Ok(outcome)
}

async fn record_first(
    tx: &mut Transaction<'static, Sqlite>,
    job_id: i64,
    attempt_id: i64,
    token: &str,
    result: &PreparedResult,
    now: Millis,
) -> Result<(), QueueError> {
    let (state, kind, spec): (String, String, String) =
        sqlx::query_as("SELECT state, kind, spec_json FROM jobs WHERE id = ?")
            .bind(job_id)
            .fetch_one(&mut **tx)
            .await?;
    if state == "cancelled" {
        return Err(QueueError::LeaseLost { job_id });
    }
    if kind != result.kind {
        return Err(QueueError::WrongKind(format!("result.kind: a {} result for {kind} job {job_id}", result.kind)));
    }
    if let Some(fit) = &result.fit {
        check_fit_answers(job_id, &spec, fit)?;
    }
    // A live lease held by another token is superseded by this (earlier, expired) lease's result.
    sqlx::query(
        "UPDATE attempts SET outcome = 'superseded', ended_ms = ? \
         WHERE job_id = ? AND outcome = 'running' AND token != ?",
    )
    .bind(now.0)
    .bind(job_id)
    .bind(token)
    .execute(&mut **tx)
    .await?;
    sqlx::query("UPDATE attempts SET outcome = 'succeeded', ended_ms = COALESCE(ended_ms, ?) WHERE id = ?")
        .bind(now.0)
        .bind(attempt_id)
        .execute(&mut **tx)
        .await?;
    sqlx::query(
        "UPDATE jobs SET state = 'succeeded', lease_token = NULL, lease_expires_ms = NULL, lease_worker = NULL, \
         updated_ms = ?1, finished_ms = ?1, last_error = NULL WHERE id = ?2",
    )
    .bind(now.0)
    .bind(job_id)
    .execute(&mut **tx)
    .await?;
    insert_result(tx, job_id, token, result, now).await
}

/// A fit result must answer its job's items one by one (a worker bug otherwise, refused as a 400).
fn check_fit_answers(job_id: i64, spec: &str, fit: &FitResult) -> Result<(), QueueError> {
    let spec: FitSpec = match serde_json::from_str(spec) {
        Ok(JobSpec::Fit(spec)) => spec,
        Ok(_) => return Err(QueueError::Corrupt(format!("job {job_id} is a fit job without a fit spec"))),
        Err(e) => return Err(QueueError::Corrupt(format!("the spec of job {job_id}: {e}"))),
    };
    let problems = fit.problems_against(&spec);
    if problems.is_empty() {
        return Ok(());
    }
    let listed: Vec<String> = problems.iter().take(10).map(|p| p.to_string()).collect();
    Err(QueueError::WrongKind(format!("the result does not answer job {job_id}: {}", listed.join("; "))))
}

async fn insert_result(
    tx: &mut Transaction<'static, Sqlite>,
    job_id: i64,
    token: &str,
    result: &PreparedResult,
    now: Millis,
) -> Result<(), QueueError> {
    let p = &result.provenance;
    sqlx::query(
        "INSERT INTO results (job_id, token, checksum, result_json, accepted, code_version, host, worker_id, \
         wall_time_s, discretization, time_step_s, beats, elements, received_ms, \
         hr_bpm, sv_ml, apwv_m_s, dbp_mmhg, sbp_mmhg, mbp_mmhg) \
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
    )
    .bind(job_id)
    .bind(token)
    .bind(&result.checksum)
    .bind(&result.result_json)
    .bind(result.accepted)
    .bind(&p.code_version)
    .bind(&p.host)
    .bind(&p.worker_id)
    .bind(p.wall_time_s)
    .bind(&p.discretization)
    .bind(p.time_step_s)
    .bind(p.beats as i64)
    .bind(p.elements as i64)
    .bind(now.0)
    .bind(result.measures.map(|m| m.hr_bpm))
    .bind(result.measures.map(|m| m.sv_ml))
    .bind(result.measures.map(|m| m.apwv_m_s))
    .bind(result.measures.map(|m| m.dbp_mmhg))
    .bind(result.measures.map(|m| m.sbp_mmhg))
    .bind(result.measures.map(|m| m.mbp_mmhg))
    .execute(&mut **tx)
    .await?;
    for criterion in &result.rejections {
        sqlx::query("INSERT INTO result_rejections (job_id, criterion) VALUES (?, ?)")
            .bind(job_id)
            .bind(criterion)
            .execute(&mut **tx)
            .await?;
    }
    if let Some(w) = &result.waveforms {
        sqlx::query(
            "INSERT INTO waveforms (job_id, encoding, sample_interval_s, samples, site_names_json, data) \
             VALUES (?, ?, ?, ?, ?, ?)",
        )
        .bind(job_id)
        .bind(waveform_codec::ENCODING)
        .bind(w.sample_interval_s)
        .bind(w.samples as i64)
        .bind(&w.site_names)
        .bind(&w.data)
        .execute(&mut **tx)
        .await?;
    }
    Ok(())
}

async fn credit_worker(tx: &mut Transaction<'static, Sqlite>, worker_id: &str, now: Millis) -> Result<(), QueueError> {
    sqlx::query(
        "UPDATE workers SET succeeded = succeeded + 1, consecutive_failures = 0, last_failed_job = NULL, \
         last_seen_ms = MAX(last_seen_ms, ?) WHERE worker_id = ?",
    )
    .bind(now.0)
    .bind(worker_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}
