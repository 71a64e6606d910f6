//! Records the git revision the worker was built from, for every result's provenance.

use std::process::Command;

fn main() {
    let revision = Command::new("git")
        .args(["rev-parse", "--short=7", "HEAD"])
        .output()
        .ok()
        .filter(|output| output.status.success())
        .and_then(|output| String::from_utf8(output.stdout).ok())
        .map(|text| text.trim().to_string())
        .filter(|text| !text.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=PULSEFARM_GIT_REVISION={revision}");
    // A new commit moves HEAD (or the branch it names): rebuild to record it. Only the paths that
    // exist: cargo counts a missing one as changed, which rebuilt the worker on every cargo
    // command (a checkout without packed refs has no .git/packed-refs).
    println!("cargo:rerun-if-changed=build.rs");
    for path in ["../.git/HEAD", "../.git/refs/heads", "../.git/packed-refs"] {
        if std::path::Path::new(path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
}
