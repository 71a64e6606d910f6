//! `coordinator run` as an operator stops it: SIGINT (Ctrl-C) or SIGTERM (`timeout`, Slurm,
//! systemd) sent to the run's pid alone drains the workers, stops `serve`, leaves no process
//! behind, says how to resume, and the rerun resumes where it stopped.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::{coordinator_binary, scratch_dir, worker_binary};

/// Six subjects of the full model at two beats and the fast presets: a few seconds each.
const STUDY: &str = "name = \"interrupted\"\nseed = 7\ntrain_subjects = 4\ntest_subjects = 2\nbeats = 2\n\
                     train_discretization = \"fast-train\"\ntest_discretization = \"fast-train\"\n";

fn start_run(study: &Path, out: &Path) -> Child {
    Command::new(coordinator_binary())
        .args([
            "run",
            study.to_str().unwrap(),
            "--local-workers",
            "1",
            "--slots-per-worker",
            "1",
            "--no-analysis",
            "--out",
        ])
        .arg(out)
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The pids of the processes (other than the test) whose command line names `needle`.
fn processes_naming(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|name| name.parse::<u32>().ok()) else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        let zombie = std::fs::read_to_string(entry.path().join("stat")).is_ok_and(|stat| stat.contains(") Z "));
        if cmdline.contains(needle) && pid != std::process::id() && !zombie {
            pids.push(pid);
        }
    }
    pids
}

/// How many subjects have a stored result, read through `coordinator export`.
fn stored_results(out: &Path) -> usize {
    let export = out.join("export");
    let _ = std::fs::remove_dir_all(&export);
    let output = Command::new(coordinator_binary())
        .args([
            "export",
            "--db",
            out.join("farm.sqlite").to_str().unwrap(),
            "--format",
            "csv",
            "--no-waveforms",
            "--out",
        ])
        .arg(&export)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    // Every subject has a row; those with a result have their cost.
    let subjects = std::fs::read_to_string(export.join("subjects.csv")).unwrap();
    let mut lines = subjects.lines();
    let wall = lines.next().unwrap().split(',').position(|name| name == "wall_time_s").unwrap();
    lines.filter(|line| !line.split(',').nth(wall).unwrap().is_empty()).count()
}

/// Sends `signal` to the run's pid once its worker has stored a result, and returns the run's
/// exit code and standard error.
fn interrupt_after_a_result(study: &Path, out: &Path, name: &str) -> (Option<i32>, String) {
    let log = out.join("logs").join("worker-0.stderr.log");
    let before = std::fs::read_to_string(&log).map_or(0, |text| text.len());
    let mut run = start_run(study, out);
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        // This run's part of the log (a rerun appends).
        if text.get(before..).is_some_and(|this_run| this_run.contains("complete: recorded")) {
            break;
        }
        assert!(run.try_wait().unwrap().is_none(), "the run ended before it was interrupted");
        assert!(Instant::now() < deadline, "no result was recorded within 300 s:\n{text}");
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = Command::new("kill").args([&format!("-{name}"), &run.id().to_string()]).status().unwrap();
    assert!(status.success());
    wait_with_deadline(run, Duration::from_secs(120))
}

