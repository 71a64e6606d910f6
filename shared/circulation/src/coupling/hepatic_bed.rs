//! The hepatic bed (the paper's Fig. 3b): the hepatic artery and the splanchnic beds feed, each
//! through Z_art, C_art and R_vb, one portal/arterial compartment C_p/a; the liver leads from it
//! to the venous compartment and through Z_ven into the hepatic vein. Ends: [arterial terminal
//! outlets…, hepatic vein inlet]. Lumped states advance by Adams–Bashforth 2 like the generic
//! bed's (the same [`LumpedBed`]).

use super::lumped::{Compartments, LumpedBed};
use super::EndState;
use crate::lumped_models::{BedInletSpec, HepaticBedSpec};

pub(crate) type HepaticBed = LumpedBed<HepaticBedSpec>;

/// Compartments: the arterial ones (one per inlet), then the portal one, then the venous one.
impl Compartments for HepaticBedSpec {
    fn inlets(&self) -> &[BedInletSpec] {
        &self.inlets
    }

    fn venous_impedance(&self) -> f64 {
        self.venous_impedance_pa_s_m3
    }

    fn downstream_initial_pressures(&self) -> Vec<f64> {
        vec![self.portal_initial_pressure_pa, self.venous_initial_pressure_pa]
    }

    fn derivatives(&self, pressures: &[f64], states: &[EndState], derivatives: &mut [f64]) {
        let n = self.inlets.len();
        let (portal, venous) = (pressures[n], pressures[n + 1]);
        let mut into_portal = 0.0;
        for (k, inlet) in self.inlets.iter().enumerate() {
            let capillary = self.inlet_resistance(inlet).flow(pressures[k], portal);
            into_portal += capillary;
            derivatives[k] = (states[k].outflow() - capillary) / inlet.compliance_m3_pa;
        }
        let liver = self.liver_flow(portal, venous);
        derivatives[n] = (into_portal - liver) / self.portal_compliance_m3_pa;
        derivatives[n + 1] = (liver + states[n].outflow()) / self.venous_compliance_m3_pa;
    }

    fn stored_volume(&self, pressures: &[f64]) -> f64 {
        let n = self.inlets.len();
        let arterial: f64 = self.inlets.iter().zip(pressures).map(|(i, p)| i.compliance_m3_pa * p).sum();
        arterial + self.portal_compliance_m3_pa * pressures[n] + self.venous_compliance_m3_pa * pressures[n + 1]
    }

    fn lumped_values(&self, pressures: &[f64], out: &mut Vec<(&'static str, f64)>) {
        let n = self.inlets.len();
        out.push(("portal_pressure_pa", pressures[n]));
        out.push(("venous_pressure_pa", pressures[n + 1]));
    }
}
