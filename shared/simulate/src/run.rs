//! The run: build, choose the time step, step through every beat, record the last two at exact
//! sample times; with per-subject time stepping, a run that fails is run again at half the step.

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{
    plan_time_steps, time_step_for_substeps, InvalidNetwork, LocalTimeStepping, Network, Simulation, SimulationError,
    SimulationSettings, StabilityBounds, TimeScheme, TimeStepPlan,
};

use crate::record::{BeatRecord, ChamberRecord, SiteRecord};
use crate::recording::{Recording, SampleTimes, CHAMBERS};
use crate::settings::{Phase, RunSettings, TimeStepping};
use crate::sites::SITES;

/// Why a run could not be done.
#[derive(Clone, Debug, PartialEq)]
pub enum SubjectRunError {
    Network(InvalidNetwork),
    Simulation(SimulationError),
    Tables(String),
    Settings(String),
    /// Every run of a fast preset failed: the last run's error, how many runs there were and the
    /// steps the last one took.
    Retried {
        error: Box<SubjectRunError>,
        runs: u32,
        context: String,
    },
}

impl std::fmt::Display for SubjectRunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SubjectRunError::Network(e) => write!(f, "the subject's network is invalid: {e}"),
            SubjectRunError::Simulation(e) => write!(f, "{e}"),
            SubjectRunError::Tables(e) => write!(f, "the network tables: {e}"),
            SubjectRunError::Settings(e) => write!(f, "{e}"),
            SubjectRunError::Retried { error, runs: 1, context } => write!(f, "{error} ({context})"),
            SubjectRunError::Retried { error, runs, context } => {
                write!(f, "{error} (the last of {runs} runs, each at half the steps of the one before, {context})")
            }
        }
    }
}

impl std::error::Error for SubjectRunError {}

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
) -> Result<SubjectRun, SubjectRunError> {
    check_beats(subject)?;
    let tables = Tables::shared().map_err(SubjectRunError::Tables)?;
    let network = adult_circulation(tables, subject, &settings.mesh).map_err(SubjectRunError::Network)?;
    match settings.time_stepping {
        TimeStepping::Fixed { time_step_s } => {
            if !(time_step_s > 0.0 && time_step_s <= settings.sample_interval_s) {
                return Err(SubjectRunError::Settings(format!(
                    "the time step must be positive and at most the sampling interval, got {time_step_s} s"
                )));
            }
            let simulation = Simulation::new(&network, SimulationSettings::new(time_step_s, None))
                .map_err(SubjectRunError::Simulation)?;
            let mut run =
                run_beats(simulation, subject, settings, Vec::new(), progress).map_err(SubjectRunError::Simulation)?;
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
                .map_err(SubjectRunError::Simulation)?;
                let (switches, starts) =
                    phase_switches(subject, [&settle, &previous, &record], &plans, SubstepPlan::Local(local), &network);
                let mut run = run_beats(simulation, subject, settings, switches, progress)
                    .map_err(|error| SubjectRunError::Simulation(error).describe_steps(&plans))?;
                run.element_steps_per_s = average_work(subject, &plans, starts);
                Ok(run)
            })?;
            Ok(with_failures(outcome))
        }
        TimeStepping::Lockstep { retries, .. } => {
            let substeps = lockstep_substeps(tables, settings)?;
            let outcome = with_retries(retries, |scale| {
                let attempt = lockstep_attempt(tables, subject, settings, &substeps, scale)?;
                let mut run = run_beats(attempt.simulation, subject, settings, attempt.switches, progress)
                    .map_err(|error| SubjectRunError::Simulation(error).describe_steps(&attempt.plans))?;
                run.element_steps_per_s = attempt.element_steps_per_s;
                Ok(run)
            })?;
            Ok(with_failures(outcome))
        }
    }
}

/// The run that finished, with the runs that failed before it and the first one's failure.
pub(crate) fn with_failures((mut run, failed, first_failure): (SubjectRun, u32, Option<String>)) -> SubjectRun {
    run.stability_retries = failed;
    run.first_failure = first_failure;
    run
}

