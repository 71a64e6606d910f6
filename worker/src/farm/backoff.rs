//! Exponential backoff with jitter, for resending results and reaching the coordinator again.
//!
//! Delays double from `initial` up to `cap`; each is then drawn uniformly from [½·d, d] so that a
//! fleet of workers that lost the coordinator at the same moment does not come back in step.

use std::time::Duration;

#[derive(Clone, Debug)]
pub struct Backoff {
    initial: Duration,
    cap: Duration,
    failures: u32,
}

impl Backoff {
    pub fn new(initial: Duration, cap: Duration) -> Self {
        Backoff { initial, cap: cap.max(initial), failures: 0 }
    }

    /// For talking to the coordinator: 0.5 s, 1 s, 2 s, … capped at 30 s.
    pub fn for_coordinator() -> Self {
        Backoff::new(Duration::from_millis(500), Duration::from_secs(30))
    }

    /// The delay before the next try, with `unit` in [0, 1) as the jitter draw (so tests can pin
    /// it); counts one more failure.
    pub fn next_delay_with(&mut self, unit: f64) -> Duration {
        let doubling = 2f64.powi(self.failures.min(30) as i32);
        let ceiling = (self.initial.as_secs_f64() * doubling).min(self.cap.as_secs_f64());
        self.failures = self.failures.saturating_add(1);
        Duration::from_secs_f64(ceiling * (0.5 + 0.5 * unit.clamp(0.0, 1.0)))
    }

    pub fn next_delay(&mut self) -> Duration {
        self.next_delay_with(fastrand::f64())
    }

    /// A success: the next failure starts from `initial` again.
    pub fn reset(&mut self) {
        self.failures = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_double_up_to_the_cap() {
        let mut backoff = Backoff::new(Duration::from_millis(500), Duration::from_secs(4));
        let delays: Vec<f64> = (0..6).map(|_| backoff.next_delay_with(1.0).as_secs_f64()).collect();
        assert_eq!(delays, [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn jitter_stays_between_half_and_the_full_delay() {
        let mut backoff = Backoff::new(Duration::from_secs(2), Duration::from_secs(60));
        assert_eq!(backoff.next_delay_with(0.0), Duration::from_secs(1));
        for _ in 0..100 {
            let mut fresh = Backoff::new(Duration::from_secs(2), Duration::from_secs(60));
            let delay = fresh.next_delay().as_secs_f64();
            assert!((1.0..=2.0).contains(&delay), "{delay}");
        }
    }

    #[test]
    fn a_reset_starts_again_from_the_initial_delay() {
        let mut backoff = Backoff::new(Duration::from_millis(100), Duration::from_secs(10));
        for _ in 0..5 {
            backoff.next_delay_with(1.0);
        }
        backoff.reset();
        assert_eq!(backoff.next_delay_with(1.0), Duration::from_millis(100));
    }

    #[test]
    fn many_failures_do_not_overflow() {
        let mut backoff = Backoff::new(Duration::from_secs(1), Duration::from_secs(30));
        for _ in 0..1000 {
            backoff.next_delay_with(1.0);
        }
        assert_eq!(backoff.next_delay_with(1.0), Duration::from_secs(30));
    }
}
