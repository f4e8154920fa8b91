//! The cubic kernel `(1 − q)³`, q = (r/R)², 0 beyond R: C² at the support boundary; the kernel of
//! the segment-tracing paper's benchmark scenes.

/// The kernel at q = (r/R)², unit strength.
#[inline]
pub(crate) fn value(q: f64) -> f64 {
    if q < 1.0 {
        let t = 1.0 - q;
        t * t * t
    } else {
        0.0
    }
}

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64) -> f64 {
    if q < 1.0 {
        let t = 1.0 - q;
        -3.0 * t * t
    } else {
        0.0
    }
}

/// Where |dk/dx| = 6x(1 − x²)² peaks: x = 1/√5, giving 1.7173.
pub(crate) fn peak_slope_x() -> f64 {
    1.0 / 5.0_f64.sqrt()
}
