//! `coordinator calibrate`: the population's calibration.
//! - `calibrate STUDY [--set knob=value]…`: one evaluation. It writes the study with those knobs
//!   in its `[model]` table to `OUT/<study>-<knobs hash>/study.toml`, runs the baseline subject
//!   with the same knobs (`worker simulate`, fast-train) against every physiological target and
//!   MS2015 band, runs the study with `coordinator run --no-analysis` (an ordinary, resumable farm
//!   study), counts the acceptance statistics against the paper's into `acceptance.json` and
//!   `acceptance.md` beside the study, and appends a row to `OUT/calibration.csv`.
//! - `calibrate --design DESIGN.toml [--points A..B]`: every point of a design (`protocol::
//!   design_file`) as such an evaluation under `OUT/<design>/`, with `design.csv` listing them;
//!   a point already evaluated is skipped (the design resumes), and a point whose baseline does not
//!   run is recorded as such and its population not run. A screen design (`population = false`)
//!   runs its points' baselines alone, as many at once as the farm would have slots.
//! - `calibrate --history-match OUT/<design> [OUT/<wave 2> …]`: the history match over the
//!   waves' evaluated points (`coordinator::calibration::history`), written to
//!   `OUT/<design>/history-matching/` (or `--report-dir`).
//! - `calibrate --db FILE`: only the acceptance statistics of a finished database.

use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use clap::Args;
use coordinator::acceptance::{acceptance_counts, AcceptanceCounts, CRITERIA};
use coordinator::calibration::design::{design_csv, evaluation_study, point_knobs, unit_points};
use coordinator::calibration::history::{history_match, read_wave};
use coordinator::queue::Store;
use protocol::design_file::DesignFile;
use protocol::farm::StudyFile;

#[derive(Args)]
pub struct CalibrateArgs {
    /// The study file of the evaluation (its seed and subjects; ≥ 200 training subjects for a
    /// calibration, as docs/model.md records them)
    #[arg(required_unless_present_any = ["db", "design", "history_match"])]
    study: Option<PathBuf>,
    /// A calibration knob, `name=value` in the knob's unit (repeatable; `anatomy::KNOBS`, listed
    /// by an unknown name's error)
    #[arg(long = "set", value_name = "KNOB=VALUE")]
    set: Vec<String>,
    /// Run every point of this design file (protocol::design_file) as an evaluation
    #[arg(long, conflicts_with_all = ["study", "set", "db", "history_match"])]
    design: Option<PathBuf>,
    /// Only the design's points A to B − 1 (a piece of the design; the rest resume later; A..A
    /// writes the design's files and runs none)
    #[arg(long, value_name = "A..B", requires = "design")]
    points: Option<String>,
    /// History-match the evaluated points of these design folders (one design's waves)
    #[arg(long = "history-match", value_name = "DESIGN_DIR", num_args = 1.., conflicts_with_all = ["study", "set", "db"])]
    history_match: Vec<PathBuf>,
    /// Points of the knobs' cube the history match judges
    #[arg(long, default_value_t = 100_000, requires = "history_match")]
    samples: usize,
    /// Points of the next wave the history match proposes
    #[arg(long, default_value_t = 20, requires = "history_match")]
    wave_points: usize,
    /// An output the history match leaves out (repeatable): one found out of reach of every knob,
    /// to see what the others allow
    #[arg(long = "leave-out", value_name = "OUTPUT", requires = "history_match")]
    leave_out: Vec<String>,
    /// Where the history match writes (default: the first design folder's history-matching/)
    #[arg(long, requires = "history_match")]
    report_dir: Option<PathBuf>,
    /// Folder of the evaluations and of calibration.csv, their log
    #[arg(long, default_value = "out/calibration")]
    out: PathBuf,
    /// Local worker processes (passed to `coordinator run`)
    #[arg(long, default_value_t = 1)]
    local_workers: usize,
    /// Simulation slots of each local worker (a screen design runs local workers × slots
    /// baselines at once)
    #[arg(long, default_value_t = 2)]
    slots_per_worker: usize,
    /// Only report the acceptance statistics of this finished database
    #[arg(long, conflicts_with_all = ["study", "set"])]
    db: Option<PathBuf>,
}

