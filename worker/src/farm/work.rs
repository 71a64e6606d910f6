//! What a leased job computes: a subject's simulation (on a compute thread) or a test-only noop,
//! turned into the `JobResult` the coordinator stores, or into a failure that says whether
//! retrying could help.

use std::time::{Duration, Instant};

use protocol::farm::{
    JobResult, NoopResult, NoopSpec, Provenance, SimulateResult, SimulateSpec, SiteWaveform, Waveforms, MAX_BODY_BYTES,
};
use simulate::{run_subject, RunSettings, SubjectRun, SubjectRunError};

use super::compute::{BeatCounter, CancelFlag};
use super::log::JobLog;

/// The stored waveforms' sampling interval (docs/farm-api.md): the fiducials are located on the
/// solver's 0.1 ms record before this.
pub const STORED_SAMPLE_INTERVAL_S: f64 = 1e-3;

/// Who computed a result, for its provenance.
#[derive(Clone, Debug)]
pub struct Identity {
    pub worker_id: String,
    pub host: String,
    /// `0.1.0 (git abc1234)`.
    pub code_version: String,
}

/// How a job's computation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum WorkOutcome {
    Finished(Box<JobResult>),
    /// `permanent`: the subject's own fault (divergence, non-convergence, invalid parameters, an
    /// unanalysable beat), which the same stored parameters would repeat on any worker.
    Failed {
        permanent: bool,
        error: String,
    },
}

impl WorkOutcome {
    pub fn permanent(error: String) -> WorkOutcome {
        WorkOutcome::Failed { permanent: true, error }
    }
}

/// Runs one subject; `cancel` is polled at every progress report of the run, and `beat` set to
/// the beat the run is in.
pub fn simulate_job(
    spec: &SimulateSpec,
    identity: &Identity,
    log: &JobLog,
    cancel: &CancelFlag,
    beat: &BeatCounter,
) -> WorkOutcome {
    let (subject, settings) = match prepare_simulation(spec) {
        Ok(prepared) => prepared,
        Err(error) => return WorkOutcome::permanent(error),
    };
    let started = Instant::now();
    let mut progress = ProgressReport::new(spec, &subject, started);
    let run = run_subject(&subject, &settings, &mut |fraction| {
        cancel.stop_if_cancelled();
        progress.report(fraction, beat, log);
    });
    simulation_outcome(run, spec, &subject, &settings, identity, started.elapsed().as_secs_f64())
}

/// A simulation job's subject, cut to its beats, and its settings; the job's own fault if not.
pub fn prepare_simulation(spec: &SimulateSpec) -> Result<(anatomy::Subject, RunSettings), String> {
    let subject = protocol::subject_from_value(&spec.subject)
        .map_err(|e| format!("the job's subject file is invalid: {e}"))
        .and_then(|subject| crate::simulate::with_beats(subject, spec.beats as usize))?;
    let settings = crate::simulate::run_settings(spec.discretization, spec.time_step_s)
        .map_err(|e| format!("the job's time_step_s: {e}"))?;
    Ok((subject, settings))
}

/// What a running simulation reports: the beat it is in (for the heartbeats) and, every quarter
/// of its beats, a log line.
pub struct ProgressReport {
    subject_index: u64,
    durations: Vec<f64>,
    total_s: f64,
    started: Instant,
    next_report: f64,
}

impl ProgressReport {
    pub fn new(spec: &SimulateSpec, subject: &anatomy::Subject, started: Instant) -> ProgressReport {
        let durations: Vec<f64> = subject.beats.iter().map(|b| b.duration_s).collect();
        let total_s = durations.iter().sum();
        ProgressReport { subject_index: spec.subject_index, durations, total_s, started, next_report: 0.25 }
    }

    pub fn report(&mut self, fraction: f64, beat: &BeatCounter, log: &JobLog) {
        beat.set(crate::simulate::beat_at(&self.durations, fraction * self.total_s));
        if fraction >= self.next_report && fraction < 1.0 {
            log.line(&format!(
                "subject {} {:.0} % after {:.0} s",
                self.subject_index,
                fraction * 100.0,
                self.started.elapsed().as_secs_f64()
            ));
            self.next_report += 0.25;
        }
    }
}

