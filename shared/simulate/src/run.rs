//! The run: build, choose the time step, step through every beat, record the last two at exact
//! sample times; with per-subject time stepping, a run that fails is run again at half the step.

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{
    plan_time_steps, InvalidNetwork, LocalTimeStepping, Network, Simulation, SimulationError, SimulationSettings,
    StabilityBounds, TimeScheme, TimeStepPlan,
};

use crate::record::{BeatRecord, ChamberRecord, SiteRecord};
use crate::recording::{Recording, SampleTimes, CHAMBERS};
use crate::settings::{Phase, RunSettings, TimeStepping};
use crate::sites::SITES;

/// Why a run could not be done.
#[derive(Clone, Debug, PartialEq)]
pub enum RunError {
    Network(InvalidNetwork),
    Simulation(SimulationError),
    Tables(String),
    Settings(String),
    /// Every run of a fast preset failed: the last run's error, how many runs there were and the
    /// steps the last one took.
    Retried {
        error: Box<RunError>,
        runs: u32,
        context: String,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Network(e) => write!(f, "the subject's network is invalid: {e}"),
            RunError::Simulation(e) => write!(f, "{e}"),
            RunError::Tables(e) => write!(f, "the network tables: {e}"),
            RunError::Settings(e) => write!(f, "{e}"),
            RunError::Retried { error, runs: 1, context } => write!(f, "{error} ({context})"),
            RunError::Retried { error, runs, context } => {
                write!(f, "{error} (the last of {runs} runs, each at half the steps of the one before, {context})")
            }
        }
    }
}

impl std::error::Error for RunError {}

/// A finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectRun {
    pub last_beat: BeatRecord,
    /// The aortic-root pressure over the beat before the last, sampled like the last.
    pub previous_beat_aortic_pressure_pa: Vec<f64>,
    /// (blood volume at the end − at the start) / at the start, 1D segments and lumped parts.
    pub blood_volume_drift_rel: f64,
    /// Network steps taken by the run that finished.
    pub steps: u64,
    pub elements: usize,
    /// The network step Δt of the run that finished, s.
    pub time_step_s: f64,
    /// The most substeps any segment took per network step (1: one step for all).
    pub max_substeps: u32,
    /// Element-steps per simulated second (elements × their substeps / Δt).
    pub element_steps_per_s: f64,
    /// Runs that failed before this one, each at twice this one's step or more.
    pub stability_retries: u32,
    /// Why the first of them failed.
    pub first_failure: Option<String>,
}

