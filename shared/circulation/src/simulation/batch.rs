//! Subjects in lockstep: one pass of the time loop advances a batch of simulations that share
//! a mesh structure and a substep plan — the same segments with the same element counts,
//! orders and tube-law exponents, the same couplings at the same ends, and the same substeps
//! of every segment — while each lane keeps its own parameters, time step, time scheme, step
//! count, heart and beds.
//!
//! The element kernels run over all lanes at once ([`crate::batch_segment`]: four lanes of one
//! element in a 256-bit vector); everything else — the couplings' solves, the end fluxes, the
//! multirate exchanges, the lumped states — is each lane's own [`Simulation`], called lane by
//! lane with its own clock. A lane's arithmetic is exactly what its simulation does alone, in
//! the same order, so its results are bit-for-bit the same (`tests/batch.rs`).
//!
//! A lane that fails stops with its own error, and the others go on; a lane can be parked (its
//! subject is done), read, taken out, or replaced by another subject of the same structure.

use std::fmt;

use super::{Simulation, SimulationError};
use crate::batch_segment::{
    adams_bashforth_update, distribute_fluxes, interior_fluxes, volume_pass, BatchSegment, LaneMask, MAX_LANES,
};
use crate::multistep::{StepWeights, TimeScheme};
use crate::network::{End, SegmentId};
use crate::tube_law::TubeLawExponent;

/// Where a lane stands.
#[derive(Clone, Debug, PartialEq)]
pub enum LaneStatus {
    /// It steps with the batch.
    Running,
    /// Its subject is done (or it was taken out): the batch steps it no more.
    Parked,
    /// It failed with this error, at the step its simulation alone would have failed at.
    Failed(SimulationError),
}

/// A batch of simulations in lockstep. Built from simulations of one structure
/// ([`BatchSimulation::new`]); each lane is read through [`BatchSimulation::lane`].
pub struct BatchSimulation {
    lanes: Vec<Simulation>,
    status: Vec<LaneStatus>,
    segments: Vec<BatchSegment>,
    /// Who takes part in each substep: every lane's schedule (lane 0's copy).
    schedule: Vec<super::Substep>,
    /// ω of every lane at the ends starting a step, `position · lanes + k` (scratch).
    outgoing: Vec<f64>,
    scratch: Scratch,
    /// Per end slot, whether its coupling steps faster than its segment (the same in every
    /// lane: they share the plan, and a lane's change of step keeps it).
    multirate: Vec<bool>,
    /// Whether lane k's simulation holds its current state (reading it writes it back from the
    /// batch first). Always true of a lane that is not running.
    synced: Vec<bool>,
}

/// What a step of the batch works in, kept between steps: each lane's start time and time at
/// the current substep, how many lanes the vector kernels took at each starting end, each lane's
/// weights and their three factors as rows.
#[derive(Default)]
struct Scratch {
    starts: Vec<f64>,
    times: Vec<f64>,
    vector_lanes: Vec<usize>,
    weights: Vec<StepWeights>,
    scaled: [Vec<f64>; 3],
}

/// Why simulations cannot share a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchError {
    pub message: String,
}

impl fmt::Display for BatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "these simulations cannot run in lockstep: {}", self.message)
    }
}

impl std::error::Error for BatchError {}

impl BatchSimulation {
    /// A batch of `lanes` (1 … [`MAX_LANES`]), each lane going on from its simulation's state
    /// exactly. Refused, naming the first difference, unless every simulation has the first
    /// one's structure and substep plan.
    pub fn new(lanes: Vec<Simulation>) -> Result<Self, BatchError> {
        if lanes.is_empty() || lanes.len() > MAX_LANES {
            return Err(BatchError { message: format!("a batch has 1–{MAX_LANES} lanes, got {}", lanes.len()) });
        }
        if let Some((k, i)) = lanes
            .iter()
            .enumerate()
            .find_map(|(k, lane)| lane.viscous_walls.iter().position(Option::is_some).map(|i| (k, i)))
        {
            return Err(BatchError {
                message: format!(
                    "lane {k}: segment {} has a viscoelastic wall, which lockstep batches do not step \
                     (run it on its own)",
                    lanes[k].network.segments[i].name
                ),
            });
        }
        for (k, lane) in lanes.iter().enumerate().skip(1) {
            structure_difference(&lanes[0], lane)
                .map_or(Ok(()), |message| Err(BatchError { message: format!("lane {k}: {message}") }))?;
        }
        let segments = (0..lanes[0].meshes.len()).map(|i| lay_out(&lanes, i)).collect();
        let count = lanes.len();
        Ok(BatchSimulation {
            schedule: lanes[0].schedule.clone(),
            outgoing: Vec::new(),
            scratch: Scratch::default(),
            multirate: lanes[0].exchanges.iter().map(|exchange| exchange.multirate).collect(),
            status: vec![LaneStatus::Running; count],
            synced: vec![true; count],
            lanes,
            segments,
        })
    }

