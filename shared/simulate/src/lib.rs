//! # simulate — one virtual subject, start to finish
//!
//! Brief overview. [`run_subject`] builds the subject's network ([`anatomy::adult_circulation`]),
//! runs every beat with a fixed Δt, and records the final beat: pressure, flow, area and wave
//! speed at the [`Site`]s (aortic root, arch, carotids, brachials, radials, femorals, main
//! pulmonary artery, coronary ostia) and the four chambers' pressures and volumes, all at a fixed
//! sampling interval from the last beat's R-wave. It also measures the blood-volume drift and
//! the beat-to-beat periodicity. A [`Preset`] names how a subject is run (`paper-train`,
//! `paper-test`: the paper's discretizations at one fixed Δt; `fast-train`, `fast-test`: the same
//! orders with Δt chosen per subject and local time stepping) and gives its [`RunSettings`].
//!
//! No I/O and no clock: the caller times the run and writes the records.

mod lockstep;
mod record;
mod recording;
mod run;
mod settings;
mod sites;

pub use circulation::MAX_LANES;
pub use lockstep::{run_subjects, run_subjects_as_they_end, SubjectEvents};
pub use record::{BeatRecord, ChamberRecord, SiteRecord};
pub use run::{run_subject, SubjectRun, SubjectRunError};
pub use settings::{
    Phase, Preset, RunSettings, TimeStepping, FAST_BOUNDS, FAST_MAX_SUBSTEPS, FAST_PREVIOUS, FAST_RECORD, FAST_RETRIES,
    FAST_SETTLE, SAMPLE_INTERVAL_S, STABILITY_LIMIT,
};
pub use sites::{Site, SITES};
