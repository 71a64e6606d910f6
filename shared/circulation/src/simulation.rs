//! The time loop of the paper's section 2.2: DG in space on every segment, couplings at the
//! segment ends, second-order Adams–Bashforth with a fixed Δt — or, with local time stepping
//! (`local_time_stepping.rs`), a fixed network step Δt within which each segment and coupling
//! takes its own power-of-two number of substeps.

use std::fmt;
use std::ops::Range;

use crate::boundary::BoundaryKind;
use crate::coupling::{
    CoronaryBed, Coupling, CouplingDiagnostics, EndState, EndTrace, GenericBed, Heart, HepaticBed, Junction,
    PrescribedFlow, PrescribedPressure, ReflectionFree, SegmentValve, Signals, Windkessel,
};
use crate::legendre::legendre_values;
use crate::local_time_stepping::{segment_substeps, EndExchange, LocalTimeStepping};
use crate::multistep::{StepWeights, TimeScheme};
use crate::network::{ComponentKind, End, Network, SegmentEnd, SegmentId, SegmentSpec};
use crate::segment::{
    adams_bashforth_update, interface_pass, physical_flux, volume_pass, KernelConstants, SegmentMesh, SegmentState,
    MAX_MODES,
};
use crate::tube_law::TubeLaw;

/// How a network is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationSettings {
    pub time_step_s: f64,
    /// The network starts at rest at this uniform pressure; `None` starts every segment at its
    /// reference pressure P0 (A = A0).
    pub initial_pressure_pa: Option<f64>,
    /// Which element kernels to use; they give bit-identical results.
    pub kernels: Kernels,
    /// `None`: every segment steps with Δt. Otherwise Δt is the network's step and each segment
    /// takes as many substeps (a power of two) as its stability estimate needs.
    pub local_time_stepping: Option<LocalTimeStepping>,
    /// The multistep scheme of the coefficients and the lumped states (the paper's AB2 by
    /// default).
    pub time_scheme: TimeScheme,
}

impl SimulationSettings {
    /// Settings with the fastest kernels this processor has, one step for all segments.
    pub fn new(time_step_s: f64, initial_pressure_pa: Option<f64>) -> Self {
        SimulationSettings {
            time_step_s,
            initial_pressure_pa,
            kernels: Kernels::Fastest,
            local_time_stepping: None,
            time_scheme: TimeScheme::AdamsBashforth2,
        }
    }

    /// The same settings with another time scheme.
    pub fn with_time_scheme(self, time_scheme: TimeScheme) -> Self {
        SimulationSettings { time_scheme, ..self }
    }

    /// The same settings with local time stepping.
    pub fn with_local_time_stepping(self, local_time_stepping: LocalTimeStepping) -> Self {
        SimulationSettings { local_time_stepping: Some(local_time_stepping), ..self }
    }
}

/// The element kernels: scalar everywhere, or 256-bit vectors (AVX2) where available.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Kernels {
    #[default]
    Fastest,
    Scalar,
}

impl Kernels {
    fn use_vectors(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self == Kernels::Fastest {
            return crate::kernel_avx2::available();
        }
        false
    }
}

/// Why a simulation stopped. Every variant names where and when.
#[derive(Clone, Debug, PartialEq)]
pub enum SimulationError {
    /// A segment's state became non-finite or its area non-positive.
    NonFinite { time_s: f64, segment: String },
    /// A coupling's solve failed.
    NotConverged { time_s: f64, component: String, iterations: usize, residual: f64, reason: String },
    /// The settings cannot be used with this network.
    InvalidSettings { message: String },
}

impl fmt::Display for SimulationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimulationError::NonFinite { time_s, segment } => write!(
                f,
                "the solution became non-finite or the area non-positive in segment {segment} at t = {time_s:.6} s \
                 (the time step may be too large for the mesh)"
            ),
            SimulationError::NotConverged { time_s, component, iterations, residual, reason } => write!(
                f,
                "{component} failed at t = {time_s:.6} s: {reason} ({iterations} iterations, residual {residual:e})"
            ),
            SimulationError::InvalidSettings { message } => write!(f, "invalid simulation settings: {message}"),
        }
    }
}