    pub fn lane_count(&self) -> usize {
        self.lanes.len()
    }

    pub fn status(&self, k: usize) -> &LaneStatus {
        &self.status[k]
    }

    /// Whether any lane still steps.
    pub fn any_running(&self) -> bool {
        self.status.iter().any(|s| *s == LaneStatus::Running)
    }

    /// Lane k's simulation as it stands now (its state written back from the batch first).
    pub fn lane(&mut self, k: usize) -> &Simulation {
        self.sync(k);
        &self.lanes[k]
    }

    /// Lane k's simulation with the states of `segments` current and the others as they were
    /// when last read: enough to sample probes on those segments, and to read the lane's clock
    /// and its couplings (always current), without writing back the whole network.
    pub fn lane_with_segments(&mut self, k: usize, segments: &[SegmentId]) -> &Simulation {
        for &SegmentId(i) in segments {
            self.sync_segment(k, i);
        }
        &self.lanes[k]
    }

    /// Lane k's time and network step (cheap: no state is written back).
    pub fn lane_clock(&self, k: usize) -> (f64, f64) {
        (self.lanes[k].time_s(), self.lanes[k].time_step_s)
    }

    /// Stops stepping lane k (its subject is done); it can still be read or replaced.
    pub fn park(&mut self, k: usize) {
        if self.status[k] == LaneStatus::Running {
            self.sync(k);
            self.status[k] = LaneStatus::Parked;
        }
    }

    /// Lane k goes on with another step and scheme, its substeps unchanged (the batch shares
    /// them): [`Simulation::change_time_step_with_substeps`] on the lane, whose integrators
    /// restart there. Refused (nothing changed) if the step cannot be used.
    pub fn change_time_step(&mut self, k: usize, time_step_s: f64, scheme: TimeScheme) -> Result<(), SimulationError> {
        let substeps = self.lanes[k].segment_substeps.clone();
        self.lanes[k].change_time_step_with_substeps(time_step_s, scheme, &substeps)
    }

    /// Puts `simulation` in lane k, running, in place of what was there (returned, its state
    /// current). Refused, giving `simulation` back, unless it has the batch's structure and plan.
    pub fn replace(&mut self, k: usize, simulation: Simulation) -> Result<Simulation, (BatchError, Simulation)> {
        let reference = if k == 0 && self.lanes.len() > 1 { 1 } else { 0 };
        if let Some(message) = structure_difference(&self.lanes[reference], &simulation) {
            return Err((BatchError { message }, simulation));
        }
        self.sync(k);
        let previous = std::mem::replace(&mut self.lanes[k], simulation);
        for i in 0..self.segments.len() {
            let simulation = &self.lanes[k];
            if simulation.meshes[i].elements <= self.segments[i].elements {
                self.segments[i].set_mesh(k, &simulation.meshes[i]);
                self.segments[i].gather(k, &simulation.states[i]);
            } else {
                // More elements than any lane had: the segment is laid out afresh, every other
                // lane's state written back and taken in again (exactly).
                for other in 0..self.lanes.len() {
                    if other != k {
                        self.sync_segment(other, i);
                    }
                }
                self.segments[i] = lay_out(&self.lanes, i);
            }
        }
        self.status[k] = LaneStatus::Running;
        self.synced[k] = true;
        Ok(previous)
    }

    /// Every lane's simulation with its current state, and its status.
    pub fn into_lanes(mut self) -> Vec<(Simulation, LaneStatus)> {
        for k in 0..self.lanes.len() {
            self.sync(k);
        }
        self.lanes.into_iter().zip(self.status).collect()
    }

