//! The worker binary at its command line: a configuration it cannot use is refused with exit 78
//! (EX_CONFIG, which supervisors treat as "do not restart") and a message naming what is wrong,
//! before it contacts any coordinator; `worker subject` prints a subject file that reads back.
//!
//! These tests also make `cargo test --workspace` build the worker binary itself, with the
//! workspace's features: the system tests use that binary instead of building another one with
//! the worker's own feature set (which compiled serde and everything above it a second time).

use std::path::PathBuf;
use std::process::{Command, Output};

fn worker(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_worker")).args(args).output().expect("the worker starts")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsefarm-worker-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Port 9 (discard) on loopback: nothing answers, and a worker that got past its configuration
/// would wait on it, not exit 78.
const NOWHERE: &str = "http://127.0.0.1:9";

#[test]
fn a_missing_token_file_is_refused_with_exit_78_naming_it() {
    let dir = scratch("token");
    let missing = dir.join("no-such.token");
    let spool = dir.join("spool");
    let output =
        worker(&["--url", NOWHERE, "--token-file", missing.to_str().unwrap(), "--spool", spool.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains("--token-file") && stderr.contains(missing.to_str().unwrap()), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_spool_that_is_a_file_is_refused_with_exit_78_naming_it() {
    let dir = scratch("spool");
    let token = dir.join("farm.token");
    std::fs::write(&token, "0123456789abcdef\n").unwrap();
    let spool = dir.join("spool");
    std::fs::write(&spool, "not a directory").unwrap();
    let output =
        worker(&["--url", NOWHERE, "--token-file", token.to_str().unwrap(), "--spool", spool.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains(&format!("spool: cannot use {}: it is not a directory", spool.display())), "{stderr}");
    assert!(stderr.contains("ERROR"), "a fatal error at ERROR level: {stderr}");
    assert_eq!(std::fs::read_to_string(&spool).unwrap(), "not a directory", "the file is left as it was");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_baseline_subject_file_reads_back_with_its_beats() {
    let output = worker(&["subject", "baseline"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let subject: serde_json::Value = serde_json::from_slice(&output.stdout).expect("a subject file is JSON");
    let beats = subject["beats"].as_array().expect("the subject has its beats");
    assert!(beats.len() >= 11, "11 beats at least: {}", beats.len());
    assert!(beats.iter().all(|b| b["duration_s"].as_f64().is_some_and(|d| d > 0.2 && d < 2.0)), "{beats:?}");
}
