//! Core-seconds per 11-beat subject of the baseline at every preset, side by side.
//!
//! `cargo bench -p simulate --bench beat [-- quick]`. The paper's presets (one fixed Δt) are timed
//! over a stretch of steps after a warm-up of 0.1 s and scaled to the subject's 8.8 s (per-step
//! cost does not depend on the phase of the beat except through the couplings' Newton
//! iterations, which the stretch covers at the start of systole); a whole run of theirs takes
//! minutes to hours. The fast presets run the whole subject, three times (once with `quick`),
//! and report the median: their cost depends on the phase (settling, recorded) and the plan.
//! Single-threaded; the machine and the date go in BENCHMARKS.md.

use std::time::Instant;

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{Simulation, SimulationSettings};
use simulate::{run_subject, Preset, TimeStepping};

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let tables = Tables::load().expect("the tables load");
    let subject = Subject::baseline();
    let onsets = subject.onsets();
    let simulated_s = onsets[onsets.len() - 1] + subject.beats[subject.beats.len() - 1].duration_s;
    println!(
        "{:<12} {:>8} {:>12} {:>16} {:>14} {:>20}",
        "preset", "elements", "Δt (s)", "element-steps/s", "core-s/subject", "ns per element-step"
    );
    for preset in Preset::ALL {
        let settings = preset.settings();
        let network = adult_circulation(&tables, &subject, &settings.mesh).expect("the baseline builds");
        let (time_step, element_steps_per_s, core_s) = match settings.time_stepping {
            TimeStepping::Fixed { time_step_s } => {
                let mut simulation =
                    Simulation::new(&network, SimulationSettings::new(time_step_s, None)).expect("valid settings");
                for _ in 0..(0.1 / time_step_s) as usize {
                    simulation.step().expect("the warm-up runs");
                }
                let steps = if quick { 5_000 } else { 50_000 };
                let per_step = median(
                    (0..3)
                        .map(|_| {
                            let start = Instant::now();
                            for _ in 0..steps {
                                simulation.step().expect("the benchmark runs");
                            }
                            start.elapsed().as_secs_f64() / steps as f64
                        })
                        .collect(),
                );
                let element_steps_per_s = network.total_elements() as f64 / time_step_s;
                (format!("{time_step_s:.1e}"), element_steps_per_s, per_step * simulated_s / time_step_s)
            }
            TimeStepping::PerSubject { .. } | TimeStepping::Lockstep { .. } => {
                let mut last = None;
                let times = (0..if quick { 1 } else { 3 })
                    .map(|_| {
                        let start = Instant::now();
                        last = Some(run_subject(&subject, &settings, &mut |_| {}).expect("the baseline runs"));
                        start.elapsed().as_secs_f64()
                    })
                    .collect();
                let run = last.expect("one run at least");
                (format!("{:.2e}", run.time_step_s), run.element_steps_per_s, median(times))
            }
        };
        println!(
            "{:<12} {:>8} {:>12} {:>16.3e} {:>14.1} {:>20.1}",
            preset.name(),
            network.total_elements(),
            time_step,
            element_steps_per_s,
            core_s,
            1e9 * core_s / (element_steps_per_s * simulated_s)
        );
    }
}