/// The changes of a fast run's time stepping: to the beat before the last (onto the preset's
/// mesh if the settling phase ran on other orders) and to the last, each at its phase's planned
/// step, with `plan`'s substeps; and when they happen.
fn phase_switches(
    subject: &Subject,
    [settle, previous, record]: [&Phase; 3],
    plans: &[TimeStepPlan; 3],
    plan: SubstepPlan,
    network: &Network,
) -> (Vec<Switch>, [f64; 2]) {
    let [previous_from, last_from] = phase_starts(subject, previous, record);
    let switches = vec![
        Switch {
            at_s: previous_from,
            time_step_s: plans[1].time_step_s,
            scheme: previous.scheme,
            plan: plan.clone(),
            network: settle.orders.is_some().then(|| network.clone()),
        },
        Switch { at_s: last_from, time_step_s: plans[2].time_step_s, scheme: record.scheme, plan, network: None },
    ];
    (switches, [previous_from, last_from])
}

/// The substeps every subject of a lockstep run shares: the baseline subject's cheapest plans,
/// for the settling phase on its orders and for the record phase, which the beat before the
/// last shares (a batch changes a lane's step, never its substeps, without a change of mesh).
pub(crate) fn lockstep_substeps(tables: &Tables, settings: &RunSettings) -> Result<[Vec<u32>; 2], SubjectRunError> {
    let TimeStepping::Lockstep { bounds, settle, record, max_substeps, .. } = settings.time_stepping else {
        return Err(SubjectRunError::Settings(format!("{} does not run in lockstep", settings.preset)));
    };
    let baseline = Subject::baseline();
    let network = adult_circulation(tables, &baseline, &settings.mesh).map_err(SubjectRunError::Network)?;
    let settle_network = phase_network(tables, &baseline, settings, &settle, &network)?;
    let local = LocalTimeStepping { bounds, max_substeps };
    Ok([plan(&settle_network, &local, &settle, 1.0)?.substeps, plan(&network, &local, &record, 1.0)?.substeps])
}

/// A lockstep run's first simulation, its switches and its three phases' plans, at `scale`
/// times each phase's step (1 the first time, halved by each retry).
pub(crate) struct LockstepAttempt {
    pub simulation: Simulation,
    pub switches: Vec<Switch>,
    pub plans: [TimeStepPlan; 3],
    pub element_steps_per_s: f64,
}

pub(crate) fn lockstep_attempt(
    tables: &Tables,
    subject: &Subject,
    settings: &RunSettings,
    substeps: &[Vec<u32>; 2],
    scale: f64,
) -> Result<LockstepAttempt, SubjectRunError> {
    check_beats(subject)?;
    let TimeStepping::Lockstep { bounds, settle, previous, record, .. } = settings.time_stepping else {
        return Err(SubjectRunError::Settings(format!("{} does not run in lockstep", settings.preset)));
    };
    let network = adult_circulation(tables, subject, &settings.mesh).map_err(SubjectRunError::Network)?;
    let settle_network = phase_network(tables, subject, settings, &settle, &network)?;
    let phase_plan = |network: &Network, phase: &Phase, substeps: &[u32]| {
        let stable = time_step_for_substeps(network, &bounds, phase.scheme, substeps, phase.largest_step_s)
            .ok_or_else(|| {
                SubjectRunError::Settings(format!(
                    "the lockstep plan does not fit this subject's network ({} segments, the plan {})",
                    network.segments.len(),
                    substeps.len()
                ))
            })?;
        let time_step_s = stable * scale;
        let work: f64 =
            network.segments.iter().zip(substeps).map(|(s, &r)| (s.elements as u64 * r as u64) as f64).sum();
        let segment_steps: f64 = substeps.iter().map(|&r| r as f64).sum();
        Ok::<_, SubjectRunError>(TimeStepPlan {
            time_step_s,
            element_steps_per_s: work / time_step_s,
            segment_steps_per_s: segment_steps / time_step_s,
            substeps: substeps.to_vec(),
        })
    };
    let plans = [
        phase_plan(&settle_network, &settle, &substeps[0])?,
        phase_plan(&network, &previous, &substeps[1])?,
        phase_plan(&network, &record, &substeps[1])?,
    ];
    let mut simulation = Simulation::new(
        &settle_network,
        SimulationSettings::new(plans[0].time_step_s, None).with_time_scheme(settle.scheme),
    )
    .map_err(SubjectRunError::Simulation)?;
    simulation
        .change_time_step_with_substeps(plans[0].time_step_s, settle.scheme, &substeps[0])
        .map_err(SubjectRunError::Simulation)?;
    let (switches, starts) = phase_switches(
        subject,
        [&settle, &previous, &record],
        &plans,
        SubstepPlan::Substeps(substeps[1].clone()),
        &network,
    );
    let element_steps_per_s = average_work(subject, &plans, starts);
    Ok(LockstepAttempt { simulation, switches, plans, element_steps_per_s })
}