fn parse_knob(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("--set {text}: expected KNOB=VALUE"))?;
    let value: f64 = value.trim().parse().map_err(|_| format!("--set {text}: {:?} is not a number", value.trim()))?;
    Ok((name.trim().to_string(), value))
}

fn read_study(path: &Path) -> Result<StudyFile, String> {
    coordinator::queue::read_study_file(path)
}

/// What the baseline with the evaluation's knobs gave: its summary (every number), the
/// physiological targets and MS2015 bands it misses; or why it did not run.
enum Baseline {
    Ran { summary: BTreeMap<String, f64>, misses: Vec<String>, band_misses: Vec<String> },
    Failed(String),
}

/// The evaluation's baseline subject run once with `worker simulate` at fast-train (kept in
/// `dir/baseline/`, so a rerun reads it back).
fn baseline_check(study: &StudyFile, dir: &Path) -> Result<Baseline, String> {
    let out = dir.join("baseline");
    let summary_path = out.join("summary.json");
    let failure_path = out.join("failure.txt");
    if let Ok(reason) = fs::read_to_string(&failure_path) {
        return Ok(Baseline::Failed(reason.trim().to_string()));
    }
    if !summary_path.is_file() {
        let baseline = study.baseline().map_err(|problems| problems.join("; "))?;
        let subject_path = dir.join("baseline-subject.json");
        let json = serde_json::to_string_pretty(&protocol::subject_to_json(&baseline)).expect("a subject serialises");
        fs::write(&subject_path, json + "\n").map_err(|e| format!("{}: {e}", subject_path.display()))?;
        let (_, worker) = crate::supervision::binaries()?;
        eprintln!("calibrate: the baseline with these knobs (worker simulate, fast-train)");
        let output = Command::new(&worker)
            .args(["simulate", "--subject"])
            .arg(&subject_path)
            .args(["--discretization", "fast-train", "--out"])
            .arg(&out)
            .output()
            .map_err(|e| format!("cannot start {}: {e}", worker.display()))?;
        if !output.status.success() {
            let reason = format!("{}: {}", output.status, String::from_utf8_lossy(&output.stderr).trim());
            fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            fs::write(&failure_path, &reason).map_err(|e| format!("{}: {e}", failure_path.display()))?;
            return Ok(Baseline::Failed(reason));
        }
    }
    let text = fs::read_to_string(&summary_path).map_err(|e| format!("{}: {e}", summary_path.display()))?;
    let entries: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary_path.display()))?;
    let summary: BTreeMap<String, f64> = entries.iter().filter_map(|(k, v)| Some((k.clone(), v.as_f64()?))).collect();
    let value = |key: &str| summary.get(key).copied();
    let misses = pulse::haemodynamics::baseline_target_misses(value);
    let band_misses = pulse::haemodynamics::ms2015_band_misses(value);
    Ok(Baseline::Ran { summary, misses, band_misses })
}

