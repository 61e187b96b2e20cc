//! The one cancel mechanism of pm-axis: a flag that a long run polls (the simulation loop every inner
//! sample) and that anyone may set, from another thread, a signal handler's thread or a watcher. A
//! cancelled run returns [`crate::Error::Cancelled`] at its next poll. Polling is one relaxed atomic
//! load: it takes no lock and allocates nothing. The same token carries the run's progress (samples done
//! of the total), which the run reports every [`PROGRESS_EVERY`] samples and a watcher may read.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// A run reports its progress every this many samples (one relaxed atomic store).
pub const PROGRESS_EVERY: usize = 4096;

#[derive(Debug, Default)]
struct State {
    cancelled: AtomicBool,
    done: AtomicU64,
    total: AtomicU64,
}

/// A shared cancel flag and progress; clones share them.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<State>);

impl Cancel {
    /// A flag that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the flag: every run polling it stops at its next poll.
    pub fn cancel(&self) {
        self.0.cancelled.store(true, Ordering::Relaxed);
    }

    /// Clears the flag (a session's token, before its next run).
    pub fn reset(&self) {
        self.0.cancelled.store(false, Ordering::Relaxed);
    }

    /// True once [`Cancel::cancel`] was called.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.cancelled.load(Ordering::Relaxed)
    }

    /// `Err(Cancelled)` once the flag is set.
    #[inline]
    pub fn check(&self) -> crate::Result<()> {
        if self.is_cancelled() {
            Err(crate::Error::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The run polling this token has done `done` of its `total` samples.
    #[inline]
    pub fn report(&self, done: usize, total: usize) {
        self.0.total.store(total as u64, Ordering::Relaxed);
        self.0.done.store(done as u64, Ordering::Relaxed);
    }

    /// The fraction of its samples the run has done, in [0, 1]; `None` before it reported any.
    pub fn progress(&self) -> Option<f64> {
        let total = self.0.total.load(Ordering::Relaxed);
        let done = self.0.done.load(Ordering::Relaxed);
        (total > 0).then(|| (done.min(total) as f64) / total as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_shared_by_clones_and_bounded() {
        let c = Cancel::new();
        assert_eq!(c.progress(), None);
        c.clone().report(25, 100);
        assert_eq!(c.progress(), Some(0.25));
        c.report(200, 100);
        assert_eq!(c.progress(), Some(1.0));
    }
}
