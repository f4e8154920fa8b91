//! Box queries and nearest primitive, over either BIH kind.
//!
//! Box query: a child is entered when the query reaches its clip plane (`query.min <= left max`,
//! `query.max >= right min`), closed so touching counts; each primitive lives in one leaf, so each is
//! reported once without deduplication.
//!
//! Culling walks the same boxes: a node outside the frustum's bounding box or separated by one of its
//! planes is skipped, one inside is taken whole, a leaf's primitives are tested one by one with the
//! shared predicate [`may_be_visible`], so the answer is exactly that of testing every primitive's box.
//!
//! Nearest: branch and bound. The descent tracks each node's box (the scene box cut by the clip
//! planes on the path to it, the region the node's primitives lie in); a node is skipped when the
//! distance from the point to that box is not below the best distance so far, and of two children
//! the nearer is visited first.

use super::tree::{Tree, View};
use crate::structure::{Nearest, may_be_visible};
use isotrace_geom::{Aabb, Frustum, Point3, Visibility};

/// The scene box as an `f64` box.
fn scene_box<T: Tree>(tree: &T) -> Aabb {
    let (min, max) = tree.scene();
    Aabb::new(glam::Vec3::from_array(min).as_dvec3(), glam::Vec3::from_array(max).as_dvec3())
}

/// Calls `f` for every primitive whose box in `bounds` overlaps `query`.
pub(super) fn for_each_overlapping<T: Tree>(tree: &T, bounds: &[Aabb], query: &Aabb, mut f: impl FnMut(u32)) {
    let Some(root) = tree.root() else { return };
    if query.is_empty() || !scene_box(tree).overlaps(query) {
        return;
    }
    let mut stack = vec![root];
    while let Some(node) = stack.pop() {
        match tree.view(node) {
            View::Leaf(primitives) => {
                for &p in primitives {
                    if bounds.get(p as usize).is_some_and(|b| b.overlaps(query)) {
                        f(p);
                    }
                }
            }
            View::Interior { axis, clip, left, right } => {
                if query.max[axis] >= f64::from(clip[1]) {
                    stack.push(right);
                }
                if query.min[axis] <= f64::from(clip[0]) {
                    stack.push(left);
                }
            }
        }
    }
}

/// The primitive nearest to `point` closer than `max_distance` by `distance` (NaN ignored).
pub(super) fn nearest<T: Tree>(
    tree: &T,
    point: Point3,
    max_distance: f64,
    mut distance: impl FnMut(u32) -> f64,
) -> Option<Nearest> {
    let root = tree.root()?;
    if !point.is_finite() || max_distance.is_nan() {
        return None;
    }
    let mut best: Option<Nearest> = None;
    let mut bound = max_distance;
    let scene = scene_box(tree);
    // (node, its box, the distance to it)
    let mut stack = vec![(root, scene, scene.distance_squared_to(point).sqrt())];
    while let Some((node, node_box, lower)) = stack.pop() {
        if lower >= bound {
            continue;
        }
        match tree.view(node) {
            View::Leaf(primitives) => {
                for &primitive in primitives {
                    let d = distance(primitive);
                    if d < bound {
                        bound = d;
                        best = Some(Nearest { primitive, distance: d });
                    }
                }
            }
            View::Interior { axis, clip, left, right } => {
                let (left_box, right_box) = split_box(&node_box, axis, clip);
                let dl = left_box.distance_squared_to(point).sqrt();
                let dr = right_box.distance_squared_to(point).sqrt();
                // nearer pushed last, so visited first
                if dl <= dr {
                    stack.push((right, right_box, dr));
                    stack.push((left, left_box, dl));
                } else {
                    stack.push((left, left_box, dl));
                    stack.push((right, right_box, dr));
                }
            }
        }
    }
    best
}

/// The children's boxes under a node's clip planes.
fn split_box(node_box: &Aabb, axis: usize, clip: [f32; 2]) -> (Aabb, Aabb) {
    let (mut left_box, mut right_box) = (*node_box, *node_box);
    left_box.max[axis] = left_box.max[axis].min(f64::from(clip[0]));
    right_box.min[axis] = right_box.min[axis].max(f64::from(clip[1]));
    (left_box, right_box)
}

/// Appends every primitive whose box the frustum's planes do not separate (unsorted).
pub(super) fn cull<T: Tree>(tree: &T, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
    let Some(root) = tree.root() else { return };
    let hull = frustum.bounding_box();
    let mut stack = vec![(root, scene_box(tree), false)];
    while let Some((node, node_box, inside)) = stack.pop() {
        if !inside && hull.is_some_and(|h| !h.overlaps(&node_box)) {
            continue;
        }
        let inside = inside
            || match frustum.classify_aabb(&node_box) {
                Visibility::Outside => continue,
                Visibility::Inside => true,
                Visibility::Intersecting => false,
            };
        match tree.view(node) {
            View::Leaf(primitives) => visible.extend(primitives.iter().copied().filter(|&p| {
                inside || bounds.get(p as usize).is_some_and(|b| may_be_visible(frustum, hull.as_ref(), b))
            })),
            View::Interior { axis, clip, left, right } => {
                let (left_box, right_box) = split_box(&node_box, axis, clip);
                stack.push((right, right_box, inside));
                stack.push((left, left_box, inside));
            }
        }
    }
}
