//! What the final stage's full point-estimate tables cost: `analysis::runner::plan` and `run` with
//! no bootstrap reps (one point fit per model: the paper's 8 setups × 23 input combinations × 4
//! targets = 736 fits) at the paper's size, 5222 accepted training and 930 accepted test subjects.
//!
//! The data are synthetic ([`synthetic`]: seeded, shaped like the virtual database's rows, not
//! simulated), read through `Dataset::from_csv` like an export. Measured: wall time and CPU
//! seconds (getrusage, user + system of the process) of the whole run, and with `--threads 1`,
//! where the fits run one after another on one worker thread while this thread waits, each fit's
//! CPU seconds as the process's CPU time between two finished items. On a shared machine CPU
//! seconds are the robust figure; wall time measures the neighbours.
//!
//! `cargo bench -p analysis --bench tables -- [--threads N] [--setups paper|all|PTT_LCA,…]
//! [--limit N]` (defaults: 1 thread, the paper's 8 setups, every model). Each fit's line goes to
//! `tables-bench-fits.csv` under the bench's temporary folder.

#[path = "tables/synthetic.rs"]
mod synthetic;

use analysis::grid::{self, ModelKey, Setup};
use analysis::runner::{self, EvaluationOptions};
use analysis::work::CompletedWork;
use analysis::Dataset;
use std::io::Write;
use std::time::Instant;

const DATA_SEED: u64 = 20191209;

struct Arguments {
    threads: usize,
    setups: Vec<Setup>,
    limit: Option<usize>,
}

fn parse_arguments() -> Arguments {
    let mut arguments = Arguments { threads: 1, setups: grid::paper_setups(), limit: None };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| panic!("{arg} needs a value"));
        match arg.as_str() {
            "--bench" => {} // cargo bench passes it to every bench binary
            "--threads" => arguments.threads = value().parse().expect("--threads N"),
            "--limit" => arguments.limit = Some(value().parse().expect("--limit N")),
            "--setups" => {
                arguments.setups = match value().as_str() {
                    "paper" => grid::paper_setups(),
                    "all" => grid::all_setups(),
                    names => names
                        .split(',')
                        .map(|name| Setup::parse(name).unwrap_or_else(|| panic!("`{name}` is not a setup")))
                        .collect(),
                }
            }
            other => panic!("unknown argument `{other}` (--threads N, --setups paper|all|A,B, --limit N)"),
        }
    }
    arguments
}

/// CPU seconds of this process, user + system, all threads.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we own and reads nothing else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) }, 0, "getrusage");
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

/// Peak resident memory of this process in MiB (ru_maxrss is in KiB on Linux).
fn peak_memory_mib() -> f64 {
    // SAFETY: as in `cpu_seconds`.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) }, 0, "getrusage");
    usage.ru_maxrss as f64 / 1024.0
}

/// One finished fit as measured here.
struct FitTiming {
    key: ModelKey,
    wall_s: f64,
    cpu_s: f64,
    iterations: usize,
    evaluations: usize,
    converged: bool,
    r: Option<f64>,
    error: Option<String>,
}

impl FitTiming {
    fn inputs(&self) -> usize {
        self.key.inputs.len()
    }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, count) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    sum / count as f64
}

fn main() {
    let arguments = parse_arguments();
    let started = Instant::now();
    let csv = synthetic::dataset_csv(DATA_SEED);
    let dataset = Dataset::from_csv(&csv).unwrap_or_else(|e| panic!("the synthetic dataset does not read: {e:?}"));
    drop(csv);
    let mut models = grid::grid(&arguments.setups);
    models.truncate(arguments.limit.unwrap_or(usize::MAX));
    let planned = runner::plan(&dataset, &models).unwrap_or_else(|missing| panic!("columns missing: {missing:?}"));
    let first = &planned[0].data;
    println!(
        "synthetic data (seed {DATA_SEED}, shaped like the database, not simulated): {} rows, {} train and {} test \
         rows per model, {} not accepted; built in {:.1} s",
        dataset.rows(),
        first.train_rows.len(),
        first.test_rows.len(),
        first.left_out.not_accepted,
        started.elapsed().as_secs_f64()
    );
    let options = EvaluationOptions { bootstrap_reps: 0, ..EvaluationOptions::default() };
    let max_iterations = options.fit.max_iterations;
    println!("{} point fits on {} thread(s)", planned.len(), arguments.threads);

    let mut timings = Vec::with_capacity(planned.len());
    let (run_wall, run_cpu) = (Instant::now(), cpu_seconds());
    let (mut last_wall, mut last_cpu) = (0.0, run_cpu);
    let records = runner::run(
        &dataset,
        &planned,
        &options,
        arguments.threads,
        Vec::new(),
        &mut |_, _| {},
        &mut |completed: &CompletedWork| {
            let (wall, cpu) = (run_wall.elapsed().as_secs_f64(), cpu_seconds());
            let summary = completed.model_file.as_ref().map(|file| file.summary.clone());
            let timing = FitTiming {
                key: ModelKey::parse(&completed.record.model).expect("a model of the grid"),
                wall_s: wall - last_wall,
                cpu_s: cpu - last_cpu,
                iterations: summary.as_ref().map_or(0, |s| s.iterations),
                evaluations: summary.as_ref().map_or(0, |s| s.evaluations),
                converged: summary.as_ref().is_some_and(|s| s.converged),
                r: completed.record.r,
                error: completed.record.error.clone(),
            };
            (last_wall, last_cpu) = (wall, cpu);
            println!(
                "[{}/{}] {:<28} {:6.2} CPU s {:6.2} s wall, {:3} iterations, {:3} evaluations{}, r = {}",
                timings.len() + 1,
                planned.len(),
                completed.record.model,
                timing.cpu_s,
                timing.wall_s,
                timing.iterations,
                timing.evaluations,
                if timing.converged { "" } else { " (not converged)" },
                timing
                    .r
                    .map_or_else(|| format!("none: {}", timing.error.as_deref().unwrap_or("?")), |r| format!("{r:.3}"))
            );
            timings.push(timing);
            Ok(())
        },
    )
    .expect("the handler never refuses");
    let (wall, cpu) = (run_wall.elapsed().as_secs_f64(), cpu_seconds() - run_cpu);
    assert_eq!(records.len(), planned.len());
    write_fits_csv(&timings);
    report(&arguments, &timings, wall, cpu, max_iterations);
}

