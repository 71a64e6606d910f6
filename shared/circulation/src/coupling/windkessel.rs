//! The three-element windkessel: R1 between the segment end and the compliance C, which drains
//! through R2 to the outflow pressure. At the end, R1·A*v* = p(c*) − p_C; in the wave speed the
//! residual g(c) = R1·A v − p + p_C has g' = (4/b)[R1 (A/c)(v − c) − ρc] < 0, a unique root. In
//! the compliance C dp_C/dt = q − (p_C − p_out)/R2, integrated by its own second-order
//! Adams–Bashforth.

use crate::multistep::StepWeights;

use super::{newton_on_wave_speed, Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals};
use crate::boundary::WindkesselSpec;

pub(crate) struct Windkessel {
    spec: WindkesselSpec,
    compliance_pressure: f64,
    /// The derivative one and two steps back.
    previous_derivatives: [f64; 2],
    last_wave_speed: Option<f64>,
    diagnostics: CouplingDiagnostics,
}

impl Windkessel {
    pub fn new(spec: WindkesselSpec, initial_pressure: f64) -> Self {
        Windkessel {
            compliance_pressure: spec.initial_pressure_pa.unwrap_or(initial_pressure),
            spec,
            previous_derivatives: [0.0; 2],
            last_wave_speed: None,
            diagnostics: CouplingDiagnostics::default(),
        }
    }
}

impl Coupling for Windkessel {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let trace = &ends[0];
        let law = trace.law;
        let reference = *law.reference();
        let r1 = self.spec.r1_pa_s_m3;
        let pc = self.compliance_pressure;
        let density = law.density_kg_m3();
        let guess = self.last_wave_speed.unwrap_or(reference.wave_speed_m_s);
        let scale = density * reference.wave_speed_m_s * reference.wave_speed_m_s;
        let (wave_speed, iterations) = newton_on_wave_speed(guess, scale, |c| {
            let area = law.area_at_wave_speed(c);
            let v = trace.outgoing - law.characteristic_integral_at_wave_speed(c);
            let g = r1 * area * v - (law.pressure_at_wave_speed(c) - pc);
            (g, law.four_over_b() * (r1 * area / c * (v - c) - density * c))
        })?;
        self.last_wave_speed = Some(wave_speed);
        self.diagnostics.newton_iterations += iterations as u64;
        self.diagnostics.solves += 1;
        states[0] = EndState::at_wave_speed(trace, wave_speed);
        Ok(())
    }

    fn advance(&mut self, weights: &StepWeights, states: &[EndState]) {
        let spec = &self.spec;
        let inflow = states[0].outflow();
        let derivative =
            (inflow - (self.compliance_pressure - spec.outflow_pressure_pa) / spec.r2_pa_s_m3) / spec.compliance_m3_pa;
        self.compliance_pressure +=
            weights.increment_factored(derivative, self.previous_derivatives[0], self.previous_derivatives[1]);
        self.previous_derivatives = [derivative, self.previous_derivatives[0]];
    }

    fn is_boundary(&self) -> bool {
        true
    }

    fn stored_volume(&self) -> f64 {
        self.spec.compliance_m3_pa * self.compliance_pressure
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }
}