impl std::error::Error for SimulationError {}

/// A point of a segment where the state can be read cheaply, every step.
#[derive(Clone, Debug)]
pub struct ProbePoint {
    pub segment: SegmentId,
    /// Relative position along the segment, 0–1.
    pub position: f64,
    element: usize,
    basis: [f64; MAX_MODES],
    law: TubeLaw,
}

/// The state at a probe.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProbeSample {
    pub area_m2: f64,
    pub velocity_m_s: f64,
    pub pressure_pa: f64,
    pub flow_m3_s: f64,
    pub wave_speed_m_s: f64,
}

/// A network being simulated.
pub struct Simulation {
    network: Network,
    meshes: Vec<SegmentMesh>,
    states: Vec<SegmentState>,
    constants: KernelConstants,
    couplings: Vec<Box<dyn Coupling>>,
    coupling_labels: Vec<String>,
    coupling_ends: Vec<Range<usize>>,
    ends: Vec<SegmentEnd>,
    end_traces: Vec<EndTrace>,
    end_states: Vec<EndState>,
    /// Indices into `ends` of the ends owned by boundaries (not junctions).
    boundary_slots: Vec<usize>,
    /// Index into `ends` of each segment's inlet and outlet.
    inlet_slot: Vec<usize>,
    outlet_slot: Vec<usize>,
    signals: Signals,
    time_step_s: f64,
    steps: u64,
    /// Where the current Δt began: the time and the step count then. Every time integrator
    /// (re)starts there with an Euler step.
    origin_time_s: f64,
    origin_steps: u64,
    boundary_inflow_m3: f64,
    /// Per coupling, its boundary inflow at its last two substeps, newest first (boundaries
    /// only).
    previous_boundary_inflow_m3_s: Vec<[f64; 2]>,
    time_scheme: TimeScheme,
    /// Substeps per network step: of each segment, of each coupling (its fastest segment's),
    /// and the most of any.
    segment_substeps: Vec<u32>,
    coupling_substeps: Vec<u32>,
    max_substeps: u32,
    /// Per end slot, the exchange with a coupling faster than its segment.
    exchanges: Vec<EndExchange>,
    /// Per substep of the fastest segment, who takes part in it.
    schedule: Vec<Substep>,
}

/// The work of one substep: the segments and couplings whose steps start at it, and the
/// segments whose steps end with it.
#[derive(Clone, Debug, Default)]
struct Substep {
    starting_segments: Vec<usize>,
    /// The end slots of the starting segments (their outgoing characteristics are fresh).
    starting_slots: Vec<usize>,
    starting_couplings: Vec<usize>,
    ending_segments: Vec<usize>,
}

