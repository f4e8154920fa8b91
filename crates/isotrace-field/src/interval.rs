//! Closed real intervals, the currency of the field bounds: `value_bounds(box)` of a field node is
//! an [`Interval`] that contains the node's value at every point of the box (interval arithmetic,
//! Snyder 1992; Lipschitz bounds, Hart 1996).

/// The closed interval `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The lower end.
    pub lo: f64,
    /// The upper end.
    pub hi: f64,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// `[v, v]`.
    pub const fn point(v: f64) -> Self {
        Self { lo: v, hi: v }
    }

    /// `[center − radius, center + radius]`.
    pub fn around(center: f64, radius: f64) -> Self {
        Self { lo: center - radius, hi: center + radius }
    }

    /// True when `v` lies in the interval.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// `c − self`.
    pub fn subtracted_from(self, c: f64) -> Self {
        Self { lo: c - self.hi, hi: c - self.lo }
    }

    /// `self · s` for s ≥ 0.
    pub fn scaled(self, s: f64) -> Self {
        debug_assert!(s >= 0.0);
        Self { lo: self.lo * s, hi: self.hi * s }
    }

    /// The image under a function that is non-decreasing in both arguments.
    pub fn monotone2(a: Self, b: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self { lo: f(a.lo, b.lo), hi: f(a.hi, b.hi) }
    }

    /// True when the interval is entirely above zero: the box is surely outside the solid.
    pub fn is_positive(&self) -> bool {
        self.lo > 0.0
    }

    /// True when the interval is entirely at or below zero: the box is surely inside the solid.
    pub fn is_nonpositive(&self) -> bool {
        self.hi <= 0.0
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;

    /// `−[lo, hi] = [−hi, −lo]`.
    fn neg(self) -> Interval {
        Interval { lo: -self.hi, hi: -self.lo }
    }
}
