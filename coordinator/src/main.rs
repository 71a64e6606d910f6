//! The pulsefarm coordinator. Thin glue over the library crates.
//!
//! `coordinator sample --seed S --index I` prints subject I of the study with seed S as a
//! subject file (JSON): the same (seed, index) is the same subject on every machine.
//! `coordinator run study.toml` is the one-command local study (serve, local workers, progress,
//! final stage). `coordinator serve` serves a study's job queue to workers (docs/farm-api.md); `check` runs
//! the invariant checker on a database; `export` writes the dataset and the waveforms; `manifest`
//! publishes chunks of exports as one database.
//! `coordinator analyze` runs the final stage (tables, figures, report, models) on a dataset CSV
//! or the farm database; `predict` applies a saved model to measured timings.

mod analyze_command;
mod bench_command;
mod calibrate_command;
mod check_command;
mod export_command;
mod manifest_command;
mod migrate_command;
mod predict_command;
mod run_command;
mod serve_command;
mod supervision;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use population::{PopulationSpec, Sampler};

#[derive(Parser)]
#[command(name = "coordinator", version, about = "pulsefarm coordinator: virtual-subject studies")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// How log lines are written: `text`, or `json` (one object a line, for a cluster's log
    /// collector). `RUST_LOG` filters them (default `info`; `debug` adds every HTTP request).
    #[arg(long, global = true, value_enum, env = "PULSEFARM_LOG_FORMAT", default_value = "text")]
    log_format: farm_log::LogFormat,
}

#[derive(Subcommand)]
enum Command {
    /// Print one sampled virtual subject as a subject file (JSON) on standard output.
    Sample {
        /// The study's seed
        #[arg(long)]
        seed: u64,
        /// The subject's index in the study
        #[arg(long)]
        index: u64,
        /// Also print the drawn subject-level variables (HR, σ, α, β, γ, …) as JSON on standard error
        #[arg(long)]
        variables: bool,
    },
    /// The one-command local study: serve it, run local workers, show progress, then the final stage.
    Run(run_command::RunArgs),
    /// Serve a study's job queue to workers over HTTP (docs/farm-api.md).
    Serve(serve_command::ServeArgs),
    /// Check the lifecycle's invariants on a database; exits 1 if any is broken.
    Check(check_command::CheckArgs),
    /// Write one row per subject (CSV or Parquet) and the waveforms.
    Export(export_command::ExportArgs),
    /// Write (or --check) the manifest of a published database: chunk folders of `export --gzip
    /// --no-waveforms`, merged and counted, every file with its SHA-256
    Manifest(manifest_command::ManifestArgs),
    /// Bring a database written by an older coordinator up to this one's schema.
    Migrate(migrate_command::MigrateArgs),
    /// The population's calibration: one evaluation (a study with knobs set, its acceptance
    /// statistics against the paper's and its baseline against the targets), every point of a
    /// design (--design), the history match over a design's waves (--history-match), or the
    /// statistics of a database (--db)
    Calibrate(calibrate_command::CalibrateArgs),
    /// The final stage: fit the paper's grid of regressors, BCa intervals, tables, figures, report.
    Analyze(analyze_command::AnalyzeArgs),
    /// Apply a saved model (DIR/models/…) to a timings CSV: prints `prediction,sd` per row.
    Predict(predict_command::PredictArgs),
    /// Load benchmark: concurrent HTTP clients leasing and completing noop jobs (BENCHMARKS.md).
    #[command(hide = true)]
    BenchQueue(bench_command::BenchArgs),
}

fn sample(seed: u64, index: u64, variables: bool) -> ExitCode {
    let sampler = match Sampler::new(PopulationSpec::default()) {
        Ok(sampler) => sampler,
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            return ExitCode::from(1);
        }
    };
    match sampler.sample(seed, index) {
        Ok(virtual_subject) => {
            let json = protocol::subject_to_json(&virtual_subject.subject);
            println!("{}", serde_json::to_string_pretty(&json).expect("a subject serialises"));
            if variables {
                let json = coordinator::queue::variables_json(&virtual_subject.variables);
                eprintln!("{}", serde_json::to_string_pretty(&json).expect("numbers serialise"));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("coordinator: error: subject {index} of seed {seed}: {e}");
            ExitCode::from(1)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(message) = farm_log::init(cli.log_format, coordinator::progress::print_line) {
        eprintln!("coordinator: error: {message}");
        return ExitCode::from(2);
    }
    // Every process a command starts (serve, workers, a calibration's run) logs the same way.
    // Set before any thread exists.
    std::env::set_var("PULSEFARM_LOG_FORMAT", cli.log_format.as_str());
    match cli.command {
        Command::Sample { seed, index, variables } => sample(seed, index, variables),
        Command::Run(args) => run_command::run(args),
        Command::Serve(args) => serve_command::serve(args),
        Command::Check(args) => check_command::check(args),
        Command::Export(args) => export_command::export(args),
        Command::Manifest(args) => manifest_command::manifest(args),
        Command::Migrate(args) => migrate_command::migrate(args),
        Command::Analyze(args) => analyze_command::analyze(args),
        Command::Calibrate(args) => calibrate_command::calibrate(args),
        Command::Predict(args) => predict_command::predict(args),
        Command::BenchQueue(args) => bench_command::bench(args),
    }
}

/// The async runtime of the commands that talk to a database (serve, check, export, migrate,
/// bench).
/// Runs `future` to its end on a multi-threaded tokio runtime; an error, not a panic, where the
/// runtime cannot start (no threads or file descriptors left), naming the cause.
pub(crate) fn block_on<F: std::future::Future>(future: F) -> Result<F::Output, String> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("the async runtime cannot start: {e}"))?;
    Ok(runtime.block_on(future))
}
