//! The counting global allocator: every allocation of the process goes through [`Counting`], which
//! forwards it to the system allocator and keeps the bytes live, their peak and the largest single
//! request since [`measure`] began. While a measurement runs with a limit, a request that is larger
//! than the limit, or that would lift the live bytes above the baseline by more than the limit, is
//! refused (the allocator returns null, which Rust turns into an abort, so libFuzzer records the
//! input as a crash at the very allocation) after one line on standard error that names the sizes.
//!
//! The counters are process-wide atomics, so allocations made on other threads (rayon's workers in
//! the scene target) count too. libFuzzer's own allocations are C++ `malloc` calls that do not go
//! through Rust's global allocator and are not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicIsize, AtomicUsize, Ordering::Relaxed};

/// Bytes allocated and not yet freed, over the whole process (signed: a measurement may free
/// memory allocated before it began).
static LIVE: AtomicIsize = AtomicIsize::new(0);
/// The highest value of [`LIVE`] since the measurement began.
static PEAK: AtomicIsize = AtomicIsize::new(0);
/// The largest single request since the measurement began.
static LARGEST: AtomicUsize = AtomicUsize::new(0);
/// Whether a limit is being enforced.
static LIMITED: AtomicBool = AtomicBool::new(false);
/// [`LIVE`] when the measurement began.
static BASELINE: AtomicIsize = AtomicIsize::new(0);
/// The limit, in bytes, on one request and on the growth of the live bytes over the baseline.
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);
/// The size of the first request refused during the measurement (0: none).
static REFUSED: AtomicUsize = AtomicUsize::new(0);

/// The allocator: the system allocator with counters.
pub struct Counting;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// What one measurement saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Usage {
    /// The most bytes live at once above what was live when the measurement began.
    pub peak: usize,
    /// The largest single allocation (or reallocation's new size) requested.
    pub largest: usize,
    /// The size of a request the limit refused, if one was.
    pub refused: Option<usize>,
}

/// Runs `f` and returns its result with the memory it used; with `limit`, refuses (see the module
/// page) any request that would break it. One measurement runs at a time (a lock holds others
/// back); allocations on other threads while it runs count as its own.
pub fn measure<T>(limit: Option<usize>, f: impl FnOnce() -> T) -> (T, Usage) {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let live = LIVE.load(Relaxed);
    BASELINE.store(live, Relaxed);
    PEAK.store(live, Relaxed);
    LARGEST.store(0, Relaxed);
    REFUSED.store(0, Relaxed);
    LIMIT.store(limit.unwrap_or(usize::MAX), Relaxed);
    LIMITED.store(limit.is_some(), Relaxed);
    let out = f();
    LIMITED.store(false, Relaxed);
    let peak = (PEAK.load(Relaxed) - live).max(0) as usize;
    let refused = REFUSED.load(Relaxed);
    (out, Usage { peak, largest: LARGEST.load(Relaxed), refused: (refused > 0).then_some(refused) })
}

/// Whether a request of `size` bytes may go ahead under the current limit; says why not on
/// standard error (without allocating) when it may not.
fn admit(size: usize) -> bool {
    // a panic's message and backtrace may allocate what they need: the input has failed already
    if !LIMITED.load(Relaxed) || std::thread::panicking() {
        return true;
    }
    let limit = LIMIT.load(Relaxed);
    let growth = (LIVE.load(Relaxed) - BASELINE.load(Relaxed)).max(0) as usize;
    if size <= limit && growth.saturating_add(size) <= limit {
        return true;
    }
    if REFUSED.compare_exchange(0, size, Relaxed, Relaxed).is_ok() {
        let mut line = Line::default();
        line.push(b"isotrace-fuzz: refused an allocation of ");
        line.number(size);
        line.push(b" bytes with ");
        line.number(growth);
        line.push(b" bytes already live for this input: the bound is ");
        line.number(limit);
        line.push(b" bytes\n");
        let _ = std::io::stderr().write_all(line.as_bytes());
    }
    false
}

/// Counts `size` new bytes live (negative: freed).
fn count(size: isize) {
    let live = LIVE.fetch_add(size, Relaxed) + size;
    PEAK.fetch_max(live, Relaxed);
}

// SAFETY: every method forwards its arguments unchanged to `System`, which implements
// `GlobalAlloc`, and returns what `System` returned (or null, which `alloc` may always return);
// the counters do not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Relaxed);
        if !admit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract for `layout`.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Relaxed);
        if !admit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by this allocator, that is by `System`, with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        count(-(layout.size() as isize));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Relaxed);
        if new_size > layout.size() && !admit(new_size - layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: the caller upholds `GlobalAlloc::realloc`'s contract; `ptr` came from `System`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            count(new_size as isize - layout.size() as isize);
        }
        p
    }
}

/// A line of text built on the stack, for messages from inside the allocator.
struct Line {
    bytes: [u8; 200],
    len: usize,
}

impl Default for Line {
    fn default() -> Self {
        Line { bytes: [0; 200], len: 0 }
    }
}

impl Line {
    fn push(&mut self, text: &[u8]) {
        let n = text.len().min(self.bytes.len() - self.len);
        self.bytes[self.len..self.len + n].copy_from_slice(&text[..n]);
        self.len += n;
    }

    fn number(&mut self, mut n: usize) {
        let mut digits = [0u8; 20];
        let mut k = digits.len();
        loop {
            k -= 1;
            digits[k] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                break;
            }
        }
        self.push(&digits[k..]);
    }

    fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measurement_sees_the_peak_and_the_largest_request() {
        let (len, usage) = measure(None, || {
            let a = vec![1u8; 10_000];
            let b = vec![2u8; 30_000];
            drop(a);
            let c = vec![3u8; 5_000];
            b.len() + c.len()
        });
        assert_eq!(len, 35_000);
        assert!((40_000..41_000).contains(&usage.peak), "{usage:?}");
        assert_eq!(usage.largest, 30_000);
        assert_eq!(usage.refused, None);
    }

    #[test]
    fn a_limit_refuses_what_would_break_it_and_only_that() {
        // try_reserve reports the refusal as an error instead of aborting
        let (outcome, usage) = measure(Some(100_000), || {
            let mut small: Vec<u8> = Vec::new();
            let fits = small.try_reserve_exact(60_000).is_ok();
            let mut big: Vec<u8> = Vec::new();
            let refused = big.try_reserve_exact(50_000).is_err();
            (fits, refused)
        });
        assert_eq!(outcome, (true, true), "60 000 fit, 60 000 + 50 000 did not");
        assert_eq!(usage.refused, Some(50_000));
        let (ok, usage) = measure(Some(100_000), || Vec::<u8>::new().try_reserve_exact(90_000).is_ok());
        assert!(ok && usage.refused.is_none(), "a new measurement starts from its own baseline");
    }

    #[test]
    fn numbers_are_written_in_decimal() {
        let mut line = Line::default();
        line.number(0);
        line.push(b" ");
        line.number(18_446_744_073_709_551_615);
        assert_eq!(line.as_bytes(), b"0 18446744073709551615");
    }
}
