//! Pieces shared by the vascular-bed couplings: the impedance end condition and the
//! Adams–Bashforth step of a vector of lumped states.

use crate::multistep::StepWeights;

use super::{newton_on_wave_speed, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, WarmStart};

/// The state at a segment end joined through an impedance Z to a compartment at pressure
/// p_c: Z·(A v) = p(c) − p_c, A v the flow out of the segment (negative into a vein). Newton in
/// the wave speed from `guess`; returns the state, its wave speed and the iterations.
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
    let (c, iterations) = newton_on_wave_speed(guess.unwrap_or(reference.wave_speed_m_s), scale, |c| {
        let area = law.area_at_wave_speed(c);
        let v = trace.outgoing - law.characteristic_integral_at_wave_speed(c);
        let g = impedance * area * v - (law.pressure_at_wave_speed(c) - compartment_pressure);
        (g, law.four_over_b() * (impedance * area / c * (v - c) - density * c))
    })?;
    Ok((EndState::at_wave_speed(trace, c), c, iterations))
}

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
