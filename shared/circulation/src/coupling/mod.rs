//! Couplings: what sits at segment ends. Each coupling owns one or more segment ends and, given
//! the outgoing characteristics there, finds the upwind states (A*, U*) the way the paper's
//! section 2.2 does for the interfaces (`eq:Wfb_condition`): the characteristic leaving the
//! segment is kept, the coupling's own law replaces the one entering it.
//!
//! Every end is seen from outside its segment: the *outward* velocity v = σU (σ = +1 at an
//! outlet, −1 at an inlet) and the outgoing characteristic ω = σU + Ψ(A), so that for all
//! couplings v* = ω − Ψ(A*) and the flow out of the segment into the coupling is A*·v*.
//! One file per coupling; the solver holds them as `Box<dyn Coupling>`.

mod coronary_bed;
mod flow;
mod generic_bed;
mod heart;
mod hepatic_bed;
mod junction;
mod lumped;
mod pressure;
mod reflection_free;
mod segment_valve;
mod windkessel;

pub(crate) use coronary_bed::CoronaryBed;
pub(crate) use flow::PrescribedFlow;
pub(crate) use generic_bed::GenericBed;
pub(crate) use heart::Heart;
pub(crate) use hepatic_bed::HepaticBed;
pub(crate) use junction::Junction;
pub(crate) use pressure::PrescribedPressure;
pub(crate) use reflection_free::ReflectionFree;
pub(crate) use segment_valve::SegmentValve;
pub(crate) use windkessel::Windkessel;

use crate::multistep::StepWeights;
use crate::tube_law::TubeLaw;

/// What a coupling knows about one of its ends before solving: the tube law there and the
/// outgoing characteristic ω = σU + Ψ(A) of the segment's trace.
#[derive(Clone, Copy, Debug)]
pub(crate) struct EndTrace {
    pub law: TubeLaw,
    pub outgoing: f64,
}

impl EndTrace {
    /// The wave speed c* of the sonic state on this end's outgoing characteristic, where the
    /// outward velocity ω − (4/b)(c − c0) equals c: the state of the largest outflow the end can
    /// deliver, A(c*)·c*. `None` when the characteristic allows no outflow at all (c* ≤ 0).
    pub fn sonic_wave_speed(&self) -> Option<f64> {
        let four_over_b = self.law.four_over_b();
        let sonic = (self.outgoing + four_over_b * self.law.reference().wave_speed_m_s) / (1.0 + four_over_b);
        (sonic > 0.0 && sonic.is_finite()).then_some(sonic)
    }

    /// The largest outflow the end can deliver on its outgoing characteristic (m³/s): A(c*)·c*
    /// at the sonic state, 0 when it allows none.
    pub fn largest_outflow(&self) -> f64 {
        self.sonic_wave_speed().map_or(0.0, |c| self.law.area_at_wave_speed(c) * c)
    }
}

/// An end with a uniform b = 1 wall (A0, c0, P0) in blood of 1060 kg/m³ and outgoing
/// characteristic `outgoing`: the couplings' unit tests' ends.
#[cfg(test)]
pub(crate) fn test_end(area0: f64, wave_speed0: f64, pressure0: f64, outgoing: f64) -> EndTrace {
    use crate::tube_law::{TubeLawExponent, WallReference};
    let reference = WallReference { area_m2: area0, wave_speed_m_s: wave_speed0, pressure_pa: pressure0 };
    EndTrace { law: TubeLaw::new(reference, TubeLawExponent::One, 1060.0), outgoing }
}

/// The upwind state at one end: area and outward velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct EndState {
    pub area: f64,
    pub outward_velocity: f64,
}

impl EndState {
    /// Flow out of the segment into the coupling.
    pub fn outflow(&self) -> f64 {
        self.area * self.outward_velocity
    }

    /// The state with wave speed c on the outgoing characteristic: A = A(c), v = ω − Ψ(c).
    pub fn at_wave_speed(trace: &EndTrace, wave_speed: f64) -> Self {
        EndState {
            area: trace.law.area_at_wave_speed(wave_speed),
            outward_velocity: trace.outgoing - trace.law.characteristic_integral_at_wave_speed(wave_speed),
        }
    }
}

/// Why a coupling could not find its state.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CouplingFailure {
    pub iterations: usize,
    pub residual: f64,
    pub reason: &'static str,
}

