//! Progress reporting: the callback type the public functions take, and the counter that the
//! parallel passes add their finished work units to.

use std::sync::atomic::{AtomicU64, Ordering};

/// A progress callback: `(done, total)` work units, called from worker threads.
pub type Progress<'a> = Option<&'a (dyn Fn(u64, u64) + Sync)>;

/// Counts work units and reports them.
pub(crate) struct Reporter<'a> {
    callback: Progress<'a>,
    done: AtomicU64,
    total: u64,
}

impl<'a> Reporter<'a> {
    /// A counter of `total` units that reports to `callback` (nothing when it is `None`).
    pub(crate) fn new(callback: Progress<'a>, total: u64) -> Self {
        Self { callback, done: AtomicU64::new(0), total }
    }

    /// Adds `units` finished units and reports the running total.
    pub(crate) fn add(&self, units: u64) {
        if let Some(f) = self.callback {
            let done = self.done.fetch_add(units, Ordering::Relaxed) + units;
            f(done.min(self.total), self.total);
        }
    }

    /// Reports that all the work is done.
    pub(crate) fn finish(&self) {
        if let Some(f) = self.callback {
            f(self.total, self.total);
        }
    }
}
