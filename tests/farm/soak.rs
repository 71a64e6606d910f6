//! The soak (issue 33, item 3). `coordinator serve` with thousands of noop jobs that each take a
//! while (`--test-job-ms`, heartbeating like a simulation), at least 16 workers kept running by a
//! supervisor (as systemd's `Restart=` or a Slurm requeue would), and faults at random moments:
//! - a worker killed with SIGKILL every few seconds;
//! - the coordinator killed with SIGKILL and restarted on the same database;
//! - a worker paused with SIGSTOP past its lease, then resumed;
//! - the database's disk filled (a tmpfs of its own) and freed a few seconds later.
//!
//! At the end the invariant checker (`coordinator check --finished`) reads the whole history:
//! every job succeeded exactly once (none lost, none accepted twice), every lease was fenced (no
//! heartbeat accepted after its lease ended, no lease granted while another was live), and every
//! worker's spool is empty.
//!
//! The suite runs a short version. The long one is the same test at scale, for example
//! `PULSEFARM_SOAK_JOBS=20000 PULSEFARM_SOAK_REPORT=soak.json cargo test --profile test-release
//! -p system-tests --test system soak -- --nocapture`; the knobs are the `PULSEFARM_SOAK_*`
//! variables of [`Plan::from_environment`]. The disk fault needs `mount` (root, or `sudo -n`);
//! where neither is allowed the soak runs without it and says so in its report.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::harness::{count, farm_dir, fast_queue, signal, Coordinator, Tmpfs, Worker};
use super::http::request;

/// The soak's size and its faults.
#[derive(Debug)]
struct Plan {
    jobs: u64,
    workers: usize,
    slots: usize,
    job_ms: u64,
    /// Mean seconds between worker kills.
    worker_kill_every_s: f64,
    coordinator_kills: usize,
    pauses: usize,
    disk_fills: usize,
    seed: u64,
    /// The test fails if the soak takes longer.
    limit: Duration,
}

fn env_number<T: std::str::FromStr>(name: &str, default: T) -> T {
    match std::env::var(name) {
        Ok(text) => text.trim().parse().unwrap_or_else(|_| panic!("{name}={text:?} is not a number")),
        Err(_) => default,
    }
}

impl Plan {
    /// The short version by default; `PULSEFARM_SOAK_JOBS`, `_WORKERS`, `_SLOTS`, `_JOB_MS`,
    /// `_KILL_EVERY_S`, `_COORDINATOR_KILLS`, `_PAUSES`, `_DISK_FILLS`, `_SEED` and `_LIMIT_S`
    /// change it.
    fn from_environment() -> Plan {
        let jobs = env_number("PULSEFARM_SOAK_JOBS", 1500u64);
        Plan {
            jobs,
            workers: env_number("PULSEFARM_SOAK_WORKERS", 16),
            slots: env_number("PULSEFARM_SOAK_SLOTS", 2),
            job_ms: env_number("PULSEFARM_SOAK_JOB_MS", 400),
            worker_kill_every_s: env_number("PULSEFARM_SOAK_KILL_EVERY_S", 2.0),
            coordinator_kills: env_number("PULSEFARM_SOAK_COORDINATOR_KILLS", 5),
            pauses: env_number("PULSEFARM_SOAK_PAUSES", 2),
            disk_fills: env_number("PULSEFARM_SOAK_DISK_FILLS", 1),
            seed: env_number("PULSEFARM_SOAK_SEED", 33),
            limit: Duration::from_secs(env_number("PULSEFARM_SOAK_LIMIT_S", 60 + jobs / 10)),
        }
    }
}

/// The lease's TTL (s): it outlives a coordinator's restart (heartbeats resume), not a pause.
const LEASE_TTL_S: &str = "3";
/// A pause: the lease's TTL and 2.5 s more, so that the reaper has expired the paused leases.
const PAUSE: Duration = Duration::from_millis(5500);
const DISK_FULL_FOR: Duration = Duration::from_secs(5);

struct Random(u64);

impl Random {
    fn uniform(&mut self) -> f64 {
        crate::uniform(&mut self.0)
    }

