//! How a subject is run: the named presets (the paper's two discretizations and our fast ones),
//! the time stepping each uses, and the one check of a time step that every entry point (study
//! file, command line, farm job) applies.
//!
//! - `paper-train`, `paper-test`: the paper's orders (3/2, 4/3), ⌈0.5 L⌉ elements of the subject's
//!   lengths, one fixed Δt for all (2·10⁻⁶ s, 0.5·10⁻⁶ s).
//! - `fast-train`, `fast-test`: the same orders, element counts from the baseline lengths (so every
//!   subject of a study has one mesh structure), and Δt chosen per subject: the cheapest network
//!   step of at most [`FAST_LARGEST_STEP_S`] with local time stepping, from the subject's own
//!   stability estimate at [`FAST_BOUNDS`] (faster waves in stiffer subjects mean smaller steps).

use anatomy::{ElementLengths, Mesh};
use circulation::{segment_stable_time_steps, Network, StabilityBounds};

/// The flow the stability estimate must allow for: 250 mmHg anywhere (above the 200 mmHg of the
/// acceptance filter: rejected subjects are simulated too) and 1 m/s, at the full AB2 limit.
pub const STABILITY_LIMIT: StabilityBounds =
    StabilityBounds { peak_pressure_pa: 250.0 * MMHG_PA, peak_velocity_m_s: 1.0, safety_factor: 1.0 };

/// The fast presets' bounds: [`STABILITY_LIMIT`] at 90 % of the AB2 limit.
pub const FAST_BOUNDS: StabilityBounds = StabilityBounds { safety_factor: 0.9, ..STABILITY_LIMIT };

/// The largest network step of the fast presets, set by accuracy rather than stability: AB2's
/// phase error grows as Δt², and at 10⁻⁴ s (where most of the network would still be stable) the
/// baseline's femoral upstroke arrived 0.19 ms early by the single-rate runs' Δt² extrapolation
/// (0.23 ms measured with local time stepping); at 5·10⁻⁵ s it is 0.05 ms. Half the recording
/// interval, so every sample sits at the same phase between two network steps.
pub const FAST_LARGEST_STEP_S: f64 = 5.0e-5;

/// The most substeps a segment takes within a network step in the fast presets.
pub const FAST_MAX_SUBSTEPS: u32 = 32;

/// How many times a fast run that fails is run again, each time at half the network step.
pub const FAST_RETRIES: u32 = 3;

const MMHG_PA: f64 = 133.322_387_415;

/// The recording interval of the final beat in every preset.
pub const SAMPLE_INTERVAL_S: f64 = 1.0e-4;

/// A named way of running a subject.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    PaperTrain,
    PaperTest,
    FastTrain,
    FastTest,
}

impl Preset {
    pub const ALL: [Preset; 4] = [Preset::PaperTrain, Preset::PaperTest, Preset::FastTrain, Preset::FastTest];

