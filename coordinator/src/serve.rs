//! `coordinator serve`: one coordinator per database (an flock'd `<db>.lock`), the study created
//! or checked, the bearer token in `<db>.token` (mode 0600), open leases given one TTL of grace,
//! the reaper every few seconds, the API on the listen address (also written to `<db>.url`), and
//! a graceful shutdown on SIGTERM or SIGINT. [`start_serving`] is the one start of the HTTP
//! service, which `analyze --farm` uses too.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::net::SocketAddr;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::queue::{self, Created, QueueSettings, Store, SystemClock, TestStudy};
use crate::{app, log, AppState};

/// Everything `serve` needs, lowered from the command line.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    pub db: PathBuf,
    pub listen: SocketAddr,
    pub study: Option<PathBuf>,
    pub test_study: Option<TestStudy>,
    /// Overrides the study file's `max_attempts`.
    pub max_attempts: Option<u32>,
    pub settings: QueueSettings,
    pub reaper_interval_s: f64,
    pub limits: crate::http_server::HttpLimits,
}

/// Why `serve` stopped with an error.
#[derive(Debug)]
pub enum ServeError {
    /// Another coordinator holds the database's lock.
    AlreadyRunning {
        lock: PathBuf,
        holder: String,
    },
    /// A file could not be read or written.
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The study file is wrong, conflicts with the database, or none is known.
    Study(String),
    Queue(queue::QueueError),
}

impl std::fmt::Display for ServeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ServeError::AlreadyRunning { lock, holder } => {
                write!(f, "another coordinator ({holder}) holds {}: one coordinator per database", lock.display())
            }
            ServeError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            ServeError::Study(message) => write!(f, "{message}"),
            ServeError::Queue(e) => write!(f, "{e}"),
        }
    }
}

impl From<queue::QueueError> for ServeError {
    fn from(e: queue::QueueError) -> Self {
        match e {
            queue::QueueError::Study(message) => ServeError::Study(message),
            other => ServeError::Queue(other),
        }
    }
}

/// `<db><suffix>`: the lock, token and url files beside the database.
pub fn beside(db: &Path, suffix: &str) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ServeError + '_ {
    move |error| ServeError::Io { path: path.to_path_buf(), error }
}

/// Takes the database's exclusive lock (held until the file is dropped). An flock rather than
/// `locking_mode=EXCLUSIVE` so that `check` and `export` can still read the database through WAL
/// while it is served; on a network filesystem without shared memory, see docs/farm-api.md.
pub fn lock_database(db: &Path) -> Result<File, ServeError> {
    let path = beside(db, ".lock");
    let mut file =
        OpenOptions::new().create(true).truncate(false).read(true).write(true).open(&path).map_err(io(&path))?;
    // SAFETY: flock on a file descriptor this function owns; no memory is involved.
    let locked = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0;
    if !locked {
        let holder = std::fs::read_to_string(&path).unwrap_or_default().trim().to_string();
        let holder = if holder.is_empty() { "unknown process".to_string() } else { holder };
        return Err(ServeError::AlreadyRunning { lock: path, holder });
    }
    file.set_len(0).map_err(io(&path))?;
    write!(file, "pid {}", std::process::id()).map_err(io(&path))?;
    Ok(file)
}

/// The study's bearer token: read from `<db>.token`, or generated (256 random bits) at first
/// start and written with mode 0600.
pub fn load_or_create_token(db: &Path) -> Result<String, ServeError> {
    let path = beside(db, ".token");
    if path.exists() {
        let token = std::fs::read_to_string(&path).map_err(io(&path))?.trim().to_string();
        if token.len() < 32 {
            return Err(ServeError::Study(format!("{}: the token is shorter than 32 characters", path.display())));
        }
        return Ok(token);
    }
    let token = format!("{}{}", queue::new_token(), queue::new_token());
    let mut file = OpenOptions::new().write(true).create_new(true).mode(0o600).open(&path).map_err(io(&path))?;
    writeln!(file, "{token}").map_err(io(&path))?;
    file.sync_all().map_err(io(&path))?;
    Ok(token)
}

async fn create_or_check_study(store: &Store, options: &ServeOptions) -> Result<(), ServeError> {
    let created = if let Some(path) = &options.study {
        let mut study = queue::read_study_file(path).map_err(ServeError::Study)?;
        if let Some(max_attempts) = options.max_attempts {
            study.max_attempts = max_attempts;
        }
        log(&format!("sampling study {:?}: {} subjects", study.name, study.total_subjects()));
        queue::create_study(store, &study, &SystemClock).await?
    } else if let Some(test_study) = &options.test_study {
        queue::create_test_study(store, test_study, &SystemClock).await?
    } else if queue::load_study(store).await?.is_none() {
        return Err(ServeError::Study(format!(
            "{} holds no study yet: pass --study FILE (or --test-jobs N)",
            store.path().display()
        )));
    } else {
        Created::AlreadyThere
    };
    match created {
        Created::New { jobs } => log(&format!("created the study: {jobs} jobs")),
        Created::AlreadyThere => log("the database's study is unchanged"),
    }
    Ok(())
}

