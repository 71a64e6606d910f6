//! # coordinator — the farm's job queue and HTTP API
//!
//! Brief overview. [`queue`] is the job queue on SQLite: a [`queue::Store`] (WAL, one writer
//! connection, migrations from `migrations/`) and one function per operation — create the study,
//! lease, heartbeat, complete, fail, release, cancel, reap — each taking a [`queue::Clock`] read
//! after the write lock is held, so tests pass a fixed instant and never sleep; the read-only
//! views and the invariant checker read beside it.

pub mod queue;