    /// Writes lane k's state of segment i back into its simulation (if it is behind).
    fn sync_segment(&mut self, k: usize, i: usize) {
        if !self.synced[k] {
            self.segments[i].scatter(k, &mut self.lanes[k].states[i]);
        }
    }

    fn sync(&mut self, k: usize) {
        if !self.synced[k] {
            for (segment, state) in self.segments.iter().zip(&mut self.lanes[k].states) {
                segment.scatter(k, state);
            }
            self.synced[k] = true;
        }
    }

    /// Lane k stops with `error`; its simulation keeps the state it had when it failed —
    /// the state it would have alone, which stops at the same point.
    fn fail(&mut self, k: usize, error: SimulationError) {
        if self.status[k] == LaneStatus::Running {
            self.sync(k);
            self.status[k] = LaneStatus::Failed(error);
        }
    }

    /// Marks the running lanes of `failed` as failed with a non-finite state in segment `i`.
    fn fail_non_finite(&mut self, failed: LaneMask, i: usize, times: &[f64]) {
        if failed == 0 {
            return;
        }
        for k in 0..self.lanes.len() {
            if failed & (1 << k) != 0 {
                let segment = self.lanes[k].network.segments[i].name.clone();
                self.fail(k, SimulationError::NonFinite { time_s: times[k], segment });
            }
        }
    }

    /// ω at end `slot` (the `position`-th starting end of this substep) of the first lanes, four
    /// at a time, into `outgoing`, where the vector kernels run and the segment has b = 1 — the
    /// operations of `Simulation::fresh_outgoing`; returns how many lanes it did.
    fn vector_outgoing(&mut self, position: usize, slot: usize) -> usize {
        let end = self.lanes[0].ends[slot];
        let segment = &self.segments[end.segment.0];
        let lanes = segment.lanes;
        if !(self.lanes[0].constants.vector_kernels && segment.exponent == TubeLawExponent::One) {
            return 0;
        }
        let done = lanes - lanes % 4;
        for k in (0..done).step_by(4) {
            let traces: [(f64, f64); 4] = std::array::from_fn(|l| segment.end_trace(k + l, end.end));
            let law = |values: &[f64]| std::array::from_fn(|l| values[segment.end_interface(k + l, end.end)]);
            let (area, outward) = (traces.map(|t| t.0), traces.map(|t| t.1));
            let (wave_speed0, inverse_area0) =
                (law(&segment.interface_wave_speed0), law(&segment.interface_inverse_area0));
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
            let omega = unsafe { crate::kernel_avx2::batch_outgoing(area, outward, wave_speed0, inverse_area0) };
            #[cfg(not(target_arch = "x86_64"))]
            let omega: [f64; 4] = unreachable!(
                "vector kernels run on x86-64 only ({area:?} {outward:?} {wave_speed0:?} {inverse_area0:?})"
            );
            self.outgoing[position * lanes + k..position * lanes + k + 4].copy_from_slice(&omega);
        }
        done
    }

