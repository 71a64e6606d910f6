//! `coordinator serve` as a real process: it writes its address and token, refuses a second
//! coordinator on the same database (exit 3) and bad flags (exit 2), and stops cleanly on
//! SIGTERM (exit 0). The reliability suite with workers lives in the workspace's tests/farm.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn coordinator() -> Command {
    Command::new(env!("CARGO_BIN_EXE_coordinator"))
}

fn serve(db: &Path, extra: &[&str]) -> Child {
    coordinator()
        .args(["serve", "--listen", "127.0.0.1:0", "--db"])
        .arg(db)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Polls for `path` to appear (the coordinator writes `<db>.url` once it listens).
fn wait_for(path: &Path, child: &mut Child) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if let Ok(text) = std::fs::read_to_string(path) {
            if !text.is_empty() {
                return text;
            }
        }
        assert!(child.try_wait().unwrap().is_none(), "the coordinator exited before listening");
        assert!(Instant::now() < deadline, "no {} after 30 s", path.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn serve_listens_refuses_a_second_coordinator_and_stops_on_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("farm.sqlite");
    let mut first = serve(&db, &["--test-jobs", "2"]);
    let url = wait_for(&dir.path().join("farm.sqlite.url"), &mut first);
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    assert_eq!(std::fs::read_to_string(dir.path().join("farm.sqlite.token")).unwrap().trim().len(), 64);
    let second = serve(&db, &["--test-jobs", "2"]).wait_with_output().unwrap();
    assert_eq!(second.status.code(), Some(3), "{}", String::from_utf8_lossy(&second.stderr));
    assert!(String::from_utf8_lossy(&second.stderr).contains("one coordinator per database"));
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(first.id() as i32, libc::SIGTERM) }, 0);
    let stopped = first.wait_with_output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));
    let restarted = serve(&db, &["--test-jobs", "3"]).wait_with_output().unwrap();
    assert_eq!(restarted.status.code(), Some(78));
    assert!(String::from_utf8_lossy(&restarted.stderr).contains("differs in: jobs"));
}

#[test]
fn bad_flags_and_a_bad_study_file_are_refused_with_their_reasons() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("farm.sqlite");
    let flags = serve(&db, &["--test-jobs", "1", "--lease-ttl-s", "1", "--heartbeat-interval-s", "2"]);
    let flags = flags.wait_with_output().unwrap();
    assert_eq!(flags.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&flags.stderr).contains("--heartbeat-interval-s (2) must be shorter"));
    let study = dir.path().join("study.toml");
    std::fs::write(&study, "name = \"x y\"\nseed = 1\ntrain_subjects = 1\ntest_subjects = 0\nbeats = 1\ntrain_discretization = \"paper-train\"\ntest_discretization = \"paper-test\"\n").unwrap();
    let refused = serve(&db, &["--study", study.to_str().unwrap()]).wait_with_output().unwrap();
    assert_eq!(refused.status.code(), Some(78));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("name:") && stderr.contains("beats:"), "{stderr}");
    // A study refused while it is sampled (a population override of the wrong shape) leaves
    // nothing behind: no database, WAL, shared memory or lock.
    std::fs::write(&study, "name = \"x\"\nseed = 1\ntrain_subjects = 1\ntest_subjects = 0\nbeats = 2\ntrain_discretization = \"fast-train\"\ntest_discretization = \"fast-test\"\n[population]\nheart_rate_per_min = { low = 1.0, high = 2.0 }\n").unwrap();
    let refused = serve(&db, &["--study", study.to_str().unwrap()]).wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains("population.heart_rate_per_min"), "{stderr}");
    let mut left: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    left.sort();
    assert_eq!(left, ["study.toml"], "a refused new study leaves no files");
}

/// A database written before the latest migration: read-only commands refuse it, naming
/// `coordinator migrate`, which brings it up to date; then they read it.
#[test]
fn an_older_database_is_refused_by_reads_until_migrated() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("old.sqlite");
    tokio::runtime::Runtime::new().unwrap().block_on(async {
        use sqlx::Connection;
        let options = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(&db)
            .create_if_missing(true)
            .journal_mode(sqlx::sqlite::SqliteJournalMode::Wal);
        let mut connection = sqlx::SqliteConnection::connect_with(&options).await.unwrap();
        let older = sqlx::migrate::Migrator {
            migrations: std::borrow::Cow::Owned(coordinator::queue::MIGRATOR.migrations[..4].to_vec()),
            ..sqlx::migrate::Migrator::DEFAULT
        };
        older.run(&mut connection).await.unwrap();
        connection.close().await.unwrap();
    });
    let db_arg = db.to_str().unwrap();
    let refused = coordinator().args(["check", "--db", db_arg]).output().unwrap();
    let message = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2));
    let latest = coordinator::queue::MIGRATOR.migrations.len();
    let expected = format!("written by an older coordinator (4 of {latest} schema migrations applied)");
    assert!(message.contains(&expected), "{message}");
    assert!(message.contains(&format!("coordinator migrate --db {db_arg}")), "{message}");
    let migrated = coordinator().args(["migrate", "--db", db_arg]).output().unwrap();
    assert!(migrated.status.success(), "{}", String::from_utf8_lossy(&migrated.stderr));
    let applied = format!("{} migration(s) applied, now at schema version {latest}", latest - 4);
    assert!(
        String::from_utf8_lossy(&migrated.stdout).contains(&applied),
        "{}",
        String::from_utf8_lossy(&migrated.stdout)
    );
    let again = coordinator().args(["migrate", "--db", db_arg]).output().unwrap();
    assert!(String::from_utf8_lossy(&again.stdout).contains(&format!("already at schema version {latest}")));
    let checked = coordinator().args(["check", "--db", db_arg]).output().unwrap();
    assert!(checked.status.success(), "{}", String::from_utf8_lossy(&checked.stdout));
}

