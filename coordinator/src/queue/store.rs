//! Opening the database: WAL, `synchronous=NORMAL`, `busy_timeout`, foreign keys, the
//! migrations of `migrations/`, one writer connection and a few readers.
//!
//! The migrations run on a connection of their own with foreign keys off, which SQLite's
//! table-rebuild procedure needs (migration 0005 rebuilds `jobs`, which `attempts` and `results`
//! reference); the foreign keys are checked afterwards, and every other connection enforces them.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Connection, Sqlite, SqlitePool, Transaction};

use super::{QueueError, QueueSettings};

/// The embedded migrations (`migrations/` at the workspace root).
pub static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations");

/// The queue's database and its policy.
#[derive(Clone, Debug)]
pub struct Store {
    pub(crate) writer: SqlitePool,
    pub(crate) reader: SqlitePool,
    pub settings: QueueSettings,
    path: PathBuf,
}

fn options(path: &Path) -> Result<SqliteConnectOptions, QueueError> {
    let url = format!("sqlite://{}", path.display());
    let options = SqliteConnectOptions::from_str(&url)?
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Normal)
        .busy_timeout(Duration::from_secs(10))
        .foreign_keys(true);
    Ok(options)
}

/// Creates the database if needed and applies the pending migrations (see the module docs).
/// Creates the database file readable by its owner only (0600, like its token: the results and
/// the workers' names are the study's own), unless it exists. SQLite then fills the empty file,
/// and gives its WAL and shared-memory files the same mode.
fn create_private(path: &Path) -> Result<(), QueueError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        match std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(QueueError::Study(format!("cannot create the database {}: {e}", path.display()))),
        }
    }
    Ok(())
}

async fn migrate(path: &Path) -> Result<(), QueueError> {
    let mut connection =
        sqlx::SqliteConnection::connect_with(&options(path)?.create_if_missing(true).foreign_keys(false)).await?;
    MIGRATOR.run(&mut connection).await.map_err(|e| QueueError::Database(e.into()))?;
    let dangling: Vec<(String, i64, String)> =
        sqlx::query_as("SELECT \"table\", rowid, parent FROM pragma_foreign_key_check")
            .fetch_all(&mut connection)
            .await?;
    connection.close().await?;
    if let Some((table, rowid, parent)) = dangling.first() {
        return Err(QueueError::Corrupt(format!(
            "{} rows point at missing parents after the migrations, the first: {table} row {rowid} → {parent}",
            dangling.len()
        )));
    }
    Ok(())
}

/// Whether the writer connection may be handed out: not inside a transaction. A transaction
/// whose COMMIT failed on a full disk (SQLITE_FULL, SQLITE_IOERR) has been rolled back by
/// SQLite itself; sqlx's ROLLBACK on dropping it then fails, and the connection goes on counting
/// an open transaction, refusing every later BEGIN ("non-zero transaction depth"). Such a
/// connection is closed (the pool opens a fresh one), so that the queue writes again once space
/// is freed. A rollback still queued on the connection is waited for first (one round trip),
/// only when the count is not zero.
async fn outside_any_transaction(connection: &mut sqlx::SqliteConnection) -> Result<bool, sqlx::Error> {
    if connection.is_in_transaction() {
        connection.ping().await?;
    }
    Ok(!connection.is_in_transaction())
}

impl Store {
    /// Opens (creating if needed) the database at `path` and applies the migrations.
    pub async fn open(path: &Path, settings: QueueSettings) -> Result<Store, QueueError> {
        create_private(path)?;
        migrate(path).await?;
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .acquire_timeout(Duration::from_secs(60))
            .before_acquire(|connection, _| Box::pin(outside_any_transaction(connection)))
            .connect_with(options(path)?)
            .await?;
        let reader = SqlitePoolOptions::new()
            .max_connections(4)
            .acquire_timeout(Duration::from_secs(60))
            .connect_with(options(path)?.read_only(true))
            .await?;
        Ok(Store { writer, reader, settings, path: path.to_path_buf() })
    }

    /// Opens an existing database for reading only (`check`, `export`), beside a running
    /// coordinator if there is one.
    pub async fn open_for_reading(path: &Path) -> Result<Store, QueueError> {
        if !path.is_file() {
            return Err(QueueError::Study(format!("there is no database at {}", path.display())));
        }
        let reader = SqlitePoolOptions::new()
            .max_connections(2)
            .acquire_timeout(Duration::from_secs(60))
            .connect_with(options(path)?.read_only(true))
            .await?;
        let store =
            Store { writer: reader.clone(), reader, settings: QueueSettings::default(), path: path.to_path_buf() };
        store.ready().await?;
        Ok(store)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `error` as [`QueueError::DiskFull`], naming this database, where it is SQLite's
    /// SQLITE_FULL (13) or an I/O error ENOSPC; any other error unchanged.
    pub fn name_full_disk(&self, error: QueueError) -> QueueError {
        let full = match &error {
            QueueError::Database(sqlx::Error::Database(e)) => {
                e.code().is_some_and(|code| code.parse::<i32>().is_ok_and(|c| c & 0xff == 13))
            }
            QueueError::Database(sqlx::Error::Io(e)) => e.raw_os_error() == Some(28),
            _ => false,
        };
        if full {
            QueueError::DiskFull { database: self.path.clone(), detail: error.to_string() }
        } else {
            error
        }
    }

    /// A write transaction holding SQLite's write lock from its first statement.
    pub(crate) async fn begin_write(&self) -> Result<Transaction<'static, Sqlite>, QueueError> {
        Ok(self.writer.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// Whether the database answers and every migration is applied (for `/readyz`, and before a
    /// read-only command reads it).
    pub async fn ready(&self) -> Result<(), QueueError> {
        let applied: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations WHERE success = 1")
            .fetch_one(&self.reader)
            .await?;
        let expected = MIGRATOR.iter().count() as i64;
        if applied < expected {
            return Err(QueueError::Study(format!(
                "{} was written by an older coordinator ({applied} of {expected} schema migrations applied): run \
                 `coordinator migrate --db {}` first (while no coordinator serves it), or serve it with this one",
                self.path.display(),
                self.path.display()
            )));
        }
        Ok(())
    }

    /// How many migrations a database has applied (0 for a file without the table).
    pub async fn applied_migrations(path: &Path) -> Result<usize, QueueError> {
        // Plain options: setting WAL would write to a database still in another journal mode.
        let plain = SqliteConnectOptions::from_str(&format!("sqlite://{}", path.display()))?.read_only(true);
        let mut connection = sqlx::SqliteConnection::connect_with(&plain).await?;
        let table: Option<String> =
            sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'")
                .fetch_optional(&mut connection)
                .await?;
        let applied: i64 = match table {
            Some(_) => {
                sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations WHERE success = 1")
                    .fetch_one(&mut connection)
                    .await?
            }
            None => 0,
        };
        connection.close().await?;
        Ok(applied as usize)
    }

    /// Closes both pools (checkpointing the WAL on the last connection).
    pub async fn close(&self) {
        self.reader.close().await;
        self.writer.close().await;
    }
}
