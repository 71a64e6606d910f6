//! The generic vascular bed (the paper's Fig. 3a and `eq:partven`): each arterial terminal feeds
//! its own arterial compartment through Z_art (like a windkessel's R1); the compartments drain
//! through the pressure-dependent R_vb into one venous compartment, which feeds a vein through
//! Z_ven. Ends: [arterial terminal outlets…, vein inlet].
//!
//! Every end solves Z·(A v) = p(c) − p_compartment in the wave speed (at the vein inlet A v < 0
//! is the flow into the vein). The compartments, C_art dp_art/dt = q_art − q_cap and
//! C_ven dp_ven/dt = Σ q_cap − q_ven, advance by second-order Adams–Bashforth (the paper: forward
//! Euler) in step with the 1D solution, which conserves volume to round-off.

use super::lumped::{solve_impedance_ends, LumpedIntegrator};
use crate::multistep::StepWeights;

use super::{Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, WarmStart};
use crate::heart::GenericBedSpec;

pub(crate) struct GenericBed {
    spec: GenericBedSpec,
    /// The arterial compartments' pressures, then the venous one.
    pressures: Vec<f64>,
    derivatives: Vec<f64>,
    integrator: LumpedIntegrator,
    warm_starts: Vec<WarmStart>,
    diagnostics: CouplingDiagnostics,
}

impl GenericBed {
    pub fn new(spec: GenericBedSpec) -> Self {
        let n = spec.inlets.len();
        let mut pressures: Vec<f64> = spec.inlets.iter().map(|i| i.initial_pressure_pa).collect();
        pressures.push(spec.venous_initial_pressure_pa);
        GenericBed {
            pressures,
            derivatives: vec![0.0; n + 1],
            integrator: LumpedIntegrator::default(),
            warm_starts: vec![WarmStart::default(); n + 1],
            diagnostics: CouplingDiagnostics::default(),
            spec,
        }
    }
}

impl Coupling for GenericBed {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let n = self.spec.inlets.len();
        let conditions = (0..=n).map(|k| {
            let impedance =
                if k < n { self.spec.inlets[k].impedance_pa_s_m3 } else { self.spec.venous_impedance_pa_s_m3 };
            (impedance, self.pressures[k])
        });
        solve_impedance_ends(ends, states, conditions, &mut self.warm_starts, &mut self.diagnostics)
    }

    fn advance(&mut self, weights: &StepWeights, states: &[EndState]) {
        let n = self.spec.inlets.len();
        let venous = self.pressures[n];
        let mut capillary_total = 0.0;
        for k in 0..n {
            let inlet = &self.spec.inlets[k];
            let capillary = self.spec.capillary_flow(inlet, self.pressures[k], venous);
            capillary_total += capillary;
            self.derivatives[k] = (states[k].outflow() - capillary) / inlet.compliance_m3_pa;
        }
        // states[n].outflow() is the flow out of the vein into the bed: −q_ven.
        self.derivatives[n] = (capillary_total + states[n].outflow()) / self.spec.venous_compliance_m3_pa;
        self.integrator.step(&mut self.pressures, &self.derivatives, weights);
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn stored_volume(&self) -> f64 {
        let n = self.spec.inlets.len();
        let arterial: f64 = self.spec.inlets.iter().zip(&self.pressures).map(|(i, p)| i.compliance_m3_pa * p).sum();
        arterial + self.spec.venous_compliance_m3_pa * self.pressures[n]
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }

    fn lumped_values(&self, out: &mut Vec<(&'static str, f64)>) {
        out.push(("arterial_pressure_pa", self.pressures[0]));
        out.push(("venous_pressure_pa", self.pressures[self.spec.inlets.len()]));
    }
}
