//! Ray traversal: front to back with a stack of `(node, tmin, tmax)` in `f64` (see the module page).
//!
//! At a node the ray's signed distance to the plane, `s(t) = dist + t · rate` with
//! `dist = n · (o − p)` and `rate = n · d`, is computed with error bounds `e_dist`, `e_rate` (a few
//! units in the last place of the sums of absolute terms). When `|rate|` is clearly above its error
//! the crossing `t = −dist / rate` is known within `h` (its rounding, plus the coplanarity band
//! divided by the rate), and the two children get the overlapping intervals `[tmin, t + h]` and
//! `[t − h, tmax]`; otherwise the ray is parallel within rounding and goes to the side `s` is
//! certainly on over the whole interval, or to both. Each child's interval is then clipped to the
//! child's box (the slab test; no hit of a primitive stored below lies outside it).

use super::BspTree;
use crate::Ray;
use crate::slab::{GAMMA3, InlineStack, ray_box_interval};
use crate::structure::{Hit, TraversalStats};
use glam::Vec3A;

/// The unit roundoff of `f64`.
const U: f64 = f64::EPSILON * 0.5;

/// Entries of the per-ray mailbox.
const MAILBOX: usize = 32;

/// A stack of `(node, tmin, tmax)` on the call stack, spilling to the heap beyond 64 entries.
type IntervalStack = InlineStack<(u32, f64, f64), 64>;

