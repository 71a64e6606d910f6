//! `coordinator run study.toml [--local-workers N]`: the one-command local study. It starts this
//! binary's own `serve` on the embedded SQLite database (a child process, so the run uses
//! exactly the code a cluster does), starts N local `worker` processes against it over
//! loopback, prints the dashboard's address, draws a progress bar from `/api/v1/status` until
//! every job has ended, stops the coordinator, checks the database's invariants, and runs the
//! final stage (`coordinator analyze --db …`).
//!
//! Files, all under `--out` (default `out/<study name>`): `farm.sqlite` (+ `.token`, `.lock`,
//! `.url`), `logs/coordinator.log`, `logs/worker-<i>.log`, `spool/worker-<i>/`, `analysis/`.
//! A rerun appends to the logs, under a line that says when it started.
//!
//! The run owns its processes: each child is in a process group of its own (so a terminal's
//! Ctrl-C reaches the run alone) and, on Linux, is sent SIGTERM if the run dies without stopping
//! it. SIGINT or SIGTERM to the run drains the workers (their unfinished jobs released), stops
//! `serve`, prints how to resume and exits 130 or 143.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use protocol::farm::StatusView;

use crate::supervision::{binaries, log_file, owned, spawn_worker, tail, terminate};

#[derive(Args)]
pub struct RunArgs {
    /// The study file (TOML; docs/farm-api.md). `coordinator/studies/demo.toml` is a small one.
    study: PathBuf,
    /// Local worker processes, one simulation slot each (default: the machine's cores)
    #[arg(long)]
    local_workers: Option<usize>,
    /// Simulation slots of each local worker (one subject each at a time, or one lockstep batch)
    #[arg(long, default_value_t = 1)]
    slots_per_worker: usize,
    /// Output folder (default: out/<study name>); a rerun with the same folder resumes the study
    #[arg(long)]
    out: Option<PathBuf>,
    /// Address of the coordinator (port 0: a free one). Only 127.0.0.1 unless you mean otherwise.
    #[arg(long, default_value = "127.0.0.1:0")]
    listen: String,
    /// Bootstrap reps per model in the final stage (0: point estimates only; 100 is a first look,
    /// the paper's is 500, which `coordinator analyze` takes by default)
    #[arg(long, default_value_t = 100)]
    bootstrap: usize,
    /// Setups of the final stage (`paper`, `all`, or names; see `coordinator analyze --help`)
    #[arg(long, default_value = "paper")]
    setups: String,
    /// Stop after the simulations (no final stage)
    #[arg(long)]
    no_analysis: bool,
}

/// How a run ended early: a failure (what went wrong, as a sentence for the terminal), or a
/// signal that stopped it (the farm stopped cleanly).
enum Stopped {
    Failed(String),
    Interrupted(i32),
}

impl From<String> for Stopped {
    fn from(message: String) -> Self {
        Stopped::Failed(message)
    }
}

/// SIGINT and SIGTERM, caught: the run stops its farm before it exits.
#[derive(Clone)]
struct Interrupts {
    /// The number of the last signal received (0: none), and how many arrived.
    last: Arc<AtomicUsize>,
    count: Arc<AtomicUsize>,
}

impl Interrupts {
    fn install() -> Result<Self, String> {
        let interrupts = Interrupts { last: Arc::new(AtomicUsize::new(0)), count: Arc::new(AtomicUsize::new(0)) };
        for signal in [libc::SIGINT, libc::SIGTERM] {
            let (last, count) = (Arc::clone(&interrupts.last), Arc::clone(&interrupts.count));
            // SAFETY: the action only stores to atomics, which is async-signal-safe.
            unsafe {
                signal_hook::low_level::register(signal, move || {
                    last.store(signal as usize, Ordering::SeqCst);
                    count.fetch_add(1, Ordering::SeqCst);
                })
            }
            .map_err(|e| format!("cannot install the handler of signal {signal}: {e}"))?;
        }
        Ok(interrupts)
    }

    /// The signal that asked the run to stop, if one did.
    fn received(&self) -> Option<i32> {
        match self.last.load(Ordering::SeqCst) {
            0 => None,
            signal => Some(signal as i32),
        }
    }

    fn count(&self) -> usize {
        self.count.load(Ordering::SeqCst)
    }
}

