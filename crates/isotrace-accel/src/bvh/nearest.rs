//! Nearest primitive to a point, with the caller's distance.
//!
//! Depth-first branch and bound: a node is skipped when the distance from the point to its box
//! (a lower bound on the distance to anything inside) is not below the best distance found so far;
//! of two children the one whose box is nearer is visited first. The caller's `distance(primitive)`
//! must be at least the distance from the point to that primitive's box (true for any exact
//! point-to-shape distance), or the pruning may skip the true nearest.
//!
//! ```
//! use isotrace_accel::{Accelerator, bvh::{Bvh, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! let centers: Vec<Point3> = (0..50).map(|i| Point3::new(i as f64, (i * 7 % 5) as f64, 0.0)).collect();
//! let bounds: Vec<Aabb> = centers.iter().map(|&c| Aabb::around(c, 0.25)).collect();
//! let bvh = Bvh::build(&bounds, &centers, Quality::Medium.into()).unwrap();
//! let query = Point3::new(20.2, 0.1, 3.0);
//! let nearest = bvh.nearest(query, f64::INFINITY, |p| (centers[p as usize] - query).length());
//! assert_eq!(nearest.map(|n| n.primitive), Some(20));
//! ```

use super::Bvh;
use super::node::BvhNode;
use crate::structure::Nearest;
use isotrace_geom::Point3;

/// The distance from `p` to a node's box (0 inside), computed in `f64` from the `f32` corners.
pub(super) fn box_distance(node: &BvhNode, p: Point3) -> f64 {
    let mut squared = 0.0;
    for axis in 0..3 {
        let below = f64::from(node.min[axis]) - p[axis];
        let above = p[axis] - f64::from(node.max[axis]);
        let gap = below.max(above).max(0.0);
        squared += gap * gap;
    }
    squared.sqrt()
}

impl Bvh {
    /// The primitive nearest to `point` closer than `max_distance`, by `distance(primitive)`
    /// (NaN distances are ignored); `None` when the BVH is empty, `point` is not finite, or nothing
    /// is closer than `max_distance`.
    pub(super) fn nearest_impl(
        &self,
        point: Point3,
        max_distance: f64,
        mut distance: impl FnMut(u32) -> f64,
    ) -> Option<Nearest> {
        if self.nodes.is_empty() || !point.is_finite() || max_distance.is_nan() {
            return None;
        }
        let mut best: Option<Nearest> = None;
        let mut bound = max_distance;
        // (node, lower bound on its distance) pairs still to visit.
        let mut stack: Vec<(u32, f64)> = vec![(0, box_distance(&self.nodes[0], point))];
        while let Some((index, lower)) = stack.pop() {
            if lower >= bound {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                for &primitive in self.leaf_primitives(node) {
                    let d = distance(primitive);
                    if d < bound {
                        bound = d;
                        best = Some(Nearest { primitive, distance: d });
                    }
                }
            } else {
                let left = node.left_child();
                let dl = box_distance(&self.nodes[left as usize], point);
                let dr = box_distance(&self.nodes[left as usize + 1], point);
                // Nearer child pushed last, so visited first.
                if dl <= dr {
                    stack.push((left + 1, dr));
                    stack.push((left, dl));
                } else {
                    stack.push((left, dl));
                    stack.push((left + 1, dr));
                }
            }
        }
        best
    }
}
