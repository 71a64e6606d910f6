//! # circulation — 1D blood flow in vessel networks
//!
//! Brief overview. A [`Network`] (validated by [`NetworkBuilder`]) lists segments, junctions
//! and boundaries. A [`Simulation`] lowers it: every [`SegmentSpec`] becomes a mesh of modal
//! Legendre DG elements of its order (the paper's section 2.2, after Alastruey et al. 2012)
//! with the tube law [`TubeLaw`] (`eq:ptoArelationship`) precomputed at the quadrature
//! points; every segment end is owned by one coupling (a boundary condition or a junction). A
//! segment may have a viscoelastic wall ([`WallViscosity`], MS2015's; the paper's is elastic),
//! taken by an implicit viscous step after each of its elastic steps.
//! [`Simulation::step`] advances everything by one fixed Δt of second-order Adams–Bashforth.
//! [`ProbePoint`]s read A, U, p, q and c anywhere, cheaply, every step; the [`Recorder`]
//! samples them at a fixed rate.
//!
//! The crate does no I/O, reads no clock, environment or global random state, and never
//! panics on bad data: problems in a description are [`InvalidNetwork`], failures during a
//! run are [`SimulationError`] values naming the segment or coupling and the time.
//! Units are SI throughout.

mod batch_segment;
mod boundary;
mod coupling;
mod interpolation;
mod kernel_avx2;
mod legendre;
mod local_time_stepping;
pub mod lumped_models;
mod multistep;
mod network;
mod network_checks;
mod recorder;
mod segment;
mod simulation;
mod stability;
mod tube_law;
mod viscous_wall;

pub use batch_segment::MAX_LANES;
pub use boundary::{
    BoundaryKind, FlowSignal, Interpolation, PreparedPressure, PressureSignal, TimeTable, WindkesselSpec,
};
pub use coupling::CouplingDiagnostics;
pub use interpolation::Interpolant;
pub use legendre::{gauss_legendre, legendre_values, quadrature_points_for_order};
pub use local_time_stepping::LocalTimeStepping;
pub use multistep::TimeScheme;
pub use network::{
    default_element_count, BoundaryId, BoundaryInput, BoundarySpec, ComponentInput, ComponentKind, ComponentSpec, End,
    Fluid, InvalidNetwork, JunctionId, JunctionInput, JunctionSpec, Network, NetworkBuilder, NetworkProblem,
    SegmentEnd, SegmentId, SegmentSpec, WallLaw, WallViscosity,
};
pub use recorder::{ProbeRecord, Recorder};
pub use simulation::{
    BatchError, BatchSimulation, Kernels, LaneStatus, ProbePoint, ProbeSample, Simulation, SimulationError,
    SimulationSettings,
};
pub use stability::{
    plan_time_steps, segment_stable_time_steps, substeps_for, time_step_for_substeps, StabilityBounds, TimeStepPlan,
};
pub use tube_law::{TubeLaw, TubeLawExponent, WallReference};
