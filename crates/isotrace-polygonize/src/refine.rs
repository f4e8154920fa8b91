//! Refinement of an edge vertex on the true field: the root of φ along a lattice edge, found by
//! Newton's method safeguarded by bisection (the hybrid of Numerical Recipes' `rtsafe`; Press et
//! al. 2007, §9.4), started from the linear interpolation of marching cubes (Lorensen and Cline
//! 1987), so that a vertex lies on the surface to a chosen tolerance rather than where the
//! straight line between two samples crosses zero.
//!
//! The sign change is bracketed by [lo, hi] ⊂ [0, 1], the end at t = 0 carrying the sign of the
//! edge's first lattice point (as sampled, so the bracket agrees with the mesh's topology). Every
//! evaluation narrows the bracket; a Newton step that would leave it, or that has no slope, is
//! replaced by the bracket's midpoint. The result never leaves the edge.

use crate::Refinement;

/// The refined fraction along an edge of `length` (world units): `eval(t)` gives φ and dφ/dt at
/// fraction t, `t0` is the starting guess, `inside_at_0` whether the edge's start is inside
/// (φ ≤ 0). Returns a t in [0, 1].
pub(crate) fn refine_root(
    eval: impl Fn(f64) -> (f64, f64),
    t0: f64,
    inside_at_0: bool,
    length: f64,
    r: &Refinement,
) -> f64 {
    // the tolerance as a fraction of the edge
    let tol = r.tolerance / length;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut t = if t0.is_finite() { t0.clamp(0.0, 1.0) } else { 0.5 };
    for _ in 0..r.max_iterations {
        let (v, dv) = eval(t);
        if v == 0.0 {
            return t;
        }
        if v.is_nan() {
            // no information here: keep to the bracket
            t = 0.5 * (lo + hi);
            continue;
        }
        if (v <= 0.0) == inside_at_0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - v / dv;
        if newton.is_finite() && newton > lo && newton < hi {
            if (newton - t).abs() <= tol {
                return newton;
            }
            t = newton;
        } else {
            t = 0.5 * (lo + hi);
        }
        if hi - lo <= tol {
            return 0.5 * (lo + hi);
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refinement(tolerance: f64) -> Refinement {
        Refinement { tolerance, max_iterations: 60 }
    }

    #[test]
    fn newton_converges_on_a_smooth_root() {
        // φ(t) = t³ + t − 0.5, root near 0.4238; inside (φ ≤ 0) at t = 0
        let f = |t: f64| (t * t * t + t - 0.5, 3.0 * t * t + 1.0);
        let root = 0.423_853_799_069_838_5;
        let t = refine_root(f, 0.25, true, 1.0, &refinement(1e-14));
        assert!((t - root).abs() < 1e-13, "{t}");
        // a long edge: the tolerance is in world units
        let t = refine_root(f, 0.25, true, 1000.0, &refinement(1e-9));
        assert!((t - root).abs() * 1000.0 < 1e-9, "{t}");
    }

    #[test]
    fn steps_that_leave_the_bracket_bisect_instead() {
        // atan: Newton from far out overshoots; the bracket keeps it on the edge
        let f = |t: f64| ((10.0 * (t - 0.9)).atan(), 10.0 / (1.0 + 100.0 * (t - 0.9) * (t - 0.9)));
        let t = refine_root(f, 0.05, true, 1.0, &refinement(1e-12));
        assert!((t - 0.9).abs() < 1e-11, "{t}");
        // no slope at all (a step function's flat parts): pure bisection
        let g = |t: f64| (if t < 0.3 { -1.0 } else { 1.0 }, 0.0);
        let t = refine_root(g, 0.5, true, 1.0, &refinement(1e-10));
        assert!((t - 0.3).abs() < 1e-10, "{t}");
    }

    #[test]
    fn the_result_stays_on_the_edge() {
        // the field disagrees with the sampled signs (no root in [0, 1]): the vertex goes to the end
        // where the sampled sign change would be
        let f = |t: f64| (t + 0.5, 1.0);
        let t = refine_root(f, 0.5, true, 1.0, &refinement(1e-9));
        assert!((0.0..1e-8).contains(&t), "{t}");
        // outside at the start, decreasing
        let g = |t: f64| (0.7 - t, -1.0);
        assert!((refine_root(g, 0.1, false, 1.0, &refinement(1e-12)) - 0.7).abs() < 1e-12);
        // NaN starts and values do not escape either
        let h = |t: f64| if t > 0.6 { (f64::NAN, f64::NAN) } else { (t - 0.4, 1.0) };
        let t = refine_root(h, f64::NAN, true, 1.0, &refinement(1e-9));
        assert!((t - 0.4).abs() < 1e-8, "{t}");
    }

    #[test]
    fn a_zero_value_is_the_root() {
        let f = |t: f64| (if t == 0.25 { 0.0 } else { t - 0.25 }, 1.0);
        assert_eq!(refine_root(f, 0.25, true, 1.0, &refinement(1e-12)), 0.25);
    }

    #[test]
    fn the_iteration_limit_holds() {
        use std::cell::Cell;
        let calls = Cell::new(0);
        let f = |t: f64| {
            calls.set(calls.get() + 1);
            (if t < 0.123_456 { -1.0 } else { 1.0 }, 0.0)
        };
        refine_root(f, 0.5, true, 1.0, &Refinement { tolerance: 1e-15, max_iterations: 5 });
        assert_eq!(calls.get(), 5);
    }
}
