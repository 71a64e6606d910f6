//! What a running [`Simulation`] tells: time and steps, volumes (segments, compartments,
//! boundary inflow), the couplings' diagnostics and lumped values, probes, and a stability
//! estimate of a network.

use super::{ProbePoint, ProbeSample, Simulation};
use crate::coupling::CouplingDiagnostics;
use crate::legendre::legendre_values;
use crate::network::{Network, SegmentId};
use crate::segment::MAX_MODES;

impl Simulation {
    /// Substeps per network step of a segment (1 without local time stepping).
    pub fn substeps(&self, segment: SegmentId) -> u32 {
        self.segment_substeps[segment.0]
    }

    pub fn time_s(&self) -> f64 {
        self.origin_time_s + (self.steps - self.origin_steps) as f64 * self.time_step_s
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn time_step_s(&self) -> f64 {
        self.time_step_s
    }

    pub fn network(&self) -> &Network {
        &self.network
    }

    /// Blood in the 1D segments, m³.
    pub fn segment_volume_m3(&self) -> f64 {
        self.meshes.iter().zip(&self.states).map(|(m, s)| s.volume(m)).sum()
    }

    /// Blood stored in the couplings' compartments (windkessel compliances), m³.
    pub fn lumped_volume_m3(&self) -> f64 {
        self.couplings.iter().map(|c| c.stored_volume()).sum()
    }

    /// Net inflow through the network's boundaries since the start, m³, integrated with the
    /// time scheme's weights.
    pub fn boundary_inflow_m3(&self) -> f64 {
        self.boundary_inflow_m3
    }

    /// Diagnostics of every coupling, labelled ("junction bif", "boundary d1:outlet").
    pub fn coupling_diagnostics(&self) -> Vec<(String, CouplingDiagnostics)> {
        self.coupling_labels.iter().cloned().zip(self.couplings.iter().map(|c| c.diagnostics())).collect()
    }

    /// The index of the coupling labelled `label` ("component heart", "junction j1").
    pub fn coupling_index(&self, label: &str) -> Option<usize> {
        self.coupling_labels.iter().position(|l| l == label)
    }

    /// The lumped quantities of one coupling now, into `out` (cleared first; allocates nothing
    /// once `out` has grown): what [`Simulation::lumped_values`] lists for it, in that order.
    pub fn coupling_lumped_values(&self, index: usize, out: &mut Vec<(&'static str, f64)>) {
        out.clear();
        self.couplings[index].lumped_values(out);
    }

    /// The lumped quantities of every coupling now: (coupling label, quantity, value), e.g.
    /// ("component heart", "left_ventricle_pressure_pa", 1.6e4).
    pub fn lumped_values(&self) -> Vec<(String, &'static str, f64)> {
        let mut values = Vec::new();
        let mut scratch = Vec::new();
        for (label, coupling) in self.coupling_labels.iter().zip(&self.couplings) {
            scratch.clear();
            coupling.lumped_values(&mut scratch);
            values.extend(scratch.iter().map(|(name, value)| (label.clone(), *name, *value)));
        }
        values
    }

    /// A probe at relative position `position` ∈ [0, 1] of `segment`.
    pub fn probe_point(&self, segment: SegmentId, position: f64) -> ProbePoint {
        let mesh = &self.meshes[segment.0];
        let (element, xi) = mesh.locate(position);
        let values = legendre_values(mesh.order, xi);
        let mut basis = [0.0; MAX_MODES];
        basis[..values.len()].copy_from_slice(&values);
        let law = mesh.law_at(self.network.segment(segment), &self.network.fluid, position);
        ProbePoint { segment, position, element, basis, law }
    }

    /// The state at a probe now.
    pub fn sample(&self, probe: &ProbePoint) -> ProbeSample {
        let mesh = &self.meshes[probe.segment.0];
        let state = &self.states[probe.segment.0];
        let m = mesh.modes();
        let offset = probe.element * m;
        let mut area = 0.0;
        let mut velocity = 0.0;
        for i in 0..m {
            area += probe.basis[i] * state.area[offset + i];
            velocity += probe.basis[i] * state.velocity[offset + i];
        }
        ProbeSample {
            area_m2: area,
            velocity_m_s: velocity,
            pressure_pa: probe.law.pressure(area),
            flow_m3_s: area * velocity,
            wave_speed_m_s: probe.law.wave_speed(area),
        }
    }

    /// A and U at relative position s of a segment (allocates; for analysis, not per step).
    pub fn state_at(&self, segment: SegmentId, position: f64) -> (f64, f64) {
        let mesh = &self.meshes[segment.0];
        let (element, xi) = mesh.locate(position);
        self.states[segment.0].evaluate(mesh, element, xi)
    }

    /// Element count and order of a segment.
    pub fn discretisation(&self, segment: SegmentId) -> (usize, usize) {
        let mesh = &self.meshes[segment.0];
        (mesh.elements, mesh.order)
    }

    /// An estimate of the largest stable Δt: min over segments of h / (c0,max (2p + 1)²) × the
    /// safety factor. Adams–Bashforth 2 with upwind DG stays stable well below it in our tests.
    pub fn stable_time_step_estimate(network: &Network) -> f64 {
        let fluid = network.fluid;
        network
            .segments
            .iter()
            .map(|s| {
                let h = s.length_m / s.elements as f64;
                let c = [0.0, 1.0]
                    .iter()
                    .map(|&t| s.wall.reference_wave_speed(s.radius_at(t), t, fluid.density_kg_m3))
                    .fold(0.0f64, f64::max);
                let p = s.order as f64;
                h / (c * (2.0 * p + 1.0))
            })
            .fold(f64::INFINITY, f64::min)
    }
}