impl Simulation {
    pub fn new(network: &Network, settings: SimulationSettings) -> Result<Self, SimulationError> {
        if !(settings.time_step_s.is_finite() && settings.time_step_s > 0.0) {
            return Err(SimulationError::InvalidSettings {
                message: format!("the time step must be positive and finite, got {} s", settings.time_step_s),
            });
        }
        if settings.initial_pressure_pa.is_some_and(|p| !p.is_finite()) {
            return Err(SimulationError::InvalidSettings { message: "the initial pressure must be finite".into() });
        }
        let segment_substeps = segment_substeps(
            network,
            settings.time_step_s,
            settings.time_scheme,
            settings.local_time_stepping.as_ref(),
        )
        .map_err(|message| SimulationError::InvalidSettings { message })?;
        let fluid = network.fluid;
        let meshes: Vec<SegmentMesh> = network.segments.iter().map(|s| SegmentMesh::new(s, &fluid)).collect();
        let mut states = Vec::with_capacity(meshes.len());
        for (spec, mesh) in network.segments.iter().zip(&meshes) {
            let mut state = SegmentState::new(mesh);
            initialise_at_rest(spec, mesh, &fluid, settings.initial_pressure_pa, &mut state).map_err(|message| {
                SimulationError::InvalidSettings { message: format!("segment {}: {message}", spec.name) }
            })?;
            states.push(state);
        }
        let mut simulation = Simulation {
            network: network.clone(),
            meshes,
            states,
            constants: KernelConstants {
                inverse_density: 1.0 / fluid.density_kg_m3,
                friction_over_density: fluid.friction_coefficient() / fluid.density_kg_m3,
                vector_kernels: settings.kernels.use_vectors(),
            },
            couplings: Vec::new(),
            coupling_labels: Vec::new(),
            coupling_ends: Vec::new(),
            ends: Vec::new(),
            end_traces: Vec::new(),
            end_states: Vec::new(),
            boundary_slots: Vec::new(),
            inlet_slot: vec![usize::MAX; network.segments.len()],
            outlet_slot: vec![usize::MAX; network.segments.len()],
            signals: Signals::default(),
            time_step_s: settings.time_step_s,
            steps: 0,
            origin_time_s: 0.0,
            origin_steps: 0,
            boundary_inflow_m3: 0.0,
            previous_boundary_inflow_m3_s: Vec::new(),
            time_scheme: settings.time_scheme,
            max_substeps: segment_substeps.iter().copied().max().unwrap_or(1),
            segment_substeps,
            coupling_substeps: Vec::new(),
            exchanges: Vec::new(),
            schedule: Vec::new(),
        };
        for component in &network.components {
            let density = fluid.density_kg_m3;
            let coupling: Box<dyn Coupling> = match &component.kind {
                ComponentKind::Heart { spec, left_veins } => {
                    let right_veins = component.ends.len() - left_veins - 2;
                    Box::new(Heart::new(spec.clone(), *left_veins, right_veins, density))
                }
                ComponentKind::Valve(spec) => Box::new(SegmentValve::new(*spec, density, component.ends.len() - 1)),
                ComponentKind::GenericBed(spec) => Box::new(GenericBed::new(spec.clone())),
                ComponentKind::HepaticBed(spec) => Box::new(HepaticBed::new(spec.clone())),
                ComponentKind::CoronaryBed(spec) => Box::new(CoronaryBed::new(spec.clone())),
            };
            simulation.add_coupling(coupling, format!("component {}", component.name), &component.ends);
        }
        for boundary in &network.boundaries {
            let initial_pressure =
                settings.initial_pressure_pa.unwrap_or(network.segment(boundary.at.segment).reference_pressure_pa);
            let coupling: Box<dyn Coupling> = match &boundary.kind {
                BoundaryKind::Flow(_) | BoundaryKind::GaussianFlow { .. } => {
                    let signal = boundary.kind.prescribed_flow().expect("a flow boundary has a flow signal");
                    Box::new(PrescribedFlow::new(signal))
                }
                BoundaryKind::Pressure(signal) => Box::new(PrescribedPressure::new(signal.clone())),
                BoundaryKind::ReflectionFree => {
                    let law = simulation.end_law(boundary.at);
                    let rest_area = match settings.initial_pressure_pa {
                        Some(p) => law.area(p).unwrap_or(law.reference().area_m2),
                        None => law.reference().area_m2,
                    };
                    Box::new(ReflectionFree::new(-law.characteristic_integral(rest_area)))
                }
                BoundaryKind::Windkessel(spec) => Box::new(Windkessel::new(*spec, initial_pressure)),
            };
            let label = format!("boundary {}", network.end_label(boundary.at));
            simulation.add_coupling(coupling, label, &[boundary.at]);
        }
        for junction in &network.junctions {
            let label = format!("junction {}", junction.name);
            simulation.add_coupling(Box::new(Junction::new(junction.ends.len())), label, &junction.ends);
        }
        simulation.schedule = simulation.build_schedule();
        Ok(simulation)
    }

    /// Who takes part in each substep: an entity with r substeps per step starts its steps at
    /// the substeps that are multiples of stride = max/r and ends them one substep before.
    fn build_schedule(&self) -> Vec<Substep> {
        let max = self.max_substeps;
        let mut schedule = vec![Substep::default(); max as usize];
        for (k, work) in schedule.iter_mut().enumerate() {
            let k = k as u32;
            for (i, &r) in self.segment_substeps.iter().enumerate() {
                let stride = max / r;
                if k % stride == 0 {
                    work.starting_segments.push(i);
                    work.starting_slots.extend([self.inlet_slot[i], self.outlet_slot[i]]);
                }
                if (k + 1) % stride == 0 {
                    work.ending_segments.push(i);
                }
            }
            for (c, &r) in self.coupling_substeps.iter().enumerate() {
                if k % (max / r) == 0 {
                    work.starting_couplings.push(c);
                }
            }
        }
        schedule
    }

