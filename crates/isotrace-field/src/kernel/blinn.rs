//! Blinn's "blobby molecule" Gaussian (1982), `e^(−b r²/R²)`, truncated at the support radius R and
//! offset and rescaled to stay continuous there: `k(q) = (e^(−b q) − e^(−b)) / (1 − e^(−b))`,
//! q = (r/R)². With the default blobbiness b = 8 the truncation removes less than 0.04% of the peak,
//! so this is Blinn's `a·e^(−b' r²)` (b' = b/R²) to within that.

/// The kernel at q = (r/R)², unit strength, blobbiness `b`.
#[inline]
pub(crate) fn value(q: f64, b: f64) -> f64 {
    if q < 1.0 {
        let floor = (-b).exp();
        ((-b * q).exp() - floor) / (1.0 - floor)
    } else {
        0.0
    }
}

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64, b: f64) -> f64 {
    if q < 1.0 { -b * (-b * q).exp() / (1.0 - (-b).exp()) } else { 0.0 }
}

/// Where |dk/dx| = 2bx e^(−b x²)/(1 − e^(−b)) peaks: x = 1/√(2b), or the support edge when b < ½.
pub(crate) fn peak_slope_x(b: f64) -> f64 {
    (1.0 / (2.0 * b)).sqrt().min(1.0)
}
