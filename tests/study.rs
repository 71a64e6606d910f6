//! The slow end-to-end checks that CI runs (`RUN_SLOW_TESTS=1`, installed tools: see `.ci/run`):
//! a real study through the whole farm — `coordinator run` with one worker process over HTTP,
//! the smoke study's reduced model, through the final stage — the dashboard in a headless
//! browser (`tests/browser/run.sh`), and the deployment files (`deploy/check.sh`).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{coordinator_binary, scratch_dir, worker_binary};

fn slow_tests_enabled() -> bool {
    std::env::var_os("RUN_SLOW_TESTS").is_some()
}

fn repository_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the repository").to_path_buf()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs a script with the binaries named in its environment; panics with its output on failure
/// or if its summary line is not `summary`.
fn run_script(script: &str, summary: &str) {
    let root = repository_root();
    let output = Command::new("bash")
        .arg(root.join(script))
        .env("COORDINATOR_BIN", coordinator_binary())
        .env("WORKER_BIN", worker_binary())
        .current_dir(&root)
        .output()
        .unwrap_or_else(|e| panic!("{script} does not start: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{script} failed ({}):\n{text}", output.status);
    assert!(text.contains(summary), "{script} did not print {summary:?}:\n{text}");
}

#[test]
fn a_smoke_study_runs_end_to_end_through_the_farm_and_the_final_stage() {
    if !slow_tests_enabled() {
        return;
    }
    let out = scratch_dir("smoke-study");
    worker_binary();
    let output = Command::new(coordinator_binary())
        .args(["run", "coordinator/studies/smoke.toml", "--local-workers", "1", "--slots-per-worker", "2"])
        .args(["--bootstrap", "20", "--setups", "PTT_LCA,PAT_LCA", "--out"])
        .arg(&out)
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .current_dir(repository_root())
        .output()
        .expect("coordinator run starts");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "coordinator run failed:\n{stderr}\n{}", String::from_utf8_lossy(&output.stdout));
    assert!(stderr.contains("simulations done: 18 succeeded, 0 failed"), "{stderr}");
    assert!(
        stderr.contains("every invariant holds")
            || String::from_utf8_lossy(&output.stdout).contains("every invariant holds")
    );

    // The final stage read the farm's database and wrote every output.
    let analysis = out.join("analysis");
    let tables = read(&analysis.join("tables.csv"));
    let mut lines = tables.lines();
    assert_eq!(lines.next(), Some("setup,inputs,target,r,ci_lo,ci_hi"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // 2 setups × 23 input combinations × 4 targets.
    assert_eq!(rows.len(), 2 * 23 * 4, "{tables}");
    let with_r = rows.iter().filter(|row| row[3].parse::<f64>().is_ok_and(|r| (-1.0..=1.0).contains(&r))).count();
    assert!(with_r > rows.len() / 2, "most models should have an r on the smoke study:\n{tables}");
    for file in ["tables.md", "tables.tex", "report.html", "results.jsonl"] {
        assert!(analysis.join(file).metadata().is_ok_and(|m| m.len() > 0), "analysis/{file} missing or empty");
    }
    let report = read(&analysis.join("report.html"));
    // Self-contained: figures inline, nothing fetched (the SVG namespace URI is not a fetch).
    assert!(report.contains("<svg"), "report.html has no inline figure");
    for fetch in ["src=\"http", "href=\"http", "<link", "url(http", "@import"] {
        assert!(!report.contains(fetch), "report.html fetches something ({fetch})");
    }
    assert!(std::fs::read_dir(analysis.join("models")).is_ok_and(|d| d.count() > 0), "no saved models");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_dashboard_passes_its_headless_browser_tests() {
    if !slow_tests_enabled() {
        return;
    }
    run_script("tests/browser/run.sh", "# fail 0");
}

#[test]
fn the_deployment_files_pass_their_checks() {
    if !slow_tests_enabled() {
        return;
    }
    run_script("deploy/check.sh", " passed, 0 failed");
}