    /// The tube law at a segment end.
    fn end_law(&self, end: SegmentEnd) -> TubeLaw {
        let mesh = &self.meshes[end.segment.0];
        mesh.interface_laws[match end.end {
            End::Inlet => 0,
            End::Outlet => mesh.elements,
        }]
    }

    fn add_coupling(&mut self, coupling: Box<dyn Coupling>, label: String, ends: &[SegmentEnd]) {
        let start = self.ends.len();
        for &end in ends {
            let slot = self.ends.len();
            match end.end {
                End::Inlet => self.inlet_slot[end.segment.0] = slot,
                End::Outlet => self.outlet_slot[end.segment.0] = slot,
            }
            self.ends.push(end);
            let law = self.end_law(end);
            self.end_traces.push(EndTrace { law, outgoing: 0.0 });
            self.end_states.push(EndState::default());
        }
        if coupling.is_boundary() {
            self.boundary_slots.extend(start..self.ends.len());
        }
        let substeps = ends.iter().map(|end| self.segment_substeps[end.segment.0]).max().unwrap_or(1);
        for &end in ends {
            let multirate = substeps > self.segment_substeps[end.segment.0];
            self.exchanges.push(EndExchange { multirate, ..Default::default() });
        }
        self.coupling_substeps.push(substeps);
        self.previous_boundary_inflow_m3_s.push([0.0; 2]);
        self.couplings.push(coupling);
        self.coupling_labels.push(label);
        self.coupling_ends.push(start..self.ends.len());
    }

    /// One time step of length Δt, in the order of the paper's section 2.2 — once per substep
    /// of the fastest segment, each segment and coupling taking part in the substeps that start
    /// (and end) its own steps.
    pub fn step(&mut self) -> Result<(), SimulationError> {
        let start = self.time_s();
        for substep in 0..self.max_substeps {
            let time = start + substep as f64 * self.time_step_s / self.max_substeps as f64;
            // The weak form `eq:DGproblem` on every element: volume and friction integrals, traces.
            self.evaluate_element_integrals(time, substep)?;
            // The characteristic problem at every segment end (`eq:Wfb_condition`): boundaries
            // and junctions give the upwind states (A*, U*).
            self.solve_couplings(time, substep)?;
            // The upwind fluxes F* = F(A*, U*) at element interfaces and segment ends.
            self.add_interface_fluxes(time, substep)?;
            // Second-order Adams–Bashforth for the 1D coefficients; the couplings' own lumped
            // states advance by their own schemes.
            self.advance_in_time(substep);
        }
        self.steps += 1;
        Ok(())
    }

    /// Substeps of the fastest segment per step of an entity with `substeps`.
    fn stride(&self, substeps: u32) -> u32 {
        self.max_substeps / substeps
    }

    /// Whether an entity with `substeps` starts one of its steps at `substep`.
    fn starts_at(&self, substeps: u32, substep: u32) -> bool {
        substep % self.stride(substeps) == 0
    }

    fn evaluate_element_integrals(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        for &i in &self.schedule[substep as usize].starting_segments {
            if !volume_pass(&self.meshes[i], &mut self.states[i], self.constants) {
                return Err(SimulationError::NonFinite {
                    time_s: time,
                    segment: self.network.segments[i].name.clone(),
                });
            }
        }
        Ok(())
    }

    /// ω = σU + Ψ(A) at an end from its segment's traces.
    fn fresh_outgoing(&self, slot: usize) -> f64 {
        let end = self.ends[slot];
        let state = &self.states[end.segment.0];
        let (area, outward_velocity) = match end.end {
            End::Inlet => (state.traces.left_area[0], -state.traces.left_velocity[0]),
            End::Outlet => {
                let last = state.traces.right_area.len() - 1;
                (state.traces.right_area[last], state.traces.right_velocity[last])
            }
        };
        outward_velocity + self.end_traces[slot].law.characteristic_integral(area)
    }