fn baseline_markdown(baseline: &Baseline) -> String {
    let (summary, misses, band_misses) = match baseline {
        Baseline::Failed(reason) => return format!("\nThe baseline with these knobs did not run: {reason}\n"),
        Baseline::Ran { summary, misses, band_misses } => (summary, misses, band_misses),
    };
    let value = |key: &str| summary.get(key).copied().unwrap_or(f64::NAN);
    let mut text = format!(
        "\nThe baseline with these knobs (fast-train): aortic {:.0}/{:.0} mmHg (mean {:.1}), left brachial {:.0}/{:.0}, left radial sensor {:.0} (mean {:.1}), right femoral sensor mean {:.1}, SV {:.1} mL, CO {:.2} L/min, peak flow {:.0} mL/s, aPWV {:.2} m/s — ",
        value("aortic_sbp_mmhg"),
        value("aortic_dbp_mmhg"),
        value("aortic_mbp_mmhg"),
        value("brachial_left_sbp_mmhg"),
        value("brachial_left_dbp_mmhg"),
        value("radial_left_sbp_mmhg"),
        value("radial_left_mbp_mmhg"),
        value("femoral_right_mbp_mmhg"),
        value("sv_ml"),
        value("co_l_min"),
        value("peak_aortic_flow_ml_s"),
        value("apwv_m_s"),
    );
    if misses.is_empty() {
        text.push_str("on every physiological target.\n");
    } else {
        text.push_str(&format!("misses {} target(s):\n", misses.len()));
        for miss in misses {
            text.push_str(&format!("- {miss}\n"));
        }
    }
    if band_misses.is_empty() {
        text.push_str("\nWithin every MS2015 band of the history matching.\n");
    } else {
        text.push_str(&format!("\nOutside {} MS2015 band(s) of the history matching:\n", band_misses.len()));
        for miss in band_misses {
            text.push_str(&format!("- {miss}\n"));
        }
    }
    text
}

fn counts_of(db: &Path) -> Result<AcceptanceCounts, String> {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let store = Store::open_for_reading(db).await.map_err(|e| e.to_string())?;
        let counts = acceptance_counts(&store).await.map_err(|e| e.to_string());
        store.close().await;
        counts
    })
}

/// One row of calibration.csv; the header when `header`. The columns are fixed: one pair per
/// position of `pulse::acceptance::BRACHIAL_PROBE_POSITIONS`, empty for results without probes.
fn log_row(study: &StudyFile, counts: &AcceptanceCounts, baseline_misses: usize, header: bool) -> String {
    let positions = pulse::acceptance::BRACHIAL_PROBE_POSITIONS.map(|(position, _)| position);
    if header {
        let mut columns: Vec<String> =
            ["evaluation", "code", "seed", "subjects", "failed", "knobs", "baseline_misses"].map(String::from).to_vec();
        columns.extend(CRITERIA.iter().map(|c| c.key.to_string()));
        columns.push("pp_above_100".to_string());
        for position in positions {
            columns.push(format!("pp_at_{position:.2}"));
            columns.push(format!("accepted_at_{position:.2}"));
        }
        return columns.join(",") + "\n";
    }
    let knobs: Vec<String> = study.model.iter().map(|(k, v)| format!("{k}={v}")).collect();
    let mut row = vec![
        study.name.clone(),
        format!("\"{}\"", counts.code_versions.join(" + ")),
        study.seed.to_string(),
        counts.subjects.to_string(),
        counts.failed.to_string(),
        format!("\"{}\"", knobs.join(";")),
        baseline_misses.to_string(),
    ];
    row.extend(CRITERIA.iter().map(|c| counts.count(c.key).to_string()));
    row.push(counts.count("pp_above_100").to_string());
    for position in positions {
        match counts.probes.iter().find(|p| p.position == position) {
            Some(p) => row.extend([p.pp.to_string(), p.accepted.to_string()]),
            None => row.extend([String::new(), String::new()]),
        }
    }
    row.join(",") + "\n"
}

