//! The worker's spool under faults (issue 33, items 2 and 4). Every finished result is written
//! to the spool (temporary file, fsync, rename) before it is uploaded, and removed once it is
//! acknowledged. A worker killed with SIGKILL at random moments — mid-write, between the write
//! and the acknowledgement, anywhere — loses no result and records none twice; a spool on a
//! full disk is an error naming the file, and the result is uploaded all the same.

use std::path::Path;
use std::time::Duration;

use super::harness::{count, farm_dir, Coordinator, Tmpfs, Worker, FAST_QUEUE};

fn names(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    entries.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
}

#[test]
fn a_worker_killed_anywhere_around_its_spool_loses_no_result_and_records_none_twice() {
    let dir = farm_dir("spool-kills");
    let jobs = 400;
    // 400 kB results: the spool's write and fsync, and the upload, take a while.
    let coordinator = Coordinator::serve(
        &dir,
        &[&["--test-jobs", &jobs.to_string(), "--test-payload-bytes", "400000", "--max-attempts", "100"], FAST_QUEUE]
            .concat(),
    );
    let mut state = 0x5eed_u64;
    let (mut kills, mut mid_write, mut unacknowledged) = (0, 0, 0);
    let mut temporaries_seen = 0;
    while kills < 60 {
        let mut worker = Worker::start(&coordinator, "killed", &["--slots", "1"]);
        let uniform = crate::uniform(&mut state);
        std::thread::sleep(Duration::from_secs_f64(0.02 + 0.2 * uniform));
        if worker.try_exit().is_some() {
            break; // the study is done
        }
        worker.kill();
        kills += 1;
        let left = names(&worker.spool);
        let temporaries = left.iter().filter(|n| n.starts_with(".tmp-")).count();
        if temporaries > temporaries_seen {
            mid_write += 1;
        }
        temporaries_seen = temporaries;
        if left.iter().any(|n| n.ends_with(".json") && !n.starts_with('.')) {
            unacknowledged += 1;
        }
    }
    let mut worker = Worker::start(&coordinator, "killed", &["--slots", "1"]);
    worker.assert_exits_with(0, Duration::from_secs(120));
    println!("spool: {kills} kills, {mid_write} mid-write, {unacknowledged} with a result not yet acknowledged");
    assert!(kills >= 50, "only {kills} kills before the study ended");
    assert!(mid_write >= 1 && unacknowledged >= 1, "the kills missed the spool: {mid_write}, {unacknowledged}");
    let status = coordinator.status();
    assert_eq!((count(&status, "succeeded"), count(&status, "failed")), (jobs, 0), "{status}");
    coordinator.assert_finished_and_consistent();
    assert_eq!(worker.spooled(), Vec::<String>::new(), "every result acknowledged and removed");
    let left = names(&worker.spool);
    assert!(!left.iter().any(|n| n.contains("corrupt")), "a spool file did not read back: {left:?}");
}

#[test]
fn a_spool_on_a_full_disk_is_named_and_every_result_still_arrives() {
    let dir = farm_dir("spool-full");
    let spool = dir.join("spool-full");
    let disk = match Tmpfs::mount(&spool, "1m") {
        Ok(disk) => disk,
        Err(why) => {
            println!("spool: no tmpfs here ({why}); the full spool disk cannot be tested on this machine");
            return;
        }
    };
    let filled = disk.fill();
    assert!(filled > 0);
    let jobs = 20;
    let coordinator = Coordinator::serve(
        &dir,
        &[&["--test-jobs", &jobs.to_string(), "--test-payload-bytes", "20000"], FAST_QUEUE].concat(),
    );
    let mut worker = Worker::start(&coordinator, "full", &["--slots", "2"]);
    worker.assert_exits_with(0, Duration::from_secs(60));
    let log = worker.log();
    let refusals = log.lines().filter(|l| l.contains("No space left on device")).count();
    assert!(refusals >= jobs as usize, "each result's spool write is refused: {refusals}\n{log}");
    assert!(log.contains(&spool.display().to_string()) && log.contains("uploading without a spool copy"), "{log}");
    let status = coordinator.status();
    assert_eq!(count(&status, "succeeded"), jobs, "{status}");
    coordinator.assert_finished_and_consistent();
    assert_eq!(names(&spool), ["filler"], "no partial file is left on the full disk");
    disk.free();
    // Unmounted before the coordinator's drop removes the directory around it.
    drop(worker);
    drop(disk);
    drop(coordinator);
}
