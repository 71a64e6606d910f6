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

/// ARCHITECTURE.md's crate graph: each package and the workspace packages it depends on, from
/// the table under "### The crate graph".
fn stated_crate_graph() -> std::collections::BTreeMap<String, Vec<String>> {
    let text = std::fs::read_to_string(workspace_root().join("ARCHITECTURE.md")).unwrap();
    let section = text.split("### The crate graph").nth(1).expect("ARCHITECTURE.md has a crate graph section");
    let section = section.split("\n#").next().unwrap();
    let names = |cell: &str| -> Vec<String> {
        cell.split(',').map(|n| n.trim().trim_matches('`').to_string()).filter(|n| !n.is_empty() && n != "—").collect()
    };
    section
        .lines()
        .filter(|line| line.starts_with("| `"))
        .map(|line| {
            let cells: Vec<&str> = line.trim_matches('|').split('|').collect();
            assert_eq!(cells.len(), 2, "a crate graph row is | package | depends on |: {line}");
            let mut deps = names(cells[1]);
            deps.sort();
            (names(cells[0]).pop().expect("a package name"), deps)
        })
        .collect()
}

#[test]
fn the_crate_graph_of_architecture_md_is_cargos() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(workspace_root())
        .output()
        .expect("cargo metadata runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let metadata: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let packages = metadata["packages"].as_array().unwrap();
    let members: std::collections::BTreeSet<&str> = packages.iter().map(|p| p["name"].as_str().unwrap()).collect();
    let actual: std::collections::BTreeMap<String, Vec<String>> = packages
        .iter()
        .map(|p| {
            let mut deps: Vec<String> = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["kind"].is_null() && members.contains(d["name"].as_str().unwrap()))
                .map(|d| d["name"].as_str().unwrap().to_string())
                .collect();
            deps.sort();
            deps.dedup();
            (p["name"].as_str().unwrap().to_string(), deps)
        })
        .collect();
    let stated = stated_crate_graph();
    let mut differences = Vec::new();
    for name in actual.keys().chain(stated.keys()).collect::<std::collections::BTreeSet<_>>() {
        match (stated.get(name), actual.get(name)) {
            (Some(s), Some(a)) if s == a => {}
            (s, a) => differences.push(format!("{name}: ARCHITECTURE.md says {s:?}, Cargo.toml has {a:?}")),
        }
    }
    assert!(differences.is_empty(), "update ARCHITECTURE.md's crate graph:\n{}", differences.join("\n"));
}

/// The files a test may run or read paths from: every Rust source, and the scripts under tools/
/// but the converters (tools/convert, tools/anatomy), which turn ../shared into the project's
/// files and which no test runs.
fn files_that_tests_run() -> Vec<PathBuf> {
    let mut files = Vec::new();
    rust_files(&workspace_root(), &mut files);
    let tools = workspace_root().join("tools");
    for dir in std::fs::read_dir(&tools).unwrap() {
        let dir = dir.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        if !dir.is_dir() || name == "convert" || name == "anatomy" {
            continue;
        }
        for file in std::fs::read_dir(&dir).unwrap() {
            let file = file.unwrap().path();
            if file.extension().is_some_and(|e| e == "py" || e == "sh") {
                files.push(file);
            }
        }
    }
    files
}

#[test]
fn no_test_reads_the_workplaces_shared_folder() {
    let own: std::collections::BTreeSet<String> = std::fs::read_dir(workspace_root().join("shared"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    let mut offences = Vec::new();
    // Spelt in pieces, so that this test does not find itself.
    let (up, up_windows) = (["..", "shared"].join("/"), ["..", "shared"].join("\\"));
    let files = files_that_tests_run();
    assert!(files.iter().any(|f| f.extension().is_some_and(|e| e == "py")), "the scan reads the scripts too");
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let comment = if path.extension().is_some_and(|e| e == "rs") { "//" } else { "#" };
        let shown = path.strip_prefix(workspace_root()).unwrap().display().to_string();
        for (number, line) in text.lines().enumerate() {
            if line.trim_start().starts_with(comment) {
                continue;
            }
            if line.contains(&up) || line.contains(&up_windows) {
                offences.push(format!("{shown}:{}: a path out of the repository: {}", number + 1, line.trim()));
            }
            for (at, _) in line.match_indices("shared/") {
                // `shared/<dir>` must name a folder of the repository's shared/ (not ../shared's
                // paper, notes or data), unless it is the tail of a longer name.
                if line[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == '-') {
                    continue;
                }
                let dir: String =
                    line[at + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '-' || *c == '_').collect();
                if !dir.is_empty() && !own.contains(&dir) {
                    offences.push(format!("{shown}:{}: shared/{dir} is not a folder of the repository", number + 1));
                }
            }
        }
    }
    assert!(offences.is_empty(), "{}", offences.join("\n"));
}