/// Appends the evaluation's row to the log, with the header if the log is new; a log whose header
/// is another (an older coordinator's) is refused rather than mixed.
fn append_to_log(log: &Path, study: &StudyFile, counts: &AcceptanceCounts, misses: usize) -> Result<(), String> {
    let header = log_row(study, counts, misses, true);
    let mut text = String::new();
    match fs::read_to_string(log) {
        Ok(existing) if existing.lines().next().is_some_and(|first| format!("{first}\n") != header) => {
            return Err(format!(
                "{} has other columns (an older coordinator's); move it aside to start a new log",
                log.display()
            ))
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => text.push_str(&header),
        Err(e) => return Err(format!("{}: {e}", log.display())),
    }
    text.push_str(&log_row(study, counts, misses, false));
    let mut file =
        OpenOptions::new().create(true).append(true).open(log).map_err(|e| format!("{}: {e}", log.display()))?;
    file.write_all(text.as_bytes()).map_err(|e| format!("{}: {e}", log.display()))
}

/// Writes `path` whole or not at all, durably (`coordinator::durable`): a design resumes from the
/// reports that exist.
fn write_atomically(path: &Path, text: &[u8]) -> Result<(), String> {
    coordinator::durable::write(path, text).map_err(|e| e.to_string())
}

/// One evaluation in `out/<its name>/`: its report, and whether its baseline ran. `source` names
/// where the study came from in the written study file's header; without `population` (a screen
/// design's point) the baseline runs alone.
fn evaluate(
    study: &StudyFile,
    source: &str,
    out: &Path,
    args: &CalibrateArgs,
    population: bool,
) -> Result<(String, bool), String> {
    let dir = out.join(&study.name);
    fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let study_path = dir.join("study.toml");
    let header = format!("# A calibration evaluation of `coordinator calibrate`, from {source}.\n");
    fs::write(&study_path, header + &study.to_toml()).map_err(|e| format!("{}: {e}", study_path.display()))?;
    eprintln!("calibrate: evaluation {} in {}", study.name, dir.display());
    let baseline = baseline_check(study, &dir)?;
    let counts = match &baseline {
        // A baseline that does not run rules its knobs out: its population is not run.
        Baseline::Failed(_) => None,
        Baseline::Ran { .. } if !population => None,
        Baseline::Ran { .. } => {
            let farm = dir.join("farm");
            let me = std::env::current_exe().map_err(|e| format!("cannot locate the coordinator binary: {e}"))?;
            let status = Command::new(me)
                .arg("run")
                .arg(&study_path)
                .args(["--local-workers", &args.local_workers.to_string()])
                .args(["--slots-per-worker", &args.slots_per_worker.to_string()])
                .arg("--out")
                .arg(&farm)
                .arg("--no-analysis")
                // Its messages go to standard error: standard output is the report alone.
                .stdout(std::process::Stdio::from(std::io::stderr()))
                .status()
                .map_err(|e| format!("cannot start `coordinator run`: {e}"))?;
            if !status.success() {
                return Err(format!("`coordinator run` failed ({status}); rerun the same command to resume"));
            }
            Some(counts_of(&farm.join("farm.sqlite"))?)
        }
    };
    let mut report = counts.as_ref().map_or_else(String::new, AcceptanceCounts::to_markdown);
    if !population {
        report.push_str(SCREEN_NOTE);
        report.push('\n');
    }
    report.push_str(&baseline_markdown(&baseline));
    let baseline_json = match &baseline {
        Baseline::Ran { summary, misses, band_misses } => {
            serde_json::json!({ "summary": summary, "misses": misses, "ms2015_band_misses": band_misses })
        }
        Baseline::Failed(reason) => serde_json::json!({ "error": reason }),
    };
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "evaluation": study.name,
        "code": counts.as_ref().map(|c| c.code_versions.clone()),
        "seed": study.seed,
        "knobs": study.model,
        "counts": counts,
        "population": if population { serde_json::Value::Null } else { SCREEN_NOTE.into() },
        "within_bands": counts.as_ref().map(AcceptanceCounts::within_bands),
        "baseline": baseline_json,
    }))
    .expect("the counts serialise");
    write_atomically(&dir.join("acceptance.md"), report.as_bytes())?;
    write_atomically(&dir.join("acceptance.json"), (json + "\n").as_bytes())?;
    if let (Some(counts), Baseline::Ran { misses, .. }) = (&counts, &baseline) {
        let log = out.join("calibration.csv");
        append_to_log(&log, study, counts, misses.len())?;
        eprintln!("calibrate: appended to {}", log.display());
    }
    Ok((report, matches!(baseline, Baseline::Ran { .. })))
}