fn wait_with_deadline(mut child: Child, limit: Duration) -> (Option<i32>, String) {
    let deadline = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the run did not stop within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let output = child.wait_with_output().unwrap();
    (output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn an_interrupted_run_stops_its_farm_and_the_rerun_resumes() {
    let dir = scratch_dir("interrupted-run");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let out = dir.join("out");
    let needle = out.to_str().unwrap().to_string();

    for (name, code) in [("TERM", 143), ("INT", 130)] {
        let (exit, stderr) = interrupt_after_a_result(&study, &out, name);
        assert_eq!(exit, Some(code), "SIG{name}: {stderr}");
        assert!(stderr.contains(&format!("interrupted by SIG{name}")), "{stderr}");
        assert!(stderr.contains("To resume, run the same command again"), "{stderr}");
        assert_eq!(processes_naming(&needle), Vec::<u32>::new(), "after SIG{name}, no serve or worker is left");
        let lease_released = std::fs::read_to_string(out.join("logs").join("worker-0.stderr.log")).unwrap();
        assert!(lease_released.contains("draining"), "the worker drained:\n{lease_released}");
    }
    let kept = stored_results(&out);
    assert!(kept >= 2, "both interrupted runs kept their results ({kept})");

    // The rerun resumes (no "another coordinator holds the lock": nothing was orphaned) and ends.
    let run = start_run(&study, &out);
    let (exit, stderr) = wait_with_deadline(run, Duration::from_secs(600));
    assert_eq!(exit, Some(0), "{stderr}");
    let first_progress = stderr.lines().find(|line| line.contains(" jobs (")).unwrap();
    let done: usize = first_progress.split(']').nth(1).unwrap().trim().split('/').next().unwrap().parse().unwrap();
    assert!(done >= kept, "the rerun starts from the stored results: {first_progress} ({kept} stored)");
    assert_eq!(stored_results(&out), 6);
    // The logs of all three runs are kept, one after another.
    let log = std::fs::read_to_string(out.join("logs").join("coordinator.stderr.log")).unwrap();
    assert_eq!(log.matches("=== started").count(), 3, "{log}");
    assert_eq!(processes_naming(&needle), Vec::<u32>::new());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A study whose `[population]` overrides are wrong is refused by `coordinator run` before it
/// starts anything: the error names the file and each bad field, and no output folder or
/// database is created. A good `k2` override is taken (it once was refused by a second list).
#[test]
fn a_bad_population_override_is_refused_before_any_process_starts() {
    let dir = scratch_dir("bad-override");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("bad.toml");
    std::fs::write(
        &study,
        format!(
            "{STUDY}[population]\nk2 = {{ mean = 1.0, percent = -5.0 }}\nlenght_common = {{ mean = 1.0, percent = 5.0 }}\n\
             aortic_stiffening = {{ mean = 1.0, percent = 5.0 }}\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let output = Command::new(coordinator_binary())
        .args(["run", study.to_str().unwrap(), "--no-analysis", "--out", out.to_str().unwrap()])
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    for needle in [
        study.to_str().unwrap(),
        "population.lenght_common: not a field of population::PopulationSpec",
        "population.aortic_stiffening: expected { low = …, high = … } (a uniform)",
        "k2: the relative SD must be non-negative and finite, got -5 %",
    ] {
        assert!(stderr.contains(needle), "{needle:?} not in:\n{stderr}");
    }
    assert!(!stderr.contains("local worker"), "nothing started: {stderr}");
    assert!(!out.exists(), "no output folder for a refused study");

    // The same study with a good k2 override runs, and every subject has the k2 it says: a
    // spread of 0 % leaves the factor at its mean.
    let good = dir.join("good.toml");
    std::fs::write(&good, format!("{STUDY}[population]\nk2 = {{ mean = 1.0, percent = 0.0 }}\n")).unwrap();
    let output = Command::new(coordinator_binary())
        .args(["run", good.to_str().unwrap(), "--no-analysis", "--local-workers", "1", "--out", out.to_str().unwrap()])
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .args(["--slots-per-worker", "2"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let export = dir.join("export");
    let output = Command::new(coordinator_binary())
        .args(["export", "--no-waveforms", "--db"])
        .arg(out.join("farm.sqlite"))
        .arg("--out")
        .arg(&export)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let table = std::fs::read_to_string(export.join("subjects.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k2 = header.iter().position(|c| *c == "k2").expect("a k2 column");
    let values: Vec<f64> = lines.map(|l| l.split(',').nth(k2).unwrap().parse().unwrap()).collect();
    assert_eq!(values, vec![1.0; 6], "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}
