//! `coordinator analyze` and `coordinator predict` as real processes on a small synthetic dataset:
//! every output file is written and parses, a rerun resumes from the results log instead of
//! refitting, a saved model predicts, and bad input is refused naming its line and column.

use std::path::Path;
use std::process::{Command, Output};

use coordinator::queue::{complete, create_study, lease, Millis, PreparedResult, QueueSettings, Store};
use protocol::farm::{JobResult, LeaseRequest, LeaseResponse, StudyFile};

mod common;

const COORDINATOR: &str = env!("CARGO_BIN_EXE_coordinator");

fn coordinator(args: &[&str]) -> Output {
    Command::new(COORDINATOR).args(args).output().expect("the coordinator runs")
}

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn analyze_writes_every_output_resumes_and_its_models_predict() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = dir.path().join("subjects.csv");
    std::fs::write(&dataset, common::synthetic_csv(40, 20)).unwrap();
    let out = dir.path().join("out");
    let args = [
        "analyze",
        "--dataset",
        dataset.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--bootstrap",
        "4",
        "--jackknife-reps",
        "3",
        "--setups",
        "PTT_LCA",
        "--threads",
        "2",
    ];
    let first = coordinator(&args);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    assert!(String::from_utf8_lossy(&first.stdout).contains("92 models, 736 fits"), "{first:?}");
    assert!(
        String::from_utf8_lossy(&first.stderr).contains(
            "92 models × (1 point fit + 4 bootstrap refits + 3 jackknife refits (fewer if fewer rows)) = 736 fits, refit reps"
        ),
        "the cost is said up front: {first:?}"
    );

    let tables = text(&out.join("tables.csv"));
    assert_eq!(tables.lines().count(), 1 + 92);
    assert!(tables.lines().skip(1).all(|line| line.starts_with("PTT_LCA,") && line.split(',').count() == 6));
    assert!(text(&out.join("tables.md")).contains("| ff + p + D + HR |"));
    assert!(text(&out.join("tables.tex")).contains("\\label{tab:results_PTT_LCA}"));
    let report = text(&out.join("report.html"));
    assert!(report.starts_with("<!DOCTYPE html>") && report.contains("<svg"));
    for figure in [
        "histograms",
        "predicted_aPWV_PTT_LCA",
        "predicted_DBP_PTT_LCA",
        "predicted_SBP_PTT_LCA",
        "predicted_SV_PTT_LCA",
    ] {
        assert!(text(&out.join(format!("figures/{figure}.svg"))).starts_with("<svg"), "{figure}");
        let png = std::fs::read(out.join(format!("figures/{figure}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{figure}");
    }
    let log = text(&out.join("results.jsonl"));
    assert_eq!(log.lines().count(), 1 + 736, "header and one record per fit");

    let again = coordinator(&args);
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("(736 fits done)"), "{again:?}");
    assert_eq!(text(&out.join("results.jsonl")).lines().count(), 1 + 736, "nothing refitted");
    assert_eq!(text(&out.join("tables.csv")), tables, "the same tables from the log");

    let model = out.join("models/PTT_LCA/ff+HR__DBP.json");
    let timings = dir.path().join("timings.csv");
    std::fs::write(&timings, "hr_bpm,note,LCA_ptt_ff_ms\n70,a,60\n95.5,b,110\n70,c,400\n20,d,1e308\n").unwrap();
    let predicted = coordinator(&["predict", "--model", model.to_str().unwrap(), "--input", timings.to_str().unwrap()]);
    let warnings = String::from_utf8_lossy(&predicted.stderr);
    assert!(predicted.status.success(), "{warnings}");
    let lines: Vec<String> = String::from_utf8_lossy(&predicted.stdout).lines().map(String::from).collect();
    assert_eq!(lines[0], "prediction,sd,outside_training_range");
    assert_eq!(lines.len(), 5);
    let first_row: Vec<&str> = lines[1].split(',').collect();
    let (mean, sd): (f64, f64) = (first_row[0].parse().unwrap(), first_row[1].parse().unwrap());
    assert!((mean - (50.0 + 0.4 * 70.0 + 1.5)).abs() < 5.0 && sd > 0.0, "{lines:?}");
    assert_eq!(first_row[2], "", "inside the training data");
    // Rows beyond the training data are flagged per input, and summarised on standard error.
    assert!(lines[3].ends_with(",LCA_ptt_ff_ms"), "{lines:?}");
    assert!(lines[4].ends_with(",LCA_ptt_ff_ms;hr_bpm"), "{lines:?}");
    assert!(lines.iter().all(|line| line.len() < 80), "no 300-digit numbers: {lines:?}");
    assert!(warnings.contains("warning: LCA_ptt_ff_ms: 2 of 4 rows outside the training data's range"), "{warnings}");
    assert!(warnings.contains("(lines 4, 5)") && warnings.contains("hr_bpm: 1 of 4 rows"), "{warnings}");

    std::fs::write(&timings, "hr_bpm,LCA_ptt_ff_ms\n70,sixty\n,80\n").unwrap();
    let refused = coordinator(&["predict", "--model", model.to_str().unwrap(), "--input", timings.to_str().unwrap()]);
    let message = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1));
    assert!(message.contains("line 2, column `LCA_ptt_ff_ms`: `sixty` is not a finite number"), "{message}");
    assert!(message.contains("line 3, column `hr_bpm`: empty"), "{message}");
}

