//! What the CPU can do, asked once, and the one way to reach code that needs it.
//!
//! isotrace's eight-lane paths (the wide BVH's node test, the packet tracer, the renderer's path
//! lanes, the volume mesher's cell classification) use AVX2 and FMA. Running such an instruction
//! on a CPU without it is undefined behaviour, so reaching one must be impossible from safe code
//! that has not checked. This module is the only place in the workspace that asks the CPU
//! (`is_x86_feature_detected!`), once per process, and the only place that can make an [`Avx2`]:
//! a zero-size token whose existence proves both features are present (the pattern of the `pulp`
//! crate and the `std::arch` documentation).
//!
//! Every AVX2 routine takes an [`Avx2`] argument. Its scalar twin sits beside it and takes none; a
//! caller picks with [`Avx2::get`], which returns `None` on CPUs without the features, on other
//! architectures, and when the environment variable `ISOTRACE_SIMD` is `off` (to compare the two
//! paths, or to work around a CPU that misreports itself). An AVX2 routine is a
//! `#[target_feature(enable = "avx2,fma")]` function; its safe entry point calls it inside one
//! `unsafe` block whose only justification is the token it was handed.
//!
//! ```
//! use isotrace_geom::cpu::Avx2;
//! // The token costs nothing to pass around; `None` means every caller takes its scalar path.
//! assert_eq!(std::mem::size_of::<Option<Avx2>>(), 1);
//! ```

use std::sync::OnceLock;

/// Proof that the CPU running this process supports AVX2 and FMA.
///
/// Zero-size and `Copy`; only [`Avx2::get`] makes one, after asking the CPU, so a function that
/// takes an `Avx2` may run AVX2 and FMA instructions. Its private field keeps other code from
/// making one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx2 {
    _proof: (),
}

impl Avx2 {
    /// The token, if the CPU supports AVX2 and FMA and `ISOTRACE_SIMD` is not `off`; asked once
    /// per process, then cached, so it is cheap to call per row or per ray batch.
    #[inline]
    pub fn get() -> Option<Avx2> {
        static DETECTED: OnceLock<Option<Avx2>> = OnceLock::new();
        *DETECTED.get_or_init(|| {
            let disabled = std::env::var("ISOTRACE_SIMD").is_ok_and(|v| v.eq_ignore_ascii_case("off"));
            (!disabled && detect()).then_some(Avx2 { _proof: () })
        })
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_is_stable_and_agrees_with_the_cpu() {
        let first = Avx2::get();
        assert_eq!(first, Avx2::get(), "the answer is cached");
        if std::env::var("ISOTRACE_SIMD").is_ok_and(|v| v.eq_ignore_ascii_case("off")) {
            assert!(first.is_none());
        } else {
            assert_eq!(first.is_some(), detect());
        }
        assert_eq!(std::mem::size_of::<Avx2>(), 0);
    }
}