    fn solve_couplings(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        let first = self.steps == self.origin_steps && substep == 0;
        // The outgoing characteristics of every segment starting a step, in one pass (their
        // roots are independent, so they overlap in the pipeline).
        for position in 0..self.schedule[substep as usize].starting_slots.len() {
            let slot = self.schedule[substep as usize].starting_slots[position];
            let fresh = self.fresh_outgoing(slot);
            self.exchanges[slot].record_outgoing(fresh, first);
            self.end_traces[slot].outgoing = fresh;
        }
        for position in 0..self.schedule[substep as usize].starting_couplings.len() {
            let index = self.schedule[substep as usize].starting_couplings[position];
            let substeps = self.coupling_substeps[index];
            let range = self.coupling_ends[index].clone();
            // A segment as fast as its coupling starts a step whenever the coupling does; a
            // slower one, between its steps, is extrapolated.
            for slot in range.clone() {
                let segment_substeps = self.segment_substeps[self.ends[slot].segment.0];
                if self.exchanges[slot].multirate && !self.starts_at(segment_substeps, substep) {
                    let stride = self.stride(segment_substeps);
                    let fraction = (substep % stride) as f64 / stride as f64;
                    self.end_traces[slot].outgoing =
                        self.exchanges[slot].extrapolated_outgoing(fraction, self.time_scheme);
                }
            }
            self.couplings[index]
                .solve(time, &self.end_traces[range.clone()], &mut self.end_states[range.clone()], &mut self.signals)
                .map_err(|failure| SimulationError::NotConverged {
                    time_s: time,
                    component: self.coupling_labels[index].clone(),
                    iterations: failure.iterations,
                    residual: failure.residual,
                    reason: failure.reason.to_string(),
                })?;
            let weights = self.weights(substeps, substep);
            for slot in range {
                if self.exchanges[slot].multirate {
                    let flux = self.end_flux(slot);
                    self.exchanges[slot].accumulate(flux, &weights);
                }
            }
        }
        Ok(())
    }

    /// F* = F(A*, U*) at an end from its coupling's state (U* = σ v*).
    fn end_flux(&self, slot: usize) -> (f64, f64) {
        let state = self.end_states[slot];
        let velocity = match self.ends[slot].end {
            End::Inlet => -state.outward_velocity,
            End::Outlet => state.outward_velocity,
        };
        physical_flux(&self.end_traces[slot].law, state.area, velocity, self.constants.inverse_density)
    }

    fn add_interface_fluxes(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        let inverse_density = self.constants.inverse_density;
        for &i in &self.schedule[substep as usize].starting_segments {
            let (mesh, state) = (&self.meshes[i], &mut self.states[i]);
            let (inlet_slot, outlet_slot) = (self.inlet_slot[i], self.outlet_slot[i]);
            let inlet = self.end_states[inlet_slot];
            let outlet = self.end_states[outlet_slot];
            let inlet_law = &mesh.interface_laws[0];
            let outlet_law = &mesh.interface_laws[mesh.elements];
            // An end whose coupling steps faster gets its flux as an integral at the step's end.
            let inlet_flux = if self.exchanges[inlet_slot].multirate {
                (0.0, 0.0)
            } else {
                physical_flux(inlet_law, inlet.area, -inlet.outward_velocity, inverse_density)
            };
            let outlet_flux = if self.exchanges[outlet_slot].multirate {
                (0.0, 0.0)
            } else {
                physical_flux(outlet_law, outlet.area, outlet.outward_velocity, inverse_density)
            };
            if !interface_pass(mesh, state, inlet_flux, outlet_flux, self.constants) {
                return Err(SimulationError::NonFinite {
                    time_s: time,
                    segment: self.network.segments[i].name.clone(),
                });
            }
        }
        Ok(())
    }