fn write_fits_csv(timings: &[FitTiming]) {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("tables-bench-fits.csv");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&path).expect("fits CSV"));
    writeln!(file, "model,inputs,cpu_s,wall_s,iterations,evaluations,converged,r,error").unwrap();
    for t in timings {
        let r = t.r.map_or(String::new(), |r| r.to_string());
        let error = t.error.as_deref().unwrap_or("").replace([',', '\n'], ";");
        writeln!(
            file,
            "{},{},{:.3},{:.3},{},{},{},{r},{error}",
            t.key.name(),
            t.inputs(),
            t.cpu_s,
            t.wall_s,
            t.iterations,
            t.evaluations,
            t.converged
        )
        .unwrap();
    }
    println!("each fit: {}", path.display());
}

fn report(arguments: &Arguments, timings: &[FitTiming], wall: f64, cpu: f64, max_iterations: usize) {
    let setups: Vec<String> = arguments.setups.iter().map(|s| s.name()).collect();
    let failed = timings.iter().filter(|t| t.error.is_some()).count();
    println!();
    println!("| setups | fits | threads | wall s | CPU s | CPU s per fit | failed | peak memory |");
    println!("|---|---|---|---|---|---|---|---|");
    println!(
        "| {} | {} | {} | {wall:.0} | {cpu:.0} | {:.2} | {failed} ({:.1} %) | {:.0} MiB |",
        setups.join(", "),
        timings.len(),
        arguments.threads,
        cpu / timings.len() as f64,
        100.0 * failed as f64 / timings.len() as f64,
        peak_memory_mib()
    );
    let per_fit = arguments.threads == 1;
    println!();
    if !per_fit {
        println!("(per-fit CPU seconds below are the run's mean: fits overlap on {} threads)", arguments.threads);
    }
    println!("| inputs d | fits | CPU s per fit, mean (min–max) | evaluations, mean (max) | iterations, max | not converged | test r, mean |");
    println!("|---|---|---|---|---|---|---|");
    let mut cpu_by_inputs = Vec::new();
    for d in 1..=4 {
        let group: Vec<&FitTiming> = timings.iter().filter(|t| t.inputs() == d).collect();
        if group.is_empty() {
            continue;
        }
        let cpu_mean = if per_fit { mean(group.iter().map(|t| t.cpu_s)) } else { cpu / timings.len() as f64 };
        cpu_by_inputs.push((d, cpu_mean));
        let range = if per_fit {
            let min = group.iter().map(|t| t.cpu_s).fold(f64::INFINITY, f64::min);
            let max = group.iter().map(|t| t.cpu_s).fold(0.0, f64::max);
            format!(" ({min:.1}–{max:.1})")
        } else {
            String::new()
        };
        println!(
            "| {d} | {} | {cpu_mean:.2}{range} | {:.1} ({}) | {} | {} | {:.3} |",
            group.len(),
            mean(group.iter().map(|t| t.evaluations as f64)),
            group.iter().map(|t| t.evaluations).max().unwrap_or(0),
            group.iter().map(|t| t.iterations).max().unwrap_or(0),
            group.iter().filter(|t| !t.converged).count(),
            mean(group.iter().filter_map(|t| t.r)),
        );
    }
    let at_cap = timings.iter().filter(|t| t.iterations >= max_iterations).count();
    println!("fits at the iteration cap ({max_iterations}): {at_cap}");

    println!();
    println!("| setup | aPWV r | DBP r | SBP r | SV r | (mean over the combinations fitted) |");
    println!("|---|---|---|---|---|---|");
    for setup in &arguments.setups {
        let cells: Vec<String> = grid::Target::ALL
            .iter()
            .map(|&target| {
                let rs = timings.iter().filter(|t| &t.key.setup == setup && t.key.target == target).filter_map(|t| t.r);
                format!("{:.3}", mean(rs))
            })
            .collect();
        println!("| {} | {} | |", setup.name(), cells.join(" | "));
    }
    extrapolate(&cpu_by_inputs);
}

/// The paper's whole grid at this run's mean CPU seconds per fit for each number of inputs.
fn extrapolate(cpu_by_inputs: &[(usize, f64)]) {
    let paper = grid::grid(&grid::paper_setups());
    let mut core_seconds = 0.0;
    for key in &paper {
        let Some(&(_, cpu)) = cpu_by_inputs.iter().find(|(d, _)| *d == key.inputs.len()) else {
            println!("\nno extrapolation: this run has no fit with {} inputs", key.inputs.len());
            return;
        };
        core_seconds += cpu;
    }
    println!();
    println!(
        "EXTRAPOLATION to the paper's {} point fits (8 setups × 92) from this run's CPU s per fit by d: \
         {:.0} CPU s = {:.2} core-hours; wall on N cores ≈ CPU / N: 2 cores {:.0} min, 16 cores {:.0} min, \
         64 cores {:.1} min",
        paper.len(),
        core_seconds,
        core_seconds / 3600.0,
        core_seconds / 2.0 / 60.0,
        core_seconds / 16.0 / 60.0,
        core_seconds / 64.0 / 60.0
    );
}