#[test]
fn analyze_refuses_a_bad_dataset_and_unknown_setups() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = dir.path().join("subjects.csv");
    let mut csv = common::synthetic_csv(4, 2);
    csv.push_str("7,train,maybe,70,6,80,120,70,50,1,2,x\n");
    std::fs::write(&dataset, csv).unwrap();
    let out = dir.path().join("out");
    let refused = coordinator(&["analyze", "--dataset", dataset.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let message = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1));
    assert!(message.contains("line 8, column `accepted`: `maybe`"), "{message}");
    assert!(message.contains("line 8, column `LCA_ptt_dat_ms`: `x` is not a number"), "{message}");

    std::fs::write(&dataset, common::synthetic_csv(4, 2)).unwrap();
    let absent = coordinator(&[
        "analyze",
        "--dataset",
        dataset.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--setups",
        "PTT_RFem",
    ]);
    assert!(
        String::from_utf8_lossy(&absent.stderr).contains("the dataset has no column `RFem_ptt_ff_ms`"),
        "{absent:?}"
    );
    let unknown = coordinator(&[
        "analyze",
        "--dataset",
        dataset.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--setups",
        "PTT_Aorta",
    ]);
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("unknown setup `PTT_Aorta`"), "{unknown:?}");
    assert!(!out.join("results.jsonl").exists(), "nothing is written for a refused run");
}

/// `lines` of a dataset (header first) as a chunk with provenance columns appended.
fn chunk(header: &str, rows: &[&str], seed: &str) -> String {
    let mut text = format!("{header},seed,population_id,code_version\n");
    for row in rows {
        text.push_str(&format!("{row},{seed},0123456789abcdef,0.1.0 (git abcdef0)\n"));
    }
    text
}