/// A simulation's end as the job's outcome: its stored result, or a failure that says whether
/// another worker could do better. `wall_time_s`: what the run cost (its provenance's).
pub fn simulation_outcome(
    run: Result<SubjectRun, SubjectRunError>,
    spec: &SimulateSpec,
    subject: &anatomy::Subject,
    settings: &RunSettings,
    identity: &Identity,
    wall_time_s: f64,
) -> WorkOutcome {
    let run = match run {
        Ok(run) => run,
        // The tables are compiled into the binary; failing to read them is this installation's
        // problem, not the subject's: another worker may succeed.
        Err(SubjectRunError::Tables(e)) => {
            return WorkOutcome::Failed { permanent: false, error: format!("the network tables: {e}") }
        }
        Err(e) => return WorkOutcome::permanent(format!("the simulation failed: {e}")),
    };
    let provenance = Provenance {
        code_version: identity.code_version.clone(),
        host: identity.host.clone(),
        worker_id: identity.worker_id.clone(),
        wall_time_s,
        discretization: spec.discretization.name().to_string(),
        time_step_s: run.time_step_s,
        beats: spec.beats,
        elements: run.elements as u64,
        stability_retries: run.stability_retries,
    };
    match simulate_result(&run, subject, settings, provenance) {
        Ok(result) => WorkOutcome::Finished(Box::new(JobResult::Simulate(result))),
        Err(error) => WorkOutcome::permanent(error),
    }
}

/// The stored result of a finished run: the same summary and database row as summary.json.
pub fn simulate_result(
    run: &SubjectRun,
    subject: &anatomy::Subject,
    settings: &RunSettings,
    provenance: Provenance,
) -> Result<SimulateResult, String> {
    let summary = pulse::haemodynamics::summarise(run).map_err(|e| format!("cannot summarise the run: {e}"))?;
    let tables = anatomy::Tables::shared().map_err(|e| format!("the network tables: {e}"))?;
    let row = pulse::row::database_row(run, subject, tables)?;
    let result = SimulateResult {
        provenance,
        hr_bpm: summary.hr_bpm,
        summary: summary.entries().into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
        timings: row.timings,
        differences: row.differences,
        targets: row.targets,
        acceptance: row.acceptance,
        path_length_cm: row.path_length_cm,
        waveforms: Some(stored_waveforms(run, settings.sample_interval_s)),
    };
    let problems = JobResult::Simulate(result.clone()).validate();
    if !problems.is_empty() {
        let list: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
        return Err(format!("the run's result is not storable: {}", list.join("; ")));
    }
    Ok(result)
}

/// The last beat at every recorded site, resampled from the solver's record to 1 ms.
pub fn stored_waveforms(run: &SubjectRun, recorded_interval_s: f64) -> Waveforms {
    let resample = |values: &[f64]| resample(values, recorded_interval_s, STORED_SAMPLE_INTERVAL_S);
    let sites: Vec<SiteWaveform> = run
        .last_beat
        .sites
        .iter()
        .map(|site| SiteWaveform {
            name: site.name.clone(),
            pressure_pa: resample(&site.pressure_pa),
            flow_m3_s: resample(&site.flow_m3_s),
            area_m2: resample(&site.area_m2),
        })
        .collect();
    let samples = sites.first().map_or(0, |s| s.pressure_pa.len());
    Waveforms { sample_interval_s: STORED_SAMPLE_INTERVAL_S, samples, sites }
}