fn check_beats(subject: &Subject) -> Result<(), SubjectRunError> {
    if subject.beats.len() < 2 {
        return Err(SubjectRunError::Settings(format!(
            "a run needs at least two beats, the subject has {}",
            subject.beats.len()
        )));
    }
    Ok(())
}

/// Runs `attempt(scale)` with scale 1, ½, ¼, … until it succeeds or fails for a reason that a
/// smaller step cannot mend, at most `retries` times again: the result, the failed attempts and
/// the first failure's message.
pub(crate) fn with_retries<T>(
    retries: u32,
    mut attempt: impl FnMut(f64) -> Result<T, RetryableError>,
) -> Result<(T, u32, Option<String>), SubjectRunError> {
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
                return Err(SubjectRunError::Retried { error: Box::new(error), runs: failed + 1, context })
            }
        }
    }
    unreachable!("the last attempt returns")
}

/// A failed attempt: whether a smaller step might mend it (a non-finite state or a coupling
/// that did not converge), and the steps it ran at.
#[derive(Debug)]
pub(crate) struct RetryableError {
    pub error: SubjectRunError,
    pub retryable: bool,
    pub context: String,
}

impl From<SubjectRunError> for RetryableError {
    fn from(error: SubjectRunError) -> Self {
        RetryableError { error, retryable: false, context: String::new() }
    }
}