/// Chunks of one database (one plain, one gzip) analyse exactly as the whole does; chunks of
/// another seed, or with a subject twice, are refused naming the files.
#[test]
fn analyze_merges_the_chunks_of_one_database_and_refuses_others() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::synthetic_csv(40, 20);
    let lines: Vec<&str> = whole.lines().collect();
    let (header, rows) = (lines[0], &lines[1..]);
    let path = |name: &str| dir.path().join(name);
    std::fs::write(path("whole.csv"), chunk(header, rows, "7")).unwrap();
    std::fs::write(path("a.csv"), chunk(header, &rows[..25], "7")).unwrap();
    std::fs::write(path("b.csv.gz"), common::gzip(&chunk(header, &rows[25..], "7"))).unwrap();
    std::fs::write(path("other-seed.csv"), chunk(header, &rows[25..], "8")).unwrap();
    let analyze = |datasets: &[&str], out: &str| {
        let mut args = vec!["analyze"];
        let files: Vec<String> = datasets.iter().map(|d| path(d).to_str().unwrap().to_string()).collect();
        for file in &files {
            args.extend(["--dataset", file.as_str()]);
        }
        let out = path(out);
        let out = out.to_str().unwrap().to_string();
        args.extend(["--out", &out, "--bootstrap", "0", "--setups", "PTT_LCA"]);
        coordinator(&args)
    };
    let one = analyze(&["whole.csv"], "whole");
    assert!(one.status.success(), "{}", String::from_utf8_lossy(&one.stderr));
    let merged = analyze(&["a.csv", "b.csv.gz"], "merged");
    assert!(merged.status.success(), "{}", String::from_utf8_lossy(&merged.stderr));
    assert_eq!(text(&path("merged").join("tables.csv")), text(&path("whole").join("tables.csv")));

    let other = analyze(&["a.csv", "other-seed.csv"], "refused");
    let message = String::from_utf8_lossy(&other.stderr);
    assert_eq!(other.status.code(), Some(1), "{message}");
    assert!(message.contains("seed is `8` in") && message.contains("other-seed.csv"), "{message}");
    let twice = analyze(&["a.csv", "whole.csv"], "refused");
    let message = String::from_utf8_lossy(&twice.stderr);
    assert!(message.contains("subject `0` is in both") && message.contains("whole.csv"), "{message}");
    assert!(!path("refused").join("results.jsonl").exists(), "nothing is written for a refused run");

    // --models: just the named models, in place of the grid; an unknown name is refused.
    let out = path("two");
    let two = coordinator(&[
        "analyze",
        "--dataset",
        path("whole.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--bootstrap",
        "0",
        "--models",
        "PTT_LCA/ff/aPWV,PTT_LCA/ff+HR/SBP,PTT_LCA/ff/aPWV",
    ]);
    assert!(String::from_utf8_lossy(&two.stdout).contains("2 models, 2 fits"), "{two:?}");
    // Without --jackknife-reps the jackknife follows B (here 5: 2 × (1 + 5 + 5) fits).
    let tied = coordinator(&[
        "analyze",
        "--dataset",
        path("whole.csv").to_str().unwrap(),
        "--out",
        path("tied").to_str().unwrap(),
        "--bootstrap",
        "5",
        "--models",
        "PTT_LCA/ff/aPWV,PTT_LCA/ff+HR/SBP",
    ]);
    assert!(String::from_utf8_lossy(&tied.stdout).contains("2 models, 22 fits"), "{tied:?}");
    let bogus = coordinator(&[
        "analyze",
        "--dataset",
        path("whole.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--models",
        "PTT_LCA/ff/aPWV,PTT_LCA/xx/SBP",
    ]);
    let message = String::from_utf8_lossy(&bogus.stderr);
    assert!(message.contains("--models: not a model of the grid: PTT_LCA/xx/SBP"), "{message}");
}

const STUDY: &str = r#"
name = "analyze"
seed = 3
train_subjects = 2
test_subjects = 1
beats = 3
train_discretization = "paper-train"
test_discretization = "paper-test"
"#;

/// The --db route reads the farm database through the export's table: here three subjects, one
/// with a (rejected) result, so every model is left without rows and says so in the report.
#[tokio::test]
async fn analyze_reads_the_farm_database_through_the_export() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("farm.sqlite");
    let store = Store::open(&db, QueueSettings::default()).await.unwrap();
    create_study(&store, &StudyFile::from_toml(STUDY).unwrap(), &Millis(0)).await.unwrap();
    let request = LeaseRequest { worker_id: "w".into(), host: "h".into(), version: "0".into(), slots: 1, jobs: 1 };
    let LeaseResponse::Leased(protocol::farm::Lease { job_id, lease_token, .. }) =
        lease(&store, &request, &Millis(1)).await.unwrap()
    else {
        panic!("no lease")
    };
    let result: JobResult = serde_json::from_value(common::simulate_result(10, [10, 10])).unwrap();
    complete(&store, job_id, &lease_token, &PreparedResult::new(&result), &Millis(2)).await.unwrap();
    drop(store);
    let out = dir.path().join("out");
    let ran = coordinator(&[
        "analyze",
        "--db",
        db.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--bootstrap",
        "0",
        "--setups",
        "PAT_LCA",
    ]);
    assert!(ran.status.success(), "{}", String::from_utf8_lossy(&ran.stderr));
    assert!(String::from_utf8_lossy(&ran.stdout).contains("92 model(s) with a problem (failed fits"), "{ran:?}");
    let report = text(&out.join("report.html"));
    assert!(report.contains("farm database") && report.contains("point fit failed"));
    // The paper's row order: HR first.
    assert_eq!(text(&out.join("tables.csv")).lines().nth(1), Some("PAT_LCA,HR,aPWV,,,"));
}

/// A learning curve's point: `--train-subjects N` fits on the first N accepted training
/// subjects and says so; more than the dataset has is refused with the count.
#[test]
fn train_subjects_cuts_the_training_split_for_a_learning_curve() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = dir.path().join("subjects.csv");
    std::fs::write(&dataset, common::synthetic_csv(60, 20)).unwrap();
    let run = |out: &str, extra: &[&str]| {
        let out = dir.path().join(out);
        let mut args = vec!["analyze", "--dataset", dataset.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(["--bootstrap", "0", "--models", "PTT_LCA/ff/aPWV"]);
        args.extend(extra);
        (coordinator(&args), out)
    };
    let (all, all_out) = run("all", &[]);
    assert!(all.status.success(), "{}", String::from_utf8_lossy(&all.stderr));
    let (cut, cut_out) = run("cut", &["--train-subjects", "20"]);
    assert!(cut.status.success(), "{}", String::from_utf8_lossy(&cut.stderr));
    assert!(text(&cut_out.join("report.html")).contains("(training cut to its first 20 accepted subjects)"));
    let model = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&text(&out.join("models/PTT_LCA/ff__aPWV.json"))).unwrap()
    };
    assert_eq!(model(&cut_out)["training_inputs"].as_array().unwrap().len(), 20);
    assert_eq!(model(&all_out)["training_inputs"].as_array().unwrap().len(), 54, "60 less the 6 rejected");
    let (refused, _) = run("refused", &["--train-subjects", "55"]);
    assert!(!refused.status.success());
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(message.contains("--train-subjects 55: the dataset has 54 accepted training subjects"), "{message}");
}