async fn shutdown_signal() {
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    let sigterm = async {
        match terminate.as_mut() {
            Some(signal) => {
                signal.recv().await;
            }
            None => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => log("SIGINT: shutting down"),
        _ = sigterm => log("SIGTERM: shutting down"),
    }
}

pub fn spawn_reaper(store: Store, interval_s: f64) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut ticker = tokio::time::interval(Duration::from_secs_f64(interval_s.max(0.05)));
        ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            ticker.tick().await;
            match queue::reap(&store, &SystemClock).await {
                Ok(r) if r.requeued + r.failed + r.cancelled > 0 => log(&format!(
                    "reaper: {} expired leases requeued, {} failed, {} cancelled",
                    r.requeued, r.failed, r.cancelled
                )),
                Ok(_) => {}
                Err(e) => log(&format!("reaper: {e}")),
            }
        }
    })
}

/// A store being served: the API bound and running, `<db>.url` written, the reaper reaping.
pub struct Served {
    pub url: String,
    pub address: SocketAddr,
    server: tokio::task::JoinHandle<std::io::Result<()>>,
    reaper: tokio::task::JoinHandle<()>,
}

/// The one start of a farm's HTTP service, for `serve` and `analyze --farm` alike: the bearer
/// token (`<db>.token`), one lease TTL of grace for open leases, the API bound on `listen` with
/// `limits` (the URL written to `<db>.url`), and the reaper every `reaper_interval_s`. It serves
/// until `shutdown` completes; [`Served::finish`] then waits for the drain.
pub async fn start_serving(
    store: &Store,
    db: &Path,
    listen: SocketAddr,
    limits: crate::http_server::HttpLimits,
    reaper_interval_s: f64,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<Served, ServeError> {
    let token = load_or_create_token(db)?;
    let graced = queue::grant_grace(store, &SystemClock).await?;
    if graced > 0 {
        log(&format!("{graced} open leases get one lease TTL of grace"));
    }
    let listener = tokio::net::TcpListener::bind(listen)
        .await
        .map_err(|error| ServeError::Io { path: PathBuf::from(listen.to_string()), error })?;
    let address = listener.local_addr().map_err(io(db))?;
    let url = format!("http://{address}");
    let url_file = beside(db, ".url");
    std::fs::write(&url_file, format!("{url}\n")).map_err(io(&url_file))?;
    let reaper = spawn_reaper(store.clone(), reaper_interval_s);
    let mut state = AppState::new(store.clone(), token, Arc::new(SystemClock));
    state.request_timeout = limits.request_timeout;
    let server = tokio::spawn(crate::http_server::serve(listener, app(state), limits, shutdown));
    Ok(Served { url, address, server, reaper })
}

impl Served {
    /// Waits for the server to drain after its shutdown, then stops the reaper.
    pub async fn finish(self) -> Result<(), ServeError> {
        let served = self.server.await;
        self.reaper.abort();
        let error = match served {
            Ok(Ok(())) => return Ok(()),
            Ok(Err(error)) => error,
            Err(join) => std::io::Error::other(join.to_string()),
        };
        Err(ServeError::Io { path: PathBuf::from(self.address.to_string()), error })
    }
}

/// Serves the database until SIGTERM or SIGINT.
pub async fn serve(options: ServeOptions) -> Result<(), ServeError> {
    let fresh = !options.db.exists();
    let lock = lock_database(&options.db)?;
    let store = Store::open(&options.db, options.settings).await?;
    if let Err(refused) = create_or_check_study(&store, &options).await {
        if fresh {
            // Nothing was stored: leave no database, WAL, shared memory or lock behind.
            store.close().await;
            drop(lock);
            for suffix in ["", "-wal", "-shm", ".lock"] {
                let _ = std::fs::remove_file(beside(&options.db, suffix));
            }
        }
        return Err(refused);
    }
    let served = start_serving(
        &store,
        &options.db,
        options.listen,
        options.limits,
        options.reaper_interval_s,
        shutdown_signal(),
    )
    .await?;
    log(&format!("listening on {} (token in {})", served.url, beside(&options.db, ".token").display()));
    let finished = served.finish().await;
    store.close().await;
    finished?;
    log("stopped");
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::PermissionsExt;

    use super::*;

    #[test]
    fn a_second_lock_on_the_same_database_is_refused_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("farm.sqlite");
        let first = lock_database(&db).unwrap();
        let Err(ServeError::AlreadyRunning { holder, .. }) = lock_database(&db) else { panic!("locked twice") };
        assert_eq!(holder, format!("pid {}", std::process::id()));
        drop(first);
        assert!(lock_database(&db).is_ok());
    }

    #[test]
    fn the_token_is_created_once_with_mode_0600_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("farm.sqlite");
        let token = load_or_create_token(&db).unwrap();
        assert_eq!(token.len(), 64);
        assert!(token.chars().all(|c| c.is_ascii_hexdigit()));
        let mode = std::fs::metadata(beside(&db, ".token")).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        assert_eq!(load_or_create_token(&db).unwrap(), token);
        std::fs::write(beside(&db, ".token"), "short\n").unwrap();
        assert!(matches!(load_or_create_token(&db), Err(ServeError::Study(_))));
    }
}