    fn advance_in_time(&mut self, substep: u32) {
        let work = &self.schedule[substep as usize];
        for &i in &work.ending_segments {
            // The step that ends now started `stride − 1` substeps ago.
            let substeps = self.segment_substeps[i];
            let weights = self.weights(substeps, substep + 1 - self.stride(substeps));
            adams_bashforth_update(&mut self.states[i], &weights);
            for (slot, end) in [(self.inlet_slot[i], End::Inlet), (self.outlet_slot[i], End::Outlet)] {
                if self.exchanges[slot].multirate {
                    let integral = self.exchanges[slot].take_integral();
                    add_end_flux_integral(&self.meshes[i], &mut self.states[i], end, integral);
                }
            }
        }
        for &index in &work.starting_couplings {
            let weights = self.weights(self.coupling_substeps[index], substep);
            let range = self.coupling_ends[index].clone();
            self.couplings[index].advance(&weights, &self.end_states[range.clone()]);
            if self.couplings[index].is_boundary() {
                // The boundary inflow integrated with the same weights as the coefficients, so
                // that the volume balance holds to round-off.
                let inflow: f64 = range.map(|slot| -self.end_states[slot].outflow()).sum();
                let [previous, earlier] = self.previous_boundary_inflow_m3_s[index];
                self.boundary_inflow_m3 += weights.increment_factored(inflow, previous, earlier);
                self.previous_boundary_inflow_m3_s[index] = [inflow, previous];
            }
        }
    }

    /// The weights of the step that an entity with `substeps` per network step starts at
    /// `substep` of the current network step.
    fn weights(&self, substeps: u32, substep: u32) -> StepWeights {
        let taken = (self.steps - self.origin_steps) * substeps as u64 + (substep / self.stride(substeps)) as u64;
        StepWeights::new(self.time_scheme, self.time_step_s / substeps as f64, taken)
    }

    /// Goes on from now on `network` — this network with other polynomial orders (the same
    /// segments, element counts, couplings and fluid) — at another step, scheme and local time
    /// stepping: the solution is carried over exactly (a Legendre expansion of a lower order is
    /// one of a higher order with zero trailing modes; trailing modes are dropped going down),
    /// every coupling keeps its lumped state, and every time integrator restarts with an Euler
    /// step. Refused, naming what differs, if `network` is not this one remeshed.
    pub fn remeshed(mut self, network: &Network, settings: SimulationSettings) -> Result<Simulation, SimulationError> {
        let differs = |message: String| SimulationError::InvalidSettings { message };
        let same_structure = network.segments.len() == self.network.segments.len()
            && network.junctions == self.network.junctions
            && network.boundaries == self.network.boundaries
            && network.components == self.network.components
            && network.fluid == self.network.fluid;
        if !same_structure {
            return Err(differs("a remeshed network must have the same segments, couplings and fluid".into()));
        }
        for (old, new) in self.network.segments.iter().zip(&network.segments) {
            let remeshed = SegmentSpec { order: old.order, ..new.clone() };
            if remeshed != *old {
                return Err(differs(format!("segment {} differs in more than its order", new.name)));
            }
        }
        let mut next = Simulation::new(network, settings)?;
        for ((state, mesh), (old_state, old_mesh)) in
            next.states.iter_mut().zip(&next.meshes).zip(self.states.iter().zip(&self.meshes))
        {
            let (m, old_m) = (mesh.modes(), old_mesh.modes());
            for e in 0..mesh.elements {
                for i in 0..m {
                    let (area, velocity) = if i < old_m {
                        (old_state.area[e * old_m + i], old_state.velocity[e * old_m + i])
                    } else {
                        (0.0, 0.0)
                    };
                    state.area[e * m + i] = area;
                    state.velocity[e * m + i] = velocity;
                }
            }
        }
        // The couplings were built in the same order from the same components, boundaries and
        // junctions: each takes over its counterpart's lumped state.
        std::mem::swap(&mut next.couplings, &mut self.couplings);
        next.signals = self.signals;
        next.origin_time_s = self.time_s();
        next.steps = self.steps;
        next.origin_steps = self.steps;
        next.boundary_inflow_m3 = self.boundary_inflow_m3;
        Ok(next)
    }

    /// Substeps per network step of a segment (1 without local time stepping).
    pub fn substeps(&self, segment: SegmentId) -> u32 {
        self.segment_substeps[segment.0]
    }