/// What a screen point's report says in place of its population's counts.
const SCREEN_NOTE: &str =
    "A point of a screen (the design's `population = false`): its baseline alone was run, not its population.";

fn single_evaluation(args: &CalibrateArgs) -> Result<(), String> {
    let path = args.study.as_ref().expect("clap requires a study without --db, --design or --history-match");
    let mut knobs = BTreeMap::new();
    for text in &args.set {
        let (name, value) = parse_knob(text)?;
        knobs.insert(name, value);
    }
    let study = evaluation_study(&read_study(path)?, &knobs)?;
    let (report, baseline_ran) = evaluate(&study, &path.display().to_string(), &args.out, args, true)?;
    print!("{report}");
    if !baseline_ran {
        return Err("the baseline with these knobs did not run, so neither did its population".into());
    }
    Ok(())
}

fn parse_range(text: &str, points: usize) -> Result<std::ops::Range<usize>, String> {
    let (a, b) = text.split_once("..").ok_or_else(|| format!("--points {text}: expected A..B"))?;
    let parse = |v: &str, default: usize| -> Result<usize, String> {
        if v.is_empty() {
            Ok(default)
        } else {
            v.parse().map_err(|_| format!("--points {text}: {v:?} is not a point number"))
        }
    };
    let (a, b) = (parse(a, 0)?, parse(b, points)?.min(points));
    // A..A is empty: the design's files are written and no point runs.
    if a > b {
        return Err(format!("--points {text}: not a range of the design's {points} points"));
    }
    Ok(a..b)
}

fn run_design(path: &Path, args: &CalibrateArgs) -> Result<(), String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let design = DesignFile::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let here = path.parent().unwrap_or(Path::new("."));
    let base = read_study(&here.join(&design.study))?;
    let csv = match &design.points_csv {
        Some(file) => {
            let csv_path = here.join(file);
            Some(fs::read_to_string(&csv_path).map_err(|e| format!("{}: {e}", csv_path.display()))?)
        }
        None => None,
    };
    let points = unit_points(&design, csv.as_deref()).map_err(|e| format!("{}: {e}", path.display()))?;
    let studies: Vec<StudyFile> =
        points.iter().map(|p| evaluation_study(&base, &point_knobs(&design, p))).collect::<Result<_, _>>()?;
    let range = match &args.points {
        Some(text) => parse_range(text, points.len())?,
        None => 0..points.len(),
    };
    let out = args.out.join(&design.name);
    fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    // The design as it ran (with its points written out, so that a wave reads alone).
    let mut copy = design.clone();
    if let Some(csv) = &csv {
        write_atomically(&out.join("points.csv"), csv.as_bytes())?;
        copy.points_csv = Some("points.csv".into());
    }
    let copied = out.join("design.toml");
    match fs::read_to_string(&copied) {
        Ok(existing) if DesignFile::from_toml(&existing).ok().as_ref() != Some(&copy) => {
            return Err(format!("{} holds another design of this name; use another name or --out", copied.display()))
        }
        _ => write_atomically(&copied, copy.to_toml().as_bytes())?,
    }
    let names: Vec<String> = studies.iter().map(|s| s.name.clone()).collect();
    write_atomically(&out.join("design.csv"), design_csv(&design, &points, &names).as_bytes())?;
    let mut pending = Vec::new();
    for i in range {
        if out.join(&names[i]).join("acceptance.json").is_file() {
            eprintln!("calibrate: point {i} of {} done before ({})", points.len(), names[i]);
        } else {
            pending.push(i);
        }
    }
    let run_point = |i: usize| {
        eprintln!("calibrate: point {i} of {} ({})", points.len(), design.name);
        let source = format!("point {i} of the design {}", path.display());
        evaluate(&studies[i], &source, &out, args, design.population).map(|_| ())
    };
    if design.population {
        // A population's farm uses every slot itself: one point at a time.
        return pending.into_iter().try_for_each(run_point);
    }
    // A screen's points are single baselines: as many at once as the farm would have slots, on a
    // pool of that size. A point that panics is that point's error; the others go on.
    let parallel = (args.local_workers * args.slots_per_worker).clamp(1, pending.len().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(parallel)
        .thread_name(|k| format!("screen-{k}"))
        .build()
        .map_err(|e| format!("the screen's {parallel} threads: {e}"))?;
    let errors: Vec<String> = pool.install(|| {
        use rayon::prelude::*;
        pending
            .par_iter()
            .with_max_len(1)
            .filter_map(|&i| match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_point(i))) {
                Ok(Ok(())) => None,
                Ok(Err(e)) => Some(format!("point {i}: {e}")),
                Err(_) => Some(format!("point {i}: its evaluation panicked")),
            })
            .collect()
    });
    if errors.is_empty() {
        Ok(())
    } else {
        Err(format!("{} point(s) of the screen did not finish (rerun to resume): {}", errors.len(), errors.join("; ")))
    }
}

