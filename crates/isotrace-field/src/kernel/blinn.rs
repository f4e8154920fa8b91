//! Blinn's "blobby molecule" Gaussian (1982), `e^(−b r²/R²)`, truncated at the support radius R and
//! offset and rescaled to stay continuous there: `k(q) = (e^(−b q) − e^(−b)) / (1 − e^(−b))`,
//! q = (r/R)². With the default blobbiness b = 8 the truncation removes less than 0.04% of the peak,
//! so this is Blinn's `a·e^(−b' r²)` (b' = b/R²) to within that.

/// The kernel at q = (r/R)², unit strength, blobbiness `b`.
#[inline]
pub(crate) fn value(q: f64, b: f64) -> f64 {
    if q < 1.0 {
        if b < SMALL_BLOBBINESS {
            // (e^(−bq) − 1 − (e^(−b) − 1)) / (1 − e^(−b)): 1 − e^(−b) loses its digits as b → 0
            // (it is 0 below 1.1e-16, and the kernel was 0 / 0); e^x − 1 keeps them, and the
            // kernel tends to 1 − q
            let below = -(-b).exp_m1();
            return ((-b * q).exp_m1() + below) / below;
        }
        let floor = (-b).exp();
        ((-b * q).exp() - floor) / (1.0 - floor)
    } else {
        0.0
    }
}

/// Below this blobbiness the kernel is computed with `exp_m1` (above it, as it always was: the
/// same bits); at 1e-3, 1 − e^(−b) has lost 3 of its 16 digits to the cancellation.
const SMALL_BLOBBINESS: f64 = 1e-3;

/// dk/dq at q.
#[inline]
pub(crate) fn derivative(q: f64, b: f64) -> f64 {
    if q >= 1.0 {
        0.0
    } else if b < SMALL_BLOBBINESS {
        -b * (-b * q).exp() / -(-b).exp_m1()
    } else {
        -b * (-b * q).exp() / (1.0 - (-b).exp())
    }
}

/// Where |dk/dx| = 2bx e^(−b x²)/(1 − e^(−b)) peaks: x = 1/√(2b), or the support edge when b < ½.
pub(crate) fn peak_slope_x(b: f64) -> f64 {
    (1.0 / (2.0 * b)).sqrt().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_blobbiness_tends_to_the_linear_falloff() {
        // as b → 0, (e^(−bq) − e^(−b)) / (1 − e^(−b)) → 1 − q and its derivative → −1; below
        // 1.1e-16 the old form was 0 / 0
        for b in [1e-4, 1e-10, 1e-16, 1e-150, 1e-300, f64::MIN_POSITIVE] {
            for q in [0.0, 0.25, 0.5, 0.999] {
                let (k, dk) = (value(q, b), derivative(q, b));
                assert!((k - (1.0 - q)).abs() < 1e-3, "b {b}, q {q}: {k}");
                assert!((dk + 1.0).abs() < 1e-3, "b {b}, q {q}: {dk}");
            }
        }
        // across the switch the two forms agree
        for q in [0.0, 0.3, 0.9] {
            let (below, above) = (value(q, SMALL_BLOBBINESS * (1.0 - 1e-12)), value(q, SMALL_BLOBBINESS));
            assert!((below - above).abs() < 1e-9, "q {q}: {below} {above}");
        }
    }
}
