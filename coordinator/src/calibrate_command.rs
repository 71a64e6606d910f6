//! `coordinator calibrate STUDY [--set knob=value]…`: one evaluation of the population's
//! calibration. It writes the study with those knobs in its `[model]` table to
//! `OUT/<study>-<knobs hash>/study.toml`, runs it with `coordinator run --no-analysis` (so the
//! evaluation is an ordinary, resumable farm study), then counts the acceptance statistics
//! against the paper's, writes them to `acceptance.json` and `acceptance.md` beside the
//! study, and appends one row to `OUT/calibration.csv`, the log of every evaluation. Before the
//! study it runs the baseline subject with the same knobs (`worker simulate`, fast-train) and
//! reports every physiological target of `pulse::haemodynamics::BASELINE_TARGETS` it misses. With
//! `--db FILE` it only reports on a finished database.

use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use clap::Args;
use coordinator::acceptance::{acceptance_counts, AcceptanceCounts, CRITERIA};
use coordinator::queue::Store;
use protocol::farm::StudyFile;

#[derive(Args)]
pub struct CalibrateArgs {
    /// The study file of the evaluation (its seed and subjects; ≥ 200 training subjects for a
    /// calibration, as docs/model.md records them)
    #[arg(required_unless_present = "db")]
    study: Option<PathBuf>,
    /// A calibration knob, `name=value` in the knob's unit (repeatable; `anatomy::KNOBS`, listed
    /// by an unknown name's error)
    #[arg(long = "set", value_name = "KNOB=VALUE")]
    set: Vec<String>,
    /// Folder of the evaluations and of calibration.csv, their log
    #[arg(long, default_value = "out/calibration")]
    out: PathBuf,
    /// Local worker processes (passed to `coordinator run`)
    #[arg(long, default_value_t = 1)]
    local_workers: usize,
    /// Simulation slots of each local worker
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

/// The study of the evaluation: the file's, with the knobs set and a name that tells them apart.
fn evaluation_study(path: &Path, set: &[String]) -> Result<StudyFile, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut study = StudyFile::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    for knob in set {
        let (name, value) = parse_knob(knob)?;
        study.model.insert(name, value);
    }
    let knobs = toml::to_string(&study.model).map_err(|e| e.to_string())?;
    let hash = coordinator::sha256_hex(knobs.as_bytes())[..8].to_string();
    let base: String = study.name.chars().take(64 - 9).collect();
    study.name = format!("{base}-{hash}");
    let problems = study.problems();
    if !problems.is_empty() {
        return Err(format!("the evaluation's study is invalid: {}", problems.join("; ")));
    }
    Ok(study)
}

/// The evaluation's baseline subject (the study's knobs on `Subject::baseline`) run once with
/// `worker simulate` at fast-train: its summary and every physiological target it misses.
fn baseline_check(study: &StudyFile, dir: &Path) -> Result<(BTreeMap<String, f64>, Vec<String>), String> {
    let out = dir.join("baseline");
    let summary_path = out.join("summary.json");
    if !summary_path.is_file() {
        let baseline = study.baseline().map_err(|problems| problems.join("; "))?;
        let subject_path = dir.join("baseline-subject.json");
        let json = serde_json::to_string_pretty(&protocol::subject_to_json(&baseline)).expect("a subject serialises");
        fs::write(&subject_path, json + "\n").map_err(|e| format!("{}: {e}", subject_path.display()))?;
        let (_, worker) = crate::run_command::binaries()?;
        eprintln!("calibrate: the baseline with these knobs (worker simulate, fast-train)");
        let output = Command::new(&worker)
            .args(["simulate", "--subject"])
            .arg(&subject_path)
            .args(["--discretization", "fast-train", "--out"])
            .arg(&out)
            .output()
            .map_err(|e| format!("cannot start {}: {e}", worker.display()))?;
        if !output.status.success() {
            return Err(format!(
                "the baseline with these knobs did not run ({}): {}",
                output.status,
                String::from_utf8_lossy(&output.stderr).trim()
            ));
        }
    }
    let text = fs::read_to_string(&summary_path).map_err(|e| format!("{}: {e}", summary_path.display()))?;
    let entries: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary_path.display()))?;
    let numbers: BTreeMap<String, f64> = entries.iter().filter_map(|(k, v)| Some((k.clone(), v.as_f64()?))).collect();
    let misses = pulse::haemodynamics::baseline_target_misses(|key| numbers.get(key).copied());
    let shown: BTreeMap<String, f64> = pulse::haemodynamics::BASELINE_TARGETS
        .iter()
        .map(|t| t.0)
        .chain(["brachial_left_sbp_mmhg", "brachial_left_dbp_mmhg"])
        .filter_map(|key| Some((key.to_string(), *numbers.get(key)?)))
        .collect();
    Ok((shown, misses))
}

fn baseline_markdown(summary: &BTreeMap<String, f64>, misses: &[String]) -> String {
    let value = |key: &str| summary.get(key).copied().unwrap_or(f64::NAN);
    let mut text = format!(
        "\nThe baseline with these knobs (fast-train): aortic {:.0}/{:.0} mmHg, left brachial {:.0}/{:.0}, SV {:.1} mL, CO {:.2} L/min, aPWV {:.2} m/s — ",
        value("aortic_sbp_mmhg"),
        value("aortic_dbp_mmhg"),
        value("brachial_left_sbp_mmhg"),
        value("brachial_left_dbp_mmhg"),
        value("sv_ml"),
        value("co_l_min"),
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

fn calibrate_or_error(args: CalibrateArgs) -> Result<(), String> {
    if let Some(db) = &args.db {
        print!("{}", counts_of(db)?.to_markdown());
        return Ok(());
    }
    let path = args.study.as_ref().expect("clap requires a study without --db");
    let study = evaluation_study(path, &args.set)?;
    let dir = args.out.join(&study.name);
    fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let study_path = dir.join("study.toml");
    let header = format!("# A calibration evaluation of `coordinator calibrate`, from {}.\n", path.display());
    fs::write(&study_path, header + &study.to_toml()).map_err(|e| format!("{}: {e}", study_path.display()))?;
    eprintln!("calibrate: evaluation {} in {}", study.name, dir.display());
    let (baseline, misses) = baseline_check(&study, &dir)?;
    let me = std::env::current_exe().map_err(|e| format!("cannot locate the coordinator binary: {e}"))?;
    let farm = dir.join("farm");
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
    let counts = counts_of(&farm.join("farm.sqlite"))?;
    let report = counts.to_markdown() + &baseline_markdown(&baseline, &misses);
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "evaluation": study.name,
        "code": counts.code_versions,
        "seed": study.seed,
        "knobs": study.model,
        "counts": counts,
        "within_bands": counts.within_bands(),
        "baseline": { "summary": baseline, "misses": misses },
    }))
    .expect("the counts serialise");
    for (file, text) in [("acceptance.json", json + "\n"), ("acceptance.md", report.clone())] {
        fs::write(dir.join(file), text).map_err(|e| format!("{}: {e}", dir.join(file).display()))?;
    }
    let log = args.out.join("calibration.csv");
    append_to_log(&log, &study, &counts, misses.len())?;
    print!("{report}");
    eprintln!("calibrate: appended to {}", log.display());
    Ok(())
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