/// Bookkeeping a coupling reports about itself after a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CouplingDiagnostics {
    /// Largest net flow |Σ_k q_k| out of the segments into the coupling seen over the run, m³/s
    /// (junctions only: a junction stores no blood, so this is its mass imbalance).
    pub max_net_outflow_m3_s: f64,
    /// Largest throughput ½Σ_k |q_k| seen over the run, m³/s.
    pub max_throughput_m3_s: f64,
    /// Newton iterations over the run.
    pub newton_iterations: u64,
    pub solves: u64,
    /// Solves in which an end was choked at its sonic outflow (junctions only, see
    /// `junction.rs`): the system of mass and total pressure had no solution.
    pub choked_solves: u64,
}

impl CouplingDiagnostics {
    /// The largest mass imbalance relative to the largest throughput of the run.
    pub fn relative_mass_imbalance(&self) -> f64 {
        if self.max_throughput_m3_s > 0.0 {
            self.max_net_outflow_m3_s / self.max_throughput_m3_s
        } else {
            0.0
        }
    }
}

/// What couplings tell each other within a step: the heart publishes its ventricles' state for
/// the coronary beds' intramyocardial pressure. Couplings are solved in network order with the
/// heart first, so readers see this step's values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Signals {
    pub heart: Option<HeartSignals>,
}

/// The ventricles' pressures and free-wall elastances at the current step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeartSignals {
    pub left_ventricle_pressure_pa: f64,
    pub right_ventricle_pressure_pa: f64,
    pub left_ventricle_elastance_pa_m3: f64,
    pub right_ventricle_elastance_pa_m3: f64,
}

/// A model at one or more segment ends.
pub(crate) trait Coupling: Send {
    /// The upwind states at this coupling's ends at time `time`.
    fn solve(
        &mut self,
        time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        signals: &mut Signals,
    ) -> Result<(), CouplingFailure>;

    /// Advances the coupling's own lumped state over one step with the solver's multistep
    /// `weights` (the same as the segments'), given this step's end states. Couplings without
    /// state do nothing.
    fn advance(&mut self, _weights: &StepWeights, _states: &[EndState]) {}

    /// True for a boundary of the 1D network (flow enters or leaves the network here).
    fn is_boundary(&self) -> bool;

    /// Blood stored in the coupling's own compartments, m³ (for the volume balance).
    fn stored_volume(&self) -> f64 {
        0.0
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        CouplingDiagnostics::default()
    }

    /// The coupling's lumped quantities now, named with their units (for recording).
    fn lumped_values(&self, _out: &mut Vec<(&'static str, f64)>) {}
}

/// The warm start of a scalar Newton solve from one step to the next: the last solution
/// extrapolated linearly along the last change (the solution moves smoothly from step to step),
/// or the last alone where the extrapolation would fall below half of it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WarmStart {
    last: Option<f64>,
    before: Option<f64>,
}

impl WarmStart {
    pub fn guess(&self) -> Option<f64> {
        match (self.last, self.before) {
            (Some(last), Some(before)) if 2.0 * last - before > 0.5 * last => Some(2.0 * last - before),
            (last, _) => last,
        }
    }

    pub fn record(&mut self, solution: f64) {
        self.before = self.last;
        self.last = Some(solution);
    }
}

/// Scaled residual below which a coupling's Newton iteration has converged. Residuals are
/// scaled by A0·c0 for flows and ρc0² for pressures, so this is far below anything physical and
/// only a few hundred ulps above round-off.
pub(crate) const NEWTON_TOLERANCE: f64 = 1e-13;
pub(crate) const NEWTON_MAX_ITERATIONS: usize = 50;

/// Scalar Newton on the wave speed c for f(c) = 0, with f and f' given by `residual`; starts
/// at `guess`, stops once |f| ≤ NEWTON_TOLERANCE·`scale`, damps steps to keep c > 0. Returns
/// the root and the number of residual evaluations.
pub(crate) fn newton_on_wave_speed(
    guess: f64,
    scale: f64,
    mut residual: impl FnMut(f64) -> (f64, f64),
) -> Result<(f64, usize), CouplingFailure> {
    let mut wave_speed = guess;
    for iteration in 1..=NEWTON_MAX_ITERATIONS {
        let (f, df) = residual(wave_speed);
        if !(f.is_finite() && df.is_finite()) {
            return Err(CouplingFailure { iterations: iteration, residual: f, reason: "non-finite residual" });
        }
        if f.abs() <= NEWTON_TOLERANCE * scale {
            return Ok((wave_speed, iteration));
        }
        if df == 0.0 {
            return Err(CouplingFailure { iterations: iteration, residual: f, reason: "singular Newton step" });
        }
        let mut step = -f / df;
        while wave_speed + step <= 0.0 {
            step *= 0.5;
        }
        wave_speed += step;
    }
    let (f, _) = residual(wave_speed);
    Err(CouplingFailure { iterations: NEWTON_MAX_ITERATIONS, residual: f, reason: "Newton did not converge" })
}
