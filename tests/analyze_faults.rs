//! `coordinator analyze` under faults (issue 33, items 2 and 4), on two committed chunks of
//! data/vdb-4242 and four models of PTT_LCA (56 fits, about two seconds):
//! - killed with SIGKILL at 50 random moments, a run resuming from what the killed one before
//!   left (its results log cut anywhere, its outputs written whole or not at all), and then run
//!   to the end: its tables, its comparison with the paper and its model files are byte for byte
//!   those of an uninterrupted run, and no partial file is left (every second kill hits a
//!   resumed run, then the run is completed and compared);
//! - on a full disk (a tmpfs of its own, full from the start, then with a few pages left so that
//!   it fills mid-run): refused with an error naming the file it could not write and the cause;
//!   once space is freed, the rerun completes with the uninterrupted run's outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use crate::crash_export::median_duration;
use crate::farm::harness::Tmpfs;
use crate::{coordinator_binary, scratch_dir};

const MODELS: &str = "PTT_LCA/ff/aPWV,PTT_LCA/ff+HR/DBP,PTT_LCA/ff+p/SBP,PTT_LCA/ff/SV";

/// The files compared with the uninterrupted run (report.html and the figures carry no more).
const COMPARED: [&str; 4] = ["tables.csv", "tables.md", "tables.tex", "paper_comparison.csv"];

fn analyze(out: &Path) -> Command {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let mut command = Command::new(coordinator_binary());
    command
        .arg("analyze")
        .arg("--dataset")
        .arg(root.join("data/vdb-4242/train-00/subjects.csv.gz"))
        .arg("--dataset")
        .arg(root.join("data/vdb-4242/test-00/subjects.csv.gz"))
        .arg("--out")
        .arg(out)
        .args(["--models", MODELS, "--bootstrap", "10", "--jackknife-reps", "3", "--threads", "1"]);
    command.stdout(Stdio::null()).stderr(Stdio::null());
    command
}

/// Every compared file and model file of an output folder, by its path inside it.
fn outputs(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> =
        COMPARED.iter().map(|name| (name.to_string(), std::fs::read(out.join(name)).unwrap_or_default())).collect();
    let mut models: Vec<PathBuf> = Vec::new();
    let mut stack = vec![out.join("models")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).into_iter().flatten() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                models.push(path);
            }
        }
    }
    models.sort();
    for path in models {
        let name = path.strip_prefix(out).unwrap().to_string_lossy().into_owned();
        files.push((name, std::fs::read(&path).unwrap()));
    }
    files
}

fn partial_files(out: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![out.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).into_iter().flatten() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.to_string_lossy().ends_with(".partial") {
                found.push(path.display().to_string());
            }
        }
    }
    found
}

#[test]
fn an_analysis_killed_again_and_again_resumes_to_the_uninterrupted_outputs() {
    let dir = scratch_dir("analyze-kills");
    let reference = dir.join("reference");
    let duration = median_duration(|| {
        let _ = std::fs::remove_dir_all(&reference);
        analyze(&reference)
    });
    let expected = outputs(&reference);
    assert!(expected.len() == COMPARED.len() + 4, "the four model files: {}", expected.len());
    assert!(expected.iter().all(|(_, bytes)| !bytes.is_empty()));

    let out = dir.join("killed");
    let mut state = 0xa4a1_u64;
    let mut killed = 0;
    for point in 0..50 {
        let uniform = crate::uniform(&mut state);
        let mut child = analyze(&out).spawn().unwrap();
        std::thread::sleep(duration.mul_f64(uniform));
        if child.try_wait().unwrap().is_none() {
            killed += 1;
        }
        let _ = child.kill();
        child.wait().unwrap();
        // What a kill leaves under a final name is whole: absent, or the uninterrupted run's.
        for (name, bytes) in outputs(&out) {
            let whole = expected.iter().find(|(n, _)| *n == name).map(|(_, b)| b);
            assert!(bytes.is_empty() || whole == Some(&bytes), "kill {point}: {name} is not whole");
        }
        if point % 2 == 1 {
            // Every second kill lands on a resumed run; then the run is completed and compared,
            // and the next kill starts from an empty folder again (a resumed run has less left
            // to do, and kills timed by the whole run's duration would mostly miss it).
            assert!(analyze(&out).status().unwrap().success(), "kill {point}: the rerun failed");
            assert!(outputs(&out) == expected, "kill {point}: the rerun's outputs differ");
            assert_eq!(partial_files(&out), Vec::<String>::new(), "kill {point}");
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!("analyze {duration:?}: {killed} of 50 kills found it running");
    assert!(killed >= 25, "{killed} of 50 kills found the analysis running");
    let _ = std::fs::remove_dir_all(&dir);
}

fn run(command: &mut Command) -> Output {
    command.stderr(Stdio::piped()).output().unwrap()
}

#[test]
fn an_analysis_on_a_full_disk_names_the_file_and_its_rerun_completes() {
    let dir = scratch_dir("analyze-full");
    let reference = dir.join("reference");
    assert!(analyze(&reference).status().unwrap().success());
    let expected = outputs(&reference);
    let disk = match Tmpfs::mount(&dir.join("full"), "8m") {
        Ok(disk) => disk,
        Err(why) => {
            println!("analyze: no tmpfs here ({why}); the full disk cannot be tested on this machine");
            return;
        }
    };
    let out = disk.path.join("out");
    // Full from the start: refused at the first write, naming it.
    disk.fill();
    let refused = run(&mut analyze(&out));
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{message}");
    assert!(message.contains("No space left on device") && message.contains(&out.display().to_string()), "{message}");
    // A few pages left: the log and the first files go in, then the disk fills mid-run.
    disk.free();
    disk.fill_leaving(96 * 1024);
    let refused = run(&mut analyze(&out));
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{message}");
    assert!(message.contains("No space left on device") && message.contains(&out.display().to_string()), "{message}");
    // Space is back: the rerun resumes and completes.
    disk.free();
    let completed = run(&mut analyze(&out));
    assert!(completed.status.success(), "{}", String::from_utf8_lossy(&completed.stderr));
    assert!(outputs(&out) == expected, "the outputs after the full disk differ from the uninterrupted run's");
    assert_eq!(partial_files(&out), Vec::<String>::new());
    drop(disk);
    let _ = std::fs::remove_dir_all(&dir);
}
