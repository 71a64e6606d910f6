//! The run: build, choose the time step, step through every beat, record the last two at exact
//! sample times; with per-subject time stepping, a run that fails is run again at half the step.

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{
    plan_time_steps, InvalidNetwork, LocalTimeStepping, Network, ProbePoint, Simulation, SimulationError,
    SimulationSettings,
};

use crate::record::{BeatRecord, ChamberRecord, SiteRecord};
use crate::settings::{RunSettings, TimeStepping};
use crate::sites::SITES;

/// Why a run could not be done.
#[derive(Clone, Debug, PartialEq)]
pub enum RunError {
    Network(InvalidNetwork),
    Simulation(SimulationError),
    Tables(String),
    Settings(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Network(e) => write!(f, "the subject's network is invalid: {e}"),
            RunError::Simulation(e) => write!(f, "{e}"),
            RunError::Tables(e) => write!(f, "the network tables: {e}"),
            RunError::Settings(e) => write!(f, "{e}"),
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
    let tables = Tables::load().map_err(RunError::Tables)?;
    let network = adult_circulation(&tables, subject, &settings.mesh).map_err(RunError::Network)?;
    match settings.time_stepping {
        TimeStepping::Fixed { time_step_s } => {
            if !(time_step_s > 0.0 && time_step_s <= settings.sample_interval_s) {
                return Err(RunError::Settings(format!(
                    "the time step must be positive and at most the sampling interval, got {time_step_s} s"
                )));
            }
            let simulation =
                Simulation::new(&network, SimulationSettings::new(time_step_s, None)).map_err(RunError::Simulation)?;
            let mut run = run_beats(simulation, subject, settings, progress).map_err(RunError::Simulation)?;
            run.element_steps_per_s = network.total_elements() as f64 / time_step_s;
            Ok(run)
        }
        TimeStepping::PerSubject { bounds, largest_step_s, max_substeps, retries } => {
            let local = LocalTimeStepping { bounds, max_substeps };
            let mut largest = largest_step_s;
            let mut first_failure = None;
            for attempt in 0..=retries {
                let simulation = planned_simulation(&network, &local, largest)?;
                let time_step_s = simulation.time_step_s();
                match run_beats(simulation, subject, settings, progress) {
                    Ok(mut run) => {
                        let plan =
                            plan_time_steps(&network, &bounds, largest, max_substeps).expect("the plan was made above");
                        run.element_steps_per_s = plan.element_steps_per_s;
                        run.stability_retries = attempt;
                        run.first_failure = first_failure;
                        return Ok(run);
                    }
                    Err(error @ (SimulationError::NonFinite { .. } | SimulationError::NotConverged { .. }))
                        if attempt < retries =>
                    {
                        first_failure.get_or_insert_with(|| format!("at Δt = {time_step_s:.3e} s: {error}"));
                        largest = 0.5 * time_step_s;
                    }
                    Err(error) => return Err(RunError::Simulation(error)),
                }
            }
            unreachable!("the last attempt returns")
        }
    }
}

/// The simulation at the cheapest plan with a network step of at most `largest_step_s`.
fn planned_simulation(
    network: &Network,
    local: &LocalTimeStepping,
    largest_step_s: f64,
) -> Result<Simulation, RunError> {
    let plan = plan_time_steps(network, &local.bounds, largest_step_s, local.max_substeps).ok_or_else(|| {
        RunError::Settings(format!("no time step plan: the largest step {largest_step_s} s must be positive"))
    })?;
    let settings = SimulationSettings::new(plan.time_step_s, None).with_local_time_stepping(*local);
    Simulation::new(network, settings).map_err(RunError::Simulation)
}

/// What is recorded at one instant: every site's p, q, A, c, then the chambers' p, V, then the
/// aortic valve's flow.
struct Snapshot {
    probes: Vec<ProbePoint>,
    /// Indices into the simulation's lumped values of the chambers' pressure and volume and the
    /// aortic valve's flow.
    lumped: Vec<usize>,
    values: Vec<f64>,
    previous: Vec<f64>,
    lumped_scratch: Vec<f64>,
    names_scratch: Vec<(&'static str, f64)>,
}

const CHAMBERS: [&str; 4] = ["left_atrium", "left_ventricle", "right_atrium", "right_ventricle"];

impl Snapshot {
    fn new(simulation: &Simulation) -> Snapshot {
        let network = simulation.network();
        let probes = SITES
            .iter()
            .map(|site| {
                let segment = network.segment_id(site.segment).expect("every site's segment is in the tables");
                simulation.probe_point(segment, site.position)
            })
            .collect();
        let labels = simulation.lumped_values();
        let index_of = |label: &str, name: &str| {
            labels.iter().position(|(l, n, _)| l == label && *n == name).expect("the heart and valves record these")
        };
        let mut lumped = Vec::new();
        for chamber in CHAMBERS {
            lumped.push(index_of("component heart", &format!("{chamber}_pressure_pa")));
            lumped.push(index_of("component heart", &format!("{chamber}_volume_m3")));
        }
        lumped.push(index_of("component aortic_valve", "flow_m3_s"));
        Snapshot {
            probes,
            lumped,
            values: Vec::new(),
            previous: Vec::new(),
            lumped_scratch: Vec::new(),
            names_scratch: Vec::new(),
        }
    }

