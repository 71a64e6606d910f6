//! `coordinator migrate`: a database written by an older coordinator brought up to this one's
//! schema.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use coordinator::queue::{QueueSettings, Store};

#[derive(Args)]
pub struct MigrateArgs {
    /// The SQLite database
    #[arg(long, env = "PULSEFARM_DB")]
    db: PathBuf,
}

/// Brings a database written by an older coordinator up to this one's schema (under the
/// database's lock, so never beside a running coordinator).
pub fn migrate(args: MigrateArgs) -> ExitCode {
    if !args.db.is_file() {
        eprintln!("coordinator: error: there is no database at {}", args.db.display());
        return ExitCode::from(1);
    }
    let migrated = crate::block_on(async {
        let _lock = coordinator::serve::lock_database(&args.db).map_err(|e| e.to_string())?;
        let before = Store::applied_migrations(&args.db).await.map_err(|e| e.to_string())?;
        let store = Store::open(&args.db, QueueSettings::default()).await.map_err(|e| e.to_string())?;
        store.close().await;
        Ok::<_, String>(before)
    })
    .and_then(|migrated| migrated);
    match migrated {
        Ok(before) => {
            let expected = coordinator::queue::MIGRATOR.iter().count();
            match expected - before {
                0 => println!("{}: already at schema version {expected}", args.db.display()),
                n => println!("{}: {n} migration(s) applied, now at schema version {expected}", args.db.display()),
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
