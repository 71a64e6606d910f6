//! `coordinator check`: the lifecycle's invariants on a database (exit 1 if one is broken).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use coordinator::queue::Store;

#[derive(Args)]
pub struct CheckArgs {
    /// The SQLite database
    #[arg(long, env = "PULSEFARM_DB")]
    db: PathBuf,
    /// Also require that the study is finished (nothing queued or leased)
    #[arg(long)]
    finished: bool,
}

pub fn check(args: CheckArgs) -> ExitCode {
    let checked = crate::block_on(async {
        let store = Store::open_for_reading(&args.db).await?;
        let violations = coordinator::queue::check_invariants(&store, args.finished).await?;
        Ok::<_, coordinator::queue::QueueError>((violations, coordinator::queue::history(&store).await?))
    })
    .and_then(|checked| checked.map_err(|e| e.to_string()));
    match checked {
        Ok((violations, history)) if violations.is_empty() => {
            println!("{}: every invariant holds over {history}", args.db.display());
            ExitCode::SUCCESS
        }
        Ok((violations, _)) => {
            for violation in &violations {
                println!("{violation}");
            }
            eprintln!("coordinator: {} invariant violations in {}", violations.len(), args.db.display());
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(2)
        }
    }
}
