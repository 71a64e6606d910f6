//! What the vascular-bed couplings share: the impedance end condition, the Adams–Bashforth step
//! of a vector of lumped states, and [`LumpedBed`], the one coupling behind the generic and
//! hepatic beds, each of which only says what its compartments are ([`Compartments`]).

use crate::lumped_models::BedInletSpec;
use crate::multistep::StepWeights;

use super::{
    newton_on_wave_speed, Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, WarmStart,
};

/// The state at a segment end joined through an impedance Z to a compartment at pressure
/// p_c: Z·(A v) = p(c) − p_c, A v the flow out of the segment (negative into a vein). Newton in
/// the wave speed from `guess`; returns the state, its wave speed and the iterations.
///
/// The tube law has a floor: as the area goes to zero (c → 0) the pressure falls to
/// p(0) = p_ref − ρc0²·(2/b), and no state lies below it. A compartment below that floor draws
/// the end towards collapse, where the condition has no state (found at the beds of sampled
/// subjects with arterial stiffness factors α ≈ 0.15, wave speeds a seventh of the baseline's,
/// in their first beat); when Newton fails so, the error says it, with the shortfall
/// p(0) − p_c as its residual.
pub(crate) fn impedance_end(
    trace: &EndTrace,
    impedance: f64,
    compartment_pressure: f64,
    guess: Option<f64>,
) -> Result<(EndState, f64, usize), CouplingFailure> {
    let law = trace.law;
    let reference = *law.reference();
    let density = law.density_kg_m3();
    let scale = density * reference.wave_speed_m_s * reference.wave_speed_m_s;
    let solved = newton_on_wave_speed(guess.unwrap_or(reference.wave_speed_m_s), scale, |c| {
        let area = law.area_at_wave_speed(c);
        let v = trace.outgoing - law.characteristic_integral_at_wave_speed(c);
        let g = impedance * area * v - (law.pressure_at_wave_speed(c) - compartment_pressure);
        (g, law.four_over_b() * (impedance * area / c * (v - c) - density * c))
    });
    let (c, iterations) = solved.map_err(|failure| {
        let floor = law.pressure_at_wave_speed(0.0);
        if compartment_pressure < floor {
            CouplingFailure { residual: floor - compartment_pressure, reason: BELOW_TUBE_LAW_FLOOR, ..failure }
        } else {
            failure
        }
    })?;
    Ok((EndState::at_wave_speed(trace, c), c, iterations))
}

/// Why an impedance end has no state when its compartment lies below the tube law's floor.
pub(crate) const BELOW_TUBE_LAW_FLOOR: &str =
    "no solution: the compartment's pressure is below the lowest pressure this segment end can have \
     (its tube law at zero area), so the end would have to collapse to meet it; the flow here is beyond what \
     the 1D model represents (the residual is the shortfall, Pa)";

/// Solves every end of a bed through its (impedance, compartment pressure), warm-started from
/// `warm_starts`, counting the work in `diagnostics`.
pub(crate) fn solve_impedance_ends(
    ends: &[EndTrace],
    states: &mut [EndState],
    conditions: impl IntoIterator<Item = (f64, f64)>,
    warm_starts: &mut [WarmStart],
    diagnostics: &mut CouplingDiagnostics,
) -> Result<(), CouplingFailure> {
    for (k, (impedance, pressure)) in conditions.into_iter().enumerate() {
        let (state, c, iterations) = impedance_end(&ends[k], impedance, pressure, warm_starts[k].guess())?;
        warm_starts[k].record(c);
        diagnostics.newton_iterations += iterations as u64;
        states[k] = state;
    }
    diagnostics.solves += 1;
    Ok(())
}

/// Adams–Bashforth for lumped states y' = f with the solver's weights; keeps the last two f.
#[derive(Clone, Debug, Default)]
pub(crate) struct LumpedIntegrator {
    previous: Vec<f64>,
    earlier: Vec<f64>,
}

impl LumpedIntegrator {
    pub fn step(&mut self, states: &mut [f64], derivatives: &[f64], weights: &StepWeights) {
        if self.previous.len() != derivatives.len() {
            self.previous = vec![0.0; derivatives.len()];
            self.earlier = vec![0.0; derivatives.len()];
        }
        for (k, (y, f)) in states.iter_mut().zip(derivatives).enumerate() {
            *y += weights.increment_factored(*f, self.previous[k], self.earlier[k]);
        }
        std::mem::swap(&mut self.previous, &mut self.earlier);
        self.previous.copy_from_slice(derivatives);
    }
}