impl SubjectRunError {
    pub(crate) fn describe_steps(self, plans: &[TimeStepPlan; 3]) -> RetryableError {
        let retryable = matches!(
            self,
            SubjectRunError::Simulation(SimulationError::NonFinite { .. } | SimulationError::NotConverged { .. })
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
) -> Result<Network, SubjectRunError> {
    match phase.orders {
        None => Ok(own.clone()),
        Some((artery_order, vein_order)) => {
            let mesh = anatomy::Mesh { artery_order, vein_order, ..settings.mesh };
            adult_circulation(tables, subject, &mesh).map_err(SubjectRunError::Network)
        }
    }
}

/// The cheapest plan of a phase, its largest step scaled by `scale` (retries halve it).
fn plan(
    network: &Network,
    local: &LocalTimeStepping,
    phase: &Phase,
    scale: f64,
) -> Result<TimeStepPlan, SubjectRunError> {
    let largest = phase.largest_step_s * scale;
    plan_time_steps(network, &local.bounds, phase.scheme, largest, local.max_substeps).ok_or_else(|| {
        SubjectRunError::Settings(format!("no time step plan: the largest step {largest} s must be positive"))
    })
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
pub(crate) struct Switch {
    /// At the first network step that ends after this time.
    pub at_s: f64,
    pub time_step_s: f64,
    pub scheme: TimeScheme,
    pub plan: SubstepPlan,
    /// The network to go on with, if the settling phase ran on other orders.
    pub network: Option<Network>,
}

/// How the segments' substeps are chosen after a switch.
#[derive(Clone, Debug)]
pub(crate) enum SubstepPlan {
    /// Planned from the network's own stability estimate.
    Local(LocalTimeStepping),
    /// Given (a lockstep run's, shared by every subject).
    Substeps(Vec<u32>),
}

/// Goes on at the next planned step, scheme or mesh.
pub(crate) fn switch(simulation: Simulation, change: &Switch) -> Result<Simulation, SimulationError> {
    let mut simulation = match &change.network {
        None => simulation,
        Some(network) => {
            let mut settings = SimulationSettings::new(change.time_step_s, None).with_time_scheme(change.scheme);
            if let SubstepPlan::Local(local) = change.plan {
                settings = settings.with_local_time_stepping(local);
            }
            simulation.remeshed(network, settings)?
        }
    };
    match &change.plan {
        SubstepPlan::Local(local) if change.network.is_none() => {
            simulation.change_time_step(change.time_step_s, change.scheme, Some(*local))?
        }
        SubstepPlan::Local(_) => {}
        SubstepPlan::Substeps(substeps) => {
            simulation.change_time_step_with_substeps(change.time_step_s, change.scheme, substeps)?
        }
    }
    Ok(simulation)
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
    let mut beats = BeatRun::new(&simulation, subject, settings, switches);
    while !beats.is_done(simulation.time_s()) {
        while let Some(change) = beats.due_switch(simulation.time_s(), simulation.time_step_s()) {
            simulation = switch(simulation, &change)?;
            beats.switched();
        }
        simulation.step()?;
        beats.stepped(&simulation, progress);
    }
    Ok(beats.finish(&simulation, progress))
}

/// One run through a subject's beats, step by step, whoever steps its simulation (alone, or a
/// lane of a lockstep batch): the switches due, the recording, the end.
pub(crate) struct BeatRun {
    switches: std::iter::Peekable<std::vec::IntoIter<Switch>>,
    recording: Recording,
    /// The window recorded: from a few steps before the first sample to the end.
    recording_from: f64,
    end: f64,
    initial_volume: f64,
    reported: f64,
}

impl BeatRun {
    pub fn new(simulation: &Simulation, subject: &Subject, settings: &RunSettings, switches: Vec<Switch>) -> Self {
        let onsets = subject.onsets();
        let last = onsets.len() - 1;
        let (previous_start, last_start) = (onsets[last - 1], onsets[last]);
        let last_duration = subject.beats[last].duration_s;
        let record = BeatRecord {
            r_wave_s: last_start,
            duration_s: last_duration,
            sample_interval_s: settings.sample_interval_s,
            sites: SITES.iter().map(|s| SiteRecord { name: s.name.to_string(), ..Default::default() }).collect(),
            chambers: CHAMBERS.iter().map(|n| ChamberRecord { name: n.to_string(), ..Default::default() }).collect(),
            aortic_valve_flow_m3_s: Vec::new(),
        };
        let times = SampleTimes::new(previous_start, last_start, last_duration, settings.sample_interval_s);
        BeatRun {
            switches: switches.into_iter().peekable(),
            recording: Recording::new(times, record),
            recording_from: previous_start - 0.005,
            end: last_start + last_duration,
            initial_volume: simulation.segment_volume_m3() + simulation.lumped_volume_m3(),
            reported: 0.0,
        }
    }

    /// Whether the run has reached its end at `time_s`.
    pub fn is_done(&self, time_s: f64) -> bool {
        time_s >= self.end - 1e-9 * self.end.max(1.0)
    }

    /// The next switch, if the coming step (from `time_s`, of `time_step_s`) is to be taken
    /// with it.
    pub fn due_switch(&mut self, time_s: f64, time_step_s: f64) -> Option<Switch> {
        let next = time_s + time_step_s;
        self.switches.next_if(|s| next > s.at_s)
    }

    /// After a switch: the snapshots held stay samples of the same solution (the interpolation
    /// takes any spacing); the probes must be the new mesh's.
    pub fn switched(&mut self) {
        self.recording.forget_probes();
    }

    /// Whether a step ending at `time_s` is recorded (the recording then reads the sites'
    /// segments).
    pub fn is_recording(&self, time_s: f64) -> bool {
        time_s >= self.recording_from
    }

    /// After a step: the recording, and the progress reported every 0.5 %.
    pub fn stepped(&mut self, simulation: &Simulation, progress: &mut dyn FnMut(f64)) {
        let now = simulation.time_s();
        if now >= self.recording_from {
            self.recording.take(simulation, now);
        }
        let fraction = now / self.end;
        if fraction >= self.reported + 0.005 {
            progress(fraction.min(1.0));
            self.reported = fraction;
        }
    }

    pub fn finish(self, simulation: &Simulation, progress: &mut dyn FnMut(f64)) -> SubjectRun {
        let (last_beat, previous_beat) = self.recording.finish();
        progress(1.0);
        let final_volume = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
        SubjectRun {
            last_beat,
            previous_beat_aortic_pressure_pa: previous_beat,
            blood_volume_drift_rel: (final_volume - self.initial_volume) / self.initial_volume,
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
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failure(retryable: bool) -> RetryableError {
        RetryableError {
            error: SubjectRunError::Simulation(SimulationError::NonFinite { time_s: 0.1, segment: "s".into() }),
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