    pub fn time_s(&self) -> f64 {
        self.origin_time_s + (self.steps - self.origin_steps) as f64 * self.time_step_s
    }

    /// Goes on from now with another network step, scheme and local time stepping (or none):
    /// the substeps, the schedule and the slow ends' exchanges are planned afresh, and every
    /// time integrator — the segments', the couplings' lumped states, the exchanges — restarts
    /// with an Euler step (`multistep.rs`), with the same weights everywhere, so mass stays
    /// conserved to round-off. Refused (nothing changed) if the new step cannot be used.
    pub fn change_time_step(
        &mut self,
        time_step_s: f64,
        time_scheme: TimeScheme,
        local_time_stepping: Option<LocalTimeStepping>,
    ) -> Result<(), SimulationError> {
        if !(time_step_s.is_finite() && time_step_s > 0.0) {
            return Err(SimulationError::InvalidSettings {
                message: format!("the time step must be positive and finite, got {time_step_s} s"),
            });
        }
        let segment_substeps = segment_substeps(&self.network, time_step_s, time_scheme, local_time_stepping.as_ref())
            .map_err(|message| SimulationError::InvalidSettings { message })?;
        self.time_scheme = time_scheme;
        self.origin_time_s = self.time_s();
        self.origin_steps = self.steps;
        self.time_step_s = time_step_s;
        self.max_substeps = segment_substeps.iter().copied().max().unwrap_or(1);
        self.segment_substeps = segment_substeps;
        for (index, range) in self.coupling_ends.iter().enumerate() {
            let substeps =
                self.ends[range.clone()].iter().map(|end| self.segment_substeps[end.segment.0]).max().unwrap_or(1);
            self.coupling_substeps[index] = substeps;
            for slot in range.clone() {
                let multirate = substeps > self.segment_substeps[self.ends[slot].segment.0];
                self.exchanges[slot] = EndExchange { multirate, ..Default::default() };
            }
        }
        self.schedule = self.build_schedule();
        Ok(())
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

/// Adds ∫F* dt at one end to the end element's coefficients, as the flux term of
/// `eq:DGproblem` would have: (2i+1)/h · (−1)^i ∫F*_l at the inlet, −(2i+1)/h · ∫F*_r at the
/// outlet.
fn add_end_flux_integral(mesh: &SegmentMesh, state: &mut SegmentState, end: End, integral: (f64, f64)) {
    let m = mesh.modes();
    let (element, inlet) = match end {
        End::Inlet => (0, true),
        End::Outlet => (mesh.elements - 1, false),
    };
    for i in 0..m {
        let sign = if !inlet {
            -1.0
        } else if i % 2 == 0 {
            1.0
        } else {
            -1.0
        };
        let weight = sign * mesh.mode_scale[i];
        state.area[element * m + i] += weight * integral.0;
        state.velocity[element * m + i] += weight * integral.1;
    }
}

/// Sets the coefficients to the L2 projection of the rest state A(p_rest) and U = 0.
fn initialise_at_rest(
    spec: &crate::network::SegmentSpec,
    mesh: &SegmentMesh,
    fluid: &crate::network::Fluid,
    pressure: Option<f64>,
    state: &mut SegmentState,
) -> Result<(), String> {
    let basis = &mesh.basis;
    let m = mesh.modes();
    let (nodes, weights) = crate::legendre::gauss_legendre(basis.points);
    for e in 0..mesh.elements {
        for i in 0..m {
            let mut sum = 0.0;
            for q in 0..basis.points {
                let s = (e as f64 + 0.5 * (nodes[q] + 1.0)) / mesh.elements as f64;
                let law = mesh.law_at(spec, fluid, s);
                let area = match pressure {
                    Some(p) => law.area(p).ok_or_else(|| format!("the initial pressure {p} Pa collapses it"))?,
                    None => law.reference().area_m2,
                };
                sum += weights[q] * area * basis.phi[q][i];
            }
            state.area[e * m + i] = (2 * i + 1) as f64 / 2.0 * sum;
            state.velocity[e * m + i] = 0.0;
        }
    }
    Ok(())
}
