//! `coordinator bench-queue` (hidden): the queue's load benchmark (BENCHMARKS.md).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct BenchArgs {
    /// Noop jobs in the study
    #[arg(long, default_value_t = 20_000)]
    jobs: u64,
    /// Concurrent HTTP clients
    #[arg(long, default_value_t = 256)]
    clients: u32,
    /// Bytes of each result's payload
    #[arg(long, default_value_t = 0)]
    payload_bytes: u64,
    /// The database file (replaced)
    #[arg(long, default_value = "bench-queue.sqlite")]
    db: PathBuf,
}

pub fn bench(args: BenchArgs) -> ExitCode {
    let options = coordinator::bench::BenchOptions {
        jobs: args.jobs,
        clients: args.clients,
        payload_bytes: args.payload_bytes,
        db: args.db,
    };
    match crate::block_on(coordinator::bench::bench_queue(&options))
        .and_then(|report| report.map_err(|e| e.to_string()))
    {
        Ok(report) => {
            println!(
                "{} noop jobs, {} clients, {} B payloads: {:.2} s, {:.0} jobs/s; {} leases, {} results, {} invariant violations",
                report.jobs,
                report.clients,
                report.payload_bytes,
                report.seconds,
                report.jobs_per_second,
                report.leases,
                report.results,
                report.violations.len()
            );
            for violation in &report.violations {
                println!("  {violation}");
            }
            let intact = report.violations.is_empty() && report.results == report.jobs && report.leases == report.jobs;
            if intact {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
