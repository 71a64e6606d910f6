//! How a subject is run: the named presets (the paper's two discretizations and our fast ones),
//! the time stepping each uses, and the one check of a time step that every entry point (study
//! file, command line, farm job) applies.
//!
//! - `paper-train`, `paper-test`: the paper's orders (3/2, 4/3), ⌈0.5 L⌉ elements of the subject's
//!   lengths, one fixed Δt for all (2·10⁻⁶ s, 0.5·10⁻⁶ s).
//! - `fast-train`, `fast-test`: the same orders and element rule, and Δt chosen per subject from
//!   its own stability estimate at [`FAST_BOUNDS`] (faster waves in stiffer subjects mean smaller
//!   steps), with local time stepping, in three phases: the beats before the two recorded ones
//!   settle the circulation at orders 1/1 and the cheapest stable AB2 plan ([`FAST_SETTLE`]);
//!   most of the beat before the last (recorded for the periodicity check, and where the waves
//!   settle on the preset's mesh) runs at the preset's orders and the cheapest stable AB2 plan
//!   ([`FAST_PREVIOUS`]); from 0.25 s before the last beat, the one analysed, the run goes on at
//!   the cheapest stable AB3 plan of at most the recording interval ([`FAST_RECORD`]), whose
//!   phase error is far below the timings' tolerance.

use anatomy::Mesh;
use circulation::{segment_stable_time_steps, Network, StabilityBounds, TimeScheme};

/// The flow the stability estimate must allow for: 250 mmHg anywhere (above the 200 mmHg of the
/// acceptance filter: rejected subjects are simulated too) and 1 m/s, at the full AB2 limit.
pub const STABILITY_LIMIT: StabilityBounds =
    StabilityBounds { peak_pressure_pa: 250.0 * MMHG_PA, peak_velocity_m_s: 1.0, safety_factor: 1.0 };

/// The fast presets' bounds: [`STABILITY_LIMIT`] at 90 % of the AB2 limit.
pub const FAST_BOUNDS: StabilityBounds = StabilityBounds { safety_factor: 0.9, ..STABILITY_LIMIT };

/// The fast presets' settling phase (every beat before the last two): orders 1/1 and AB2, whose
/// Courant limit is twice AB3's, at the cheapest plan the stability estimate allows (up to
/// 5·10⁻⁴ s). Only the state it reaches matters: the recorded beats start from it, and the
/// lumped states it carries over hardly depend on the orders.
pub const FAST_SETTLE: Phase =
    Phase { scheme: TimeScheme::AdamsBashforth2, largest_step_s: 5.0e-4, orders: Some((1, 1)), lead_s: 0.0 };

/// The fast presets' beat before the last, from 20 ms before its onset: the preset's orders, AB2
/// at the cheapest stable plan. Its aortic pressure only checks periodicity (to 0.3 %).
pub const FAST_PREVIOUS: Phase =
    Phase { scheme: TimeScheme::AdamsBashforth2, largest_step_s: 5.0e-4, orders: None, lead_s: 0.02 };

/// The fast presets' last beat, the one analysed: AB3 at the cheapest stable plan of at most
/// the recording interval. AB2 there would need ≤ 3·10⁻⁵ s: its phase error grows as Δt², and at
/// 5·10⁻⁵ s the upstrokes of a subject at HR 151 arrived up to 0.2 ms early, 0.08 ms for the
/// baseline; AB3's is smaller by a factor of order ωΔt. It starts 0.25 s before the last
/// beat's onset: starting it 20 ms before moved the aortic root's foot (the valve opening, every
/// PTT's reference) of subject 145 of seed 777 by 0.13 ms and a femoral foot of subject 188 by
/// as much, to 0.16 and 0.12 ms from paper-train's timings; from 0.1 s before they were within
/// 0.07 ms, from 0.25 s as close as with the whole beat before the last at AB3 (0.044 and
/// 0.058 ms). With second-order valves (2026-12-23) from 0.25 s 0.010 and 0.007 ms, from 20 ms
/// still 0.037 and 0.109 ms (docs/model.md).
pub const FAST_RECORD: Phase =
    Phase { scheme: TimeScheme::AdamsBashforth3, largest_step_s: SAMPLE_INTERVAL_S, orders: None, lead_s: 0.25 };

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
    LockstepTrain,
    LockstepTest,
}

impl Preset {
    pub const ALL: [Preset; 6] = [
        Preset::PaperTrain,
        Preset::PaperTest,
        Preset::FastTrain,
        Preset::FastTest,
        Preset::LockstepTrain,
        Preset::LockstepTest,
    ];

