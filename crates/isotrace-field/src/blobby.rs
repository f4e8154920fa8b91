//! The blobby field: the sum F = Σ aᵢ kᵢ(d²(p, skeletonᵢ), Rᵢ) of skeletal primitives, with a
//! threshold τ; the solid is where F ≥ τ (Blinn 1982, Wyvill et al. 1986, Bloomenthal 1997).
//!
//! Evaluation goes through a uniform grid over the supports ([`crate::index`]), so a point visits
//! only the primitives that can reach it; the index is built on first use after a change. Queries
//! along rays and boxes go through any acceleration structure of `isotrace-accel` over the same
//! supports ([`Blobby::support_index`], [`crate::SupportIndex`]).
//! As an operand of constructive geometry the blobby field enters as φ = τ − F, negative inside.
//!
//! ```
//! use isotrace_field::{Blobby, Kernel};
//! use isotrace_geom::Point3;
//! let mut f = Blobby::new(0.5);
//! f.add_ball(Point3::ZERO, 1.0, 1.0, Kernel::SoftObject);
//! assert!((f.sum(Point3::new(0.5, 0.0, 0.0)) - 0.5).abs() < 1e-12); // Wyvill: ½ at R/2
//! ```

use crate::index::SupportGrid;
use crate::{Interval, Kernel, Primitive};
use isotrace_geom::{Aabb, Point3, Vector3};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Points per parallel task in batch evaluation.
const BATCH_CHUNK: usize = 4096;

/// A sum of skeletal primitives with a threshold.
#[derive(Debug, Default)]
pub struct Blobby {
    primitives: Vec<Primitive>,
    threshold: f64,
    index: OnceLock<SupportGrid>,
}

impl Clone for Blobby {
    fn clone(&self) -> Self {
        Self { primitives: self.primitives.clone(), threshold: self.threshold, index: self.index.clone() }
    }
}

impl PartialEq for Blobby {
    fn eq(&self, other: &Self) -> bool {
        self.primitives == other.primitives && self.threshold == other.threshold
    }
}

impl Blobby {
    /// An empty field with threshold τ (the surface is F = τ, inside F ≥ τ).
    pub fn new(threshold: f64) -> Self {
        Self { primitives: Vec::new(), threshold, index: OnceLock::new() }
    }

    /// A field of these primitives.
    pub fn from_primitives(threshold: f64, primitives: Vec<Primitive>) -> Self {
        Self { primitives, threshold, index: OnceLock::new() }
    }

    /// The threshold τ.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Changes the threshold τ.
    pub fn set_threshold(&mut self, threshold: f64) {
        self.threshold = threshold;
    }

    /// The primitives, in the order they were added.
    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// Adds a primitive.
    pub fn push(&mut self, primitive: Primitive) {
        self.primitives.push(primitive);
        self.index = OnceLock::new();
    }

    /// Adds a ball.
    pub fn add_ball(&mut self, center: Point3, radius: f64, strength: f64, kernel: Kernel) {
        self.push(Primitive::ball(center, radius, strength, kernel));
    }

    /// Adds a segment.
    pub fn add_segment(&mut self, start: Point3, end: Point3, radius: f64, strength: f64, kernel: Kernel) {
        self.push(Primitive::segment(start, end, radius, strength, kernel));
    }

    /// Replaces the primitives (for animation), keeping the threshold.
    pub fn set_primitives(&mut self, primitives: Vec<Primitive>) {
        self.primitives = primitives;
        self.index = OnceLock::new();
    }

    /// The uniform grid over the supports that evaluation goes through (built now if it was not
    /// yet): cells list the primitives (by index into [`Blobby::primitives`]) whose support may
    /// reach them. `None` for no primitives, or where the grid could not be built (then every
    /// primitive is a candidate everywhere). For callers that copy the index elsewhere (a GPU buffer).
    pub fn support_grid(&self) -> Option<&isotrace_accel::grid::UniformGrid> {
        self.index().grid()
    }

    fn index(&self) -> &SupportGrid {
        self.index.get_or_init(|| SupportGrid::build(&self.primitives))
    }