    /// The preset's name in study files, job specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::PaperTrain => "paper-train",
            Preset::PaperTest => "paper-test",
            Preset::FastTrain => "fast-train",
            Preset::FastTest => "fast-test",
        }
    }

    pub fn from_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    /// One line for help texts.
    pub fn description(self) -> &'static str {
        match self {
            Preset::PaperTrain => "the paper's training set: orders 3/2, Δt 2·10⁻⁶ s",
            Preset::PaperTest => "the paper's test set: orders 4/3, Δt 0.5·10⁻⁶ s",
            Preset::FastTrain => "orders 3/2, Δt per subject with local time stepping",
            Preset::FastTest => "orders 4/3, Δt per subject with local time stepping",
        }
    }

    pub fn settings(self) -> RunSettings {
        let fixed = |time_step_s| TimeStepping::Fixed { time_step_s };
        let per_subject = TimeStepping::PerSubject {
            bounds: FAST_BOUNDS,
            largest_step_s: FAST_LARGEST_STEP_S,
            max_substeps: FAST_MAX_SUBSTEPS,
            retries: FAST_RETRIES,
        };
        let baseline_counts = |mesh: Mesh| Mesh { element_lengths: ElementLengths::Baseline, ..mesh };
        let (mesh, time_stepping) = match self {
            Preset::PaperTrain => (Mesh::PAPER_TRAIN, fixed(2.0e-6)),
            Preset::PaperTest => (Mesh::PAPER_TEST, fixed(0.5e-6)),
            Preset::FastTrain => (baseline_counts(Mesh::PAPER_TRAIN), per_subject),
            Preset::FastTest => (baseline_counts(Mesh::PAPER_TEST), per_subject),
        };
        RunSettings { preset: self, mesh, time_stepping, sample_interval_s: SAMPLE_INTERVAL_S }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a run chooses its time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStepping {
    /// One Δt for every segment, as the paper.
    Fixed { time_step_s: f64 },
    /// The cheapest network step of at most `largest_step_s` with local time stepping under
    /// `bounds` (at most `max_substeps` per segment), from the subject's own network; a run that
    /// fails anyway is run again at half the step, up to `retries` times.
    PerSubject { bounds: StabilityBounds, largest_step_s: f64, max_substeps: u32, retries: u32 },
}

/// Everything that says how a subject is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    pub preset: Preset,
    pub mesh: Mesh,
    pub time_stepping: TimeStepping,
    /// Recording interval of the final beat.
    pub sample_interval_s: f64,
}

impl RunSettings {
    /// The paper's training discretization: orders 3/2, Δt = 2·10⁻⁶ s.
    pub fn paper_train() -> Self {
        Preset::PaperTrain.settings()
    }

    /// The paper's test discretization: orders 4/3, Δt = 0.5·10⁻⁶ s.
    pub fn paper_test() -> Self {
        Preset::PaperTest.settings()
    }

    /// The settings with a fixed Δt other than the preset's (a quick look, a smoke study). Only
    /// fixed-step presets take one, and only a positive Δt of at most the recording interval:
    /// the reason otherwise, without the caller's name for the field.
    pub fn with_time_step(self, time_step_s: f64) -> Result<RunSettings, String> {
        match self.time_stepping {
            TimeStepping::Fixed { .. } => {}
            TimeStepping::PerSubject { .. } => {
                return Err(format!(
                    "{} chooses its time step for each subject; a fixed time step applies only to {} and {}",
                    self.preset,
                    Preset::PaperTrain,
                    Preset::PaperTest
                ))
            }
        }
        if !(time_step_s.is_finite() && time_step_s > 0.0 && time_step_s <= self.sample_interval_s) {
            return Err(format!(
                "{time_step_s} s — expected a positive time step of at most the recording interval, {} s",
                self.sample_interval_s
            ));
        }
        Ok(RunSettings { time_stepping: TimeStepping::Fixed { time_step_s }, ..self })
    }

    /// Whether a fixed Δt is within the AB2 stability limit of `network` at [`STABILITY_LIMIT`]:
    /// the reason (naming the segment that sets the limit) if it is not. Per-subject time
    /// stepping always is.
    pub fn check_stability(&self, network: &Network) -> Result<(), String> {
        let TimeStepping::Fixed { time_step_s } = self.time_stepping else { return Ok(()) };
        let stable = segment_stable_time_steps(network, &STABILITY_LIMIT);
        let Some((index, &limit)) = stable.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) else {
            return Ok(());
        };
        if time_step_s > limit {
            let segment = &network.segments[index];
            return Err(format!(
                "{time_step_s:e} s is above the stability limit of {} for this subject, {limit:.2e} s (second-order \
                 Adams–Bashforth at order {} in segment {}, {} mm per element, at up to 250 mmHg); stiffer subjects \
                 need smaller steps still: use {} or {}, which choose the step for each subject",
                self.preset,
                segment.order,
                segment.name,
                format_args!("{:.1}", 1000.0 * segment.length_m / segment.elements as f64),
                Preset::FastTrain,
                Preset::FastTest
            ));
        }
        Ok(())
    }
}