    /// Whether the preset's subjects can run in lockstep batches ([`crate::run_subjects`]): the
    /// lockstep presets, whose subjects share one mesh and substep plan.
    pub fn steps_in_lockstep(self) -> bool {
        matches!(self.settings().time_stepping, TimeStepping::Lockstep { .. })
    }

    /// The preset's name in study files, job specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::PaperTrain => "paper-train",
            Preset::PaperTest => "paper-test",
            Preset::FastTrain => "fast-train",
            Preset::FastTest => "fast-test",
            Preset::LockstepTrain => "lockstep-train",
            Preset::LockstepTest => "lockstep-test",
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
            Preset::FastTrain => {
                "orders 3/2, Δt per subject with local time stepping (AB2 to settle, AB3 for the last beat)"
            }
            Preset::FastTest => {
                "orders 4/3, Δt per subject with local time stepping (AB2 to settle, AB3 for the last beat)"
            }
            Preset::LockstepTrain => {
                "fast-train with the baseline's substep plan for every subject, for lockstep batches (about twice \
                 fast-train's cost today)"
            }
            Preset::LockstepTest => {
                "fast-test with the baseline's substep plan for every subject, for lockstep batches (about twice \
                 fast-test's cost today)"
            }
        }
    }

    pub fn settings(self) -> RunSettings {
        let fixed = |time_step_s| TimeStepping::Fixed { time_step_s };
        let per_subject = TimeStepping::PerSubject {
            bounds: FAST_BOUNDS,
            settle: FAST_SETTLE,
            previous: FAST_PREVIOUS,
            record: FAST_RECORD,
            max_substeps: FAST_MAX_SUBSTEPS,
            retries: FAST_RETRIES,
        };
        let lockstep = TimeStepping::Lockstep {
            bounds: FAST_BOUNDS,
            settle: FAST_SETTLE,
            previous: FAST_PREVIOUS,
            record: FAST_RECORD,
            max_substeps: FAST_MAX_SUBSTEPS,
            retries: FAST_RETRIES,
        };
        let (mesh, time_stepping) = match self {
            Preset::PaperTrain => (Mesh::PAPER_TRAIN, fixed(2.0e-6)),
            Preset::PaperTest => (Mesh::PAPER_TEST, fixed(0.5e-6)),
            Preset::FastTrain => (Mesh::PAPER_TRAIN, per_subject),
            Preset::FastTest => (Mesh::PAPER_TEST, per_subject),
            Preset::LockstepTrain => (Mesh::PAPER_TRAIN, lockstep),
            Preset::LockstepTest => (Mesh::PAPER_TEST, lockstep),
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
    /// One Δt for every segment, as the paper (AB2).
    Fixed { time_step_s: f64 },
    /// From the subject's own network: in each phase, the cheapest network step of at most the
    /// phase's largest with local time stepping under `bounds` (at most `max_substeps` per
    /// segment). A run that fails anyway is run again with every phase's largest step halved,
    /// up to `retries` times.
    PerSubject {
        bounds: StabilityBounds,
        /// Every beat before the beat before the last.
        settle: Phase,
        /// The beat before the last (recorded for the periodicity check).
        previous: Phase,
        /// The last beat, the one analysed.
        record: Phase,
        max_substeps: u32,
        retries: u32,
    },
    /// As `PerSubject` (the same mesh: the paper's element rule on the subject's own lengths),
    /// but every subject shares the baseline subject's substeps (each segment's, per phase: the
    /// settling phase's on its orders, and the record phase's for both recorded beats) and
    /// takes, in each phase, the largest network step at which its own segments are stable with
    /// them ([`circulation::time_step_for_substeps`]): a function of the subject alone, so that
    /// a subject gives the same numbers alone and in any lane of a lockstep batch
    /// ([`crate::run_subjects`]). A run that fails is run again at half its steps (the substeps
    /// stay), up to `retries` times.
    Lockstep { bounds: StabilityBounds, settle: Phase, previous: Phase, record: Phase, max_substeps: u32, retries: u32 },
}

/// The time stepping of one phase of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phase {
    pub scheme: TimeScheme,
    pub largest_step_s: f64,
    /// Polynomial orders (arteries, veins) for this phase instead of the preset's (the same
    /// element counts); the solution is carried over exactly at the change.
    pub orders: Option<(usize, usize)>,
    /// The phase starts at the first network step that ends later than `lead_s` before the
    /// onset of its first beat (the settling phase starts the run, and ignores it).
    pub lead_s: f64,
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
            TimeStepping::PerSubject { .. } | TimeStepping::Lockstep { .. } => {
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
        let stable = segment_stable_time_steps(network, &STABILITY_LIMIT, TimeScheme::AdamsBashforth2);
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
