//! The published database's tools (tools/database/): a chunk's farm under faults
//! (`fault-farm.py`) and the replay of its subjects alone on clean farms (`replay-subjects.py`),
//! with the real binaries.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::{coordinator_binary, scratch_dir, worker_binary};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the repository").to_path_buf()
}

fn python(script: &str, args: &[&str]) -> Output {
    Command::new("python3")
        .arg(root().join("tools/database").join(script))
        .args(args)
        .current_dir(root())
        .output()
        .expect("python3 runs (the database tools need it)")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Eight training subjects of three beats at fast-train: a second or two each.
const STUDY: &str = "name = \"fault-farm-test\"\nseed = 31\nfirst_index = 40\ntrain_subjects = 8\n\
    test_subjects = 0\nbeats = 3\ntrain_discretization = \"fast-train\"\ntest_discretization = \"fast-test\"\n";

#[test]
fn a_farm_killed_again_and_again_loses_nothing_and_its_subjects_replay_to_the_same_rows() {
    let dir = scratch_dir("fault-farm");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    worker_binary();
    let bin = coordinator_binary().parent().unwrap().to_path_buf();
    let (bin, farm) = (bin.to_str().unwrap(), dir.join("farm"));
    // Short leases, heartbeats and backoff, so that a killed worker's jobs come back in seconds.
    let output = python(
        "fault-farm.py",
        &[
            study.to_str().unwrap(),
            farm.to_str().unwrap(),
            "--bin",
            bin,
            "--slots",
            "2",
            "--worker-kill-every-s",
            "6",
            "--max-worker-kills",
            "2",
            "--coordinator-kill-at",
            "0.3",
            "--coordinator-down-s",
            "1",
            "--serve-args",
            "--lease-ttl-s 3 --heartbeat-interval-s 1 --reaper-interval-s 1 --retry-backoff-s 1 --max-attempts 20",
        ],
    );
    assert!(output.status.success(), "{}", text(&output));
    let record = json(&farm.join("faults.json"));
    let events = record["events"].as_array().unwrap();
    let kills = |kind: &str| events.iter().filter(|e| e["event"] == kind).collect::<Vec<_>>();
    assert_eq!(kills("coordinator SIGKILL").len(), 1, "{record:#}");
    assert_eq!(kills("coordinator restarted").len(), 1, "{record:#}");
    let worker_kills = kills("worker SIGKILL");
    assert_eq!(worker_kills.len(), 2, "{record:#}");
    // What a kill interrupted: leased jobs, with their subjects (the study's indices 40..47).
    let interrupted: Vec<i64> = events
        .iter()
        .flat_map(|e| e["leased"]["subjects"].as_array().cloned().unwrap_or_default())
        .map(|s| s.as_i64().unwrap())
        .collect();
    assert!(!interrupted.is_empty() && interrupted.iter().all(|s| (40..48).contains(s)), "{record:#}");
    assert_eq!(record["final_counts"]["succeeded"], 8, "{record:#}");
    assert_eq!(record["check"]["exit_code"], 0, "{record:#}");
    assert!(record["check"]["output"].as_str().unwrap().contains("every invariant holds"), "{record:#}");
    // Every interrupted job that a worker kill hit was attempted again and succeeded.
    for (job, view) in record["interrupted_jobs"].as_object().unwrap() {
        assert_eq!(view["state"], "succeeded", "job {job}: {view}");
    }

    // The chunk as run-chunks.sh publishes it: the export, and a run.json with the record.
    let chunk = dir.join("chunk");
    let export = Command::new(coordinator_binary())
        .args(["export", "--db"])
        .arg(farm.join("farm.sqlite"))
        .arg("--out")
        .arg(&chunk)
        .args(["--gzip", "--no-waveforms"])
        .output()
        .unwrap();
    assert!(export.status.success(), "{}", text(&export));
    std::fs::write(chunk.join("run.json"), serde_json::json!({ "faults": record }).to_string()).unwrap();
    let replay_dir = dir.join("replay");
    let output = python(
        "replay-subjects.py",
        &[chunk.to_str().unwrap(), "--out", replay_dir.to_str().unwrap(), "--subjects", "3", "--bin", bin],
    );
    let report = text(&output);
    assert!(output.status.success(), "{report}");
    assert!(report.contains("3 of 3 rows identical"), "{report}");
    let replay = json(&replay_dir.join("replay.json"));
    let subjects = replay["subjects"].as_array().unwrap();
    assert_eq!(subjects.len(), 3);
    assert_eq!(subjects[0]["subject"].as_i64(), Some(interrupted[0]), "the interrupted come first: {replay:#}");
    assert_eq!(subjects[0]["interrupted"], true);
    assert!(subjects.iter().all(|s| s["identical"] == true), "{replay:#}");
    assert!(replay["columns_compared"].as_u64().unwrap() >= 90, "every column but the cost: {replay:#}");

    // A chunk whose row was altered is caught, and the column named.
    let tampered = dir.join("tampered");
    std::fs::create_dir_all(&tampered).unwrap();
    for file in ["study.toml", "run.json"] {
        std::fs::copy(chunk.join(file), tampered.join(file)).unwrap();
    }
    let first = interrupted[0].to_string();
    let rewrite = Command::new("python3")
        .args([
            "-c",
            "import csv,gzip,sys\nrows=list(csv.DictReader(gzip.open(sys.argv[1],'rt',newline='')))\n\
for r in rows:\n    if r['subject']==sys.argv[3]: r['sv_ml']=str(float(r['sv_ml'])+1e-9)\n\
w=csv.DictWriter(gzip.open(sys.argv[2],'wt',newline=''),fieldnames=rows[0].keys()); w.writeheader(); w.writerows(rows)",
        ])
        .arg(chunk.join("subjects.csv.gz"))
        .arg(tampered.join("subjects.csv.gz"))
        .arg(&first)
        .output()
        .unwrap();
    assert!(rewrite.status.success(), "{}", text(&rewrite));
    let output = python(
        "replay-subjects.py",
        &[
            tampered.to_str().unwrap(),
            "--out",
            dir.join("replay-tampered").to_str().unwrap(),
            "--subjects",
            "1",
            "--bin",
            bin,
        ],
    );
    let report = text(&output);
    assert_eq!(output.status.code(), Some(1), "{report}");
    assert!(report.contains("0 of 1 rows identical") && report.contains("differs in sv_ml"), "{report}");

    // Not a chunk: refused by name, nothing run.
    let output = python("replay-subjects.py", &[dir.to_str().unwrap(), "--out", dir.join("x").to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "{}", text(&output));
    assert!(text(&output).contains("is not a published chunk: no subjects.csv.gz"), "{}", text(&output));
    let _ = std::fs::remove_dir_all(&dir);
}
