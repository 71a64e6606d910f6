//! The worker's log: one `tracing` event per happening (text or JSON lines on standard error,
//! `farm-log`), and a per-job tail.
//!
//! Operators read these lines in `journalctl`, Slurm output files or `kubectl logs`: one line
//! per lease, completion and failure, each with its job and worker as fields (`job`, `worker`).
//! The tail of a job's own lines goes with its failure report, so the dashboard shows what
//! happened on the worker.

use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use protocol::farm::MAX_LOG_TAIL_BYTES;

/// One event of the worker's own (not of a job).
pub fn log_line(message: &str) {
    tracing::info!("{message}");
}

/// An error that ends the worker (a configuration it cannot use), at ERROR level.
pub fn log_error(message: &str) {
    tracing::error!("{message}");
}

/// A job's log: every line is also an event with the job and the worker as fields.
#[derive(Clone, Debug, Default)]
pub struct JobLog {
    lines: Arc<Mutex<Vec<String>>>,
    /// The job and the worker the events name (none in tests that need no names).
    names: Option<(i64, Arc<str>)>,
}

impl JobLog {
    /// The log of job `job` on worker `worker`.
    pub fn for_job(job: i64, worker: &str) -> JobLog {
        JobLog { lines: Arc::default(), names: Some((job, Arc::from(worker))) }
    }

    pub fn line(&self, message: &str) {
        match &self.names {
            Some((job, worker)) => tracing::info!(job = *job, worker = &**worker, "{message}"),
            None => tracing::info!("{message}"),
        }
        let stamped = format!("{} {message}", humantime::format_rfc3339_seconds(SystemTime::now()));
        self.lines.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).push(stamped);
    }

    /// The last lines of the job, at most the coordinator's log-tail limit.
    pub fn tail(&self) -> String {
        let lines = self.lines.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        tail_of(&lines.join("\n"), MAX_LOG_TAIL_BYTES)
    }
}

/// The end of `text`, at most `limit` bytes, cut at a character boundary.
pub fn tail_of(text: &str, limit: usize) -> String {
    if text.len() <= limit {
        return text.to_string();
    }
    let mut start = text.len() - limit;
    while !text.is_char_boundary(start) {
        start += 1;
    }
    text[start..].to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_keeps_the_end_and_whole_characters() {
        assert_eq!(tail_of("abc", 10), "abc");
        assert_eq!(tail_of("abcdef", 3), "def");
        // "é" is two bytes: a cut inside it moves forward to the next character.
        assert_eq!(tail_of("aébc", 4), "ébc");
        assert_eq!(tail_of("aébc", 3), "bc");
    }

    #[test]
    fn a_job_log_tail_fits_the_coordinators_limit() {
        let log = JobLog::default();
        for i in 0..400 {
            log.lines.lock().unwrap().push(format!("line {i} {}", "x".repeat(40)));
        }
        let tail = log.tail();
        assert!(tail.len() <= MAX_LOG_TAIL_BYTES);
        assert!(tail.ends_with(&format!("line 399 {}", "x".repeat(40))));
    }
}