    /// The fluxes F* at both ends of segment `i` of the first lanes, four at a time, where the
    /// vector kernels run and the segment has b = 1 — the operations of
    /// `Simulation::end_fluxes`; returns how many lanes it did. An end whose coupling steps
    /// faster (the same in every lane: they share the plan) gets zero, its flux integrated.
    fn vector_end_fluxes(&mut self, i: usize) -> usize {
        let constants = self.lanes[0].constants;
        let segment = &self.segments[i];
        let lanes = segment.lanes;
        if !(constants.vector_kernels && segment.exponent == TubeLawExponent::One) {
            return 0;
        }
        let done = lanes - lanes % 4;
        let slots = [(self.lanes[0].inlet_slot[i], End::Inlet), (self.lanes[0].outlet_slot[i], End::Outlet)];
        let (simulations, segment) = (&self.lanes, &mut self.segments[i]);
        for (slot, end) in slots {
            for k in (0..done).step_by(4) {
                let at: [usize; 4] = std::array::from_fn(|l| segment.end_interface(k + l, end));
                let (mass, momentum) = if self.multirate[slot] {
                    ([0.0; 4], [0.0; 4])
                } else {
                    let state = |l: usize| simulations[k + l].end_states[slot];
                    let area: [f64; 4] = std::array::from_fn(|l| state(l).area);
                    let velocity: [f64; 4] = std::array::from_fn(|l| match end {
                        End::Inlet => -state(l).outward_velocity,
                        End::Outlet => state(l).outward_velocity,
                    });
                    let law = [
                        at.map(|j| segment.interface_inverse_area0[j]),
                        at.map(|j| segment.interface_pressure0[j]),
                        at.map(|j| segment.interface_stiffness[j]),
                    ];
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
                    let flux =
                        unsafe { crate::kernel_avx2::batch_end_flux(area, velocity, law, constants.inverse_density) };
                    #[cfg(not(target_arch = "x86_64"))]
                    let flux: ([f64; 4], [f64; 4]) =
                        unreachable!("vector kernels run on x86-64 only ({area:?} {velocity:?} {law:?})");
                    flux
                };
                for l in 0..4 {
                    segment.flux_mass[at[l]] = mass[l];
                    segment.flux_momentum[at[l]] = momentum[l];
                }
            }
        }
        done
    }

    /// One network step of every running lane, each of its own Δt: [`Simulation::step`] of all
    /// lanes at once. A lane that fails is marked so, with the error its simulation alone
    /// would have returned; the others go on. Parked and failed lanes are not stepped (the
    /// element kernels still compute them, and nothing reads those numbers).
    pub fn step(&mut self) {
        if !self.any_running() {
            return;
        }
        let lanes = self.lanes.len();
        // A lane that is not running keeps its state in its simulation, where it was synced
        // when it stopped; the batch's copy of it is scratch from now on.
        for k in 0..lanes {
            if self.status[k] == LaneStatus::Running {
                self.synced[k] = false;
            }
        }
        let max_substeps = self.lanes[0].max_substeps;
        // Scratch kept between steps: a step allocates nothing once the batch has stepped.
        let mut scratch = std::mem::take(&mut self.scratch);
        let Scratch { starts, times, vector_lanes, weights, scaled } = &mut scratch;
        starts.clear();
        starts.extend(self.lanes.iter().map(|lane| lane.time_s()));
        times.resize(lanes, 0.0);
        weights.resize(lanes, StepWeights::new(TimeScheme::AdamsBashforth2, 0.0, 0));
        self.outgoing.resize(self.lanes[0].ends.len() * lanes, 0.0);
        // The lanes share one schedule (their structure and plan are the same).
        let schedule = std::mem::take(&mut self.schedule);
        for substep in 0..max_substeps {
            for (k, lane) in self.lanes.iter().enumerate() {
                times[k] = starts[k] + substep as f64 * lane.time_step_s / lane.max_substeps as f64;
            }
            let work = &schedule[substep as usize];
            // The weak form on every element of every lane.
            for &i in &work.starting_segments {
                let failed = volume_pass(&mut self.segments[i], self.lanes[0].constants);
                self.fail_non_finite(failed, i, times);
            }
            // The outgoing characteristics at the ends of the segments starting a step, four
            // lanes at a time where the vector kernels run (the lanes beyond, one by one below).
            vector_lanes.clear();
            for (position, &slot) in work.starting_slots.iter().enumerate() {
                vector_lanes.push(self.vector_outgoing(position, slot));
            }
            // Each lane's couplings, with its own clock, from the outgoing characteristics at
            // its segments' ends (read from the batch's traces).
            for k in 0..lanes {
                if self.status[k] != LaneStatus::Running {
                    continue;
                }
                let lane = &mut self.lanes[k];
                for (position, &slot) in work.starting_slots.iter().enumerate() {
                    let fresh = if k < vector_lanes[position] {
                        self.outgoing[position * lanes + k]
                    } else {
                        let end = lane.ends[slot];
                        let (area, outward_velocity) = self.segments[end.segment.0].end_trace(k, end.end);
                        lane.outgoing_at(slot, area, outward_velocity)
                    };
                    lane.take_outgoing(slot, fresh, substep, self.multirate[slot]);
                }
                if let Err(error) = lane.solve_starting_couplings(times[k], substep) {
                    self.fail(k, error);
                }
            }
            // The upwind fluxes: the interior ones for all lanes at once, then each lane's end
            // fluxes from its couplings (after: a shorter lane's outlet is among a longer
            // lane's interior interfaces).
            for &i in &work.starting_segments {
                let failed = interior_fluxes(&mut self.segments[i], self.lanes[0].constants);
                self.fail_non_finite(failed, i, times);
                for k in self.vector_end_fluxes(i)..lanes {
                    if self.status[k] != LaneStatus::Running {
                        continue;
                    }
                    let (inlet, outlet) = self.lanes[k].end_fluxes(i);
                    self.segments[i].set_end_fluxes(k, inlet, outlet);
                }
                distribute_fluxes(&mut self.segments[i], self.lanes[0].constants);
            }
            // Adams–Bashforth with each lane's weights; the multirate ends' flux integrals;
            // then each lane's couplings' lumped states.
            for &i in &work.ending_segments {
                for (k, lane) in self.lanes.iter().enumerate() {
                    weights[k] = lane.ending_weights(i, substep);
                }
                adams_bashforth_update(&mut self.segments[i], weights, scaled, self.lanes[0].constants);
                let (inlet, outlet) = (self.lanes[0].inlet_slot[i], self.lanes[0].outlet_slot[i]);
                if !(self.multirate[inlet] || self.multirate[outlet]) {
                    continue;
                }
                for k in 0..lanes {
                    if self.status[k] != LaneStatus::Running {
                        continue;
                    }
                    for (end, integral) in self.lanes[k].take_end_integrals(i).into_iter().flatten() {
                        self.segments[i].add_end_flux_integral(k, end, integral);
                    }
                }
            }
            for k in 0..lanes {
                if self.status[k] != LaneStatus::Running {
                    continue;
                }
                self.lanes[k].advance_couplings(substep);
            }
        }
        self.schedule = schedule;
        self.scratch = scratch;
        for k in 0..lanes {
            if self.status[k] == LaneStatus::Running {
                self.lanes[k].steps += 1;
            }
        }
    }
}

