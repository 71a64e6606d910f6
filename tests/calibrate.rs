//! `coordinator calibrate` as a user runs it: a tiny evaluation (two subjects, three beats) with a
//! knob set, through `coordinator run` and a real worker, then its report, its files and the log
//! row; the same command again resumes the finished study and appends a second row; a bad knob
//! is refused before anything runs; so is `run --local-workers 0`.

use std::path::Path;
use std::process::Command;

use crate::{coordinator_binary, scratch_dir, worker_binary};

const STUDY: &str = r#"name = "calibrate-test"
seed = 777
train_subjects = 2
test_subjects = 0
beats = 3
train_discretization = "fast-train"
test_discretization = "fast-train"
"#;

fn calibrate(study: &Path, out: &Path, set: &[&str]) -> (bool, String, String) {
    let mut command = Command::new(coordinator_binary());
    command.arg("calibrate").arg(study).arg("--out").arg(out).args(["--local-workers", "1"]);
    for knob in set {
        command.args(["--set", knob]);
    }
    let output = command.env("PULSEFARM_WORKER_BIN", worker_binary()).output().expect("coordinator starts");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn an_evaluation_runs_its_knobs_reports_against_the_paper_and_logs_a_row() {
    let dir = scratch_dir("calibrate");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let out = dir.join("calibration");

    let (ok, stdout, stderr) = calibrate(&study, &out, &["resistance_scale=0.8", "lv_max_elastance_mmhg_per_ml=3.0"]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.starts_with("2 subjects with a result (0 failed permanently)"), "{stdout}");
    assert!(stdout.contains("| accepted | ") && stdout.contains("5222 (52.29 %)"), "{stdout}");
    assert!(stdout.contains("| 0.25 L |") && stdout.contains("| 0.75 L |"), "{stdout}");

    // The evaluation's own folder: the study with its knobs, the farm, the report.
    let evaluations: Vec<_> = std::fs::read_dir(&out).unwrap().flatten().filter(|e| e.path().is_dir()).collect();
    assert_eq!(evaluations.len(), 1);
    let evaluation = evaluations[0].path();
    let name = evaluation.file_name().unwrap().to_str().unwrap().to_string();
    assert!(name.starts_with("calibrate-test-") && name.len() == "calibrate-test-".len() + 8, "{name}");
    let stored = std::fs::read_to_string(evaluation.join("study.toml")).unwrap();
    assert!(stored.contains("[model]") && stored.contains("resistance_scale = 0.8"), "{stored}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(evaluation.join("acceptance.json")).unwrap()).unwrap();
    assert_eq!(json["counts"]["subjects"], 2);
    assert_eq!(json["knobs"]["resistance_scale"], 0.8);
    assert_eq!(json["counts"]["probes"].as_array().unwrap().len(), 3);
    assert!(json["code"][0].as_str().unwrap().contains("(git "), "{json}");
    assert!(evaluation.join("farm/farm.sqlite").is_file());
    // The baseline with the same knobs ran, and is judged against its targets.
    assert!(json["baseline"]["misses"].is_array(), "{json}");
    assert!(json["baseline"]["summary"]["aortic_sbp_mmhg"].as_f64().is_some_and(|p| p > 80.0), "{json}");
    assert!(stdout.contains("The baseline with these knobs (fast-train): aortic "), "{stdout}");
    let subject = std::fs::read_to_string(evaluation.join("baseline-subject.json")).unwrap();
    assert!(subject.contains("\"resistance_scale\": 0.8"), "{subject}");

    // The log: a header and one row naming the knobs.
    let log = std::fs::read_to_string(out.join("calibration.csv")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), 2, "{log}");
    assert!(lines[0].starts_with("evaluation,code,seed,subjects,failed,knobs,baseline_misses,accepted,reflection"));
    assert!(
        lines[1].starts_with(&format!("{name},\"0.1.0 (git ")) && lines[1].contains("lv_max_elastance_mmhg_per_ml=3;")
    );
    assert!(lines[0].ends_with("pp_at_0.25,accepted_at_0.25,pp_at_0.50,accepted_at_0.50,pp_at_0.75,accepted_at_0.75"));
    assert_eq!(lines[0].split(',').count(), lines[1].split(',').count(), "knobs hold one comma-free cell");

    // Again: the finished study resumes (nothing to simulate) and the log gains a row.
    let (ok, again, stderr) = calibrate(&study, &out, &["lv_max_elastance_mmhg_per_ml=3.0", "resistance_scale=0.8"]);
    assert!(ok, "{stderr}");
    assert_eq!(again, stdout);
    assert_eq!(std::fs::read_to_string(out.join("calibration.csv")).unwrap().lines().count(), 3);

    // --db reports the same acceptance table on the database alone.
    let output = Command::new(coordinator_binary())
        .args(["calibrate", "--db"])
        .arg(evaluation.join("farm/farm.sqlite"))
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(output.status.success() && stdout.starts_with(&table), "{table}");

    // A misspelt knob: refused by name before any study exists.
    let (ok, _, stderr) = calibrate(&study, &out, &["lv_emax=3"]);
    assert!(!ok);
    assert!(stderr.contains("model.lv_emax: unknown knob (known: lv_max_elastance_mmhg_per_ml"), "{stderr}");
    let (ok, _, stderr) = calibrate(&study, &out, &["resistance_scale"]);
    assert!(!ok && stderr.contains("--set resistance_scale: expected KNOB=VALUE"), "{stderr}");
    assert_eq!(std::fs::read_dir(&out).unwrap().flatten().filter(|e| e.path().is_dir()).count(), 1);

    // A log with other columns is not mixed into.
    std::fs::write(out.join("calibration.csv"), "evaluation,code\nold,1\n").unwrap();
    let (ok, _, stderr) = calibrate(&study, &out, &["resistance_scale=0.8", "lv_max_elastance_mmhg_per_ml=3.0"]);
    assert!(!ok && stderr.contains("has other columns"), "{stderr}");
    assert_eq!(std::fs::read_to_string(out.join("calibration.csv")).unwrap(), "evaluation,code\nold,1\n");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_refuses_zero_local_workers_before_anything_exists() {
    let dir = scratch_dir("zero-workers");
    let output = Command::new(coordinator_binary())
        .args(["run", "coordinator/studies/demo.toml", "--local-workers", "0", "--out"])
        .arg(&dir)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("--local-workers 0: `coordinator run` needs at least one local worker"), "{stderr}");
    assert!(!dir.exists(), "nothing is created");
}

const DESIGN: &str = r#"name = "design-test"
study = "study.toml"
seed = 3
points = 5
tries = 10
[[knob]]
set = ["lv_max_elastance_mmhg_per_ml"]
low = 2.8
high = 3.8
source = "a range around the baseline's 3.3 (docs/model.md)"
"#;

fn calibrate_with(args: &[&str], dir: &Path) -> (bool, String, String) {
    let output = Command::new(coordinator_binary())
        .arg("calibrate")
        .args(args)
        .args(["--local-workers", "1"])
        .current_dir(dir)
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .output()
        .expect("coordinator starts");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn a_design_runs_in_pieces_resumes_and_is_history_matched() {
    let dir = scratch_dir("design");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("study.toml"), STUDY).unwrap();
    std::fs::write(dir.join("design.toml"), DESIGN).unwrap();

    // A piece of the design, then the whole: the points already evaluated are skipped.
    let (ok, _, stderr) = calibrate_with(&["--design", "design.toml", "--out", "out", "--points", "0..2"], &dir);
    assert!(ok, "{stderr}");
    let folder = dir.join("out/design-test");
    let csv = std::fs::read_to_string(folder.join("design.csv")).unwrap();
    assert!(csv.starts_with("point,evaluation,lv_max_elastance_mmhg_per_ml\n0,calibrate-test-"), "{csv}");
    assert_eq!(csv.lines().count(), 6);
    let evaluated = |n: usize| {
        csv.lines()
            .skip(1)
            .filter(|l| folder.join(l.split(',').nth(1).unwrap()).join("acceptance.json").is_file())
            .count()
            == n
    };
    assert!(evaluated(2));
    let (ok, _, stderr) = calibrate_with(&["--design", "design.toml", "--out", "out"], &dir);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("point 0 of 5 done before") && stderr.contains("point 1 of 5 done before"), "{stderr}");
    assert!(!stderr.contains("point 2 of 5 done before"), "{stderr}");
    assert!(evaluated(5));
    let log = std::fs::read_to_string(folder.join("calibration.csv")).unwrap();
    assert_eq!(log.lines().count(), 6, "{log}");

    // The history match over the five points.
    let (ok, stdout, stderr) =
        calibrate_with(&["--history-match", "out/design-test", "--samples", "3000", "--wave-points", "3"], &dir);
    assert!(ok, "{stderr}");
    assert!(stdout.starts_with("# The non-implausible region"), "{stdout}");
    assert!(stdout.contains("Over 3000 uniform points of the knobs' cube"), "{stdout}");
    let report = folder.join("history-matching");
    let emulators = std::fs::read_to_string(report.join("emulators.md")).unwrap();
    assert!(emulators.contains("| sv_ml | 78.600 … 86.800 | 5 |"), "{emulators}");
    let loo = std::fs::read_to_string(report.join("loo.csv")).unwrap();
    assert!(loo.starts_with("output,observed,mean,sd,standardised_error\n"));
    assert!(loo.lines().filter(|l| l.starts_with("sv_ml,")).count() == 5);
    let png = std::fs::read(report.join("maps.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("region.json")).unwrap()).unwrap();
    assert_eq!(json["samples"], 3000);
    assert_eq!(json["evaluations"], 5);
    let next = std::fs::read_to_string(report.join("next-wave.csv")).unwrap();
    assert_eq!(next.lines().count(), 4, "{next}");
    assert_eq!(next.lines().next(), Some("lv_max_elastance_mmhg_per_ml"));

    // The next wave runs from its points CSV, and history-matches with the first.
    let wave = DESIGN.replace("design-test", "design-test-2").replace("points = 5", "points_csv = \"next.csv\"");
    std::fs::write(dir.join("wave-2.toml"), wave).unwrap();
    std::fs::write(dir.join("next.csv"), next.lines().take(2).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    let (ok, _, stderr) = calibrate_with(&["--design", "wave-2.toml", "--out", "out"], &dir);
    assert!(ok, "{stderr}");
    let (ok, _, stderr) = calibrate_with(
        &["--history-match", "out/design-test", "out/design-test-2", "--samples", "2000", "--report-dir", "pooled"],
        &dir,
    );
    assert!(ok, "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pooled/region.json")).unwrap()).unwrap();
    assert_eq!(json["evaluations"], 6);

    // A screen runs its points' baselines alone (no farm, two at once), and pools with the design:
    // the baseline's emulators take every point, the population's only those with a population.
    let screen =
        DESIGN.replace("design-test", "design-test-screen").replace("points = 5", "points = 4\npopulation = false");
    std::fs::write(dir.join("screen.toml"), screen).unwrap();
    let (ok, _, stderr) = calibrate_with(&["--design", "screen.toml", "--out", "out"], &dir);
    assert!(ok, "{stderr}");
    let screened = dir.join("out/design-test-screen");
    let csv = std::fs::read_to_string(screened.join("design.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    for line in csv.lines().skip(1) {
        let evaluation = screened.join(line.split(',').nth(1).unwrap());
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(evaluation.join("acceptance.json")).unwrap()).unwrap();
        assert!(json["counts"].is_null(), "{json}");
        assert!(json["population"].as_str().unwrap().contains("its baseline alone"), "{json}");
        assert!(json["baseline"]["summary"]["sv_ml"].as_f64().unwrap() > 50.0, "{json}");
        assert!(!evaluation.join("farm").exists(), "a screen starts no farm");
        let report = std::fs::read_to_string(evaluation.join("acceptance.md")).unwrap();
        assert!(report.starts_with("A point of a screen"), "{report}");
    }
    let (ok, _, stderr) = calibrate_with(
        &[
            "--history-match",
            "out/design-test",
            "out/design-test-screen",
            "--samples",
            "2000",
            "--report-dir",
            "screened",
        ],
        &dir,
    );
    assert!(ok, "{stderr}");
    let emulators = std::fs::read_to_string(dir.join("screened/emulators.md")).unwrap();
    assert!(emulators.contains("| sv_ml | 78.600 … 86.800 | 9 |"), "{emulators}");
    assert!(emulators.contains("| accepted | 47.000 … 57.000 | 5 |"), "{emulators}");
    // An output left out by request is no target of the match; an unknown one is refused.
    let (ok, stdout, stderr) = calibrate_with(
        &["--history-match", "out/design-test-screen", "--samples", "500", "--leave-out", "radial_mbp_fall_mmhg"],
        &dir,
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("Left out by request (`--leave-out`), so not a target here: radial_mbp_fall_mmhg."));
    let emulators = std::fs::read_to_string(screened.join("history-matching/emulators.md")).unwrap();
    assert!(!emulators.contains("| radial_mbp_fall_mmhg |") && emulators.contains("| sv_ml |"), "{emulators}");
    let (ok, _, stderr) = calibrate_with(&["--history-match", "out/design-test-screen", "--leave-out", "sv"], &dir);
    assert!(!ok && stderr.contains("--leave-out sv: no such output (known: accepted,"), "{stderr}");

    // A design whose knob is unknown or out of bounds is refused before anything runs.
    std::fs::write(
        dir.join("bad.toml"),
        DESIGN.replace("name = \"design-test\"", "name = \"bad\"").replace("high = 3.8", "high = 30.0"),
    )
    .unwrap();
    let (ok, _, stderr) = calibrate_with(&["--design", "bad.toml", "--out", "out"], &dir);
    assert!(!ok && stderr.contains("lv_max_elastance_mmhg_per_ml must stay within 0.5 … 10"), "{stderr}");
    assert!(!dir.join("out/bad").exists());
    // So is another design under a name already used.
    std::fs::write(dir.join("other.toml"), DESIGN.replace("seed = 3", "seed = 4")).unwrap();
    let (ok, _, stderr) = calibrate_with(&["--design", "other.toml", "--out", "out"], &dir);
    assert!(!ok && stderr.contains("holds another design of this name"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
