//! The pulsefarm worker. Thin glue: parses the command line, runs library code, writes files.
//!
//! `worker verify CASE --out DIR` runs one of the solver's verification cases and writes one CSV
//! per recorded site (`t_s,p_pa,q_m3_s,a_m2` over the final cycle) and `metrics.json`.
//! `worker simulate --subject baseline --out DIR` runs a whole-circulation subject and writes
//! `summary.json` and the last beat's waveforms.
//! `worker --url URL --token-file F` (or `worker run --url …`) is the farm worker: it leases
//! jobs from a coordinator until the study is done (see `farm`).

mod compare;
mod farm;
mod progress;
mod simulate;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "worker", version, about = "pulsefarm worker: simulations and solver verification")]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: the farm worker.
    #[command(flatten)]
    farm: farm::FarmArgs,
    /// How log lines are written: `text`, or `json` (one object a line, for a cluster's log
    /// collector). `RUST_LOG` filters them (default `info`).
    #[arg(long, global = true, value_enum, env = "PULSEFARM_LOG_FORMAT", default_value = "text")]
    log_format: farm_log::LogFormat,
}

#[derive(Subcommand)]
enum Command {
    /// The farm worker (the same as `worker --url …`): lease jobs from a coordinator until done.
    Run(farm::FarmArgs),
    /// Run a verification case of the 1D solver and write its waveforms and metrics.
    Verify(verify::VerifyArgs),
    /// Simulate one virtual subject (11 beats of the whole circulation) and summarise its last beat.
    Simulate(simulate::SimulateArgs),
    /// Run one subject at two presets and compare every summary quantity against fast mode's
    /// tolerances (exit 2 if one is outside).
    Compare(compare::CompareArgs),
    /// Print a subject file (JSON) to standard output: `worker subject baseline > subject.json`.
    Subject {
        /// `baseline`, or a subject file to check and print back
        name: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(message) = farm_log::init(cli.log_format, farm_log::to_stderr) {
        // Bad configuration: 78, which a supervisor does not restart (it would fail the same way).
        eprintln!("worker: error: {message}");
        return ExitCode::from(78);
    }
    let result = match cli.command {
        None => return farm::run(cli.farm),
        Some(Command::Run(args)) => return farm::run(args),
        Some(Command::Verify(args)) => verify::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Compare(args)) => compare::run(args),
        Some(Command::Subject { name }) => simulate::load_subject(&name).map(|subject| {
            let value = protocol::subject_to_json(&subject);
            println!("{}", serde_json::to_string_pretty(&value).expect("a subject serialises"));
            ExitCode::SUCCESS
        }),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("worker: error: {message}");
            ExitCode::from(1)
        }
    }
}
