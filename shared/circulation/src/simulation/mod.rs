//! The time loop of the paper's section 2.2: DG in space on every segment, couplings at the
//! segment ends, second-order Adams–Bashforth with a fixed Δt — or, with local time stepping
//! (`local_time_stepping.rs`), a fixed network step Δt within which each segment and coupling
//! takes its own power-of-two number of substeps.
//!
//! This file holds the types and the step; `build.rs` makes a simulation (and remakes it at
//! another step or order), `observe.rs` reads it.

mod batch;
mod build;
mod observe;

pub use batch::{BatchError, BatchSimulation, LaneStatus};

use std::fmt;
use std::ops::Range;

use crate::coupling::{Coupling, EndState, EndTrace, Signals};
use crate::local_time_stepping::{EndExchange, LocalTimeStepping};
use crate::multistep::{StepWeights, TimeScheme};
use crate::network::{End, Network, SegmentEnd, SegmentId};
use crate::segment::{
    adams_bashforth_update, interface_pass, physical_flux, volume_pass, KernelConstants, SegmentMesh, SegmentState,
    MAX_MODES,
};
use crate::tube_law::TubeLaw;
use crate::viscous_wall::ViscousWall;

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
    /// Per segment, its viscous wall's step (`None`: elastic, the paper's wall).
    viscous_walls: Vec<Option<ViscousWall>>,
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
            self.advance_in_time(time, substep)?;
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
        self.outgoing_at(slot, area, outward_velocity)
    }

    /// ω = σU + Ψ(A) at end `slot` from the trace (A, σU) there.
    #[inline(always)]
    fn outgoing_at(&self, slot: usize, area: f64, outward_velocity: f64) -> f64 {
        outward_velocity + self.end_traces[slot].law.characteristic_integral(area)
    }

    /// Takes ω at end `slot` of a segment starting a step at `substep`: what its coupling sees,
    /// and, where the coupling steps faster (`multirate`, the slot's exchange's own flag), what
    /// it extrapolates from between the segment's steps.
    #[inline(always)]
    fn take_outgoing(&mut self, slot: usize, fresh: f64, substep: u32, multirate: bool) {
        if multirate {
            let first = self.steps == self.origin_steps && substep == 0;
            self.exchanges[slot].record_outgoing(fresh, first);
        }
        self.end_traces[slot].outgoing = fresh;
    }

    fn solve_couplings(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        // The outgoing characteristics of every segment starting a step, in one pass (their
        // roots are independent, so they overlap in the pipeline).
        for position in 0..self.schedule[substep as usize].starting_slots.len() {
            let slot = self.schedule[substep as usize].starting_slots[position];
            let fresh = self.fresh_outgoing(slot);
            self.take_outgoing(slot, fresh, substep, self.exchanges[slot].multirate);
        }
        self.solve_starting_couplings(time, substep)
    }

    /// The couplings that start a step at `substep`, once every end's ω is taken.
    fn solve_starting_couplings(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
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

    /// The fluxes F* at segment `i`'s inlet and outlet from their couplings' states; an end
    /// whose coupling steps faster gets its flux as an integral at the step's end, so zero here.
    fn end_fluxes(&self, i: usize) -> ((f64, f64), (f64, f64)) {
        let inverse_density = self.constants.inverse_density;
        let mesh = &self.meshes[i];
        let (inlet_slot, outlet_slot) = (self.inlet_slot[i], self.outlet_slot[i]);
        let inlet = self.end_states[inlet_slot];
        let outlet = self.end_states[outlet_slot];
        let inlet_law = &mesh.interface_laws[0];
        let outlet_law = &mesh.interface_laws[mesh.elements];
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
        (inlet_flux, outlet_flux)
    }

    fn add_interface_fluxes(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        for &i in &self.schedule[substep as usize].starting_segments {
            let (inlet_flux, outlet_flux) = self.end_fluxes(i);
            if !interface_pass(&self.meshes[i], &mut self.states[i], inlet_flux, outlet_flux, self.constants) {
                return Err(SimulationError::NonFinite {
                    time_s: time,
                    segment: self.network.segments[i].name.clone(),
                });
            }
        }
        Ok(())
    }

    fn advance_in_time(&mut self, time: f64, substep: u32) -> Result<(), SimulationError> {
        for position in 0..self.schedule[substep as usize].ending_segments.len() {
            let i = self.schedule[substep as usize].ending_segments[position];
            let weights = self.ending_weights(i, substep);
            adams_bashforth_update(&mut self.states[i], &weights);
            for (end, integral) in self.take_end_integrals(i).into_iter().flatten() {
                add_end_flux_integral(&self.meshes[i], &mut self.states[i], end, integral);
            }
            // A viscoelastic wall's part of the same step, by operator splitting.
            if let Some(wall) = &mut self.viscous_walls[i] {
                if !wall.step(&self.meshes[i], &mut self.states[i], weights.dt, self.network.fluid.density_kg_m3) {
                    return Err(SimulationError::NonFinite {
                        time_s: time,
                        segment: self.network.segments[i].name.clone(),
                    });
                }
            }
        }
        self.advance_couplings(substep);
        Ok(())
    }

    /// The weights of segment `i`'s step that ends with `substep` (it started `stride − 1`
    /// substeps before).
    fn ending_weights(&self, i: usize, substep: u32) -> StepWeights {
        let substeps = self.segment_substeps[i];
        self.weights(substeps, substep + 1 - self.stride(substeps))
    }

    /// The flux integrals that segment `i`'s faster couplings gathered over its step that ends
    /// now, one per multirate end (reset for the next step).
    fn take_end_integrals(&mut self, i: usize) -> [Option<(End, (f64, f64))>; 2] {
        let mut integrals = [None, None];
        for (k, (slot, end)) in
            [(self.inlet_slot[i], End::Inlet), (self.outlet_slot[i], End::Outlet)].into_iter().enumerate()
        {
            if self.exchanges[slot].multirate {
                integrals[k] = Some((end, self.exchanges[slot].take_integral()));
            }
        }
        integrals
    }

    /// The couplings' lumped states, and the boundary inflow, over the steps they start at
    /// `substep`.
    fn advance_couplings(&mut self, substep: u32) {
        for position in 0..self.schedule[substep as usize].starting_couplings.len() {
            let index = self.schedule[substep as usize].starting_couplings[position];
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
        let weight = crate::segment::end_flux_sign(inlet, i) * mesh.mode_scale[i];
        state.area[element * m + i] += weight * integral.0;
        state.velocity[element * m + i] += weight * integral.1;
    }
}
