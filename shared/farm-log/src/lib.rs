//! The log of pulsefarm's binaries (`coordinator`, `worker`), through `tracing`: events on
//! standard error as text lines (the default) or one JSON object a line (`--log-format json`, for
//! a cluster's log collector), filtered by `RUST_LOG` (default `info`; `RUST_LOG=debug` adds
//! every HTTP request the coordinator answers). Each line goes to a printer the binary chooses, so
//! that a live progress bar is never torn.
//!
//! The events that matter to an operator carry their job and worker as fields (`job`, `worker`):
//! a lease, a result recorded or refused, a failure reported, a job released — in JSON as keys of
//! the line, in text as `job=5 worker="w1"`.

use std::io;

use tracing_subscriber::fmt::MakeWriter;
use tracing_subscriber::EnvFilter;

/// How log lines are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// `2026-12-18T16:00:00.123456Z  INFO message field=value`
    #[default]
    Text,
    /// `{"timestamp":…,"level":"INFO","message":…,"job":…,"worker":…}`
    Json,
}

impl LogFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            LogFormat::Text => "text",
            LogFormat::Json => "json",
        }
    }
}

/// What `RUST_LOG` leaves unsaid: info, and only warnings from the database driver.
const DEFAULT_FILTER: &str = "info,sqlx=warn";

/// Installs the log for this process, each line handed to `print` (without its newline). A
/// `RUST_LOG` that does not parse is refused, naming it.
pub fn init(format: LogFormat, print: fn(&str)) -> Result<(), String> {
    let filter = filter(std::env::var("RUST_LOG").ok().as_deref())?;
    // A second install (a test that runs two commands in one process) keeps the first.
    let _ = tracing::subscriber::set_global_default(subscriber(format, filter, print));
    Ok(())
}

/// The filter of `RUST_LOG`'s directives (the default when unset or empty).
pub fn filter(directives: Option<&str>) -> Result<EnvFilter, String> {
    match directives {
        Some(directives) if !directives.trim().is_empty() => {
            EnvFilter::builder().parse(directives).map_err(|e| format!("RUST_LOG={directives:?}: {e}"))
        }
        _ => Ok(EnvFilter::new(DEFAULT_FILTER)),
    }
}

/// The subscriber that formats and prints the events `filter` lets through.
pub fn subscriber(format: LogFormat, filter: EnvFilter, print: fn(&str)) -> Box<dyn tracing::Subscriber + Send + Sync> {
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_writer(Printer(print)).with_target(false);
    match format {
        LogFormat::Text => Box::new(builder.with_ansi(false).finish()),
        LogFormat::Json => Box::new(builder.json().flatten_event(true).with_current_span(true).finish()),
    }
}

/// Hands each event's text to the binary's printer, one whole line at a time.
struct Printer(fn(&str));

impl<'a> MakeWriter<'a> for Printer {
    type Writer = Line;

    fn make_writer(&'a self) -> Line {
        Line(Vec::new(), self.0)
    }
}

/// One event's text, printed when the formatter is done with it.
struct Line(Vec<u8>, fn(&str));

impl io::Write for Line {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.0.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Drop for Line {
    fn drop(&mut self) {
        let text = String::from_utf8_lossy(&self.0);
        let text = text.trim_end_matches('\n');
        if !text.is_empty() {
            (self.1)(text);
        }
    }
}

/// The standard printer: the line on standard error.
pub fn to_stderr(line: &str) {
    eprintln!("{line}");
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;

    static PRINTED: Mutex<Vec<String>> = Mutex::new(Vec::new());

    fn keep(line: &str) {
        PRINTED.lock().unwrap().push(line.to_string());
    }

    fn printed_by(format: LogFormat, directives: Option<&str>, events: impl FnOnce()) -> Vec<String> {
        let _serial = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
        PRINTED.lock().unwrap().clear();
        tracing::subscriber::with_default(subscriber(format, filter(directives).unwrap(), keep), events);
        PRINTED.lock().unwrap().clone()
    }

    static SERIAL: Mutex<()> = Mutex::new(());

    #[test]
    fn json_lines_carry_the_job_and_the_worker_as_keys() {
        let lines = printed_by(LogFormat::Json, None, || {
            tracing::info!(job = 5, worker = "w1", "leased");
            tracing::debug!("not at info");
        });
        assert_eq!(lines.len(), 1, "{lines:?}");
        let line = &lines[0];
        for key in ["\"level\":\"INFO\"", "\"message\":\"leased\"", "\"job\":5", "\"worker\":\"w1\"", "\"timestamp\":"]
        {
            assert!(line.contains(key), "{key} missing from {line}");
        }
        assert!(!line.ends_with('\n'));
    }

    #[test]
    fn text_lines_are_one_each_with_their_fields() {
        let lines = printed_by(LogFormat::Text, Some("debug"), || {
            tracing::info!(job = 7, "complete");
            tracing::debug!("now shown");
        });
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[0].contains("INFO") && lines[0].contains("complete") && lines[0].contains("job=7"),
            "{}",
            lines[0]
        );
        assert!(!lines[0].contains('\u{1b}'), "no colour codes: {}", lines[0]);
        assert!(lines[1].contains("DEBUG") && lines[1].contains("now shown"));
    }

    #[test]
    fn a_rust_log_that_does_not_parse_is_refused_naming_it() {
        let error = filter(Some("info,[bad")).unwrap_err();
        assert!(error.starts_with("RUST_LOG=\"info,[bad\""), "{error}");
        assert!(filter(Some("")).is_ok() && filter(None).is_ok() && filter(Some("worker=debug")).is_ok());
    }
}
