//! Murakami and Ichihara's kernel (1986) `(1 − q)²`, q = (r/R)², 0 beyond R.

/// The kernel at q = (r/R)², unit strength.
#[inline]
pub(crate) fn value(q: f64) -> f64 {
    if q < 1.0 { (1.0 - q) * (1.0 - q) } else { 0.0 }
}

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64) -> f64 {
    if q < 1.0 { -2.0 * (1.0 - q) } else { 0.0 }
}

/// Where |dk/dx| = 4x(1 − x²) peaks: x = 1/√3, giving 1.5396.
pub(crate) fn peak_slope_x() -> f64 {
    1.0 / 3.0_f64.sqrt()
}
