//! Ray traversal (Wächter and Keller 2006): front to back with a stack of
//! `(node, tmin, tmax)`.
//!
//! The ray is first clipped to the scene box (the shared slab test, [`crate::slab`]). At an interior
//! node the ray parameters of both clip planes are computed; the near child (the left one when the
//! direction along the axis is positive) is visited on `[tmin, min(tmax, t_near_plane)]` and the far
//! child on `[max(tmin, t_far_plane), tmax]`, each skipped when its interval is empty. The planes
//! may overlap (both children on the overlap) or leave a gap (neither, empty space skipped).
//!
//! Robustness:
//! - every plane parameter is enlarged outward by the relative bound `2γ₃` (the subtraction, the
//!   product and the reciprocal each round once; Ize 2013) and by the smallest normal `f32`
//!   (underflow), so an interval always holds the parameters where the ray is inside the child;
//! - a ray parallel to the axis (direction `±0`) has no plane parameters: a child is visited on the
//!   whole interval or not at all, by the origin's side; an origin exactly on a plane counts as
//!   inside (closed slabs), on both sides when the planes coincide;
//! - a NaN parameter (a tiny direction whose reciprocal overflows, with the origin on the plane)
//!   restricts nothing (NaN-ignoring `min`/`max`);
//! - a child whose interval starts at `+inf` (or ends at `-inf`) is not entered: the empty side of
//!   an empty-space cut has its plane at infinity;
//! - like the shared slab test, a direction component so small that its reciprocal overflows
//!   (below about `3e-39`) counts the plane parameters as infinite: such a ray is taken to stay on
//!   its side of a plane for every finite `t` (it moves less than `3e-39 · t` along that axis);
//! - invalid rays ([`Ray::is_valid`]) visit nothing and never hit.
//!
//! Closest hit shrinks `tmax` to each hit found (a stacked child whose interval starts beyond it is
//! dropped); any hit stops at the first hit. Each primitive lives in exactly one leaf, so a hit is
//! the primitive's own and no cell-exit check is needed.

use super::tree::{InlineStack, Tree, View};
use crate::Ray;
use crate::slab::{GAMMA3, ray_box_interval};
use crate::structure::{Hit, TraversalStats, offer};
use glam::Vec3A;

/// `t` enlarged upward: not below the exact parameter `t` approximates.
#[inline(always)]
fn upper(t: f32) -> f32 {
    t * if t >= 0.0 { 1.0 + 2.0 * GAMMA3 } else { 1.0 - 2.0 * GAMMA3 } + f32::MIN_POSITIVE
}

/// `t` enlarged downward: not above the exact parameter `t` approximates.
#[inline(always)]
fn lower(t: f32) -> f32 {
    t * if t >= 0.0 { 1.0 - 2.0 * GAMMA3 } else { 1.0 + 2.0 * GAMMA3 } - f32::MIN_POSITIVE
}

/// The shared traversal of both BIH kinds; with `any`, stops at the first hit.
#[inline(always)]
pub(super) fn traverse<T: Tree>(
    tree: &T,
    ray: &Ray,
    any: bool,
    stats: &mut TraversalStats,
    mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
) -> Option<Hit> {
    let root = tree.root()?;
    if !ray.is_valid() {
        return None;
    }
    let inv_vec = ray.direction.recip();
    let (scene_min, scene_max) = tree.scene();
    let (t0, t1) =
        ray_box_interval(scene_min, scene_max, Vec3A::from(ray.origin), Vec3A::from(inv_vec), ray.tmin, ray.tmax)?;
    let origin = ray.origin.to_array();
    let inv = inv_vec.to_array();
    let parallel: [bool; 3] = ray.direction.cmpeq(glam::Vec3::ZERO).into();
    let negative: [bool; 3] = ray.direction.cmplt(glam::Vec3::ZERO).into();

    let mut best: Option<Hit> = None;
    let mut best_t = ray.tmax;
    let mut stack = InlineStack::new((root, 0.0f32, 0.0f32));
    let (mut node, mut tmin, mut tmax) = (root, t0, t1);
    loop {
        stats.nodes_visited += 1;
        match tree.view(node) {
            View::Leaf(primitives) => {
                for &primitive in primitives {
                    if offer(primitive, ray, &mut best_t, &mut best, stats, &mut intersect) && any {
                        return best;
                    }
                }
            }
            View::Interior { axis, clip, left, right } => {
                let (near, far, near_tmax, far_tmin, near_ok, far_ok);
                if parallel[axis] {
                    // closed slabs: on a plane counts as inside
                    (near, far, near_tmax, far_tmin) = (left, right, tmax, tmin);
                    near_ok = origin[axis] <= clip[0];
                    far_ok = origin[axis] >= clip[1];
                } else {
                    let t_left = (clip[0] - origin[axis]) * inv[axis];
                    let t_right = (clip[1] - origin[axis]) * inv[axis];
                    let (t_exit, t_entry);
                    // moving up the axis the ray is in the left child until t_left and in the right
                    // from t_right; moving down, in the right until t_right, the left from t_left
                    (near, far, t_exit, t_entry) =
                        if negative[axis] { (right, left, t_right, t_left) } else { (left, right, t_left, t_right) };
                    near_tmax = tmax.min(upper(t_exit));
                    far_tmin = tmin.max(lower(t_entry));
                    // an infinite plane (the empty side of an empty-space cut) is never entered
                    near_ok = tmin <= near_tmax && near_tmax != f32::NEG_INFINITY;
                    far_ok = far_tmin <= tmax && far_tmin != f32::INFINITY;
                }
                match (near_ok, far_ok) {
                    (true, true) => {
                        stack.push((far, far_tmin, tmax));
                        (node, tmax) = (near, near_tmax);
                        continue;
                    }
                    (true, false) => {
                        (node, tmax) = (near, near_tmax);
                        continue;
                    }
                    (false, true) => {
                        (node, tmin) = (far, far_tmin);
                        continue;
                    }
                    (false, false) => {}
                }
            }
        }
        // next stacked child whose interval is not beyond the best hit
        loop {
            let Some((next, lo, hi)) = stack.pop() else { return best };
            let hi = hi.min(best_t);
            if lo <= hi {
                (node, tmin, tmax) = (next, lo, hi);
                break;
            }
        }
    }
}
