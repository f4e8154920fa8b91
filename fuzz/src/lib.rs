//! The shared half of isotrace's fuzz targets (`fuzz_targets/*.rs`, run by cargo-fuzz and
//! libFuzzer; see `fuzz/README.md`). Each target hands its input to one function here, which runs
//! the real reader on it and checks the target's contract:
//!
//! - the reader returns `Ok` or `Err`, never panics or aborts (libFuzzer records a panic as a
//!   crash, since `libfuzzer-sys` aborts on panic);
//! - what it accepts is sound: a mesh passes [`isotrace_mesh::Mesh::validate`] and survives a round
//!   trip through its format's writer bit for bit, a film has the asked-for size, a scene's field
//!   evaluates, bounds and meshes without panicking, animation keys pose the scene as documented;
//! - its allocations stay under a [`Bound`], a stated multiple of the input's length plus a
//!   constant, on both the largest single request and the peak of live bytes (the counting global
//!   allocator of [`alloc`] measures both and refuses a request past the bound);
//! - it runs within libFuzzer's `-timeout` (set by `scripts/fuzz.sh`; see the README).
//!
//! The bounds are constants beside each target's function, each with its reasoning. Setting
//! `ISOTRACE_FUZZ_REPORT=1` prints every input's length, peak, largest request and bound, which is
//! how the constants were checked against what the readers really use, and what each input was:
//! accepted, or refused with which message.

pub mod alloc;
pub mod animation;
pub mod draw;
pub mod mesh;
pub mod render_files;
pub mod scene;

use std::sync::OnceLock;

/// A limit on memory in bytes: `per_byte` × the input's length + `constant`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bound {
    /// Bytes allowed per byte of input.
    pub per_byte: usize,
    /// Bytes allowed whatever the input (fixed costs: messages, headers, small tables).
    pub constant: usize,
}

impl Bound {
    /// `per_byte` × length + `constant`.
    pub const fn new(per_byte: usize, constant: usize) -> Self {
        Bound { per_byte, constant }
    }

    /// The limit for an input of `len` bytes.
    pub fn limit(&self, len: usize) -> usize {
        self.per_byte.saturating_mul(len).saturating_add(self.constant)
    }
}

/// What a reader made of an input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// It was read (and passed the target's checks).
    Accepted,
    /// It was refused with this error message.
    Refused(String),
}

impl Outcome {
    /// `Refused` with the error's message, which must say something.
    pub fn refused(error: impl std::fmt::Display) -> Outcome {
        let message = error.to_string();
        assert!(!message.trim().is_empty(), "an error without a message");
        Outcome::Refused(message)
    }

    /// The outcome, printed first when `ISOTRACE_FUZZ_REPORT` is set (so that a replayed input
    /// says what the reader made of it).
    pub fn told(self, what: &str) -> Outcome {
        if report() {
            match &self {
                Outcome::Accepted => eprintln!("isotrace-fuzz {what}: accepted"),
                Outcome::Refused(message) => eprintln!("isotrace-fuzz {what}: refused: {message}"),
            }
        }
        self
    }
}

/// Whether `ISOTRACE_FUZZ_REPORT` asks for a line of memory figures per input.
fn report() -> bool {
    static REPORT: OnceLock<bool> = OnceLock::new();
    *REPORT.get_or_init(|| std::env::var_os("ISOTRACE_FUZZ_REPORT").is_some_and(|v| v != "0"))
}

/// Runs `f`, the reading of an input of `len` bytes by `what`, under `bound`; panics (a crash for
/// libFuzzer) when it allocated more than the bound allows. A single request past the bound is
/// refused at once (see [`alloc`]), so the input usually aborts inside the reader, at the
/// allocation; this catches the refusals that the reader turned into errors (`try_reserve`).
pub fn bounded<T>(what: &str, len: usize, bound: Bound, f: impl FnOnce() -> T) -> T {
    let limit = bound.limit(len);
    let report = report();
    let (out, usage) = alloc::measure(Some(limit), f);
    if report {
        eprintln!(
            "isotrace-fuzz {what}: {len} bytes in, peak {} bytes live, largest request {}, bound {limit} ({:.1} x input)",
            usage.peak,
            usage.largest,
            usage.peak as f64 / len.max(1) as f64
        );
    }
    if let Some(size) = usage.refused {
        panic!("{what}: a request of {size} bytes was refused for a {len}-byte input, whose bound is {limit} bytes");
    }
    assert!(
        usage.peak <= limit && usage.largest <= limit,
        "{what}: a {len}-byte input used {} bytes at its peak (largest request {}), past its bound of {limit}",
        usage.peak,
        usage.largest
    );
    out
}

/// Builds rayon's global pool with one thread, once: the fuzzer runs two targets at a time on two
/// cores, and one thread keeps every input's work in the same order.
pub fn one_thread() {
    static POOL: OnceLock<()> = OnceLock::new();
    POOL.get_or_init(|| {
        // an error means a pool exists already, which is as good
        let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    });
}
