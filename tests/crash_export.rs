//! Crash consistency of `coordinator export` and `coordinator manifest` (issue 33, item 2). The
//! export of a real farm database, with waveforms, killed with SIGKILL at 60 random moments:
//! after each kill every file under its final name is whole — absent, or byte for byte the uninterrupted export's — and
//! where the subjects file is, every other file is too (it is written last); the rerun into the
//! same folder gives the uninterrupted export, and the farm's database still passes its check. The
//! manifest of a copy of data/vdb-4242's chunks, killed at 50 random moments: `manifest.json` is
//! absent or the uninterrupted one's bytes, and the rerun's `--check` passes.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::{coordinator_binary, scratch_dir, worker_binary};

/// Three subjects of two beats at fast-train: a farm database with waveforms in seconds.
const STUDY: &str = "name = \"crash-export\"\nseed = 11\ntrain_subjects = 2\ntest_subjects = 1\nbeats = 2\n\
    train_discretization = \"fast-train\"\ntest_discretization = \"fast-train\"\n";

const FILES: [&str; 4] = ["study.toml", "subjects.json", "subjects.csv", "waveforms.csv"];

fn export(db: &Path, out: &Path) -> Command {
    let mut command = Command::new(coordinator_binary());
    command.args(["export", "--format", "csv", "--db"]).arg(db).arg("--out").arg(out);
    command.stdout(Stdio::null()).stderr(Stdio::null());
    command
}

/// How long a command takes: the median of five successful runs, so that one slow run (a cold
/// cache, a crowded machine) does not stretch the kill times past the end of the runs that follow.
pub(crate) fn median_duration(mut command: impl FnMut() -> Command) -> Duration {
    let mut durations: Vec<Duration> = (0..5)
        .map(|_| {
            let started = Instant::now();
            assert!(command().status().unwrap().success());
            started.elapsed()
        })
        .collect();
    durations.sort();
    durations[2]
}

#[test]
fn an_export_killed_anywhere_leaves_whole_files_and_its_rerun_completes_it() {
    let dir = scratch_dir("crash-export");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let farm = dir.join("farm");
    let run = Command::new(coordinator_binary())
        .args(["run", study.to_str().unwrap(), "--no-analysis", "--local-workers", "1", "--slots-per-worker", "2"])
        .arg("--out")
        .arg(&farm)
        .env("PULSEFARM_WORKER_BIN", worker_binary())
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let db = farm.join("farm.sqlite");

    let reference = dir.join("reference");
    let duration = median_duration(|| export(&db, &reference));
    let expected: Vec<Vec<u8>> = FILES.iter().map(|f| std::fs::read(reference.join(f)).unwrap()).collect();
    assert!(expected[3].len() > 100_000, "the waveforms take a while to write: {} bytes", expected[3].len());

    let mut rng = 33;
    let (mut killed, mut with_subjects, mut without_any) = (0, 0, 0);
    for point in 0..60 {
        let out = dir.join(format!("killed-{point}"));
        // Half the kills into an empty folder, half over an earlier complete export.
        if point % 2 == 1 {
            assert!(export(&db, &out).status().unwrap().success());
        }
        let delay = duration.mul_f64(crate::uniform(&mut rng));
        let mut child = export(&db, &out).spawn().unwrap();
        std::thread::sleep(delay);
        if child.try_wait().unwrap().is_none() {
            killed += 1;
        }
        let _ = child.kill();
        child.wait().unwrap();
        let present: Vec<bool> = FILES.iter().map(|f| out.join(f).exists()).collect();
        for (file, (&there, bytes)) in FILES.iter().zip(present.iter().zip(&expected)) {
            if there {
                let found = std::fs::read(out.join(file)).unwrap();
                assert!(found == *bytes, "kill {point} after {delay:?}: {file} is not whole ({} bytes)", found.len());
            }
        }
        if present[2] {
            with_subjects += 1;
            assert!(present.iter().all(|&p| p), "kill {point}: the subjects file before the others: {present:?}");
        }
        if present.iter().all(|&p| !p) {
            without_any += 1;
        }
        // The rerun completes it, into the same folder.
        assert!(export(&db, &out).status().unwrap().success(), "kill {point}: the rerun failed");
        for (file, bytes) in FILES.iter().zip(&expected) {
            assert!(std::fs::read(out.join(file)).unwrap() == *bytes, "kill {point}: the rerun's {file} differs");
        }
        let names: Vec<String> =
            std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert!(names.iter().all(|n| !n.ends_with(".partial")), "kill {point}: a partial file stays: {names:?}");
        let _ = std::fs::remove_dir_all(&out);
    }
    println!("export {duration:?}: {killed} of 60 kills found it running, {without_any} left no file, {with_subjects} the subjects file");
    // The kills hit the export at work, not only before or after it.
    assert!(killed >= 30, "{killed} of 60 kills found the export running");
    assert!(
        without_any >= 5 && with_subjects >= 5,
        "kills before and after the first file: {without_any}, {with_subjects}"
    );
    let check = Command::new(coordinator_binary()).args(["check", "--finished", "--db"]).arg(&db).output().unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_manifest_killed_anywhere_is_whole_or_absent_and_its_rerun_checks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let dir = scratch_dir("crash-manifest");
    let database = dir.join("database");
    std::fs::create_dir_all(&database).unwrap();
    for entry in std::fs::read_dir(root.join("data/vdb-4242")).unwrap() {
        let chunk = entry.unwrap().path();
        if chunk.join("subjects.csv.gz").is_file() {
            let copy = database.join(chunk.file_name().unwrap());
            std::fs::create_dir_all(&copy).unwrap();
            for file in ["subjects.csv.gz", "study.toml", "run.json"] {
                std::fs::copy(chunk.join(file), copy.join(file)).unwrap();
            }
        }
    }
    let manifest = |extra: &[&str]| {
        let mut command = Command::new(coordinator_binary());
        command.arg("manifest").arg(&database).args(extra).stdout(Stdio::null()).stderr(Stdio::null());
        command
    };
    let duration = median_duration(|| manifest(&[]));
    let path = database.join("manifest.json");
    let expected = std::fs::read(&path).unwrap();
    let mut rng = 34;
    let (mut killed, mut absent) = (0, 0);
    for point in 0..50 {
        // Half the kills over the manifest already there, half with none.
        if point % 2 == 0 {
            std::fs::remove_file(&path).unwrap();
        }
        let delay = duration.mul_f64(crate::uniform(&mut rng));
        let mut child = manifest(&[]).spawn().unwrap();
        std::thread::sleep(delay);
        if child.try_wait().unwrap().is_none() {
            killed += 1;
        }
        let _ = child.kill();
        child.wait().unwrap();
        match std::fs::read(&path) {
            Ok(found) => assert!(found == expected, "kill {point} after {delay:?}: manifest.json is not whole"),
            Err(_) => absent += 1,
        }
        assert!(manifest(&[]).status().unwrap().success(), "kill {point}: the rerun failed");
        assert!(std::fs::read(&path).unwrap() == expected, "kill {point}: the rerun's manifest differs");
        assert!(manifest(&["--check"]).status().unwrap().success(), "kill {point}: --check fails");
        assert!(!database.join(".manifest.json.partial").exists(), "kill {point}: a partial file stays");
    }
    assert!(killed >= 20 && absent >= 5, "{killed} kills found it running, {absent} left no manifest");
    let _ = std::fs::remove_dir_all(&dir);
}
