//! A one-line progress bar on standard error (indicatif), drawn only when it is a terminal: the
//! fraction of a run done, the beat it is in, the time spent and indicatif's estimate of the
//! time left.

use std::time::Duration;

pub struct RunProgress {
    bar: indicatif::ProgressBar,
}

/// Positions of the bar: a fraction is drawn to 0.1 %.
const STEPS: u64 = 1000;

impl RunProgress {
    pub fn new(label: &str) -> Self {
        let bar = indicatif::ProgressBar::new(STEPS);
        let style = indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:25}] {percent:>3}% {msg} {elapsed_precise} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("#>-");
        bar.set_style(style);
        bar.set_prefix(label.to_string());
        bar.enable_steady_tick(Duration::from_millis(500));
        RunProgress { bar }
    }

    pub fn update(&mut self, fraction: f64) {
        self.bar.set_position((fraction.clamp(0.0, 1.0) * STEPS as f64).round() as u64);
    }

    /// Shows the beat the run is in (`beat 7/11`).
    pub fn set_beat(&mut self, beat: u32, beats: usize) {
        self.bar.set_message(format!("beat {beat}/{beats} "));
    }

    /// Leaves the bar on its last state, on a line of its own.
    pub fn finish(&mut self) {
        if !self.bar.is_finished() {
            self.bar.abandon();
            if !self.bar.is_hidden() {
                eprintln!();
            }
        }
    }
}

impl Drop for RunProgress {
    fn drop(&mut self) {
        self.finish();
    }
}