/// Reads what the server sends until it closes the connection or `limit` passes; returns the
/// bytes and whether it closed.
fn read_until_closed(stream: &mut std::net::TcpStream, limit: Duration) -> (String, bool) {
    use std::io::Read;
    let deadline = Instant::now() + limit;
    let mut received = Vec::new();
    let mut buffer = [0u8; 4096];
    while Instant::now() < deadline {
        stream.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
        match stream.read(&mut buffer) {
            Ok(0) => return (String::from_utf8_lossy(&received).into_owned(), true),
            Ok(n) => received.extend_from_slice(&buffer[..n]),
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(_) => return (String::from_utf8_lossy(&received).into_owned(), true),
        }
    }
    (String::from_utf8_lossy(&received).into_owned(), false)
}

/// Real slow clients on raw sockets against the three limits: a head that never ends is closed
/// after the header-read timeout, a body that never ends gets 408 after the request timeout,
/// and connections beyond the limit wait until one closes.
#[test]
fn slow_and_idle_clients_are_bounded_by_timeouts_and_a_connection_limit() {
    use std::io::Write;
    use std::net::TcpStream;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("farm.sqlite");
    let limits = ["--header-read-timeout-s", "1", "--request-timeout-s", "1.5", "--max-connections", "3"];
    let mut server = serve(&db, &[&["--test-jobs", "2"][..], &limits].concat());
    let url = wait_for(&dir.path().join("farm.sqlite.url"), &mut server);
    let address = url.trim().trim_start_matches("http://").to_string();
    let token = std::fs::read_to_string(dir.path().join("farm.sqlite.token")).unwrap().trim().to_string();

    // A head that stops half-way: closed after about a second, with no response.
    let started = Instant::now();
    let mut slow_head = TcpStream::connect(&address).unwrap();
    slow_head.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ").unwrap();
    let (received, closed) = read_until_closed(&mut slow_head, Duration::from_secs(10));
    assert!(closed, "a stalled head is not held forever");
    assert!(!received.contains("200"), "{received}");
    let waited = started.elapsed();
    assert!(waited >= Duration::from_millis(900) && waited < Duration::from_secs(5), "{waited:?}");

    // A whole head, then a body that stops half-way: 408 after the request timeout.
    let started = Instant::now();
    let mut slow_body = TcpStream::connect(&address).unwrap();
    write!(
        slow_body,
        "POST /api/v1/lease HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\nContent-Type: application/json\r\nContent-Length: 200\r\n\r\n{{\"worker_id\""
    )
    .unwrap();
    let (received, _) = read_until_closed(&mut slow_body, Duration::from_secs(10));
    assert!(received.starts_with("HTTP/1.1 408"), "{received:?}");
    assert!(started.elapsed() >= Duration::from_millis(1400), "{:?}", started.elapsed());
    drop(slow_body);
    let mut scrape = TcpStream::connect(&address).unwrap();
    scrape.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").unwrap();
    let (metrics, _) = read_until_closed(&mut scrape, Duration::from_secs(5));
    assert!(metrics.contains("pulsefarm_http_errors_total{status=\"408\",code=\"none\"} 1"), "{metrics}");

    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(server.id() as i32, libc::SIGTERM) }, 0);
    let stopped = server.wait_with_output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));

    // At the default header timeout (30 s), three idle connections fill a limit of three: a
    // fourth is accepted by the kernel but not answered until one of them closes.
    let db = dir.path().join("limited.sqlite");
    let mut server = serve(&db, &["--test-jobs", "2", "--max-connections", "3"]);
    let url = wait_for(&dir.path().join("limited.sqlite.url"), &mut server);
    let address = url.trim().trim_start_matches("http://").to_string();
    let mut idle: Vec<TcpStream> = (0..3).map(|_| TcpStream::connect(&address).unwrap()).collect();
    let mut fourth = TcpStream::connect(&address).unwrap();
    fourth.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").unwrap();
    let (received, _) = read_until_closed(&mut fourth, Duration::from_secs(1));
    assert_eq!(received, "", "the fourth connection waits while the limit is full");
    idle.pop();
    let (received, _) = read_until_closed(&mut fourth, Duration::from_secs(10));
    assert!(received.starts_with("HTTP/1.1 200"), "served once a slot frees: {received:?}");
    // SAFETY: as above. The idle connections do not hold the shutdown up.
    assert_eq!(unsafe { libc::kill(server.id() as i32, libc::SIGTERM) }, 0);
    let started = Instant::now();
    let stopped = server.wait_with_output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));
    assert!(started.elapsed() < Duration::from_secs(10), "{:?}", started.elapsed());
    drop(idle);
}
