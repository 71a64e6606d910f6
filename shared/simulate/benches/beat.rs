//! Core-seconds per simulated beat of the baseline subject at the paper's discretizations.
//!
//! `cargo bench -p simulate --bench beat` times a stretch of steps (after a warm-up of the first
//! 0.1 s) on one core and scales it to one 0.8 s beat (HR 75): per-step cost does not depend on
//! the phase of the beat except through the couplings' Newton iterations, which the stretch
//! covers at the start of systole.

use std::time::Instant;

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{Simulation, SimulationSettings};
use simulate::RunSettings;

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let tables = Tables::load().expect("the tables load");
    let subject = Subject::baseline();
    println!("{:<12} {:>9} {:>10} {:>14} {:>16}", "settings", "elements", "dt (s)", "µs per step", "core-s per beat");
    for (name, settings) in [("paper-train", RunSettings::paper_train()), ("paper-test", RunSettings::paper_test())] {
        let network = adult_circulation(&tables, &subject, &settings.mesh).expect("the baseline builds");
        let simulate::TimeStepping::Fixed { time_step_s: dt } = settings.time_stepping else { unreachable!() };
        let mut simulation = Simulation::new(&network, SimulationSettings::new(dt, None)).expect("valid settings");
        let warm_up = (0.1 / dt) as usize;
        for _ in 0..warm_up {
            simulation.step().expect("the warm-up runs");
        }
        let steps = if quick { 5_000 } else { 50_000 };
        let mut per_step = Vec::new();
        for _ in 0..3 {
            let start = Instant::now();
            for _ in 0..steps {
                simulation.step().expect("the benchmark runs");
            }
            per_step.push(start.elapsed().as_secs_f64() / steps as f64);
        }
        per_step.sort_by(f64::total_cmp);
        let median = per_step[1];
        println!(
            "{name:<12} {:>9} {dt:>10.1e} {:>14.1} {:>16.1}",
            network.total_elements(),
            median * 1e6,
            median * 0.8 / dt
        );
    }
}
