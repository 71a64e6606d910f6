//! Executable architecture invariants (ARCHITECTURE.md): the layout's promises, checked.

use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn rust_files(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                rust_files(&path, found);
            }
        } else if name.ends_with(".rs") {
            found.push(path);
        }
    }
}

fn sources_of(krate: &str) -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    rust_files(&workspace_root().join(krate).join("src"), &mut files);
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

#[test]
fn every_rust_file_opens_with_a_module_comment() {
    let mut files = Vec::new();
    rust_files(&workspace_root(), &mut files);
    assert!(files.len() > 20);
    let missing: Vec<_> = files
        .iter()
        .filter(|p| !std::fs::read_to_string(p).unwrap().starts_with("//!"))
        .map(|p| p.strip_prefix(workspace_root()).unwrap().display().to_string())
        .collect();
    assert!(missing.is_empty(), "files without a leading //! comment: {missing:?}");
}

#[test]
fn the_numerical_core_depends_on_nothing() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args(["tree", "--offline", "-p", "circulation", "-e", "normal", "--prefix", "none"])
        .current_dir(workspace_root())
        .output()
        .expect("cargo tree runs");
    let tree = String::from_utf8_lossy(&output.stdout);
    let crates: Vec<&str> = tree.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(crates.len(), 1, "circulation must have no dependencies: {crates:?}");
}

#[test]
fn library_crates_do_no_io_and_read_no_clock_environment_or_randomness() {
    let forbidden = [
        "std::fs",
        "std::net",
        "std::time",
        "std::env",
        "std::process",
        "println!",
        "eprintln!",
        "Instant",
        "SystemTime",
        "thread_rng",
    ];
    for krate in [
        "shared/circulation",
        "shared/network-file",
        "shared/verification",
        "shared/anatomy",
        "shared/simulate",
        "shared/pulse",
        "shared/protocol",
        "shared/population",
        "shared/learn",
        "shared/analysis",
        "shared/random-streams",
        "shared/normal-distribution",
        "shared/ppg-sensors",
    ] {
        for (path, text) in sources_of(krate) {
            for word in forbidden {
                assert!(!text.contains(word), "{} uses {word}", path.display());
            }
        }
    }
}

#[test]
fn the_numerical_core_never_derives_serde() {
    for (path, text) in sources_of("shared/circulation") {
        assert!(!text.contains("serde"), "{} mentions serde", path.display());
    }
}

/// `cargo tree` of one package's normal dependencies, one crate name per line.
fn dependency_names(package: &str) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args(["tree", "--offline", "-p", package, "-e", "normal", "--prefix", "none"])
        .current_dir(workspace_root())
        .output()
        .expect("cargo tree runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

#[test]
fn the_numerical_and_statistical_crates_have_no_async_runtime_database_or_network() {
    for package in ["circulation", "anatomy", "population", "simulate", "pulse", "learn", "analysis"] {
        let names = dependency_names(package);
        for forbidden in ["tokio", "sqlx", "axum", "reqwest", "hyper"] {
            assert!(!names.iter().any(|n| n == forbidden), "{package} depends on {forbidden}");
        }
    }
}

#[test]
fn the_coordinator_never_runs_physics() {
    // It samples parameters and stores results; simulations happen only in workers.
    for (path, text) in sources_of("coordinator") {
        for word in ["run_subject", "adult_circulation", "Simulation::", "circulation::"] {
            assert!(!text.contains(word), "{} mentions {word}", path.display());
        }
    }
}