/// What one vascular bed is: its compartments and how they feed each other. Every bed has one
/// arterial compartment per inlet (in the inlets' order, each behind its end's impedance), then
/// compartments of its own, the venous one last (behind the vein's end). [`LumpedBed`] does the
/// rest for every bed alike: the impedance end conditions, the Adams–Bashforth step, the stored
/// volume and the diagnostics.
pub(crate) trait Compartments: Send {
    /// The arterial inlets, one end and one compartment each.
    fn inlets(&self) -> &[BedInletSpec];
    /// Z_ven, between the venous compartment and the vein's end (the last end).
    fn venous_impedance(&self) -> f64;
    /// The initial pressures of the compartments after the arterial ones, the venous one last.
    fn downstream_initial_pressures(&self) -> Vec<f64>;
    /// dp/dt of every compartment, given their pressures and the flows out of the ends' segments.
    fn derivatives(&self, pressures: &[f64], states: &[EndState], derivatives: &mut [f64]);
    /// The volume held above zero pressure: Σ C p.
    fn stored_volume(&self, pressures: &[f64]) -> f64;
    /// The named lumped values a probe may read.
    fn lumped_values(&self, pressures: &[f64], out: &mut Vec<(&'static str, f64)>);
}

/// A vascular bed of compartments `S` between arterial terminals and a vein.
pub(crate) struct LumpedBed<S: Compartments> {
    spec: S,
    pressures: Vec<f64>,
    derivatives: Vec<f64>,
    integrator: LumpedIntegrator,
    warm_starts: Vec<WarmStart>,
    diagnostics: CouplingDiagnostics,
}

impl<S: Compartments> LumpedBed<S> {
    pub fn new(spec: S) -> Self {
        let mut pressures: Vec<f64> = spec.inlets().iter().map(|i| i.initial_pressure_pa).collect();
        pressures.extend(spec.downstream_initial_pressures());
        LumpedBed {
            derivatives: vec![0.0; pressures.len()],
            pressures,
            integrator: LumpedIntegrator::default(),
            warm_starts: vec![WarmStart::default(); spec.inlets().len() + 1],
            diagnostics: CouplingDiagnostics::default(),
            spec,
        }
    }
}

impl<S: Compartments> Coupling for LumpedBed<S> {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let venous = *self.pressures.last().expect("a bed has a venous compartment");
        let conditions = self
            .spec
            .inlets()
            .iter()
            .zip(&self.pressures)
            .map(|(inlet, &pressure)| (inlet.impedance_pa_s_m3, pressure))
            .chain([(self.spec.venous_impedance(), venous)]);
        solve_impedance_ends(ends, states, conditions, &mut self.warm_starts, &mut self.diagnostics)
    }

    fn advance(&mut self, weights: &StepWeights, states: &[EndState]) {
        self.spec.derivatives(&self.pressures, states, &mut self.derivatives);
        self.integrator.step(&mut self.pressures, &self.derivatives, weights);
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn stored_volume(&self) -> f64 {
        self.spec.stored_volume(&self.pressures)
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }

    fn lumped_values(&self, out: &mut Vec<(&'static str, f64)>) {
        self.spec.lumped_values(&self.pressures, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tube_law::{TubeLaw, TubeLawExponent, WallReference};

    /// A compliant arterial end (c0 = 0.8 m/s, as at α ≈ 0.15) drawing into a compartment.
    fn compliant_end(outgoing: f64) -> EndTrace {
        let reference = WallReference { area_m2: 3e-6, wave_speed_m_s: 0.8, pressure_pa: 666.611937075 };
        EndTrace { law: TubeLaw::new(reference, TubeLawExponent::One, 1060.0), outgoing }
    }

    #[test]
    fn an_impedance_end_above_the_floor_is_solved() {
        let trace = compliant_end(0.1);
        let impedance = 1e9;
        let (state, c, _) = impedance_end(&trace, impedance, 0.0, None).expect("a solution exists");
        let g = impedance * state.area * state.outward_velocity - (trace.law.pressure(state.area) - 0.0);
        assert!(g.abs() <= 1e-9, "residual {g} Pa at c = {c}");
    }

    #[test]
    fn a_compartment_below_the_tube_laws_floor_is_reported_as_collapse() {
        let trace = compliant_end(0.1);
        let floor = trace.law.pressure_at_wave_speed(0.0);
        let failure = impedance_end(&trace, 1e9, floor - 250.0, None).expect_err("below the floor: no state");
        assert_eq!(failure.reason, BELOW_TUBE_LAW_FLOOR);
        assert!((failure.residual - 250.0).abs() < 1e-9, "the shortfall: {}", failure.residual);
        assert!(failure.reason.contains("collapse"));
    }
}
