//! Real processes for the farm's reliability tests: a `coordinator serve` on a loopback port with
//! its own database, `worker --url` processes, signals, and polling with deadlines (no test
//! sleeps for a fixed time to wait for something to happen).

use std::fs::File;
use std::io::Write;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::http::{request, Response};

/// A fresh directory for one test's database, token, logs and spools.
pub fn farm_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsefarm-farm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Polls `probe` every 25 ms until it gives a value; panics naming `what` after `timeout`.
pub fn poll_until<T>(what: &str, timeout: Duration, mut probe: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(value) = probe() {
            return value;
        }
        assert!(Instant::now() < deadline, "timed out after {timeout:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(25));
    }
}

fn free_loopback_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Sends a signal by name (`KILL`, `TERM`, `STOP`, `CONT`) to a process.
pub fn signal(pid: u32, name: &str) {
    let status = Command::new("kill").args([&format!("-{name}"), &pid.to_string()]).status().unwrap();
    assert!(status.success(), "kill -{name} {pid}");
}

/// The short timings every farm test runs with, so that expiry takes seconds, not minutes.
pub const FAST_QUEUE: &[&str] = &fast_queue("1.5");

/// [`FAST_QUEUE`] with another lease TTL (s).
pub const fn fast_queue(lease_ttl_s: &'static str) -> [&'static str; 8] {
    [
        "--lease-ttl-s",
        lease_ttl_s,
        "--heartbeat-interval-s",
        "0.3",
        "--reaper-interval-s",
        "0.2",
        "--retry-backoff-s",
        "0.2",
    ]
}

pub struct Coordinator {
    child: Option<Child>,
    pub dir: PathBuf,
    pub db: PathBuf,
    pub addr: String,
    args: Vec<String>,
    starts: usize,
}

impl Coordinator {
    /// `coordinator serve --db DIR/farm.sqlite --listen 127.0.0.1:PORT ARGS…`, ready to answer.
    pub fn serve(dir: &Path, args: &[&str]) -> Coordinator {
        Coordinator::serve_at(dir, &dir.join("farm.sqlite"), args)
    }

    /// [`Coordinator::serve`] with the database elsewhere than DIR (its logs stay in DIR).
    pub fn serve_at(dir: &Path, db: &Path, args: &[&str]) -> Coordinator {
        let db = db.to_path_buf();
        let addr = format!("127.0.0.1:{}", free_loopback_port());
        let args = args.iter().map(|a| a.to_string()).collect();
        let mut coordinator = Coordinator { child: None, dir: dir.to_path_buf(), db, addr, args, starts: 0 };
        coordinator.start();
        coordinator
    }

    fn command(&self) -> Command {
        let mut command = Command::new(crate::coordinator_binary());
        command.arg("serve").arg("--db").arg(&self.db).args(["--listen", &self.addr]).args(&self.args);
        command
    }

    /// Starts (or restarts) the process on the same database and port and waits for `/readyz`.
    pub fn start(&mut self) {
        self.starts += 1;
        let log = File::create(self.dir.join(format!("coordinator-{}.log", self.starts))).unwrap();
        let child = self.command().stdout(Stdio::null()).stderr(log).spawn().expect("the coordinator starts");
        self.child = Some(child);
        poll_until("the coordinator's /readyz", Duration::from_secs(30), || {
            if let Some(status) = self.child.as_mut().unwrap().try_wait().unwrap() {
                panic!("the coordinator exited at start-up ({status}):\n{}", self.log());
            }
            let ready = request(&self.addr, "GET", "/readyz", None, None).is_ok_and(|r| r.status == 200);
            ready.then_some(())
        });
    }