/// The signal's name, for messages.
fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Waits for a child to exit, for at most `limit`; a second interrupt meanwhile is passed on
/// (a worker's second SIGTERM ends it at once), and a child still running at the limit is
/// killed.
fn wait_at_most(child: &mut Child, limit: Duration, interrupts: Option<&Interrupts>) -> Option<ExitStatus> {
    let deadline = Instant::now() + limit;
    let mut seen = interrupts.map_or(0, Interrupts::count);
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Some(status),
            Ok(None) => {}
            Err(_) => return None,
        }
        if let Some(interrupts) = interrupts {
            if interrupts.count() > seen {
                seen = interrupts.count();
                terminate(child);
            }
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            return child.wait().ok();
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits for the coordinator to write `<db>.url`, or fails with its log if it exits first.
fn wait_for_url(
    coordinator: &mut Child,
    url_file: &Path,
    log: &Path,
    interrupts: &Interrupts,
) -> Result<String, Stopped> {
    let started = Instant::now();
    loop {
        if let Some(signal) = interrupts.received() {
            terminate(coordinator);
            wait_at_most(coordinator, Duration::from_secs(30), Some(interrupts));
            return Err(Stopped::Interrupted(signal));
        }
        if let Ok(text) = fs::read_to_string(url_file) {
            if !text.trim().is_empty() {
                return Ok(text.trim().to_string());
            }
        }
        if let Ok(Some(status)) = coordinator.try_wait() {
            return Err(format!("the coordinator stopped ({status}) before serving:\n{}", tail(log, 20)).into());
        }
        if started.elapsed() > Duration::from_secs(600) {
            terminate(coordinator);
            wait_at_most(coordinator, Duration::from_secs(30), None);
            return Err(format!("the coordinator did not start serving within 10 minutes:\n{}", tail(log, 20)).into());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn fetch_status(client: &reqwest::blocking::Client, url: &str) -> Option<StatusView> {
    client.get(format!("{url}/api/v1/status")).send().ok()?.json().ok()
}

/// The study's progress: a bar on a terminal (done/total, running, failed, rate, the
/// coordinator's ETA, acceptance), else a line every 30 s for the logs.
struct StudyProgress {
    bar: Option<coordinator::progress::Progress>,
    started: Instant,
    last_line: Option<Instant>,
}

impl StudyProgress {
    fn new() -> StudyProgress {
        let bar = coordinator::progress::Progress::new("[{bar:30}] {pos}/{len} jobs {msg}, {elapsed}");
        let bar = bar.is_drawn().then_some(bar);
        StudyProgress { bar, started: Instant::now(), last_line: None }
    }

    fn draw(&mut self, status: &StatusView, finished: bool) {
        let c = &status.counts;
        let total = c.queued + c.leased + c.succeeded + c.failed + c.cancelled;
        let ended = c.succeeded + c.failed + c.cancelled;
        let eta = match status.eta_s {
            Some(s) => format!("{s:.0} s"),
            None if status.workers.active == 0 && ended < total => "? (no active worker)".to_string(),
            None => "?".to_string(),
        };
        let message = format!(
            "({} running, {} failed), {:.0}/h, ETA {eta}, accepted {}/{}",
            c.leased, c.failed, status.throughput_per_hour, status.acceptance.accepted, status.acceptance.results
        );
        match &self.bar {
            Some(bar) => {
                bar.set(ended, total);
                bar.set_message(message);
            }
            None => {
                if finished || self.last_line.is_none_or(|t| t.elapsed() >= Duration::from_secs(30)) {
                    let fraction = if total == 0 { 1.0 } else { ended as f64 / total as f64 };
                    let filled = ((fraction * 30.0).round() as usize).min(30);
                    eprintln!(
                        "[{}{}] {ended}/{total} jobs {message}, {:.0} s",
                        "#".repeat(filled),
                        "-".repeat(30 - filled),
                        self.started.elapsed().as_secs_f64()
                    );
                    self.last_line = Some(Instant::now());
                }
            }
        }
    }
}

fn study_is_over(status: &StatusView) -> bool {
    status.counts.queued == 0 && status.counts.leased == 0
}

/// The processes of `coordinator run`: its `serve` and its local workers, each with its log.
struct LocalFarm {
    coordinator: Child,
    workers: Vec<(Child, PathBuf)>,
}

/// How long a stopping worker may take: its drain grace (10 s by default: unfinished jobs are
/// released at once, results in flight are sent) and a margin.
const WORKER_STOP_LIMIT: Duration = Duration::from_secs(30);
/// How long the stopping coordinator may take to finish its requests and close the database.
const COORDINATOR_STOP_LIMIT: Duration = Duration::from_secs(30);

impl LocalFarm {
    /// Drains the workers (SIGTERM), then stops the coordinator: the workers release their
    /// leases while it still answers. A process past its limit is killed.
    fn stop(&mut self, interrupts: &Interrupts) {
        for (worker, _) in &self.workers {
            terminate(worker);
        }
        for (worker, _) in &mut self.workers {
            wait_at_most(worker, WORKER_STOP_LIMIT, Some(interrupts));
        }
        terminate(&self.coordinator);
        wait_at_most(&mut self.coordinator, COORDINATOR_STOP_LIMIT, Some(interrupts));
    }
}

fn start_farm(
    args: &RunArgs,
    out: &Path,
    db: &Path,
    workers: usize,
    interrupts: &Interrupts,
) -> Result<(LocalFarm, String), Stopped> {
    let (coordinator_bin, worker_bin) = binaries()?;
    let logs = out.join("logs");
    fs::create_dir_all(&logs).map_err(|e| format!("cannot create {}: {e}", logs.display()))?;
    let url_file = coordinator::serve::beside(db, ".url");
    let _ = fs::remove_file(&url_file);
    let coordinator_log = logs.join("coordinator.log");
    let mut coordinator = owned(&mut Command::new(&coordinator_bin))
        .arg("serve")
        .arg("--db")
        .arg(db)
        .arg("--listen")
        .arg(&args.listen)
        .arg("--study")
        .arg(&args.study)
        .stdout(log_file(&coordinator_log)?)
        .stderr(log_file(&logs.join("coordinator.stderr.log"))?)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", coordinator_bin.display()))?;
    let url = wait_for_url(&mut coordinator, &url_file, &logs.join("coordinator.stderr.log"), interrupts)?;
    let token_file = coordinator::serve::beside(db, ".token");
    let mut farm = LocalFarm { coordinator, workers: Vec::new() };
    for i in 0..workers {
        let log = logs.join(format!("worker-{i}.log"));
        let spool = out.join("spool").join(format!("worker-{i}"));
        match spawn_worker(&worker_bin, &url, &token_file, Some(args.slots_per_worker), &spool, &log) {
            Ok(child) => farm.workers.push((child, log.with_extension("stderr.log"))),
            Err(e) => {
                farm.stop(interrupts);
                return Err(e.into());
            }
        }
    }
    Ok((farm, url))
}

/// Polls the status until every job has ended and the workers have left; fails if every
/// worker stopped while jobs remain.
fn watch(farm: &mut LocalFarm, url: &str, interrupts: &Interrupts) -> Result<StatusView, Stopped> {
    let client = reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(10))
        .build()
        .map_err(|e| format!("cannot make an HTTP client: {e}"))?;
    let mut progress = StudyProgress::new();
    let mut last_status = None;
    loop {
        if let Some(signal) = interrupts.received() {
            return Err(Stopped::Interrupted(signal));
        }
        if let Some(status) = fetch_status(&client, url) {
            progress.draw(&status, study_is_over(&status));
            let over = study_is_over(&status);
            last_status = Some(status);
            if over {
                break;
            }
        }
        if let Ok(Some(status)) = farm.coordinator.try_wait() {
            return Err(format!(
                "the coordinator stopped ({status}) before the study ended (interrupted?); run the same \
                 command again to resume: the database in the --out folder keeps every result"
            )
            .into());
        }
        let mut running = 0;
        for (worker, log) in &mut farm.workers {
            match worker.try_wait() {
                Ok(None) => running += 1,
                Ok(Some(status)) if !status.success() => {
                    return Err(format!("a worker stopped ({status}); its log ends:\n{}", tail(log, 15)).into());
                }
                _ => {}
            }
        }
        if running == 0 && last_status.as_ref().is_some_and(|s| !study_is_over(s)) {
            return Err(Stopped::Failed("every worker has stopped but jobs remain queued".into()));
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    drop(progress);
    // The workers see `done` on their next lease request and leave on their own.
    let deadline = Instant::now() + Duration::from_secs(60);
    for (worker, _) in &mut farm.workers {
        while matches!(worker.try_wait(), Ok(None)) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    last_status.ok_or_else(|| Stopped::Failed("the coordinator never answered /api/v1/status".to_string()))
}

/// Runs `coordinator <args>` to its end, or until an interrupt, which is passed on to it.
fn run_subcommand(binary: &Path, args: &[&std::ffi::OsStr], interrupts: &Interrupts) -> Result<(), Stopped> {
    let mut child = owned(&mut Command::new(binary))
        .args(args)
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", binary.display()))?;
    let status = loop {
        if let Some(signal) = interrupts.received() {
            terminate(&child);
            wait_at_most(&mut child, COORDINATOR_STOP_LIMIT, Some(interrupts));
            return Err(Stopped::Interrupted(signal));
        }
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => return Err(format!("cannot wait for {}: {e}", binary.display()).into()),
        }
    };
    if status.success() {
        Ok(())
    } else {
        Err(format!("`coordinator {}` failed ({status})", args[0].to_string_lossy()).into())
    }
}

fn run_or_error(args: RunArgs, interrupts: &Interrupts) -> Result<(), Stopped> {
    if args.local_workers == Some(0) {
        return Err(Stopped::Failed(
            "--local-workers 0: `coordinator run` needs at least one local worker (to serve a study to \
             remote workers only, use `coordinator serve`)"
                .to_string(),
        ));
    }
    let study = coordinator::queue::read_study_file(&args.study)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&study.name));
    fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let db = out.join("farm.sqlite");
    let workers = args.local_workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    eprintln!(
        "study {:?}: {} training + {} test subjects, {} beats, {} local worker(s); database {}",
        study.name,
        study.train_subjects,
        study.test_subjects,
        study.beats,
        workers,
        db.display()
    );
    let (mut farm, url) = start_farm(&args, &out, &db, workers, interrupts)?;
    eprintln!("dashboard: {url}/   (logs in {})", out.join("logs").display());
    let watched = watch(&mut farm, &url, interrupts);
    if let Err(Stopped::Interrupted(signal)) = &watched {
        eprintln!(
            "{}: stopping the workers (their unfinished jobs are released) and the coordinator",
            signal_name(*signal)
        );
    }
    farm.stop(interrupts);
    let status = watched?;
    let c = &status.counts;
    eprintln!(
        "simulations done: {} succeeded, {} failed, {} cancelled; {} of {} results accepted",
        c.succeeded, c.failed, c.cancelled, status.acceptance.accepted, status.acceptance.results
    );
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    run_subcommand(&me, &["check".as_ref(), "--db".as_ref(), db.as_os_str()], interrupts)?;
    if args.no_analysis {
        return Ok(());
    }
    let analysis = out.join("analysis");
    let bootstrap = args.bootstrap.to_string();
    run_subcommand(
        &me,
        &[
            "analyze".as_ref(),
            "--db".as_ref(),
            db.as_os_str(),
            "--out".as_ref(),
            analysis.as_os_str(),
            "--bootstrap".as_ref(),
            bootstrap.as_ref(),
            "--setups".as_ref(),
            args.setups.as_ref(),
            "--seed".as_ref(),
            study.seed.to_string().as_ref(),
        ],
        interrupts,
    )?;
    eprintln!("final stage: {}", analysis.join("report.html").display());
    Ok(())
}

pub fn run(args: RunArgs) -> ExitCode {
    let interrupts = match Interrupts::install() {
        Ok(interrupts) => interrupts,
        Err(message) => {
            eprintln!("coordinator: error: {message}");
            return ExitCode::from(1);
        }
    };
    match run_or_error(args, &interrupts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Stopped::Failed(message)) => {
            eprintln!("coordinator: error: {message}");
            ExitCode::from(1)
        }
        Err(Stopped::Interrupted(signal)) => {
            let again: Vec<String> = std::env::args().collect();
            eprintln!(
                "coordinator: interrupted by {}; every result so far is kept in the database. To resume, run \
                 the same command again:\n  {}",
                signal_name(signal),
                again.join(" ")
            );
            ExitCode::from(128 + signal as u8)
        }
    }
}
