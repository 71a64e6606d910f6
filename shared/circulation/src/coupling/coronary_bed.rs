//! A coronary bed (the paper's Fig. 3c, `eq:coronary_R12m`, `eq:coronary_Vi`): an arterial
//! compartment behind Z_art, three myocardial layers in parallel whose resistances depend on
//! their blood volumes and whose compartments feel the intramyocardial pressure of the
//! ventricle they lie in, and a venous compartment draining through Z_ven into a coronary vein.
//! Ends: [coronary artery terminal outlet, coronary vein inlet].
//!
//! States (advanced by Adams–Bashforth 2): p_art, (V1, V2) per layer, p_ven. The
//! intramyocardial pressure of the step comes from the heart's signals, which the heart
//! publishes before any bed is solved.

use super::lumped::{solve_impedance_ends, LumpedIntegrator};
use crate::multistep::StepWeights;

use super::{Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, WarmStart};
use crate::lumped_models::{Chamber, CoronaryBedSpec};

pub(crate) struct CoronaryBed {
    spec: CoronaryBedSpec,
    /// p_art, V1_0, V2_0, V1_1, V2_1, V1_2, V2_2, p_ven.
    states: [f64; 8],
    derivatives: [f64; 8],
    integrator: LumpedIntegrator,
    intramyocardial: [f64; 3],
    warm_starts: [WarmStart; 2],
    diagnostics: CouplingDiagnostics,
}

impl CoronaryBed {
    pub fn new(spec: CoronaryBedSpec) -> Self {
        let mut states = [0.0; 8];
        states[0] = spec.arterial_initial_pressure_pa;
        for (j, layer) in spec.layers.iter().enumerate() {
            states[1 + 2 * j] = layer.v01_m3;
            states[2 + 2 * j] = layer.v02_m3;
        }
        states[7] = spec.venous_initial_pressure_pa;
        CoronaryBed {
            spec,
            states,
            derivatives: [0.0; 8],
            integrator: LumpedIntegrator::default(),
            intramyocardial: [0.0; 3],
            warm_starts: [WarmStart::default(); 2],
            diagnostics: CouplingDiagnostics::default(),
        }
    }
}

impl Coupling for CoronaryBed {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let heart = signals.heart.ok_or(CouplingFailure {
            iterations: 0,
            residual: f64::NAN,
            reason: "a coronary bed needs a heart solved before it",
        })?;
        let (pressure, elastance) = match self.spec.ventricle {
            Chamber::RightVentricle => (heart.right_ventricle_pressure_pa, heart.right_ventricle_elastance_pa_m3),
            _ => (heart.left_ventricle_pressure_pa, heart.left_ventricle_elastance_pa_m3),
        };
        for (p_im, layer) in self.intramyocardial.iter_mut().zip(&self.spec.layers) {
            *p_im = layer.cavity_fraction * pressure + layer.contraction_volume_m3 * elastance;
        }
        let conditions = [
            (self.spec.arterial_impedance_pa_s_m3, self.states[0]),
            (self.spec.venous_impedance_pa_s_m3, self.states[7]),
        ];
        solve_impedance_ends(ends, states, conditions, &mut self.warm_starts, &mut self.diagnostics)
    }

    fn advance(&mut self, weights: &StepWeights, ends: &[EndState]) {
        let (arterial, venous) = (self.states[0], self.states[7]);
        let (mut into_layers, mut out_of_layers) = (0.0, 0.0);
        for (j, layer) in self.spec.layers.iter().enumerate() {
            // Volumes are kept above a thousandth of their reference so that the resistances
            // stay finite; they never come near it in a physiological run.
            let v1 = self.states[1 + 2 * j].max(1e-3 * layer.v01_m3);
            let v2 = self.states[2 + 2 * j].max(1e-3 * layer.v02_m3);
            let (s1, s2) = ((layer.v01_m3 / v1).powi(2), (layer.v02_m3 / v2).powi(2));
            let p_im = self.intramyocardial[j];
            let p1 = p_im + (v1 - layer.v01_m3) / layer.c1_m3_pa;
            let p2 = p_im + (v2 - layer.v02_m3) / layer.c2_m3_pa;
            let q1 = (arterial - p1) / (layer.r1_pa_s_m3 * s1);
            let qm = (p1 - p2) / (layer.rm_pa_s_m3 * (s1 + s2));
            let q2 = (p2 - venous) / (layer.r2_pa_s_m3 * s2);
            self.derivatives[1 + 2 * j] = q1 - qm;
            self.derivatives[2 + 2 * j] = qm - q2;
            into_layers += q1;
            out_of_layers += q2;
        }
        self.derivatives[0] = (ends[0].outflow() - into_layers) / self.spec.arterial_compliance_m3_pa;
        self.derivatives[7] = (out_of_layers + ends[1].outflow()) / self.spec.venous_compliance_m3_pa;
        self.integrator.step(&mut self.states, &self.derivatives, weights);
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn stored_volume(&self) -> f64 {
        let layers: f64 = self.states[1..7].iter().sum();
        self.spec.arterial_compliance_m3_pa * self.states[0]
            + layers
            + self.spec.venous_compliance_m3_pa * self.states[7]
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }

    fn lumped_values(&self, out: &mut Vec<(&'static str, f64)>) {
        out.push(("arterial_pressure_pa", self.states[0]));
        out.push(("venous_pressure_pa", self.states[7]));
        out.push(("subendocardial_intramyocardial_pressure_pa", self.intramyocardial[0]));
    }
}