    /// A second `serve` on the same database (another port); returns its exit status and log.
    pub fn serve_again_elsewhere(&self) -> (ExitStatus, String) {
        let mut command = Command::new(crate::coordinator_binary());
        let addr = format!("127.0.0.1:{}", free_loopback_port());
        command.arg("serve").arg("--db").arg(&self.db).args(["--listen", &addr]).args(&self.args);
        let mut child = command.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("a second coordinator on the same database kept running");
            }
            std::thread::sleep(Duration::from_millis(25));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
        (status, stderr)
    }

    /// The running process's id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            signal(child.id(), "KILL");
            let _ = child.wait();
        }
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join(format!("coordinator-{}.log", self.starts))).unwrap_or_default()
    }

    /// The logs of every start so far, in order.
    pub fn logs(&self) -> String {
        let start = |n: usize| std::fs::read_to_string(self.dir.join(format!("coordinator-{n}.log")));
        (1..=self.starts).map(|n| start(n).unwrap_or_default()).collect()
    }

    pub fn token_file(&self) -> PathBuf {
        let mut name = self.db.as_os_str().to_owned();
        name.push(".token");
        PathBuf::from(name)
    }

    pub fn token(&self) -> String {
        std::fs::read_to_string(self.token_file()).expect("the coordinator wrote its token").trim().to_string()
    }

    pub fn get(&self, path: &str) -> Value {
        let response = request(&self.addr, "GET", path, None, None).unwrap();
        assert_eq!(response.status, 200, "GET {path}: {}", response.body);
        response.json()
    }

    /// POST with the study's token.
    pub fn post(&self, path: &str, body: &Value) -> Response {
        let bytes = body.to_string().into_bytes();
        request(&self.addr, "POST", path, Some(&self.token()), Some(&bytes)).unwrap()
    }

    pub fn status(&self) -> Value {
        self.get("/api/v1/status")
    }

    /// Waits until `/api/v1/status` satisfies `done`.
    pub fn wait_for_status(&self, what: &str, timeout: Duration, done: impl Fn(&Value) -> bool) -> Value {
        poll_until(what, timeout, || {
            let status = self.status();
            done(&status).then_some(status)
        })
    }

    /// `coordinator check --db … [--finished]` on the database: the notes' invariants, and with
    /// `finished` that nothing is left queued or leased. Returns whether it passed, and its report.
    pub fn check(&self, finished: bool) -> (bool, String) {
        let mut command = Command::new(crate::coordinator_binary());
        command.arg("check").arg("--db").arg(&self.db);
        if finished {
            command.arg("--finished");
        }
        let output = command.output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
        (output.status.success(), text)
    }

    /// The study is finished and every invariant holds.
    pub fn assert_finished_and_consistent(&self) {
        let (passed, report) = self.check(true);
        assert!(passed, "coordinator check --finished found violations:\n{report}");
    }

    /// Every invariant holds (the study may still be running).
    pub fn assert_consistent(&self) {
        let (passed, report) = self.check(false);
        assert!(passed, "coordinator check found violations:\n{report}");
    }
}