    fn below(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

/// The peak resident memory (VmHWM) of a live process, in KiB.
fn peak_rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The succeeded count, or `None` while the coordinator does not answer.
fn succeeded(addr: &str) -> Option<u64> {
    let response = request(addr, "GET", "/api/v1/status", None, None).ok()?;
    (response.status == 200).then(|| count(&response.json(), "succeeded"))
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    KillCoordinator,
    Pause,
    FillDisk,
}

/// One supervised worker: restarted whenever it dies, until it exits 0 (the study is done).
struct Slot {
    name: String,
    worker: Worker,
    done: bool,
    paused_until: Option<Instant>,
}

#[derive(Default)]
struct Tally {
    worker_kills: u64,
    worker_restarts: u64,
    unreachable_exits: u64,
    coordinator_kills: u64,
    pauses: u64,
    disk_fills: u64,
    filled_bytes: u64,
    peak_coordinator_kib: u64,
    peak_worker_kib: u64,
}

#[test]
fn a_soak_under_faults_loses_no_job_and_accepts_none_twice() {
    let plan = Plan::from_environment();
    assert!(plan.workers >= 1 && plan.slots >= 1 && plan.jobs >= 1, "{plan:?}");
    let dir = farm_dir("soak");
    let db_dir = dir.join("db");
    let tmpfs = if plan.disk_fills > 0 { Some(Tmpfs::mount(&db_dir, "256m")) } else { None };
    let disk = match &tmpfs {
        Some(Ok(tmpfs)) => Some(tmpfs),
        Some(Err(why)) => {
            println!("soak: no tmpfs for the database here ({why}); the disk-full fault is left out");
            std::fs::create_dir_all(&db_dir).unwrap();
            None
        }
        None => {
            std::fs::create_dir_all(&db_dir).unwrap();
            None
        }
    };
    let queue = fast_queue(LEASE_TTL_S);
    let (jobs, job_ms) = (plan.jobs.to_string(), plan.job_ms.to_string());
    let args = [
        &["--test-jobs", &jobs, "--test-job-ms", &job_ms, "--max-attempts", "10", "--quarantine-after", "1000"][..],
        &queue[..],
    ]
    .concat();
    let mut coordinator = Coordinator::serve_at(&dir, &db_dir.join("farm.sqlite"), &args);
    let slots = plan.slots.to_string();
    let worker_args = ["--slots", slots.as_str(), "--unreachable-budget-s", "30"];
    let mut workers: Vec<Slot> = (0..plan.workers)
        .map(|i| {
            let name = format!("soak-{i:02}");
            let worker = Worker::start(&coordinator, &name, &worker_args);
            Slot { name, worker, done: false, paused_until: None }
        })
        .collect();

    // The faults other than worker kills, at random points of the progress, in order.
    let mut random = Random(plan.seed);
    let mut schedule: Vec<(f64, Fault)> = std::iter::repeat_n(Fault::KillCoordinator, plan.coordinator_kills)
        .chain(std::iter::repeat_n(Fault::Pause, plan.pauses))
        .chain(std::iter::repeat_n(Fault::FillDisk, if disk.is_some() { plan.disk_fills } else { 0 }))
        .map(|fault| (0.05 + 0.8 * random.uniform(), fault))
        .collect();
    schedule.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut schedule = schedule.into_iter().peekable();

    let mut tally = Tally::default();
    let started = Instant::now();
    let mut next_kill = started + Duration::from_secs_f64(plan.worker_kill_every_s * (0.5 + random.uniform()));
    let mut disk_full_until: Option<Instant> = None;
    let mut progress = 0;
    loop {
        assert!(
            started.elapsed() < plan.limit,
            "the soak did not finish within {:?}: {progress} of {} jobs succeeded",
            plan.limit,
            plan.jobs
        );
        let now = Instant::now();
        if let Some(kib) = coordinator.pid().and_then(peak_rss_kib) {
            tally.peak_coordinator_kib = tally.peak_coordinator_kib.max(kib);
        }
        for slot in &mut workers {
            if slot.done {
                continue;
            }
            if slot.paused_until.is_some_and(|until| now >= until) {
                signal(slot.worker.pid(), "CONT");
                slot.paused_until = None;
            }
            match slot.worker.try_exit() {
                None => {
                    if let Some(kib) = peak_rss_kib(slot.worker.pid()) {
                        tally.peak_worker_kib = tally.peak_worker_kib.max(kib);
                    }
                }
                Some(status) if status.code() == Some(0) => slot.done = true,
                Some(status) => {
                    match status.code() {
                        Some(75) => tally.unreachable_exits += 1,
                        None => {}
                        Some(_) => panic!("worker {} exited {status}; its log:\n{}", slot.name, slot.worker.log()),
                    }
                    slot.worker = Worker::start(&coordinator, &slot.name, &worker_args);
                    tally.worker_restarts += 1;
                }
            }
        }
        if disk_full_until.is_some_and(|until| now >= until) {
            disk.unwrap().free();
            disk_full_until = None;
        }
        if let Some(done) = succeeded(&coordinator.addr) {
            progress = done;
        }
        if workers.iter().all(|slot| slot.done) {
            break;
        }
        if now >= next_kill {
            let running: Vec<usize> =
                (0..workers.len()).filter(|&i| !workers[i].done && workers[i].paused_until.is_none()).collect();
            if !running.is_empty() {
                workers[running[random.below(running.len())]].worker.kill();
                tally.worker_kills += 1;
            }
            next_kill = now + Duration::from_secs_f64(plan.worker_kill_every_s * (0.5 + random.uniform()));
        }
        let due = schedule.peek().is_some_and(|(at, _)| progress as f64 >= at * plan.jobs as f64);
        if due && disk_full_until.is_none() {
            match schedule.next().unwrap().1 {
                Fault::KillCoordinator => {
                    coordinator.kill();
                    std::thread::sleep(Duration::from_secs_f64(0.2 + 1.8 * random.uniform()));
                    coordinator.start();
                    tally.coordinator_kills += 1;
                }
                Fault::Pause => {
                    let running: Vec<usize> =
                        (0..workers.len()).filter(|&i| !workers[i].done && workers[i].paused_until.is_none()).collect();
                    if let Some(&i) = running.get(random.below(running.len())) {
                        signal(workers[i].worker.pid(), "STOP");
                        workers[i].paused_until = Some(Instant::now() + PAUSE);
                        tally.pauses += 1;
                    }
                }
                Fault::FillDisk => {
                    tally.filled_bytes += disk.unwrap().fill();
                    disk_full_until = Some(Instant::now() + DISK_FULL_FOR);
                    tally.disk_fills += 1;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let wall = started.elapsed();

    // Nothing lost, nothing twice, every lease fenced: the checker over the whole history.
    let status = coordinator.status();
    assert_eq!((count(&status, "succeeded"), count(&status, "failed")), (plan.jobs, 0), "{status}");
    let (passed, report) = coordinator.check(true);
    assert!(passed, "coordinator check --finished found violations:\n{report}");
    for slot in &workers {
        assert_eq!(slot.worker.spooled(), Vec::<String>::new(), "worker {}'s spool", slot.name);
    }
    // The faults happened, and reached the history.
    assert_eq!(tally.coordinator_kills, plan.coordinator_kills as u64, "coordinator kills");
    assert_eq!(tally.pauses, plan.pauses as u64, "pauses");
    assert!(tally.worker_kills >= 1, "no worker was killed in {wall:?}");
    let outcome = |name: &str| -> u64 {
        let tail = report.split(&format!("{name} ")).nth(1).unwrap_or("0");
        tail.split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap_or(0)
    };
    assert!(outcome("expired") >= 1, "no lease expired under the faults: {report}");
    let logs = coordinator.logs();
    let disk_full_refusals = logs.matches("is full").count() as u64;
    if tally.disk_fills > 0 {
        assert!(disk_full_refusals >= 1, "the full disk refused no write; the coordinator's logs:\n{logs}");
        assert!(logs.contains(&db_dir.join("farm.sqlite").display().to_string()), "the refusal names the database");
    }
    let worker_logs: String = workers.iter().map(|slot| slot.worker.log()).collect();
    // A heartbeat or a result answered 409: the coordinator fenced a lease the worker thought live.
    let fenced = (worker_logs.matches("lease lost, stopping").count()
        + worker_logs.matches("the lease is lost (409)").count()) as u64;
    let summary = json!({
        "jobs": plan.jobs,
        "workers": plan.workers,
        "slots_per_worker": plan.slots,
        "job_ms": plan.job_ms,
        "seed": plan.seed,
        "wall_s": wall.as_secs_f64(),
        "jobs_per_s": plan.jobs as f64 / wall.as_secs_f64(),
        "worker_kills": tally.worker_kills,
        "worker_restarts": tally.worker_restarts,
        "worker_exits_unreachable": tally.unreachable_exits,
        "coordinator_kills": tally.coordinator_kills,
        "pauses": tally.pauses,
        "disk_fills": tally.disk_fills,
        "disk_fill": if disk.is_some() { Value::from("tmpfs 256 MiB") } else { Value::from("left out: no mount") },
        "filled_bytes": tally.filled_bytes,
        "disk_full_refusals_logged": disk_full_refusals,
        "lease_lost_answers_to_workers": fenced,
        "check": report.trim(),
        "peak_rss_coordinator_mib": tally.peak_coordinator_kib as f64 / 1024.0,
        "peak_rss_worker_mib": tally.peak_worker_kib as f64 / 1024.0,
    });
    println!("soak: {summary:#}");
    if let Ok(path) = std::env::var("PULSEFARM_SOAK_REPORT") {
        std::fs::write(&path, format!("{summary:#}\n")).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    // Stopped before the tmpfs is unmounted, removed after.
    drop(workers);
    coordinator.kill();
    drop(tmpfs);
    drop(coordinator);
}
