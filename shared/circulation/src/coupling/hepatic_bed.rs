//! The hepatic bed (the paper's Fig. 3b): the hepatic artery and the splanchnic beds feed, each
//! through Z_art, C_art and R_vb, one portal/arterial compartment C_p/a; the liver leads from it
//! to the venous compartment and through Z_ven into the hepatic vein. Ends: [arterial terminal
//! outlets…, hepatic vein inlet]. Lumped states advance by Adams–Bashforth 2 like the generic
//! bed's.

use super::lumped::{solve_impedance_ends, LumpedIntegrator};
use crate::multistep::StepWeights;

use super::{Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, WarmStart};
use crate::heart::HepaticBedSpec;

pub(crate) struct HepaticBed {
    spec: HepaticBedSpec,
    /// Arterial compartments, then portal, then venous.
    pressures: Vec<f64>,
    derivatives: Vec<f64>,
    integrator: LumpedIntegrator,
    warm_starts: Vec<WarmStart>,
    diagnostics: CouplingDiagnostics,
}

impl HepaticBed {
    pub fn new(spec: HepaticBedSpec) -> Self {
        let n = spec.inlets.len();
        let mut pressures: Vec<f64> = spec.inlets.iter().map(|i| i.initial_pressure_pa).collect();
        pressures.push(spec.portal_initial_pressure_pa);
        pressures.push(spec.venous_initial_pressure_pa);
        HepaticBed {
            pressures,
            derivatives: vec![0.0; n + 2],
            integrator: LumpedIntegrator::default(),
            warm_starts: vec![WarmStart::default(); n + 1],
            diagnostics: CouplingDiagnostics::default(),
            spec,
        }
    }
}

impl Coupling for HepaticBed {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let n = self.spec.inlets.len();
        let conditions = (0..=n).map(|k| {
            if k < n {
                (self.spec.inlets[k].impedance_pa_s_m3, self.pressures[k])
            } else {
                (self.spec.venous_impedance_pa_s_m3, self.pressures[n + 1])
            }
        });
        solve_impedance_ends(ends, states, conditions, &mut self.warm_starts, &mut self.diagnostics)
    }

    fn advance(&mut self, weights: &StepWeights, states: &[EndState]) {
        let n = self.spec.inlets.len();
        let (portal, venous) = (self.pressures[n], self.pressures[n + 1]);
        let mut into_portal = 0.0;
        for k in 0..n {
            let inlet = &self.spec.inlets[k];
            let capillary = self.spec.inlet_resistance(inlet).flow(self.pressures[k], portal);
            into_portal += capillary;
            self.derivatives[k] = (states[k].outflow() - capillary) / inlet.compliance_m3_pa;
        }
        let liver = self.spec.liver_flow(portal, venous);
        self.derivatives[n] = (into_portal - liver) / self.spec.portal_compliance_m3_pa;
        self.derivatives[n + 1] = (liver + states[n].outflow()) / self.spec.venous_compliance_m3_pa;
        self.integrator.step(&mut self.pressures, &self.derivatives, weights);
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn stored_volume(&self) -> f64 {
        let n = self.spec.inlets.len();
        let arterial: f64 = self.spec.inlets.iter().zip(&self.pressures).map(|(i, p)| i.compliance_m3_pa * p).sum();
        arterial
            + self.spec.portal_compliance_m3_pa * self.pressures[n]
            + self.spec.venous_compliance_m3_pa * self.pressures[n + 1]
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }

    fn lumped_values(&self, out: &mut Vec<(&'static str, f64)>) {
        let n = self.spec.inlets.len();
        out.push(("portal_pressure_pa", self.pressures[n]));
        out.push(("venous_pressure_pa", self.pressures[n + 1]));
    }
}