impl Drop for Coordinator {
    /// Stops the process; the directory (database, logs, spools) is kept only if the test failed.
    fn drop(&mut self) {
        self.kill();
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// A count from `/api/v1/status`.
pub fn count(status: &Value, state: &str) -> u64 {
    status["counts"][state].as_u64().unwrap_or_else(|| panic!("status has no count {state}: {status}"))
}

pub struct Worker {
    child: Child,
    pub log_path: PathBuf,
    pub spool: PathBuf,
    exit: Option<ExitStatus>,
}

impl Worker {
    /// `worker --url … --token-file … --spool DIR/spool-NAME --worker-id NAME ARGS…`.
    pub fn start(coordinator: &Coordinator, name: &str, args: &[&str]) -> Worker {
        Worker::start_with_token_file(coordinator, name, &coordinator.token_file(), args)
    }

    pub fn start_with_token_file(coordinator: &Coordinator, name: &str, token_file: &Path, args: &[&str]) -> Worker {
        let dir = &coordinator.dir;
        let log_path = dir.join(format!("worker-{name}.log"));
        let log = File::options().create(true).append(true).open(&log_path).unwrap();
        let spool = dir.join(format!("spool-{name}"));
        // Short enough for the tests; a test may give its own.
        let defaults = [("--unreachable-budget-s", "20"), ("--drain-grace-s", "5")];
        let child = Command::new(crate::worker_binary())
            .args(["--url", &format!("http://{}", coordinator.addr)])
            .arg("--token-file")
            .arg(token_file)
            .arg("--spool")
            .arg(&spool)
            .args(["--worker-id", name])
            .args(defaults.iter().filter(|(flag, _)| !args.contains(flag)).flat_map(|(flag, value)| [flag, value]))
            .args(args)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("the worker starts");
        Worker { child, log_path, spool, exit: None }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log_path).unwrap_or_default()
    }

    /// The results in the spool still waiting for an acknowledgement.
    pub fn spooled(&self) -> Vec<String> {
        let Ok(entries) = std::fs::read_dir(&self.spool) else { return Vec::new() };
        let names = entries.map(|e| e.unwrap().file_name().to_string_lossy().into_owned());
        names.filter(|n| n.ends_with(".json") && !n.starts_with('.')).collect()
    }

    /// The exit status if the worker has exited, without waiting.
    pub fn try_exit(&mut self) -> Option<ExitStatus> {
        if self.exit.is_none() {
            self.exit = self.child.try_wait().unwrap();
        }
        self.exit
    }

    /// Waits for the worker to exit; panics with its log after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        if let Some(status) = self.exit {
            return status;
        }
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                self.exit = Some(status);
                return status;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("the worker did not exit within {timeout:?}; its log:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(25));
        }
    }

    /// Waits for exit and asserts the code, showing the log if it differs.
    pub fn assert_exits_with(&mut self, code: i32, timeout: Duration) {
        let status = self.wait(timeout);
        assert_eq!(status.code(), Some(code), "worker exit {status}; its log:\n{}", self.log());
    }

    pub fn kill(&mut self) {
        if self.exit.is_none() {
            signal(self.pid(), "KILL");
            self.exit = Some(self.child.wait().unwrap());
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if self.exit.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A tmpfs of its own (the soak's database, a worker's spool), to fill its disk for real;
/// unmounted (and its mount point removed) on drop. Mounting needs root or `sudo -n`.
pub struct Tmpfs {
    pub path: PathBuf,
    sudo: bool,
}

impl Tmpfs {
    pub fn mount(path: &Path, size: &str) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(path).unwrap();
        let options = format!("size={size}");
        let mut tried = Vec::new();
        for sudo in [false, true] {
            let mut command = if sudo { Command::new("sudo") } else { Command::new("mount") };
            if sudo {
                command.args(["-n", "mount"]);
            }
            match command.args(["-t", "tmpfs", "-o", &options, "tmpfs"]).arg(path).output() {
                Ok(output) if output.status.success() => return Ok(Tmpfs { path: path.to_path_buf(), sudo }),
                Ok(output) => tried.push(String::from_utf8_lossy(&output.stderr).trim().to_string()),
                Err(e) => tried.push(e.to_string()),
            }
        }
        Err(tried.join("; "))
    }

    /// Writes zeros until the disk refuses (ENOSPC); returns the bytes written.
    pub fn fill(&self) -> u64 {
        let mut file = File::create(self.filler()).expect("the filler file is created");
        let mut written = 0;
        for size in [1 << 20, 4096, 1] {
            let chunk = vec![0u8; size];
            loop {
                match file.write(&chunk) {
                    Ok(0) => break,
                    Ok(n) => written += n as u64,
                    Err(e) if e.raw_os_error() == Some(28) => break,
                    Err(e) => panic!("filling {}: {e}", self.path.display()),
                }
            }
        }
        written
    }

    /// Fills the disk, then gives back `bytes` of it (rounded to pages by the kernel).
    pub fn fill_leaving(&self, bytes: u64) -> u64 {
        let written = self.fill();
        let file = File::options().write(true).open(self.filler()).expect("the filler file opens");
        file.set_len(written.saturating_sub(bytes)).expect("the filler file shrinks");
        written
    }

    pub fn free(&self) {
        std::fs::remove_file(self.filler()).expect("the filler file is removed");
    }

    fn filler(&self) -> PathBuf {
        self.path.join("filler")
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let mut command = if self.sudo { Command::new("sudo") } else { Command::new("umount") };
        if self.sudo {
            command.args(["-n", "umount"]);
        }
        if command.arg(&self.path).status().is_ok_and(|s| s.success()) {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}
