//! Wyvill, McPheeters and Wyvill's "soft object" kernel (1986), as a function of q = x², x = r/R:
//! `1 − 4/9 q³ + 17/9 q² − 22/9 q` for x < 1, 0 beyond. Its value is ½ at x = ½, and it meets zero
//! with zero slope at x = 1.

/// The kernel at q = (r/R)², unit strength.
#[inline]
pub(crate) fn value(q: f64) -> f64 {
    if q < 1.0 { 1.0 + q * (-22.0 / 9.0 + q * (17.0 / 9.0 - q * 4.0 / 9.0)) } else { 0.0 }
}

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64) -> f64 {
    if q < 1.0 { -22.0 / 9.0 + q * (34.0 / 9.0 - q * 4.0 / 3.0) } else { 0.0 }
}

/// Where |dk/dx| = |2x k'(x²)| peaks: the root of −60x⁴ + 102x² − 22 = 0 in (0, 1),
/// x² = (102 − √5124)/120, giving max |dk/dx| ≈ 1.5834.
pub(crate) fn peak_slope_x() -> f64 {
    ((102.0 - 5124.0_f64.sqrt()) / 120.0).sqrt()
}
