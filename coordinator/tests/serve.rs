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
    assert!(message.contains("written by an older coordinator (4 of 5 schema migrations applied)"), "{message}");
    assert!(message.contains(&format!("coordinator migrate --db {db_arg}")), "{message}");
    let migrated = coordinator().args(["migrate", "--db", db_arg]).output().unwrap();
    assert!(migrated.status.success(), "{}", String::from_utf8_lossy(&migrated.stderr));
    assert!(String::from_utf8_lossy(&migrated.stdout).contains("1 migration(s) applied, now at schema version 5"));
    let again = coordinator().args(["migrate", "--db", db_arg]).output().unwrap();
    assert!(String::from_utf8_lossy(&again.stdout).contains("already at schema version 5"));
    let checked = coordinator().args(["check", "--db", db_arg]).output().unwrap();
    assert!(checked.status.success(), "{}", String::from_utf8_lossy(&checked.stdout));
}
