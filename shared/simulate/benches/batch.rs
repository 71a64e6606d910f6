//! Subjects in lockstep against the same subjects alone: ns per element-step per subject.
//!
//! `cargo bench -p simulate --bench batch [-- quick]`. Sampled subjects (seed 2026), each on its
//! own mesh (the paper's element rule: their counts differ, a batch pads the shorter lanes), on
//! the baseline's substep plan at the fast presets' AB2 phase (orders 3/2), each at its own
//! stable step — the set-up of `tests/batch.rs`, whose lanes give
//! bit-for-bit their runs alone. Each subject first runs alone for 0.3 s from rest (into its
//! first systole); then the same stretch of network steps is timed alone, subject after
//! subject, and in batches of 4 and 8 lanes, three times each, alternated (median). An
//! element-step is one element advanced by one of its substeps, everything included.
//! Single-threaded; the machine and the date go in BENCHMARKS.md.

use std::time::Instant;

use anatomy::{adult_circulation, Mesh, Subject, Tables};
use circulation::{plan_time_steps, time_step_for_substeps, BatchSimulation, Simulation, SimulationSettings};
use population::{sample_subject, PopulationSpec};
use simulate::{FAST_BOUNDS, FAST_MAX_SUBSTEPS, FAST_PREVIOUS};

const MESH: Mesh = Mesh::PAPER_TRAIN;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Each subject's simulation on the shared plan at its own step, run alone for 0.3 s.
fn warmed_up(tables: &Tables, subjects: &[Subject], substeps: &[u32]) -> Vec<Simulation> {
    let scheme = FAST_PREVIOUS.scheme;
    subjects
        .iter()
        .map(|subject| {
            let network = adult_circulation(tables, subject, &MESH).expect("the subject builds");
            let step = time_step_for_substeps(&network, &FAST_BOUNDS, scheme, substeps, FAST_PREVIOUS.largest_step_s)
                .expect("a stable step");
            let mut simulation =
                Simulation::new(&network, SimulationSettings::new(step, None)).expect("valid settings");
            simulation.change_time_step_with_substeps(step, scheme, substeps).expect("the shared plan");
            while simulation.time_s() < 0.3 {
                simulation.step().expect("the warm-up runs");
            }
            simulation
        })
        .collect()
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let tables = Tables::load().expect("the tables load");
    let baseline = adult_circulation(&tables, &Subject::baseline(), &MESH).expect("the baseline builds");
    let plan =
        plan_time_steps(&baseline, &FAST_BOUNDS, FAST_PREVIOUS.scheme, FAST_PREVIOUS.largest_step_s, FAST_MAX_SUBSTEPS)
            .expect("a plan");
    let substeps = plan.substeps;
    let subjects: Vec<Subject> =
        (0..8).map(|index| sample_subject(&PopulationSpec::default(), 2026, index).expect("a subject")).collect();
    // Each subject's own element-steps per network step (the padding of a batch is not work).
    let element_steps_per_step: u64 = subjects
        .iter()
        .map(|subject| {
            let network = adult_circulation(&tables, subject, &MESH).expect("the subject builds");
            network.segments.iter().zip(&substeps).map(|(s, &r)| s.elements as u64 * r as u64).sum::<u64>()
        })
        .sum();
    let steps = if quick { 200 } else { 3000 };
    println!(
        "{} subjects, {} to {} elements, {:.0} element-steps per network step and subject, {steps} network steps timed",
        subjects.len(),
        subjects.iter().map(|s| adult_circulation(&tables, s, &MESH).unwrap().total_elements()).min().unwrap(),
        subjects.iter().map(|s| adult_circulation(&tables, s, &MESH).unwrap().total_elements()).max().unwrap(),
        element_steps_per_step as f64 / subjects.len() as f64
    );
    let per_element_step = |seconds: f64| 1e9 * seconds / (element_steps_per_step * steps as u64) as f64;
    let (mut alone, mut batch4, mut batch8) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..if quick { 1 } else { 3 } {
        let mut simulations = warmed_up(&tables, &subjects, &substeps);
        let start = Instant::now();
        for simulation in &mut simulations {
            for _ in 0..steps {
                simulation.step().expect("the subject runs");
            }
        }
        alone.push(per_element_step(start.elapsed().as_secs_f64()));
        for (width, results) in [(4, &mut batch4), (8, &mut batch8)] {
            let mut simulations = warmed_up(&tables, &subjects, &substeps);
            let mut batches = Vec::new();
            while !simulations.is_empty() {
                let rest = simulations.split_off(width.min(simulations.len()));
                batches.push(BatchSimulation::new(std::mem::replace(&mut simulations, rest)).expect("one structure"));
            }
            let start = Instant::now();
            for batch in &mut batches {
                for _ in 0..steps {
                    batch.step();
                }
                assert!((0..batch.lane_count()).all(|k| *batch.status(k) == circulation::LaneStatus::Running));
            }
            results.push(per_element_step(start.elapsed().as_secs_f64()));
        }
    }
    let range = |v: &Vec<f64>| {
        let (lo, hi) = v.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        format!("{:.1} ({lo:.1}–{hi:.1})", median(v.clone()))
    };
    println!("{:<22} {:>28}", "", "ns per element-step per subject");
    println!("{:<22} {:>28}", "alone, one by one", range(&alone));
    println!("{:<22} {:>28}", "batches of 4 lanes", range(&batch4));
    println!("{:<22} {:>28}", "batches of 8 lanes", range(&batch8));
}