    /// The sum F at `p` (NaN at a point with a NaN coordinate, which no support holds or refuses).
    #[inline]
    pub fn sum(&self, p: Point3) -> f64 {
        if p.is_nan() {
            return f64::NAN;
        }
        let mut f = 0.0;
        for q in self.index().candidates(p) {
            f += q.value(p);
        }
        f
    }

    /// The sum F and its gradient ∇F at `p` (NaN at a point with a NaN coordinate).
    #[inline]
    pub fn sum_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        if p.is_nan() {
            return (f64::NAN, Vector3::NAN);
        }
        let mut f = 0.0;
        let mut g = Vector3::ZERO;
        for q in self.index().candidates(p) {
            let (v, dv) = q.value_and_gradient(p);
            f += v;
            g += dv;
        }
        (f, g)
    }

    /// The sum F at each of `points`, over the primitives `ids` only (each below
    /// `primitives().len()`), into `out` (as long as `points`).
    ///
    /// With `ids` in increasing order and holding every primitive whose support contains the
    /// points (a superset is fine: a primitive that does not reach a point adds an exact 0), each
    /// result is [`Blobby::sum`] to the bit: the same terms, added in the same order. This is how a
    /// polygonizer that already knows the primitives reaching a box (from its bounds) evaluates the
    /// box's lattice points without searching the index per point. One thread; primitives in the
    /// outer loop, points in the inner one.
    pub fn sums_over(&self, ids: &[u32], points: &[Point3], out: &mut [f64]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        out.fill(0.0);
        let index = self.index();
        for &id in ids {
            let q = index.packed(id);
            for (o, &p) in out.iter_mut().zip(points) {
                *o += q.value(p);
            }
        }
    }

    /// F and ∇F at `p` over the primitives `ids` only: [`Blobby::sum_and_gradient`] to the bit when
    /// `ids` is increasing and holds every primitive whose support contains `p` (see
    /// [`Blobby::sums_over`]).
    #[inline]
    pub fn sum_and_gradient_over(&self, ids: &[u32], p: Point3) -> (f64, Vector3) {
        let index = self.index();
        let mut f = 0.0;
        let mut g = Vector3::ZERO;
        for &id in ids {
            let (v, dv) = index.packed(id).value_and_gradient(p);
            f += v;
            g += dv;
        }
        (f, g)
    }

    /// ∇F at `p` over the primitives `ids` only: [`Blobby::sum_and_gradient`]'s gradient to the bit,
    /// under the conditions of [`Blobby::sum_and_gradient_over`], without computing F.
    #[inline]
    pub fn gradient_over(&self, ids: &[u32], p: Point3) -> Vector3 {
        let index = self.index();
        let mut g = Vector3::ZERO;
        for &id in ids {
            g += index.packed(id).gradient(p);
        }
        g
    }

    /// The sum by visiting every primitive, without the index: the brute-force reference.
    pub fn sum_brute_force(&self, p: Point3) -> f64 {
        self.primitives.iter().map(|q| q.value(p)).sum()
    }

    /// F at every point, on all cores; `out` must be as long as `points`.
    pub fn sums(&self, points: &[Point3], out: &mut [f64]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        self.index();
        out.par_chunks_mut(BATCH_CHUNK).zip(points.par_chunks(BATCH_CHUNK)).for_each(|(o, p)| {
            for (o, &p) in o.iter_mut().zip(p) {
                *o = self.sum(p);
            }
        });
    }

    /// ∇F at every point, on all cores; `out` must be as long as `points`.
    pub fn gradients(&self, points: &[Point3], out: &mut [Vector3]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        self.index();
        out.par_chunks_mut(BATCH_CHUNK).zip(points.par_chunks(BATCH_CHUNK)).for_each(|(o, p)| {
            for (o, &p) in o.iter_mut().zip(p) {
                *o = self.sum_and_gradient(p).1;
            }
        });
    }

    /// Sound bounds of F over the box `b`: the sum of each reaching primitive's exact range.
    pub fn sum_bounds(&self, b: &Aabb) -> Interval {
        let (mut lo, mut hi) = (0.0, 0.0);
        self.index().for_each_candidate_in(b, |id| {
            let (l, h) = self.primitives[id as usize].value_range(b);
            lo += l;
            hi += h;
        });
        Interval::new(lo, hi)
    }

    /// A bound on |∇F| over the box `b`: the sum of the reaching primitives' slope bounds.
    pub fn slope_bound(&self, b: &Aabb) -> f64 {
        let mut sum = 0.0;
        self.index().for_each_candidate_in(b, |id| sum += self.primitives[id as usize].slope_bound(b));
        sum
    }

    /// A bound on |d/ds F(o + s·d)| for `s` in `[s0, s1]` along the unit direction `d`: the sum of
    /// [`Primitive::directional_slope_bound`] over the primitives whose support meets the segment's
    /// box.
    pub fn directional_slope_bound(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> f64 {
        let (a, b) = (o + s0 * d, o + s1 * d);
        let boxed = Aabb::new(a.min(b), a.max(b));
        let mut sum = 0.0;
        self.index().for_each_candidate_in(&boxed, |id| {
            sum += self.primitives[id as usize].directional_slope_bound(o, d, s0, s1)
        });
        sum
    }

    /// The first `s` in `[s0, s1]` (`d` a unit direction) at which a primitive's support meets
    /// the segment `o + s·d`, walking the spatial index along it; F is 0 along `[s0, s)`, and along the
    /// whole segment when this is `None`.
    pub fn support_entry(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> Option<f64> {
        self.index()
            .first_along(o, d, (s0, s1), |id, best| self.primitives[id as usize].support_entry(o, d, s0, s1.min(best)))
    }

    /// The global Lipschitz constant Σ |aᵢ| max|kᵢ'|: safe but, for many primitives, very loose.
    pub fn global_slope_bound(&self) -> f64 {
        self.primitives.iter().map(|p| p.strength.abs() * p.kernel.max_slope(p.radius)).sum()
    }

    /// A box outside which F = 0 < τ: the union of the supports of positive primitives
    /// (empty when τ ≤ 0 would make the solid unbounded; see [`Blobby::validate`]).
    pub fn support_bounds(&self) -> Aabb {
        self.primitives.iter().filter(|p| p.strength > 0.0).fold(Aabb::EMPTY, |b, p| b.union(&p.support_bounds()))
    }

    /// Checks the numbers: a positive finite threshold and valid primitives (the error names the
    /// primitive by index).
    pub fn validate(&self) -> Result<(), String> {
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(format!(
                "threshold must be a positive finite number (inside is F ≥ threshold, and F is 0 far away), got {}",
                self.threshold
            ));
        }
        for (i, p) in self.primitives.iter().enumerate() {
            p.validate().map_err(|e| format!("primitive {i}: {e}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_point_has_a_nan_sum_and_gradient() {
        // the support grid finds no primitive near NaN, which summed to 0 (a value inside the
        // far field, as if the point were known to be far away)
        let mut b = Blobby::new(0.5);
        b.add_ball(Point3::ZERO, 1.0, 1.0, Kernel::SoftObject);
        for p in [Point3::NAN, Point3::new(0.0, f64::NAN, 0.0), Point3::new(f64::NAN, f64::INFINITY, 0.0)] {
            assert!(b.sum(p).is_nan(), "{p}");
            let (f, g) = b.sum_and_gradient(p);
            assert!(f.is_nan() && g.is_nan(), "{p}: {f} {g}");
        }
        let points = [Point3::ZERO, Point3::NAN, Point3::splat(f64::INFINITY)];
        let mut out = [0.0; 3];
        b.sums(&points, &mut out);
        assert_eq!((out[0], out[2]), (1.0, 0.0));
        assert!(out[1].is_nan());
        let mut grads = [Vector3::ZERO; 3];
        b.gradients(&points, &mut grads);
        assert!(grads[1].is_nan() && grads[2] == Vector3::ZERO);
    }
}
