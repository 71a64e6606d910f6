//! `coordinator analyze`: the final stage as a command. Thin glue over the `analysis` crate: read
//! the dataset (a CSV of the export layout, or the farm database through the export's in-memory
//! table), run the grid on a pool of threads with a progress bar, append every finished fit to
//! `DIR/results.jsonl` (a rerun with the same options resumes from it), write each point fit's
//! model under `DIR/models/`, then the tables, figures and report. With `--farm`, the same work
//! items run as fit jobs on `worker --url …` processes instead of local threads
//! (`coordinator::fit_farm`): the fit study is served from `DIR/fits.sqlite`, and
//! `--local-workers N` starts N workers on this machine.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use analysis::grid::{all_setups, grid_with, paper_setups, Combinations, ModelKey, Setup};
use analysis::outputs::{model_file_path, render_outputs};
use analysis::report::ReportContext;
use analysis::results_log::{read_log, record_line, LogHeader};
use analysis::runner::{plan, run, EvaluationOptions, JackknifeChoice, PlannedModel, ReplicateFits};
use analysis::summary::summarise;
use analysis::work::CompletedWork;
use analysis::{Dataset, Split};
use clap::{Args, ValueEnum};
use learn::bootstrap::QuantileRule;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum JackknifeArg {
    /// Every training row left out once (n refits per model).
    Full,
    /// --jackknife-reps random leave-one-out refits, raw acceleration (the paper's choice).
    Partial,
    /// As partial, with the acceleration scaled by √(k/n) to estimate the full jackknife's.
    PartialCorrected,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum QuantilesArg {
    /// MATLAB prctile, Hyndman–Fan type 5 (the paper's bootci).
    Matlab,
    /// NumPy's default, type 7 (scipy.stats.bootstrap).
    Scipy,
}

#[derive(Clone, Copy, ValueEnum)]
enum ReplicateFitsArg {
    /// Every rep estimates its own hyperparameters (the paper's method).
    Refit,
    /// Every rep keeps its point fit's hyperparameters and refits β only.
    FixedHyperparameters,
}

#[derive(Args)]
pub struct AnalyzeArgs {
    /// The farm database to analyse (read through the export's code, nothing written to it)
    #[arg(long, conflicts_with = "dataset", required_unless_present = "dataset")]
    db: Option<PathBuf>,
    /// A dataset CSV in the export layout (coordinator export, or another group's), plain or
    /// gzip; repeat it to analyse the chunks of one database as one (refused when they are not
    /// one study's: another seed, population or code version, or a subject twice)
    #[arg(long)]
    dataset: Vec<PathBuf>,
    /// Output folder: tables, figures, report.html, models/, results.jsonl (the resumable log)
    #[arg(long)]
    out: PathBuf,
    /// Bootstrap reps B per model (0: point estimates only, no intervals)
    #[arg(long, default_value_t = 500)]
    bootstrap: usize,
    /// Setups: `paper` (its 8), `all` (15: ours too), or names such as PTT_LCA,PAT_LCA,PTT_LCA-Fem
    #[arg(long, value_delimiter = ',', default_value = "paper")]
    setups: Vec<String>,
    /// Input combinations: `paper` (its 23, in its tables' order) or `all` (those, then the five
    /// subsets of p, D and DAT the paper leaves out)
    #[arg(long, default_value = "paper", value_parser = parse_combinations)]
    combinations: Combinations,
    /// Only these models, by name (as in results.jsonl: `PTT_LCA/ff+p/aPWV`), comma-separated,
    /// instead of the --setups × --combinations grid
    #[arg(long, value_delimiter = ',')]
    models: Vec<String>,
    /// Jackknife for the BCa acceleration
    #[arg(long, value_enum, default_value_t = JackknifeArg::Partial)]
    jackknife: JackknifeArg,
    /// Leave-one-out refits of the partial jackknife (default: B, at most 500 — the paper's 500
    /// with its B = 500; never more than the model's training rows)
    #[arg(long)]
    jackknife_reps: Option<usize>,
    /// Quantile rule of the interval
    #[arg(long, value_enum, default_value_t = QuantilesArg::Matlab)]
    quantiles: QuantilesArg,
    /// How bootstrap and jackknife reps are fitted: `refit` (the paper's: each estimates its own
    /// hyperparameters) or `fixed-hyperparameters` (each keeps its point fit's θ̂ and refits β
    /// only — far cheaper, and the tables name it; docs/results.md measures it against refit)
    #[arg(long, value_enum, default_value_t = ReplicateFitsArg::Refit)]
    replicate_fits: ReplicateFitsArg,
    /// Worker threads, one fit each (default: the machine's cores)
    #[arg(long)]
    threads: Option<usize>,
    /// Study seed of every random draw (active sets, resamples, jackknife rows)
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start every bootstrap/jackknife refit at fitrgp's initial values, not the point fit's θ̂
    #[arg(long)]
    cold_replicates: bool,
    /// Fit on the first N accepted training subjects only (in the dataset's subject order, so
    /// each smaller set lies inside the larger): a point of a learning curve; the test split is
    /// unchanged
    #[arg(long)]
    train_subjects: Option<usize>,
    /// Hand the fits to farm workers as jobs (served from DIR/fits.sqlite; workers connect with
    /// `worker --url $(cat DIR/fits.sqlite.url) --token-file DIR/fits.sqlite.token`)
    #[arg(long)]
    farm: bool,
    /// With --farm: the address the fits are served on (port 0 picks a free one)
    #[arg(long, default_value = "127.0.0.1:0", requires = "farm")]
    listen: std::net::SocketAddr,
    /// With --farm: start this many workers on this machine as well
    #[arg(long, default_value_t = 0, requires = "farm")]
    local_workers: usize,
    /// With --farm: compute slots of each local worker (default: the worker's own choice)
    #[arg(long, requires = "farm")]
    slots_per_worker: Option<usize>,
    /// With --farm: bootstrap and jackknife fits per job (point fits go one to a job)
    #[arg(long, default_value_t = 20, requires = "farm")]
    fits_per_job: usize,
    /// With --farm: attempts per fit job before its fits are reported as failed
    #[arg(long, default_value_t = 3, requires = "farm")]
    max_attempts: u32,
    /// With --farm: seconds a lease lasts without a heartbeat
    #[arg(long, default_value_t = 60.0, requires = "farm")]
    lease_ttl_s: f64,
    /// With --farm: seconds between a worker's heartbeats
    #[arg(long, default_value_t = 15.0, requires = "farm")]
    heartbeat_interval_s: f64,
    /// With --farm: seconds between reaper passes over expired leases
    #[arg(long, default_value_t = 5.0, requires = "farm")]
    reaper_interval_s: f64,
}

fn parse_combinations(text: &str) -> Result<Combinations, String> {
    Combinations::parse(text).ok_or_else(|| format!("unknown combinations `{text}` (known: paper, all)"))
}

fn parse_setups(names: &[String]) -> Result<Vec<Setup>, String> {
    let mut setups = Vec::new();
    for name in names {
        let chosen = match name.as_str() {
            "all" => all_setups(),
            "paper" => paper_setups(),
            other => vec![Setup::parse(other).ok_or_else(|| {
                let known: Vec<String> = all_setups().iter().map(Setup::name).collect();
                format!("--setups: unknown setup `{other}` (known: all, paper, {})", known.join(", "))
            })?],
        };
        for setup in chosen {
            if !setups.contains(&setup) {
                setups.push(setup);
            }
        }
    }
    Ok(setups)
}

/// The partial jackknife's reps: as asked, else B up to the paper's 500 (a quick look with a
/// small B is not held up by 500 refits per model).
fn jackknife_reps(args: &AnalyzeArgs) -> usize {
    args.jackknife_reps.unwrap_or(args.bootstrap.min(500))
}

fn evaluation_options(args: &AnalyzeArgs) -> EvaluationOptions {
    let jackknife = match args.jackknife {
        JackknifeArg::Full => JackknifeChoice::Full,
        JackknifeArg::Partial => JackknifeChoice::Partial { reps: jackknife_reps(args), corrected: false },
        JackknifeArg::PartialCorrected => JackknifeChoice::Partial { reps: jackknife_reps(args), corrected: true },
    };
    let quantile_rule = match args.quantiles {
        QuantilesArg::Matlab => QuantileRule::MatlabType5,
        QuantilesArg::Scipy => QuantileRule::ScipyType7,
    };
    EvaluationOptions {
        bootstrap_reps: args.bootstrap,
        jackknife,
        quantile_rule,
        study_seed: args.seed,
        warm_start_replicates: !args.cold_replicates,
        replicate_fits: match args.replicate_fits {
            ReplicateFitsArg::Refit => ReplicateFits::Refit,
            ReplicateFitsArg::FixedHyperparameters => ReplicateFits::FixedHyperparameters,
        },
        ..EvaluationOptions::default()
    }
}

/// The dataset and where it came from.
fn load_dataset(args: &AnalyzeArgs) -> Result<(Dataset, String), String> {
    if !args.dataset.is_empty() {
        let mut parts = Vec::with_capacity(args.dataset.len());
        for path in &args.dataset {
            let dataset = coordinator::database::read_dataset(path)?;
            parts.push((path.display().to_string(), dataset));
        }
        let source = parts.iter().map(|(name, _)| name.as_str()).collect::<Vec<_>>().join(", ");
        let dataset = if parts.len() == 1 {
            parts.pop().expect("one part").1
        } else {
            Dataset::merge(parts).map_err(|e| format!("the datasets cannot be merged: {e}"))?
        };
        return Ok((dataset, source));
    }
    let db = args.db.as_ref().expect("clap requires --db or --dataset");
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    let table = runtime.block_on(async {
        let store = coordinator::queue::Store::open_for_reading(db).await.map_err(|e| e.to_string())?;
        coordinator::export::subjects_table(&store).await.map_err(|e| e.to_string())
    });
    let table = table.map_err(|e| format!("{}: {e}", db.display()))?;
    let dataset = Dataset::from_cells(table.names.clone(), coordinator::export::csv::cells(&table))
        .map_err(|e| format!("{} (as exported): {e}", db.display()))?;
    Ok((dataset, format!("{} (farm database)", db.display())))
}

/// The fits' progress: a bar with ETA on a terminal (the ETA counts only fits done in this run).
struct FitProgress(coordinator::progress::Progress);

impl FitProgress {
    fn new() -> Self {
        FitProgress(coordinator::progress::Progress::new(
            "analyze [{bar:25}] {pos}/{len} fits  {elapsed_precise} elapsed, ETA {eta}",
        ))
    }

    fn update(&mut self, done: usize, total: usize) {
        self.0.set(done as u64, total as u64);
    }

    fn finish(&self) {
        self.0.finish();
    }
}

/// The log's records from an earlier run (none if there is no log), and the log rewritten
/// clean — header, then whole records — open for appending.
fn resume_log(path: &Path, header: &LogHeader) -> Result<(Vec<analysis::work::ResultRecord>, File), String> {
    let previous = match fs::read_to_string(path) {
        Ok(text) => read_log(&text, header).map_err(|e| format!("{}: {e}", path.display()))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let mut clean = header.to_line();
    for record in &previous {
        clean.push_str(&record_line(record));
    }
    coordinator::durable::write(path, clean).map_err(|e| e.to_string())?;
    let file = OpenOptions::new().append(true).open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((previous, file))
}

fn write_file(out: &Path, relative: &str, bytes: &[u8]) -> Result<(), String> {
    let path = out.join(relative);
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    // Whole or absent (a table, a figure, a model file): a killed run leaves no part of one.
    coordinator::durable::write(&path, bytes).map_err(|e| e.to_string())
}

/// `--train-subjects N`: the dataset with its first N accepted training subjects.
fn with_training_subjects(dataset: Dataset, n: usize) -> Result<Dataset, String> {
    let available = (0..dataset.rows()).filter(|&r| dataset.split(r) == Split::Train && dataset.accepted(r)).count();
    dataset.with_training_subjects(n).ok_or_else(|| {
        format!("--train-subjects {n}: the dataset has {available} accepted training subjects (at least 1 is needed)")
    })
}

/// The models asked for: `--models` (each once, in the order given), else the grid of the setups.
fn chosen_models(args: &AnalyzeArgs, setups: &[Setup]) -> Result<Vec<ModelKey>, String> {
    if args.models.is_empty() {
        return Ok(grid_with(setups, args.combinations));
    }
    let unknown: Vec<&str> = args.models.iter().filter(|m| ModelKey::parse(m).is_none()).map(String::as_str).collect();
    if !unknown.is_empty() {
        return Err(format!(
            "--models: not a model of the grid: {} (a model is SETUP/INPUTS/TARGET, e.g. PTT_LCA/ff+p/aPWV)",
            unknown.join(", ")
        ));
    }
    let mut keys: Vec<ModelKey> = Vec::new();
    for key in args.models.iter().filter_map(|m| ModelKey::parse(m)) {
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    Ok(keys)
}

/// The cost up front: what a model costs, and in all.
fn announce_cost(models: &[PlannedModel], options: &EvaluationOptions) {
    let jackknife = match options.jackknife {
        _ if options.bootstrap_reps == 0 => "no intervals".to_string(),
        JackknifeChoice::Full => "a full jackknife (one refit per training row)".to_string(),
        JackknifeChoice::Partial { reps, .. } => format!("{reps} jackknife refits (fewer if fewer rows)"),
    };
    eprintln!(
        "analyze: {} models × (1 point fit + {} bootstrap refits + {jackknife}) = {} fits, {} reps {}",
        models.len(),
        options.bootstrap_reps,
        analysis::runner::total_items(models, options),
        options.replicate_fits.label(),
        if options.replicate_fits == ReplicateFits::Refit { "(each estimates its θ)" } else { "(θ̂ kept)" }
    );
}

fn analyze_or_error(args: AnalyzeArgs) -> Result<(), String> {
    let setups = parse_setups(&args.setups)?;
    let options = evaluation_options(&args);
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let (mut dataset, mut source) = load_dataset(&args)?;
    if let Some(n) = args.train_subjects {
        dataset = with_training_subjects(dataset, n)?;
        source.push_str(&format!(" (training cut to its first {n} accepted subjects)"));
    }
    let grid = chosen_models(&args, &setups)?;
    let models = plan(&dataset, &grid).map_err(|missing| {
        let lines: Vec<String> = missing.iter().map(|m| format!("\n  {m}")).collect();
        format!("the dataset cannot serve the chosen setups (choose others with --setups):{}", lines.concat())
    })?;
    fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let header = LogHeader::new(&dataset.fingerprint(), &options);
    let log_path = args.out.join("results.jsonl");
    let (previous, mut log) = resume_log(&log_path, &header)?;
    if !previous.is_empty() {
        eprintln!("analyze: resuming from {} ({} fits done)", log_path.display(), previous.len());
    }
    announce_cost(&models, &options);
    let mut bar = FitProgress::new();
    let mut handle = |done: &CompletedWork| -> Result<(), String> {
        log.write_all(record_line(&done.record).as_bytes()).map_err(|e| format!("{}: {e}", log_path.display()))?;
        if let (Some(file), Some(key)) = (&done.model_file, analysis::grid::ModelKey::parse(&done.record.model)) {
            let json = serde_json::to_string_pretty(file).map_err(|e| e.to_string())?;
            write_file(&args.out, &model_file_path(&key), json.as_bytes())?;
        }
        Ok(())
    };
    let records = if args.farm {
        on_farm(&args, &dataset, &models, &options, previous, &mut bar, &mut handle)?
    } else {
        run(&dataset, &models, &options, threads, previous, &mut |d, t| bar.update(d, t), &mut handle)
            .map_err(|e| e.to_string())?
    };
    bar.finish();
    let summaries = summarise(&models, &records, &options);
    let context = ReportContext { dataset_source: source, threads, options };
    for file in render_outputs(&context, &dataset, &models, &summaries).map_err(|e| e.to_string())? {
        write_file(&args.out, &file.path, &file.bytes)?;
    }
    let problems = summaries.iter().filter(|s| !s.problems.is_empty()).count();
    println!(
        "{}: {} models, {} fits; tables.csv, tables.md, tables.tex, paper_comparison.csv|md, figures/, models/, report.html",
        args.out.display(),
        models.len(),
        records.len()
    );
    if problems > 0 {
        println!(
            "{problems} model(s) with a problem (failed fits, degenerate refits, no interval): see report.html, section \
             Problems"
        );
    }
    Ok(())
}

/// Local workers of `--farm --local-workers N`, stopped (SIGTERM, the drain signal) when dropped.
struct LocalWorkers(Vec<std::process::Child>);

impl Drop for LocalWorkers {
    fn drop(&mut self) {
        for child in &self.0 {
            crate::supervision::terminate(child);
        }
        for child in &mut self.0 {
            let _ = child.wait();
        }
    }
}

fn start_local_workers(args: &AnalyzeArgs, serving: &coordinator::fit_farm::Serving) -> Result<LocalWorkers, String> {
    let mut workers = LocalWorkers(Vec::new());
    if args.local_workers == 0 {
        return Ok(workers);
    }
    let (_, worker_bin) = crate::supervision::binaries()?;
    let logs = args.out.join("logs");
    fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    for i in 0..args.local_workers {
        let log = logs.join(format!("fit-worker-{i}.log"));
        let spool = args.out.join("spool").join(format!("fit-worker-{i}"));
        let (url, token_file) = (&serving.url, &serving.token_file);
        workers.0.push(crate::supervision::spawn_worker(
            &worker_bin,
            url,
            token_file,
            args.slots_per_worker,
            &spool,
            &log,
        )?);
    }
    coordinator::progress::print_line(&format!(
        "analyze: {} local workers started (logs in {})",
        args.local_workers,
        logs.display()
    ));
    Ok(workers)
}

/// The grid's fits as farm jobs, served until they are done.
fn on_farm(
    args: &AnalyzeArgs,
    dataset: &Dataset,
    models: &[analysis::runner::PlannedModel],
    options: &EvaluationOptions,
    previous: Vec<analysis::work::ResultRecord>,
    bar: &mut FitProgress,
    handle: &mut dyn FnMut(&CompletedWork) -> Result<(), String>,
) -> Result<Vec<analysis::work::ResultRecord>, String> {
    let mut farm =
        coordinator::fit_farm::FitFarmOptions::new(coordinator::fit_farm::fit_database(&args.out), args.listen);
    farm.fits_per_job = args.fits_per_job.max(1);
    farm.max_attempts = args.max_attempts.max(1);
    farm.settings.lease_ttl_s = args.lease_ttl_s;
    farm.settings.heartbeat_interval_s = args.heartbeat_interval_s;
    farm.reaper_interval_s = args.reaper_interval_s;
    if !(args.lease_ttl_s > 0.0 && args.heartbeat_interval_s > 0.0 && args.heartbeat_interval_s < args.lease_ttl_s) {
        return Err(format!(
            "--heartbeat-interval-s {} must be positive and shorter than --lease-ttl-s {}",
            args.heartbeat_interval_s, args.lease_ttl_s
        ));
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("the async runtime: {e}"))?;
    let mut workers = None;
    let mut serving = |serving: &coordinator::fit_farm::Serving| -> Result<(), String> {
        eprintln!(
            "analyze: fits served on {} — workers: worker --url {} --token-file {}",
            serving.url,
            serving.url,
            serving.token_file.display()
        );
        workers = Some(start_local_workers(args, serving)?);
        Ok(())
    };
    let records = runtime.block_on(coordinator::fit_farm::run_on_farm(
        &farm,
        dataset,
        models,
        options,
        previous,
        &mut serving,
        &mut |d, t| bar.update(d, t),
        handle,
    ));
    drop(workers);
    records
}

pub fn analyze(args: AnalyzeArgs) -> ExitCode {
    match analyze_or_error(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("coordinator: error: {message}");
            ExitCode::from(1)
        }
    }
}
