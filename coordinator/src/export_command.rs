//! `coordinator export`: a database's subjects (the analysis dataset) and waveforms as CSV, gzip
//! CSV or Parquet.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use coordinator::queue::Store;

#[derive(Clone, Copy, ValueEnum)]
enum ExportFormat {
    Csv,
    Parquet,
}

#[derive(Args)]
pub struct ExportArgs {
    /// The SQLite database
    #[arg(long, env = "PULSEFARM_DB")]
    db: PathBuf,
    /// The directory to write subjects.<ext> and waveforms.<ext> into
    #[arg(long)]
    out: PathBuf,
    /// The files' format: csv (subjects.csv, waveforms.csv) or parquet
    #[arg(long, value_enum, default_value = "csv")]
    format: ExportFormat,
    /// Compress the CSV files with gzip (subjects.csv.gz, waveforms.csv.gz; reproducible bytes)
    #[arg(long)]
    gzip: bool,
    /// Write the subjects' dataset only, no waveforms (what a published database holds)
    #[arg(long)]
    no_waveforms: bool,
}

pub fn export(args: ExportArgs) -> ExitCode {
    let format = match (args.format, args.gzip) {
        (ExportFormat::Csv, false) => coordinator::export::Format::Csv,
        (ExportFormat::Csv, true) => coordinator::export::Format::CsvGzip,
        (ExportFormat::Parquet, false) => coordinator::export::Format::Parquet,
        (ExportFormat::Parquet, true) => {
            eprintln!("coordinator: error: --gzip compresses CSV; Parquet files are compressed already");
            return ExitCode::from(2);
        }
    };
    let exported = crate::block_on(async {
        let store = Store::open_for_reading(&args.db).await.map_err(|e| e.to_string())?;
        coordinator::export::export(&store, &args.out, format, !args.no_waveforms).await.map_err(|e| e.to_string())
    })
    .and_then(|exported| exported);
    match exported {
        Ok(done) => {
            println!("{}: {} subjects", done.subjects_file.display(), done.subjects);
            if let Some((file, rows)) = done.waveforms {
                println!("{}: {} rows", file.display(), rows);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
