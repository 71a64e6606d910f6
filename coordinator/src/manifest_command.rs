//! `coordinator manifest DIR`: writes (or, with `--check`, verifies) a published database's
//! `manifest.json` (see [`coordinator::database`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct ManifestArgs {
    /// The database folder: one subfolder per chunk, each a `coordinator export --gzip
    /// --no-waveforms` (subjects.csv.gz, study.toml, and run.json when a script recorded one)
    dir: PathBuf,
    /// Verify the files against the existing manifest instead of writing it (exit 1 on a mismatch)
    #[arg(long)]
    check: bool,
}

fn percent(k: u64, n: u64) -> String {
    format!("{:.1} %", 100.0 * k as f64 / n.max(1) as f64)
}

fn summary(manifest: &coordinator::database::Manifest) -> String {
    let mut lines = vec![format!(
        "database {}: seed {}, population {}, code {}; {} chunks, {:.2} core-hours of simulation",
        manifest.name,
        manifest.seed,
        manifest.population_id,
        manifest.code_version,
        manifest.chunks.len(),
        (manifest.train.core_seconds + manifest.test.core_seconds) / 3600.0
    )];
    for (label, split) in [("train", &manifest.train), ("test", &manifest.test)] {
        let rejected: Vec<String> = split.rejected.iter().map(|(c, n)| format!("{c} {n}")).collect();
        lines.push(format!(
            "  {label}: {} subjects, {} simulated, {} accepted ({}); rejected: {}",
            split.subjects,
            split.simulated,
            split.accepted,
            percent(split.accepted, split.simulated),
            if rejected.is_empty() { "none".to_string() } else { rejected.join(", ") }
        ));
    }
    lines.join("\n")
}

pub fn manifest(args: ManifestArgs) -> ExitCode {
    if args.check {
        return match coordinator::database::check_manifest(&args.dir) {
            Ok(manifest) => {
                println!("{}: every file matches the manifest\n{}", args.dir.display(), summary(&manifest));
                ExitCode::SUCCESS
            }
            Err(problems) => {
                for problem in problems {
                    eprintln!("coordinator: error: {problem}");
                }
                ExitCode::from(1)
            }
        };
    }
    match coordinator::database::write_manifest(&args.dir) {
        Ok(manifest) => {
            println!("{}\n{}", args.dir.join("manifest.json").display(), summary(&manifest));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
