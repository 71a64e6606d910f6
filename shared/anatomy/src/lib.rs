//! # anatomy — the adult circulation of Mynard & Smolich (2015), reconstructed
//!
//! Brief overview. [`Tables::load`] reads the compiled-in network tables (`data/`, generated
//! by `tools/anatomy/` and documented in `data/README.md`): MS2015's systemic arteries via the
//! Pulse Wave Database, and constructed coronary arteries, veins, pulmonary vessels and beds.
//! A [`Subject`] holds everything else a run needs — heart, valves, beats, per-segment and
//! per-bed scalings, reference and initial pressures; [`Subject::baseline`] is the baseline
//! adult. [`adult_circulation`] turns the two into a validated closed-loop
//! [`circulation::Network`] at a [`Mesh`].
//!
//! No I/O: the tables are compiled in.

mod build;
pub mod calibration;
mod knobs;
mod subject;
mod tables;

pub use build::{adult_circulation, network_segments, ElementLengths, Mesh, LVOT, RVOT};
pub use knobs::{knob, knob_names, Knob, CALIBRATION, KNOBS};
pub use subject::{
    BedScaling, CoronaryLayerScaling, HeartParameters, NetworkConstants, Pressures, SegmentScaling, Subject, Valves,
    MAX_BEATS,
};
pub use tables::{BedRow, JunctionRow, SegmentRow, Tables, VesselKind};