/// Runs the subject's beats and records the last.
pub fn run_subject(
    subject: &Subject,
    settings: &RunSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<SubjectRun, RunError> {
    if subject.beats.len() < 2 {
        return Err(RunError::Settings(format!(
            "a run needs at least two beats, the subject has {}",
            subject.beats.len()
        )));
    }
    let tables = Tables::shared().map_err(RunError::Tables)?;
    let network = adult_circulation(tables, subject, &settings.mesh).map_err(RunError::Network)?;
    match settings.time_stepping {
        TimeStepping::Fixed { time_step_s } => {
            if !(time_step_s > 0.0 && time_step_s <= settings.sample_interval_s) {
                return Err(RunError::Settings(format!(
                    "the time step must be positive and at most the sampling interval, got {time_step_s} s"
                )));
            }
            let simulation =
                Simulation::new(&network, SimulationSettings::new(time_step_s, None)).map_err(RunError::Simulation)?;
            let mut run =
                run_beats(simulation, subject, settings, Vec::new(), progress).map_err(RunError::Simulation)?;
            run.element_steps_per_s = network.total_elements() as f64 / time_step_s;
            Ok(run)
        }
        TimeStepping::PerSubject { bounds, settle, previous, record, max_substeps, retries } => {
            let outcome = with_retries(retries, |scale| {
                // A retry is more careful everywhere: every segment's stable step (and so every
                // substep) and every phase's largest step are scaled by `scale`.
                let bounds = StabilityBounds { safety_factor: bounds.safety_factor * scale, ..bounds };
                let local = LocalTimeStepping { bounds, max_substeps: (max_substeps as f64 / scale).min(64.0) as u32 };
                let settle_network = phase_network(tables, subject, settings, &settle, &network)?;
                let plans = [
                    plan(&settle_network, &local, &settle, scale)?,
                    plan(&network, &local, &previous, scale)?,
                    plan(&network, &local, &record, scale)?,
                ];
                let simulation = Simulation::new(
                    &settle_network,
                    SimulationSettings::new(plans[0].time_step_s, None)
                        .with_time_scheme(settle.scheme)
                        .with_local_time_stepping(local),
                )
                .map_err(RunError::Simulation)?;
                let [previous_from, last_from] = phase_starts(subject, &previous, &record);
                let switches = vec![
                    Switch {
                        at_s: previous_from,
                        time_step_s: plans[1].time_step_s,
                        scheme: previous.scheme,
                        local,
                        network: settle.orders.is_some().then(|| network.clone()),
                    },
                    Switch {
                        at_s: last_from,
                        time_step_s: plans[2].time_step_s,
                        scheme: record.scheme,
                        local,
                        network: None,
                    },
                ];
                let mut run = run_beats(simulation, subject, settings, switches, progress)
                    .map_err(|error| RunError::Simulation(error).describe_steps(&plans))?;
                run.element_steps_per_s = average_work(subject, &plans, [previous_from, last_from]);
                Ok(run)
            })?;
            let (mut run, attempts, first_failure) = outcome;
            run.stability_retries = attempts;
            run.first_failure = first_failure;
            Ok(run)
        }
    }
}

/// Runs `attempt(scale)` with scale 1, ½, ¼, … until it succeeds or fails for a reason that a
/// smaller step cannot mend, at most `retries` times again: the result, the failed attempts and
/// the first failure's message.
fn with_retries<T>(
    retries: u32,
    mut attempt: impl FnMut(f64) -> Result<T, RetryableError>,
) -> Result<(T, u32, Option<String>), RunError> {
    let mut first_failure = None;
    let mut scale = 1.0;
    for failed in 0..=retries {
        match attempt(scale) {
            Ok(value) => return Ok((value, failed, first_failure)),
            Err(RetryableError { error, retryable: true, context }) if failed < retries => {
                first_failure.get_or_insert_with(|| format!("{context}: {error}"));
                scale *= 0.5;
            }
            Err(RetryableError { error, context, .. }) if context.is_empty() => return Err(error),
            Err(RetryableError { error, context, .. }) => {
                return Err(RunError::Retried { error: Box::new(error), runs: failed + 1, context })
            }
        }
    }
    unreachable!("the last attempt returns")
}

/// A failed attempt: whether a smaller step might mend it (a non-finite state or a coupling
/// that did not converge), and the steps it ran at.
#[derive(Debug)]
struct RetryableError {
    error: RunError,
    retryable: bool,
    context: String,
}

impl From<RunError> for RetryableError {
    fn from(error: RunError) -> Self {
        RetryableError { error, retryable: false, context: String::new() }
    }
}

impl RunError {
    fn describe_steps(self, plans: &[TimeStepPlan; 3]) -> RetryableError {
        let retryable = matches!(
            self,
            RunError::Simulation(SimulationError::NonFinite { .. } | SimulationError::NotConverged { .. })
        );
        let context = format!(
            "with network steps of {:.3e} s (settling), {:.3e} s (beat before the last) and {:.3e} s (last beat)",
            plans[0].time_step_s, plans[1].time_step_s, plans[2].time_step_s
        );
        RetryableError { error: self, retryable, context }
    }
}

/// The subject's network in a phase: the run's own, or one with the phase's orders.
fn phase_network(
    tables: &Tables,
    subject: &Subject,
    settings: &RunSettings,
    phase: &Phase,
    own: &Network,
) -> Result<Network, RunError> {
    match phase.orders {
        None => Ok(own.clone()),
        Some((artery_order, vein_order)) => {
            let mesh = anatomy::Mesh { artery_order, vein_order, ..settings.mesh };
            adult_circulation(tables, subject, &mesh).map_err(RunError::Network)
        }
    }
}

/// The cheapest plan of a phase, its largest step scaled by `scale` (retries halve it).
fn plan(network: &Network, local: &LocalTimeStepping, phase: &Phase, scale: f64) -> Result<TimeStepPlan, RunError> {
    let largest = phase.largest_step_s * scale;
    plan_time_steps(network, &local.bounds, phase.scheme, largest, local.max_substeps)
        .ok_or_else(|| RunError::Settings(format!("no time step plan: the largest step {largest} s must be positive")))
}

/// When the second and third phases start: `lead_s` before the beat before the last and before
/// the last, the third never before the second.
fn phase_starts(subject: &Subject, previous: &Phase, record: &Phase) -> [f64; 2] {
    let onsets = subject.onsets();
    let previous_from = (onsets[onsets.len() - 2] - previous.lead_s).max(0.0);
    [previous_from, (onsets[onsets.len() - 1] - record.lead_s).max(previous_from)]
}

/// Element-steps per simulated second over the run: each phase's plan weighted by its time.
fn average_work(subject: &Subject, plans: &[TimeStepPlan; 3], [previous_from, last_from]: [f64; 2]) -> f64 {
    let onsets = subject.onsets();
    let end = onsets[onsets.len() - 1] + subject.beats[subject.beats.len() - 1].duration_s;
    let spans = [previous_from, last_from - previous_from, end - last_from];
    plans.iter().zip(spans).map(|(plan, span)| plan.element_steps_per_s * span).sum::<f64>() / end
}

/// Where a run changes its time stepping.
#[derive(Clone, Debug)]
struct Switch {
    /// At the first network step that ends after this time.
    at_s: f64,
    time_step_s: f64,
    scheme: TimeScheme,
    local: LocalTimeStepping,
    /// The network to go on with, if the settling phase ran on other orders.
    network: Option<Network>,
}

/// Goes on at the next planned step, scheme or mesh.
fn switch(simulation: Simulation, change: &Switch) -> Result<Simulation, SimulationError> {
    match &change.network {
        None => {
            let mut simulation = simulation;
            simulation.change_time_step(change.time_step_s, change.scheme, Some(change.local))?;
            Ok(simulation)
        }
        Some(network) => {
            let settings = SimulationSettings::new(change.time_step_s, None)
                .with_time_scheme(change.scheme)
                .with_local_time_stepping(change.local);
            simulation.remeshed(network, settings)
        }
    }
}

/// Steps through every beat, recording the beat before the last (aortic pressure) and the last
/// at exact sample times from their R-waves, each interpolated by the cubic through the four
/// network steps around it.
fn run_beats(
    mut simulation: Simulation,
    subject: &Subject,
    settings: &RunSettings,
    switches: Vec<Switch>,
    progress: &mut dyn FnMut(f64),
) -> Result<SubjectRun, SimulationError> {
    let mut switches = switches.into_iter().peekable();
    let onsets = subject.onsets();
    let last = onsets.len() - 1;
    let (previous_start, last_start) = (onsets[last - 1], onsets[last]);
    let last_duration = subject.beats[last].duration_s;
    let end = last_start + last_duration;
    let initial_volume = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    let record = BeatRecord {
        r_wave_s: last_start,
        duration_s: last_duration,
        sample_interval_s: settings.sample_interval_s,
        sites: SITES.iter().map(|s| SiteRecord { name: s.name.to_string(), ..Default::default() }).collect(),
        chambers: CHAMBERS.iter().map(|n| ChamberRecord { name: n.to_string(), ..Default::default() }).collect(),
        aortic_valve_flow_m3_s: Vec::new(),
    };
    let times = SampleTimes::new(previous_start, last_start, last_duration, settings.sample_interval_s);
    let mut recording = Recording::new(times, record);
    // The window recorded: from a few steps before the first sample to the end.
    let recording_from = previous_start - 0.005;
    let mut reported = 0.0;
    while simulation.time_s() < end - 1e-9 * end.max(1.0) {
        while switches.peek().is_some_and(|s| simulation.time_s() + simulation.time_step_s() > s.at_s) {
            simulation = switch(simulation, &switches.next().expect("peeked"))?;
            // The snapshots held stay samples of the same solution (the interpolation takes any
            // spacing); the probes must be the new mesh's.
            recording.forget_probes();
        }
        simulation.step()?;
        let now = simulation.time_s();
        if now >= recording_from {
            recording.take(&simulation, now);
        }
        let fraction = now / end;
        if fraction >= reported + 0.005 {
            progress(fraction.min(1.0));
            reported = fraction;
        }
    }
    let (last_beat, previous_beat) = recording.finish();
    progress(1.0);
    let final_volume = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    Ok(SubjectRun {
        last_beat,
        previous_beat_aortic_pressure_pa: previous_beat,
        blood_volume_drift_rel: (final_volume - initial_volume) / initial_volume,
        steps: simulation.steps(),
        elements: simulation.network().total_elements(),
        time_step_s: simulation.time_step_s(),
        max_substeps: (0..simulation.network().segments.len())
            .map(|i| simulation.substeps(circulation::SegmentId(i)))
            .max()
            .unwrap_or(1),
        element_steps_per_s: 0.0,
        stability_retries: 0,
        first_failure: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failure(retryable: bool) -> RetryableError {
        RetryableError {
            error: RunError::Simulation(SimulationError::NonFinite { time_s: 0.1, segment: "s".into() }),
            retryable,
            context: "at a step".into(),
        }
    }

    #[test]
    fn a_failed_run_is_run_again_at_half_the_scale_and_the_first_failure_is_kept() {
        let mut scales = Vec::new();
        let (value, failed, first) = with_retries(3, |scale| {
            scales.push(scale);
            if scale > 0.3 {
                Err(failure(true))
            } else {
                Ok(scale)
            }
        })
        .unwrap();
        assert_eq!((value, failed, scales), (0.25, 2, vec![1.0, 0.5, 0.25]));
        assert!(first.unwrap().starts_with("at a step: the solution became non-finite"));
    }

    #[test]
    fn retries_stop_at_their_limit_and_at_a_failure_a_smaller_step_cannot_mend() {
        let mut calls = 0;
        let exhausted = with_retries(2, |_| -> Result<(), _> {
            calls += 1;
            Err(failure(true))
        })
        .unwrap_err()
        .to_string();
        assert_eq!(calls, 3);
        // The message says that a smaller step was tried, how often, and the last run's steps.
        assert!(exhausted.starts_with("the solution became non-finite"), "{exhausted}");
        assert!(exhausted.contains("the last of 3 runs") && exhausted.ends_with("at a step)"), "{exhausted}");
        calls = 0;
        assert!(with_retries(2, |_| -> Result<(), _> {
            calls += 1;
            Err(failure(false))
        })
        .is_err());
        assert_eq!(calls, 1);
    }

    #[test]
    fn each_phase_starts_its_lead_before_its_beat_and_never_before_the_one_before() {
        use crate::settings::{FAST_PREVIOUS, FAST_RECORD};
        let mut subject = Subject::baseline();
        let onsets = subject.onsets();
        let [previous_from, last_from] = phase_starts(&subject, &FAST_PREVIOUS, &FAST_RECORD);
        assert!((previous_from - (onsets[onsets.len() - 2] - 0.02)).abs() < 1e-12);
        assert!((last_from - (onsets[onsets.len() - 1] - 0.25)).abs() < 1e-12);
        // A beat before the last shorter than the leads: the last phase starts with the one
        // before (both changes at the same step), never before it.
        let n = subject.beats.len();
        subject.beats[n - 2].duration_s = 0.2;
        let [previous_from, last_from] = phase_starts(&subject, &FAST_PREVIOUS, &FAST_RECORD);
        assert_eq!(last_from, previous_from);
    }
}
