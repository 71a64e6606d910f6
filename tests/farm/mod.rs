//! The farm's reliability suite: `coordinator serve` and `worker --url` as real processes over
//! loopback, with the faults of the notes (`../shared/notes/farm.md`, "How trusted queues test
//! this") and the invariant checker (`coordinator check`) run on every final database.
//!
//! Every test runs its own coordinator on its own database and port with short lease timings
//! (`harness::FAST_QUEUE`), so expiry takes a second or two, and waits by polling with a
//! deadline. `teeth` shows the suite can fail: the coordinator's test-only faults (a racy claim,
//! an unfenced heartbeat) must be caught.

mod fit_jobs;
pub(crate) mod harness;
mod http;
mod lifecycle;
mod lockstep_batch;
mod raw_api;
mod real_jobs;
mod recovery;
mod soak;
mod spool_faults;
mod teeth;
