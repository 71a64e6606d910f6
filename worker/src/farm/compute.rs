//! The compute pool: a rayon thread pool of one thread per slot that runs the simulations.
//!
//! Simulations are minutes of pure CPU; they must never run on the async runtime's threads (the
//! heartbeats would stall and the leases expire) nor on tokio's blocking pool (unbounded: it
//! would not respect the allocation). The lease loop hands out at most one job per slot, so the
//! queue in front of the threads is never longer than the number of free threads.
//!
//! Cancellation: `simulate::run_subject` reports progress through a callback but cannot be told
//! to stop. The callback checks the job's [`CancelFlag`] and, when it is set, unwinds out of the
//! run with a private payload ([`std::panic::resume_unwind`], which skips the panic hook, so
//! nothing is printed); the pool catches it and reports [`TaskEnd::Cancelled`]. The run's state
//! is dropped on the way out; nothing is shared with the async side but the flag.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;

use tokio::sync::oneshot;

/// Set by the async side (lease lost, cancel, drain); polled by the simulation's progress callback.
#[derive(Clone, Debug, Default)]
pub struct CancelFlag(Arc<AtomicBool>);

/// The unwinding payload of a cancelled task.
struct Cancelled;

impl CancelFlag {
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Called from inside a task: leaves it at once if the flag is set.
    pub fn stop_if_cancelled(&self) {
        if self.is_cancelled() {
            resume_unwind(Box::new(Cancelled));
        }
    }
}

/// The beat a running simulation is in (1-based), written by its progress callback on the pool
/// and read by its heartbeats on the async side.
#[derive(Clone, Debug, Default)]
pub struct BeatCounter(Arc<AtomicU32>);

impl BeatCounter {
    pub fn set(&self, beat: u32) {
        self.0.store(beat, Ordering::Relaxed);
    }

    /// The beat, or none before the first report.
    pub fn get(&self) -> Option<u32> {
        Some(self.0.load(Ordering::Relaxed)).filter(|&beat| beat > 0)
    }
}

/// How a task on the pool ended.
#[derive(Debug, PartialEq)]
pub enum TaskEnd<T> {
    Finished(T),
    Cancelled,
    /// A bug: the task panicked; the message, for the failure report.
    Panicked(String),
}

pub struct ComputePool {
    pool: rayon::ThreadPool,
}

impl ComputePool {
    pub fn new(threads: usize) -> ComputePool {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|index| format!("compute-{index}"))
            .build()
            .expect("the operating system starts the compute threads");
        ComputePool { pool }
    }

    /// Queues `work`; the receiver gets how it ended.
    pub fn submit<T: Send + 'static>(
        &self,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> oneshot::Receiver<TaskEnd<T>> {
        let (reply, answer) = oneshot::channel();
        self.pool.spawn(move || {
            let end = match catch_unwind(AssertUnwindSafe(work)) {
                Ok(value) => TaskEnd::Finished(value),
                Err(payload) if payload.is::<Cancelled>() => TaskEnd::Cancelled,
                Err(payload) => TaskEnd::Panicked(panic_message(payload.as_ref())),
            };
            // The job task may have given up waiting (the worker is exiting): nothing to tell.
            let _ = reply.send(end);
        });
        answer
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        text.to_string()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "a panic without a message".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::thread;
    use std::time::{Duration, Instant};

    fn wait<T>(answer: oneshot::Receiver<TaskEnd<T>>) -> TaskEnd<T> {
        answer.blocking_recv().expect("the pool answers")
    }

    #[test]
    fn tasks_run_on_the_pool_threads_and_return_their_value() {
        let pool = ComputePool::new(2);
        let answer = pool.submit(|| thread::current().name().unwrap().to_string());
        let TaskEnd::Finished(name) = wait(answer) else { panic!("the task finishes") };
        assert!(name.starts_with("compute-"), "{name}");
    }

    #[test]
    fn a_set_flag_stops_a_running_task_at_its_next_check() {
        let pool = ComputePool::new(1);
        let flag = CancelFlag::default();
        let inner = flag.clone();
        let started = Instant::now();
        let answer = pool.submit(move || loop {
            inner.stop_if_cancelled();
            thread::sleep(Duration::from_millis(1));
        });
        thread::sleep(Duration::from_millis(30));
        flag.cancel();
        assert_eq!(wait(answer), TaskEnd::<()>::Cancelled);
        assert!(started.elapsed() < Duration::from_secs(5));
        // The thread survives the cancellation and runs the next task.
        assert_eq!(wait(pool.submit(|| 7)), TaskEnd::Finished(7));
    }

    #[test]
    fn a_panicking_task_is_reported_and_the_thread_survives() {
        let pool = ComputePool::new(1);
        let answer = pool.submit(|| -> u8 { panic!("index out of bounds in a test") });
        assert_eq!(wait(answer), TaskEnd::Panicked("index out of bounds in a test".into()));
        assert_eq!(wait(pool.submit(|| 1)), TaskEnd::Finished(1));
    }

    #[test]
    fn the_pool_runs_as_many_tasks_at_once_as_it_has_threads() {
        let pool = ComputePool::new(3);
        let barrier = Arc::new(std::sync::Barrier::new(3));
        let answers: Vec<_> = (0..3)
            .map(|_| {
                let barrier = Arc::clone(&barrier);
                pool.submit(move || barrier.wait().is_leader())
            })
            .collect();
        let leaders = answers.into_iter().map(wait).filter(|e| *e == TaskEnd::Finished(true)).count();
        assert_eq!(leaders, 1, "all three met at the barrier, so they ran at the same time");
    }
}