/// Values sampled every `from_s`, read every `to_s` over the same span by linear interpolation.
/// When `to_s` is a whole multiple of `from_s` (1 ms from 0.1 ms) this picks every k-th value
/// exactly: the stored samples are solver output, not smoothed.
pub fn resample(values: &[f64], from_s: f64, to_s: f64) -> Vec<f64> {
    let Some(&last) = values.last() else { return Vec::new() };
    let ratio = to_s / from_s;
    let span = (values.len() - 1) as f64;
    let count = (span / ratio + 1e-9).floor() as usize + 1;
    if (ratio - ratio.round()).abs() < 1e-9 {
        let step = ratio.round() as usize;
        return values.iter().step_by(step.max(1)).copied().take(count).collect();
    }
    (0..count)
        .map(|j| {
            let position = j as f64 * ratio;
            let k = position.floor() as usize;
            match values.get(k + 1) {
                Some(&next) => values[k] + (next - values[k]) * (position - k as f64),
                None => last,
            }
        })
        .collect()
}

/// The noop kind's work: `work_ms` of waiting on the pool, in steps of at most 20 ms, leaving
/// at once when the job is stopped (as a simulation leaves at its next progress report).
pub fn noop_work(work_ms: u64, cancel: &CancelFlag) {
    let end = Instant::now() + Duration::from_millis(work_ms);
    loop {
        cancel.stop_if_cancelled();
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        std::thread::sleep(left.min(Duration::from_millis(20)));
    }
}

