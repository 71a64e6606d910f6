//! The generic vascular bed (the paper's Fig. 3a and `eq:partven`): each arterial terminal feeds
//! its own arterial compartment through Z_art (like a windkessel's R1); the compartments drain
//! through the pressure-dependent R_vb into one venous compartment, which feeds a vein through
//! Z_ven. Ends: [arterial terminal outlets…, vein inlet].
//!
//! Every end solves Z·(A v) = p(c) − p_compartment in the wave speed (at the vein inlet A v < 0
//! is the flow into the vein). The compartments, C_art dp_art/dt = q_art − q_cap and
//! C_ven dp_ven/dt = Σ q_cap − q_ven, advance by second-order Adams–Bashforth (the paper: forward
//! Euler) in step with the 1D solution, which conserves volume to round-off.

use super::lumped::{Compartments, LumpedBed};
use super::EndState;
use crate::lumped_models::{BedInletSpec, GenericBedSpec};

pub(crate) type GenericBed = LumpedBed<GenericBedSpec>;

/// Compartments: the arterial ones (one per inlet), then the venous one.
impl Compartments for GenericBedSpec {
    fn inlets(&self) -> &[BedInletSpec] {
        &self.inlets
    }

    fn venous_impedance(&self) -> f64 {
        self.venous_impedance_pa_s_m3
    }

    fn downstream_initial_pressures(&self) -> Vec<f64> {
        vec![self.venous_initial_pressure_pa]
    }

    fn derivatives(&self, pressures: &[f64], states: &[EndState], derivatives: &mut [f64]) {
        let n = self.inlets.len();
        let venous = pressures[n];
        let mut capillary_total = 0.0;
        for (k, inlet) in self.inlets.iter().enumerate() {
            let capillary = self.capillary_flow(inlet, pressures[k], venous);
            capillary_total += capillary;
            derivatives[k] = (states[k].outflow() - capillary) / inlet.compliance_m3_pa;
        }
        // states[n].outflow() is the flow out of the vein into the bed: −q_ven.
        derivatives[n] = (capillary_total + states[n].outflow()) / self.venous_compliance_m3_pa;
    }

    fn stored_volume(&self, pressures: &[f64]) -> f64 {
        let n = self.inlets.len();
        let arterial: f64 = self.inlets.iter().zip(pressures).map(|(i, p)| i.compliance_m3_pa * p).sum();
        arterial + self.venous_compliance_m3_pa * pressures[n]
    }

    fn lumped_values(&self, pressures: &[f64], out: &mut Vec<(&'static str, f64)>) {
        out.push(("arterial_pressure_pa", pressures[0]));
        out.push(("venous_pressure_pa", pressures[self.inlets.len()]));
    }
}
