//! Supervision of the farm's child processes, for every command that starts them (`run`, and
//! `analyze --farm` and `calibrate` with local workers): the binaries, a child owned by its
//! parent (its own process group; SIGTERM on Linux when the parent dies first), the logs it
//! appends to, a worker started against a coordinator, and SIGTERM, the farm's drain signal.

use std::fs;
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// Makes a child the run's own: a process group of its own (a terminal's Ctrl-C goes to the
/// run, which stops the children in order) and, on Linux, SIGTERM when the run dies first.
pub(crate) fn owned(command: &mut Command) -> &mut Command {
    command.process_group(0);
    #[cfg(target_os = "linux")]
    // SAFETY: prctl(2) is async-signal-safe and touches no memory of the parent.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    command
}

/// This binary and the `worker` binary beside it (or `PULSEFARM_WORKER_BIN`).
pub(crate) fn binaries() -> Result<(PathBuf, PathBuf), String> {
    let me = std::env::current_exe().map_err(|e| format!("cannot locate the coordinator binary: {e}"))?;
    let worker = match std::env::var_os("PULSEFARM_WORKER_BIN") {
        Some(path) => PathBuf::from(path),
        None => me.with_file_name("worker"),
    };
    if !worker.exists() {
        return Err(format!(
            "no worker binary at {} (build it with `cargo build --release -p worker`, or set PULSEFARM_WORKER_BIN)",
            worker.display()
        ));
    }
    Ok((me, worker))
}

/// A log opened for appending (a rerun keeps what the earlier runs wrote), under a line that
/// says when this run started.
pub(crate) fn log_file(path: &Path) -> Result<Stdio, String> {
    let mut file = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let now = humantime::format_rfc3339_seconds(std::time::SystemTime::now());
    writeln!(file, "=== started {now} ===").map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(Stdio::from(file))
}

/// Starts `worker --url URL --token-file F --spool DIR [--slots N]` with its standard output in
/// `log` and its standard error beside it (`<log>.stderr.log`).
pub(crate) fn spawn_worker(
    worker_bin: &Path,
    url: &str,
    token_file: &Path,
    slots: Option<usize>,
    spool: &Path,
    log: &Path,
) -> Result<Child, String> {
    let mut command = Command::new(worker_bin);
    command.arg("--url").arg(url).arg("--token-file").arg(token_file).arg("--spool").arg(spool);
    if let Some(slots) = slots {
        command.arg("--slots").arg(slots.max(1).to_string());
    }
    owned(&mut command)
        .stdout(log_file(log)?)
        .stderr(log_file(&log.with_extension("stderr.log"))?)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", worker_bin.display()))
}

/// The last lines of a log, for an error message.
pub(crate) fn tail(path: &Path, lines: usize) -> String {
    let text = fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// Sends SIGTERM (the drain signal of the farm's processes) to a child.
pub(crate) fn terminate(child: &Child) {
    // SAFETY: kill(2) on a child's pid that this process has not yet reaped.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
}