/// The noop kind's answer: text of the requested length, no physics.
pub fn noop_result(spec: &NoopSpec, identity: &Identity) -> WorkOutcome {
    // Four times the body limit is enough to test the coordinator's 413 and small enough that a
    // nonsense size cannot exhaust the worker's memory.
    let limit = 4 * MAX_BODY_BYTES as u64;
    if spec.payload_bytes > limit {
        return WorkOutcome::permanent(format!("noop payload_bytes {} is over {limit}", spec.payload_bytes));
    }
    let provenance = Provenance {
        code_version: identity.code_version.clone(),
        host: identity.host.clone(),
        worker_id: identity.worker_id.clone(),
        wall_time_s: 0.0,
        discretization: "noop".to_string(),
        time_step_s: 0.0,
        beats: 0,
        elements: 0,
        stability_retries: 0,
    };
    let payload = "x".repeat(spec.payload_bytes as usize);
    WorkOutcome::Finished(Box::new(JobResult::Noop(NoopResult { provenance, payload })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::farm::compute::{ComputePool, TaskEnd};
    use protocol::farm::Split;
    use simulate::Preset;

    fn identity() -> Identity {
        Identity { worker_id: "w-1".into(), host: "h".into(), code_version: "0.1.0".into() }
    }

    /// The baseline subject as a job: two beats at a coarse step (a smoke run, not a result).
    fn baseline_spec() -> SimulateSpec {
        SimulateSpec {
            study: "unit".into(),
            subject_index: 0,
            split: Split::Train,
            discretization: Preset::PaperTrain,
            beats: 2,
            time_step_s: Some(1e-5),
            subject: protocol::subject_to_json(&anatomy::Subject::baseline()),
        }
    }

    #[test]
    fn a_cancelled_run_stops_at_its_first_progress_report() {
        let pool = ComputePool::new(1);
        let cancel = CancelFlag::default();
        cancel.cancel();
        let answer = pool.submit(move || {
            simulate_job(&baseline_spec(), &identity(), &JobLog::default(), &cancel, &BeatCounter::default())
        });
        assert_eq!(answer.blocking_recv().unwrap(), TaskEnd::Cancelled);
    }

    #[test]
    fn a_subject_that_cannot_run_is_a_permanent_failure() {
        let mut spec = baseline_spec();
        spec.subject["heart"] = serde_json::json!("not a heart");
        let outcome =
            simulate_job(&spec, &identity(), &JobLog::default(), &CancelFlag::default(), &BeatCounter::default());
        let WorkOutcome::Failed { permanent: true, error } = outcome else { panic!("{outcome:?}") };
        assert!(error.contains("subject file is invalid") && error.contains("heart"), "{error}");
        let mut spec = baseline_spec();
        spec.time_step_s = Some(1e-4);
        let outcome =
            simulate_job(&spec, &identity(), &JobLog::default(), &CancelFlag::default(), &BeatCounter::default());
        let WorkOutcome::Failed { permanent: true, error } = outcome else { panic!("{outcome:?}") };
        assert!(error.contains("the simulation failed"), "{error}");
    }

    #[test]
    fn a_short_real_run_becomes_the_same_row_as_summary_json() {
        // About 10 s optimised, minutes unoptimised. (The worker's whole path, simulate_job
        // included, runs in the system test tests/farm/real_jobs.rs.)
        if std::env::var_os("RUN_SLOW_TESTS").is_none() {
            eprintln!("skipped: set RUN_SLOW_TESTS=1 to run a two-beat simulation");
            return;
        }
        let subject = crate::simulate::with_beats(anatomy::Subject::baseline(), 2).unwrap();
        let settings = crate::simulate::run_settings(Preset::PaperTrain, Some(1e-5)).unwrap();
        let run = simulate::run_subject(&subject, &settings, &mut |_| {}).unwrap();
        let provenance = Provenance {
            code_version: "0.1.0".into(),
            host: "h".into(),
            worker_id: "w".into(),
            wall_time_s: 1.0,
            discretization: "paper-train".into(),
            time_step_s: 1e-5,
            beats: 2,
            elements: run.elements as u64,
            stability_retries: 0,
        };
        let result = simulate_result(&run, &subject, &settings, provenance).unwrap();
        let tables = anatomy::Tables::load().unwrap();
        let row = serde_json::to_value(pulse::row::database_row(&run, &subject, &tables).unwrap()).unwrap();
        let wire = serde_json::to_value(&result).unwrap();
        for key in ["timings", "differences", "targets", "acceptance", "path_length_cm"] {
            assert_eq!(wire[key], row[key], "{key}: the farm and summary.json disagree");
        }
        assert_eq!(result.hr_bpm.round(), 75.0);
        assert_eq!(result.summary["hr_bpm"], result.hr_bpm);
        assert_eq!(result.timings.len(), 6);
        let waveforms = result.waveforms.as_ref().expect("a posted result carries its waveforms");
        assert_eq!(waveforms.sample_interval_s, 1e-3);
        assert_eq!(waveforms.samples, 800, "0.8 s at 1 ms");
        assert_eq!(waveforms.sites.len(), simulate::SITES.len());
        let recorded = &run.last_beat.sites[0].pressure_pa;
        assert_eq!(waveforms.sites[0].pressure_pa[10], recorded[100], "1 ms samples are the 0.1 ms record's");
    }

    #[test]
    fn resampling_a_whole_multiple_picks_every_kth_value() {
        let values: Vec<f64> = (0..8000).map(|k| k as f64).collect();
        let stored = resample(&values, 1e-4, 1e-3);
        assert_eq!(stored.len(), 800);
        assert_eq!(stored[0], 0.0);
        assert_eq!(stored[799], 7990.0);
        assert!(stored.iter().enumerate().all(|(j, &v)| v == (10 * j) as f64));
    }

    #[test]
    fn resampling_an_uneven_ratio_interpolates_linearly_within_the_span() {
        let values = [0.0, 1.0, 2.0, 3.0, 4.0];
        let stored = resample(&values, 1.0, 1.5);
        assert_eq!(stored, [0.0, 1.5, 3.0]);
        assert!(resample(&[], 1e-4, 1e-3).is_empty());
        assert_eq!(resample(&[5.0], 1e-4, 1e-3), [5.0]);
    }

    #[test]
    fn a_noop_job_answers_with_its_payload_and_a_provenance() {
        let identity = Identity { worker_id: "w-1".into(), host: "h".into(), code_version: "0.1.0".into() };
        let WorkOutcome::Finished(result) =
            noop_result(&NoopSpec { payload_bytes: 5, fail: None, work_ms: 0 }, &identity)
        else {
            panic!("a noop job finishes")
        };
        let JobResult::Noop(noop) = *result else { panic!("a noop result") };
        assert_eq!(noop.payload, "xxxxx");
        assert_eq!(noop.provenance.worker_id, "w-1");
        let huge = NoopSpec { payload_bytes: u64::MAX, fail: None, work_ms: 0 };
        assert!(matches!(noop_result(&huge, &identity), WorkOutcome::Failed { permanent: true, .. }));
    }
}
