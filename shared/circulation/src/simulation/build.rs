//! Building a [`Simulation`]: the segments at rest, the couplings (components, boundaries,
//! junctions, in that order) with their end slots, and the substep schedule; and going on from a
//! running one at another step (`change_time_step`) or order (`remeshed`).

use super::{Simulation, SimulationError, SimulationSettings, Substep};
use crate::boundary::BoundaryKind;
use crate::coupling::{
    CoronaryBed, Coupling, EndState, EndTrace, GenericBed, Heart, HepaticBed, Junction, PrescribedFlow,
    PrescribedPressure, ReflectionFree, SegmentValve, Signals, Windkessel,
};
use crate::local_time_stepping::{segment_substeps, EndExchange, LocalTimeStepping};
use crate::multistep::TimeScheme;
use crate::network::{ComponentKind, End, Fluid, Network, SegmentEnd, SegmentSpec};
use crate::segment::{KernelConstants, SegmentMesh, SegmentState};
use crate::tube_law::TubeLaw;
use crate::viscous_wall::ViscousWall;

impl Simulation {
    /// The network at rest (at `settings.initial_pressure_pa`, or each segment at its reference
    /// pressure), with its couplings in the order components → boundaries → junctions and the
    /// substep schedule of `settings`. Refused, naming the problem, if the settings cannot run.
    pub fn new(network: &Network, settings: SimulationSettings) -> Result<Self, SimulationError> {
        check_time_step(settings.time_step_s)?;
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
        let (meshes, states) = segments_at_rest(network, settings.initial_pressure_pa)?;
        let mut simulation = Simulation::without_couplings(network, &settings, meshes, states, segment_substeps);
        simulation.add_components(network);
        simulation.add_boundaries(network, settings.initial_pressure_pa);
        simulation.add_junctions(network);
        simulation.schedule = simulation.build_schedule();
        Ok(simulation)
    }

    /// The segments and the settings, with no coupling and no schedule yet.
    fn without_couplings(
        network: &Network,
        settings: &SimulationSettings,
        meshes: Vec<SegmentMesh>,
        states: Vec<SegmentState>,
        segment_substeps: Vec<u32>,
    ) -> Simulation {
        let fluid = network.fluid;
        let viscous_walls =
            network.segments.iter().zip(&meshes).map(|(spec, mesh)| ViscousWall::new(spec, mesh)).collect();
        Simulation {
            network: network.clone(),
            meshes,
            states,
            viscous_walls,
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
        }
    }

    /// The lumped components: heart, valves, beds.
    fn add_components(&mut self, network: &Network) {
        let density = network.fluid.density_kg_m3;
        for component in &network.components {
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
            self.add_coupling(coupling, format!("component {}", component.name), &component.ends);
        }
    }

    /// The boundary conditions, a reflection-free end at the rest state's characteristic.
    fn add_boundaries(&mut self, network: &Network, initial_pressure_pa: Option<f64>) {
        for boundary in &network.boundaries {
            let initial_pressure =
                initial_pressure_pa.unwrap_or(network.segment(boundary.at.segment).reference_pressure_pa);
            let coupling: Box<dyn Coupling> = match &boundary.kind {
                BoundaryKind::Flow(_) | BoundaryKind::GaussianFlow { .. } => {
                    let signal = boundary.kind.prescribed_flow().expect("a flow boundary has a flow signal");
                    Box::new(PrescribedFlow::new(signal))
                }
                BoundaryKind::Pressure(signal) => Box::new(PrescribedPressure::new(signal.clone())),
                BoundaryKind::ReflectionFree => {
                    let law = self.end_law(boundary.at);
                    let rest_area = match initial_pressure_pa {
                        Some(p) => law.area(p).unwrap_or(law.reference().area_m2),
                        None => law.reference().area_m2,
                    };
                    Box::new(ReflectionFree::new(-law.characteristic_integral(rest_area)))
                }
                BoundaryKind::Windkessel(spec) => Box::new(Windkessel::new(*spec, initial_pressure)),
            };
            let label = format!("boundary {}", network.end_label(boundary.at));
            self.add_coupling(coupling, label, &[boundary.at]);
        }
    }

    fn add_junctions(&mut self, network: &Network) {
        for junction in &network.junctions {
            let label = format!("junction {}", junction.name);
            self.add_coupling(Box::new(Junction::new(junction.ends.len())), label, &junction.ends);
        }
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
        check_time_step(time_step_s)?;
        let segment_substeps = segment_substeps(&self.network, time_step_s, time_scheme, local_time_stepping.as_ref())
            .map_err(|message| SimulationError::InvalidSettings { message })?;
        self.replan(time_step_s, time_scheme, segment_substeps);
        Ok(())
    }

    /// Goes on from now with another network step and scheme and the given substeps of every
    /// segment (in the network's order; powers of two, 1–64) instead of planned ones: what a
    /// batch of subjects in lockstep shares ([`crate::BatchSimulation`]). Every time integrator
    /// restarts as in [`Simulation::change_time_step`]. The caller owns the plan's stability.
    /// Refused (nothing changed) if the step or the substeps cannot be used.
    pub fn change_time_step_with_substeps(
        &mut self,
        time_step_s: f64,
        time_scheme: TimeScheme,
        substeps: &[u32],
    ) -> Result<(), SimulationError> {
        check_time_step(time_step_s)?;
        let invalid = |message: String| Err(SimulationError::InvalidSettings { message });
        if substeps.len() != self.network.segments.len() {
            return invalid(format!(
                "substeps: {} given, the network has {} segments",
                substeps.len(),
                self.network.segments.len()
            ));
        }
        if let Some((segment, r)) =
            self.network.segments.iter().zip(substeps).find(|(_, r)| !(r.is_power_of_two() && **r <= 64))
        {
            return invalid(format!("substeps of segment {}: {r} — expected a power of two, 1–64", segment.name));
        }
        self.replan(time_step_s, time_scheme, substeps.to_vec());
        Ok(())
    }

    /// Restarts every time integrator now at `time_step_s` with `segment_substeps`: the
    /// couplings' substeps, the slow ends' exchanges and the schedule follow from them.
    fn replan(&mut self, time_step_s: f64, time_scheme: TimeScheme, segment_substeps: Vec<u32>) {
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
    }
}

fn check_time_step(time_step_s: f64) -> Result<(), SimulationError> {
    if time_step_s.is_finite() && time_step_s > 0.0 {
        Ok(())
    } else {
        Err(SimulationError::InvalidSettings {
            message: format!("the time step must be positive and finite, got {time_step_s} s"),
        })
    }
}

/// Every segment's mesh and its state at rest.
fn segments_at_rest(
    network: &Network,
    initial_pressure_pa: Option<f64>,
) -> Result<(Vec<SegmentMesh>, Vec<SegmentState>), SimulationError> {
    let fluid = network.fluid;
    let meshes: Vec<SegmentMesh> = network.segments.iter().map(|s| SegmentMesh::new(s, &fluid)).collect();
    let mut states = Vec::with_capacity(meshes.len());
    for (spec, mesh) in network.segments.iter().zip(&meshes) {
        let mut state = SegmentState::new(mesh);
        initialise_at_rest(spec, mesh, &fluid, initial_pressure_pa, &mut state).map_err(|message| {
            SimulationError::InvalidSettings { message: format!("segment {}: {message}", spec.name) }
        })?;
        states.push(state);
    }
    Ok((meshes, states))
}

/// Sets the coefficients to the L2 projection of the rest state A(p_rest) and U = 0.
fn initialise_at_rest(
    spec: &SegmentSpec,
    mesh: &SegmentMesh,
    fluid: &Fluid,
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