/// Segment i of every lane side by side, each lane's state taken in.
fn lay_out(lanes: &[Simulation], i: usize) -> BatchSegment {
    let meshes: Vec<_> = lanes.iter().map(|lane| &lane.meshes[i]).collect();
    let mut segment = BatchSegment::new(&meshes);
    for (k, lane) in lanes.iter().enumerate() {
        segment.gather(k, &lane.states[i]);
    }
    segment
}

/// How `other` differs from `reference` in what a batch shares, if it does.
fn structure_difference(reference: &Simulation, other: &Simulation) -> Option<String> {
    if other.meshes.len() != reference.meshes.len() {
        return Some(format!("{} segments, the batch has {}", other.meshes.len(), reference.meshes.len()));
    }
    for (i, (a, b)) in reference.meshes.iter().zip(&other.meshes).enumerate() {
        if (a.order, a.exponent) != (b.order, b.exponent) {
            return Some(format!(
                "segment {} has order {} ({:?}), the batch order {} ({:?})",
                other.network.segments[i].name, b.order, b.exponent, a.order, a.exponent
            ));
        }
    }
    if other.coupling_labels != reference.coupling_labels
        || other.coupling_ends != reference.coupling_ends
        || other.ends != reference.ends
    {
        return Some("its couplings or their segment ends differ".into());
    }
    if other.segment_substeps != reference.segment_substeps {
        let i = (0..reference.segment_substeps.len())
            .find(|&i| other.segment_substeps[i] != reference.segment_substeps[i])
            .unwrap_or(0);
        return Some(format!(
            "segment {} takes {} substeps, the batch {} (a batch shares one substep plan)",
            other.network.segments[i].name, other.segment_substeps[i], reference.segment_substeps[i]
        ));
    }
    let (a, b) = (reference.constants, other.constants);
    if a.inverse_density.to_bits() != b.inverse_density.to_bits()
        || a.friction_over_density.to_bits() != b.friction_over_density.to_bits()
    {
        return Some("its fluid differs (a batch shares the blood's density and friction)".into());
    }
    if a.vector_kernels != b.vector_kernels {
        return Some("it asks for other element kernels".into());
    }
    None
}
