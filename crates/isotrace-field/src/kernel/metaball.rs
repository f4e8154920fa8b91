//! Nishimura et al.'s piecewise-quadratic "metaball" kernel (1985), as a function of q = x², x = r/R:
//! `1 − 3q` for x < 1/3, `3/2 (1 − x)²` for 1/3 ≤ x < 1, 0 beyond.
//! (Some course code calls this kernel "Blinn's"; it is Nishimura's.)

/// The kernel at q = (r/R)², unit strength.
#[inline]
pub(crate) fn value(q: f64) -> f64 {
    if q < 1.0 / 9.0 {
        1.0 - 3.0 * q
    } else if q < 1.0 {
        let x = q.sqrt();
        1.5 * (1.0 - x) * (1.0 - x)
    } else {
        0.0
    }
}

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64) -> f64 {
    if q < 1.0 / 9.0 {
        -3.0
    } else if q < 1.0 {
        let x = q.sqrt();
        -1.5 * (1.0 - x) / x
    } else {
        0.0
    }
}

/// Where |dk/dx| peaks: x = 1/3, where both pieces have slope 2.
pub(crate) const PEAK_SLOPE_X: f64 = 1.0 / 3.0;
