//! The final stage (issue 6): the subjects dataset, the paper's experiment grid, the evaluation
//! of every regressor with BCa intervals, and the tables, figures and report that show it.
//!
//! # Brief overview
//! [`Dataset`] reads and writes the CSV layout of the export (every problem with its line and
//! column). [`grid`] is the paper's design: [`grid::Setup`]s (PTT/PAT at a site, or a two-site
//! difference) × the 23 [`grid::InputCombination`]s × four [`grid::Target`]s, each a
//! [`grid::ModelKey`]. [`runner::plan`] selects each model's rows ([`model_data::ModelData`]);
//! [`runner::run`] executes its [`work::WorkItem`]s — a point fit, B bootstrap refits and the
//! jackknife refits — on a worker pool, one `learn::fit` per thread, skipping items already in
//! the caller's [`results_log`]. [`summary::summarise`] turns the records into r and its BCa
//! interval per model; [`tables`], [`figures`] (via [`svg`] and [`png`]) and [`report`] render
//! them, [`paper_statements`] sets ours beside every correlation the paper's text states, and
//! [`outputs::render_outputs`] gathers every file of the output folder. [`predict`] applies a
//! saved model to a timings CSV.
//!
//! No file, network, clock or environment access: the coordinator reads and writes the files;
//! this crate takes text and returns text and bytes. Randomness is keyed ([`seeds`]).

pub mod csv_text;
pub mod dataset;
mod dataset_problems;
mod dataset_reader;
pub mod diagnostics;
pub mod figures;
pub mod grid;
pub mod layout;
pub mod model_data;
pub mod outputs;
pub mod paper_statements;
pub mod png;
pub mod predict;
pub mod report;
pub mod results_log;
pub mod runner;
pub mod seeds;
pub mod summary;
pub mod svg;
pub mod tables;
pub mod work;

pub use dataset::{Dataset, MergeError, Split, SubjectRecord, PROVENANCE_COLUMNS};
pub use dataset_problems::{DatasetError, DatasetProblem};