impl BspTree {
    /// The shared walk: with `any`, stops at the first hit.
    pub(super) fn traverse(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit> {
        if self.nodes.is_empty() || !ray.is_valid() {
            return None;
        }
        stats.nodes_visited += 1;
        let (near, far) = ray_box_interval(
            self.box_min,
            self.box_max,
            Vec3A::from(ray.origin),
            Vec3A::from(ray.direction.recip()),
            ray.tmin,
            ray.tmax,
        )?;
        let o = ray.origin.as_dvec3().to_array();
        let d = ray.direction.as_dvec3().to_array();
        let mut mailbox = [u32::MAX; MAILBOX];
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        // tests one primitive; true when the walk should stop (any hit found)
        let mut test = |primitive: u32, tmax: &mut f32, best: &mut Option<Hit>, stats: &mut TraversalStats| -> bool {
            let slot = &mut mailbox[primitive as usize % MAILBOX];
            if *slot == primitive {
                return false;
            }
            *slot = primitive;
            stats.primitives_tested += 1;
            let shrunk = Ray { tmax: *tmax, ..*ray };
            if let Some(t) = intersect(primitive, &shrunk)
                && t >= ray.tmin
                && t <= *tmax
            {
                *tmax = t;
                *best = Some(Hit { primitive, t });
                return any;
            }
            false
        };
        let inv = Vec3A::from(ray.direction.recip());
        let origin = Vec3A::from(ray.origin);
        // a child is pushed with its interval clipped to its box (empty space skipped, as in a BVH)
        let clip = |child: u32, a: f64, b: f64| -> Option<(u32, f64, f64)> {
            let [min, max] = self.boxes[child as usize];
            let (near, far) = ray_box_interval(min, max, origin, inv, f32::NEG_INFINITY, f32::INFINITY)?;
            let near = f64::from(near);
            let (a, b) = (a.max(near - near.abs() * f64::from(4.0 * GAMMA3)), b.min(f64::from(far)));
            (a <= b).then_some((child, a, b))
        };
        let mut stack = IntervalStack::new();
        // the slab test enlarges `far` but may round `near` past the true entry: moved back by as much
        // (a primitive on the box's face is hit right at the entry); finite ends (a direction
        // component of 1e-45 can clip to an infinite interval), so that no product below is `0 · inf`
        let near = f64::from(near);
        let near = (near - near.abs() * f64::from(4.0 * GAMMA3)).max(f64::from(ray.tmin)).max(-1e300);
        stack.push((0, near, f64::from(far).min(1e300)));
        while let Some((index, a, b)) = stack.pop() {
            let b = b.min(f64::from(tmax));
            if a > b {
                continue;
            }
            let node = &self.nodes[index as usize];
            if !node.is_leaf() {
                stats.nodes_visited += 1;
            }
            if node.is_leaf() {
                for &primitive in self.node_primitives(node) {
                    if test(primitive, &mut tmax, &mut best, stats) {
                        return best;
                    }
                }
                continue;
            }
            let (dist, rate, e_dist, e_rate) = if node.axis < 3 {
                let axis = node.axis as usize;
                let dist = o[axis] - node.point[axis];
                (dist, d[axis], U * dist.abs(), 0.0)
            } else {
                let n = node.normal;
                let p = node.point;
                let (mut dist, mut rate, mut abs_dist, mut abs_rate) = (0.0, 0.0, 0.0, 0.0);
                for k in 0..3 {
                    let r = o[k] - p[k];
                    dist += n[k] * r;
                    rate += n[k] * d[k];
                    abs_dist += (n[k] * r).abs();
                    abs_rate += (n[k] * d[k]).abs();
                }
                // the subtraction, three products and two sums: within 6u of the absolute sums
                (dist, rate, 6.0 * U * abs_dist, 4.0 * U * abs_rate)
            };
            let band = node.band;
            // |s(t)| is certainly at most `reach` from its computed value anywhere in [a, b]
            let span = a.abs().max(b.abs());
            let reach = band + 2.0 * (e_dist + span * (e_rate + 2.0 * U * rate.abs()));
            let (sa, sb) = (dist + a * rate, dist + b * rate);
            let (s_lo, s_hi) = (sa.min(sb), sa.max(sb));
            // the coplanar primitives, when the ray comes within the band of the plane
            if node.count > 0 && s_lo <= reach && s_hi >= -reach {
                for &primitive in self.node_primitives(node) {
                    if test(primitive, &mut tmax, &mut best, stats) {
                        return best;
                    }
                }
            }
            if rate.abs() > 2.0 * e_rate && rate != 0.0 {
                let t = -dist / rate;
                let h = 2.0 * (band + e_dist + t.abs() * e_rate) / rate.abs() + 4.0 * U * t.abs();
                // s grows with t when rate > 0: the ray is behind the plane before the crossing
                let (before, after) = if rate > 0.0 { (node.back, node.front) } else { (node.front, node.back) };
                if t - h <= b
                    && let Some(entry) = clip(after, a.max(t - h), b)
                {
                    stack.push(entry);
                }
                if a <= t + h
                    && let Some(entry) = clip(before, a, b.min(t + h))
                {
                    stack.push(entry);
                }
            } else {
                // parallel within rounding: the side it is certainly on over [a, b], or both
                let (front, back) = (s_hi >= -reach, s_lo <= reach);
                for (child, go) in [(node.back, back), (node.front, front)] {
                    if go && let Some(entry) = clip(child, a, b) {
                        stack.push(entry);
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::super::build::Built;
    use super::super::{BspNode, BspOptions, Source};
    use super::*;
    use crate::Accelerator;
    use glam::{DVec3, Vec3};
    use isotrace_geom::Aabb;

    #[test]
    fn a_hit_before_the_rounded_entry_is_kept() {
        // a thin slab on top of the scene, split on its lower face (as a box build did on Sponza);
        // this ray's f32 slab entry is rounded past the crossing of that plane
        let top = Aabb::new(DVec3::new(-20.0, -20.0, 7.801486015319824), DVec3::new(20.0, 20.0, 7.801487922668457));
        let below = Aabb::new(DVec3::new(-20.0, -20.0, 0.0), DVec3::new(20.0, 20.0, 1.0));
        let plane = BspNode {
            normal: [0.0, 0.0, 1.0],
            point: [0.0, 0.0, top.min.z],
            band: 0.0,
            front: 0,
            back: 0,
            first: 0,
            count: 0,
            axis: 2,
        };
        let built = Built::Interior {
            plane,
            coplanar: Vec::new(),
            front: Box::new(Built::Leaf { primitives: vec![0], bounds: top }),
            back: Box::new(Built::Leaf { primitives: vec![1], bounds: below }),
            bounds: top.union(&below),
        };
        let tree = BspTree::assemble(Some(built), BspOptions::default(), 2, Source::Boxes);
        tree.validate(&[top, below]).unwrap();
        let ray =
            Ray::new(Vec3::new(0.0072402954, 7.373311, 52.231487), Vec3::new(-0.24836925, -0.15423268, -0.95630807));
        // "intersection": the slab's middle plane (inside its box), the lower box's top
        let hit = tree.closest_hit(&ray, |p, r| {
            let z = if p == 0 { 0.5 * (top.min.z + top.max.z) } else { below.max.z };
            let t = ((z - f64::from(r.origin.z)) / f64::from(r.direction.z)) as f32;
            (t >= r.tmin && t <= r.tmax).then_some(t)
        });
        assert_eq!(hit.map(|h| h.primitive), Some(0));
    }
}