fn run_history_match(args: &CalibrateArgs) -> Result<(), String> {
    let mut evaluations = Vec::new();
    let mut dimensions = None;
    for folder in &args.history_match {
        let (design, wave, pending) = read_wave(folder)?;
        let dims: Vec<(String, history_matching::Dimension)> = design
            .knobs
            .iter()
            .zip(coordinator::calibration::design::dimensions(&design))
            .map(|(k, d)| (k.name().to_string(), d))
            .collect();
        match &dimensions {
            None => dimensions = Some(dims),
            Some(first) if *first != dims => {
                return Err(format!("{}: its knobs or ranges differ from the first wave's", folder.display()))
            }
            Some(_) => {}
        }
        if pending > 0 {
            eprintln!("calibrate: {}: {pending} point(s) not evaluated yet, left out", folder.display());
        }
        evaluations.extend(wave);
    }
    let dimensions = dimensions.ok_or("--history-match names no design folder")?;
    let matched = history_match(&dimensions, &evaluations, args.samples, 2912, args.wave_points, &args.leave_out)?;
    let dir = args.report_dir.clone().unwrap_or_else(|| args.history_match[0].join("history-matching"));
    fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let waves: Vec<String> = args.history_match.iter().map(|p| p.display().to_string()).collect();
    let heading = format!("History matching over {} ({} points)", waves.join(" + "), evaluations.len());
    let svg = matched.maps_svg(&heading);
    let png = analysis::png::svg_to_png(&svg).map_err(|e| e.to_string())?;
    let region = matched.region_markdown();
    let files: [(&str, Vec<u8>); 7] = [
        ("emulators.md", matched.emulators_markdown().into_bytes()),
        ("loo.csv", matched.leave_one_out_csv().into_bytes()),
        ("region.md", region.clone().into_bytes()),
        ("region.json", (serde_json::to_string_pretty(&matched.region_json()).expect("json") + "\n").into_bytes()),
        ("maps.svg", svg.into_bytes()),
        ("maps.png", png),
        ("next-wave.csv", matched.next_wave_csv().into_bytes()),
    ];
    for (name, bytes) in files {
        write_atomically(&dir.join(name), &bytes)?;
    }
    print!("{region}");
    eprintln!("calibrate: the history match is in {}", dir.display());
    Ok(())
}

fn calibrate_or_error(args: CalibrateArgs) -> Result<(), String> {
    if let Some(db) = &args.db {
        print!("{}", counts_of(db)?.to_markdown());
        return Ok(());
    }
    if let Some(design) = &args.design {
        return run_design(design, &args);
    }
    if !args.history_match.is_empty() {
        return run_history_match(&args);
    }
    single_evaluation(&args)
}

pub fn calibrate(args: CalibrateArgs) -> ExitCode {
    match calibrate_or_error(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            ExitCode::from(1)
        }
    }
}
