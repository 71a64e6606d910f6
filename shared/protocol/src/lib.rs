//! # protocol — what pulsefarm reads and writes
//!
//! Brief overview. A virtual subject travels as a JSON *subject file* (format
//! `pulsefarm-subject/1`, every quantity in SI with its unit in the key).
//! [`subject_to_json`] writes an [`anatomy::Subject`]; [`subject_from_json`] reads one back,
//! checking everything and reporting every problem at once — missing keys, wrong types,
//! non-finite or unphysical values — each with its path in the file (`heart.left_ventricle.
//! max_elastance_pa_m3`). [`farm`] holds the farm's wire types (lease, job spec, job result and
//! its validation, the read-only views) and the study file (TOML); [`design_file`] the design
//! of a calibration (`coordinator calibrate --design`).

pub mod design_file;
pub mod farm;
mod subject_file;

pub use subject_file::{subject_from_json, subject_from_value, subject_to_json, SubjectFileError, SUBJECT_FORMAT};