    /// Takes the values now, keeping the last ones as `previous`.
    fn take(&mut self, simulation: &Simulation) {
        std::mem::swap(&mut self.values, &mut self.previous);
        self.values.clear();
        for probe in &self.probes {
            let sample = simulation.sample(probe);
            self.values.extend([sample.pressure_pa, sample.flow_m3_s, sample.area_m2, sample.wave_speed_m_s]);
        }
        simulation.lumped_values_into(&mut self.lumped_scratch, &mut self.names_scratch);
        self.values.extend(self.lumped.iter().map(|&i| self.lumped_scratch[i]));
    }

    /// Value `k` at time `t` in [previous time, now], linear between the two snapshots.
    fn at(&self, k: usize, t: f64, now: f64, previous_time: Option<f64>) -> f64 {
        match previous_time {
            Some(before) if now > before && !self.previous.is_empty() => {
                let weight = (t - before) / (now - before);
                self.previous[k] + weight * (self.values[k] - self.previous[k])
            }
            _ => self.values[k],
        }
    }
}

/// Steps through every beat, recording the beat before the last (aortic pressure) and the last
/// at exact sample times from their R-waves, linearly interpolated between the two network
/// steps around each.
fn run_beats(
    mut simulation: Simulation,
    subject: &Subject,
    settings: &RunSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<SubjectRun, SimulationError> {
    let onsets = subject.onsets();
    let last = onsets.len() - 1;
    let (previous_start, last_start) = (onsets[last - 1], onsets[last]);
    let last_duration = subject.beats[last].duration_s;
    let end = last_start + last_duration;
    let dt = simulation.time_step_s();
    let interval = settings.sample_interval_s;
    let initial_volume = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    let total_steps = (end / dt).ceil() as u64;
    let report_every = (total_steps / 200).max(1);
    let mut record = BeatRecord {
        r_wave_s: last_start,
        duration_s: last_duration,
        sample_interval_s: interval,
        sites: SITES.iter().map(|s| SiteRecord { name: s.name.to_string(), ..Default::default() }).collect(),
        chambers: CHAMBERS.iter().map(|n| ChamberRecord { name: n.to_string(), ..Default::default() }).collect(),
        aortic_valve_flow_m3_s: Vec::new(),
    };
    let mut previous_beat = Vec::new();
    let samples_last = (last_duration / interval).floor() as usize;
    let samples_previous = ((last_start - previous_start) / interval).floor() as usize;
    let sample_time = |k: usize| {
        if k < samples_previous {
            previous_start + k as f64 * interval
        } else {
            last_start + (k - samples_previous) as f64 * interval
        }
    };
    let total_samples = samples_previous + samples_last;
    let mut snapshot = Snapshot::new(&simulation);
    let mut next = 0usize;
    let mut snapshot_time = None;
    for step in 1..=total_steps {
        simulation.step()?;
        let now = simulation.time_s();
        // Snapshot the step before a sample time and the step at or after it.
        if next < total_samples && now + dt >= sample_time(next) {
            let before = snapshot_time;
            snapshot.take(&simulation);
            snapshot_time = Some(now);
            while next < total_samples && sample_time(next) <= now {
                let t = sample_time(next);
                let value = |k: usize| snapshot.at(k, t, now, before);
                if next < samples_previous {
                    previous_beat.push(value(0));
                } else {
                    for (s, site) in record.sites.iter_mut().enumerate() {
                        site.pressure_pa.push(value(4 * s));
                        site.flow_m3_s.push(value(4 * s + 1));
                        site.area_m2.push(value(4 * s + 2));
                        site.wave_speed_m_s.push(value(4 * s + 3));
                    }
                    let offset = 4 * record.sites.len();
                    for (c, chamber) in record.chambers.iter_mut().enumerate() {
                        chamber.pressure_pa.push(value(offset + 2 * c));
                        chamber.volume_m3.push(value(offset + 2 * c + 1));
                    }
                    record.aortic_valve_flow_m3_s.push(value(offset + 2 * record.chambers.len()));
                }
                next += 1;
            }
        } else {
            snapshot_time = None;
        }
        if step % report_every == 0 {
            progress(step as f64 / total_steps as f64);
        }
    }
    progress(1.0);
    let final_volume = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    Ok(SubjectRun {
        last_beat: record,
        previous_beat_aortic_pressure_pa: previous_beat,
        blood_volume_drift_rel: (final_volume - initial_volume) / initial_volume,
        steps: simulation.steps(),
        elements: simulation.network().total_elements(),
        time_step_s: dt,
        max_substeps: (0..simulation.network().segments.len())
            .map(|i| simulation.substeps(circulation::SegmentId(i)))
            .max()
            .unwrap_or(1),
        element_steps_per_s: 0.0,
        stability_retries: 0,
        first_failure: None,
    })
}
