//! Progress bars on standard error (indicatif), drawn only on a terminal, and the log lines that
//! arrive while one is drawn printed above it rather than across it ([`print_line`], which
//! [`crate::log`] uses).

use std::sync::Mutex;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// The bar being drawn, if any: where [`print_line`] sends its lines.
static ACTIVE: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// A bar of `done`/`total` items with a message after it; unregistered and left on its last
/// state when dropped.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// `template`: indicatif's (`{bar}`, `{pos}`, `{len}`, `{msg}`, `{elapsed}`, `{eta}`, …).
    pub fn new(template: &str) -> Progress {
        let bar = ProgressBar::new(0);
        let style = ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("#>-");
        bar.set_style(style);
        bar.enable_steady_tick(Duration::from_millis(500));
        *ACTIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(bar.clone());
        Progress { bar }
    }

    /// Whether the bar is drawn (standard error is a terminal).
    pub fn is_drawn(&self) -> bool {
        !self.bar.is_hidden()
    }

    /// `done` of `total`; the first call sets where the bar starts, so the ETA counts only the
    /// items done while it is drawn (a resumed run's earlier items do not speed it up).
    pub fn set(&self, done: u64, total: u64) {
        let first = self.bar.length() == Some(0) && self.bar.position() == 0;
        self.bar.set_length(total);
        self.bar.set_position(done);
        if first {
            self.bar.reset_eta();
        }
    }

    pub fn set_message(&self, message: String) {
        self.bar.set_message(message);
    }

    /// Leaves the bar on its last state, on a line of its own; what follows prints below it.
    pub fn finish(&self) {
        *ACTIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = None;
        if !self.bar.is_finished() {
            self.bar.abandon();
            if !self.bar.is_hidden() {
                // indicatif leaves the cursor at the end of the bar's line.
                eprintln!();
            }
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

/// One line on standard error: above the bar being drawn, if there is one.
pub fn print_line(line: &str) {
    let active = ACTIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    match active.as_ref() {
        Some(bar) if !bar.is_hidden() => bar.println(line),
        _ => eprintln!("{line}"),
    }
}
