//! The kd-tree behind the [`Accelerator`] interface: ray queries by its front-to-back traversal, box
//! queries by descending into every child whose closed half-space meets the query, nearest by branch
//! and bound with the voxel distance; refit rebuilds.
//!
//! Frustum culling walks the voxels: a voxel the frustum's planes separate is skipped, the
//! primitives under the others are tested against the planes by their own boxes. A primitive in
//! one leaf has its box inside that leaf's voxel, so skipping the voxel is right for it; a box
//! referenced by several leaves may be separated from each of its voxels by a different plane and yet
//! by no single plane from itself (the test is conservative), so those primitives (kept in a list at
//! build time) are tested by their boxes directly: the answer is the same set a test of every box
//! would give.
//!
//! Box queries report each primitive once although straddling primitives sit in several leaves: the
//! candidates are collected, sorted and deduplicated before `f` sees them (a kd-tree references a
//! primitive touching a plane on one side only, so no per-leaf ownership rule can be decided from
//! the query alone).
//!
//! ```
//! use isotrace_accel::{Accelerator, kdtree::{KdOptions, KdTree}};
//! use isotrace_geom::{Aabb, Frustum, Point3, Visibility};
//! // a long box over a row of small ones: it straddles many planes
//! let mut bounds: Vec<Aabb> = (0..40).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.25)).collect();
//! bounds.push(Aabb::new(Point3::new(0.0, -1.0, -1.0), Point3::new(39.0, 1.0, -0.5)));
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let tree = KdTree::build(&bounds, &centroids, KdOptions::default()).unwrap();
//! let mut found = Vec::new();
//! tree.for_each_overlapping(&bounds, &Aabb::new(Point3::new(2.5, -2.0, -2.0), Point3::new(30.5, 2.0, 2.0)), |p| found.push(p));
//! assert_eq!(found, (3..=30).chain([40]).collect::<Vec<u32>>());
//! let nearest = tree.nearest(Point3::new(7.1, 0.3, 0.0), f64::INFINITY, |p| bounds[p as usize].distance_squared_to(Point3::new(7.1, 0.3, 0.0)).sqrt());
//! assert_eq!(nearest.map(|n| n.primitive), Some(7));
//! ```

use super::KdTree;
use super::build::Voxel;
use crate::Ray;
use crate::error::{BuildError, ValidationError};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats, may_be_visible};
use isotrace_geom::{Aabb, Frustum, Point3, Visibility};

/// The distance from `p` to the voxel (0 inside), in `f64`.
fn voxel_distance(v: &Voxel, p: Point3) -> f64 {
    let mut squared = 0.0;
    for axis in 0..3 {
        let gap = (f64::from(v.min[axis]) - p[axis]).max(p[axis] - f64::from(v.max[axis])).max(0.0);
        squared += gap * gap;
    }
    squared.sqrt()
}

impl KdTree {
    /// The root voxel.
    pub(super) fn root(&self) -> Voxel {
        Voxel { min: self.root_min, max: self.root_max }
    }

    fn nearest_impl(&self, point: Point3, max_distance: f64, mut distance: impl FnMut(u32) -> f64) -> Option<Nearest> {
        if self.nodes.is_empty() || !point.is_finite() || max_distance.is_nan() {
            return None;
        }
        let mut best: Option<Nearest> = None;
        let mut bound = max_distance;
        let root = self.root();
        let mut stack: Vec<(u32, Voxel, f64)> = vec![(0, root, voxel_distance(&root, point))];
        while let Some((index, voxel, lower)) = stack.pop() {
            if lower >= bound {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                for &primitive in self.leaf_references(node) {
                    let d = distance(primitive);
                    if d < bound {
                        bound = d;
                        best = Some(Nearest { primitive, distance: d });
                    }
                }
            } else {
                let (below, above) = voxel.split(node.axis(), node.split());
                let (db, da) = (voxel_distance(&below, point), voxel_distance(&above, point));
                let (b, a) = ((index + 1, below, db), (node.above_child(), above, da));
                // the nearer pushed last, visited first
                if db <= da {
                    stack.extend([a, b]);
                } else {
                    stack.extend([b, a]);
                }
            }
        }
        best
    }
}

impl Accelerator for KdTree {
    fn name(&self) -> &'static str {
        "kdtree"
    }

    fn primitive_count(&self) -> usize {
        self.primitive_count
    }

    fn traverse_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        self.traverse(ray, any, stats, intersect)
    }

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, mut f: F) {
        if self.nodes.is_empty() || query.is_empty() || !self.root().to_aabb().overlaps(query) {
            return;
        }
        let mut found = Vec::new();
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                found.extend(
                    self.leaf_references(node)
                        .iter()
                        .copied()
                        .filter(|&p| bounds.get(p as usize).is_some_and(|b| b.overlaps(query))),
                );
                continue;
            }
            let (axis, split) = (node.axis(), f64::from(node.split()));
            if query.max[axis] >= split {
                stack.push(node.above_child());
            }
            if query.min[axis] <= split {
                stack.push(index + 1);
            }
        }
        found.sort_unstable();
        found.dedup();
        found.into_iter().for_each(&mut f);
    }

    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        if self.nodes.is_empty() {
            return;
        }
        let start = visible.len();
        let hull = frustum.bounding_box();
        let mut stack = vec![(0u32, self.root(), false)];
        while let Some((index, voxel, inside)) = stack.pop() {
            if !inside && hull.is_some_and(|h| !h.overlaps(&voxel.to_aabb())) {
                continue;
            }
            let inside = inside
                || match frustum.classify_aabb(&voxel.to_aabb()) {
                    Visibility::Outside => continue,
                    Visibility::Inside => true,
                    Visibility::Intersecting => false,
                };
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                let mine = self.leaf_references(node).iter().copied();
                visible.extend(
                    mine.filter(|&p| bounds.get(p as usize).is_some_and(|b| may_be_visible(frustum, hull.as_ref(), b))),
                );
            } else {
                let (below, above) = voxel.split(node.axis(), node.split());
                stack.extend([(index + 1, below, inside), (node.above_child(), above, inside)]);
            }
        }
        visible.extend(
            self.shared
                .iter()
                .copied()
                .filter(|&p| bounds.get(p as usize).is_some_and(|b| may_be_visible(frustum, hull.as_ref(), b))),
        );
        visible[start..].sort_unstable();
        let mut kept = start;
        for i in start..visible.len() {
            if i == start || visible[i] != visible[kept - 1] {
                visible[kept] = visible[i];
                kept += 1;
            }
        }
        visible.truncate(kept);
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        self.nearest_impl(point, max_distance, distance)
    }

    /// Rebuilds the tree with the options it was built with: a kd-tree's split planes are fixed in
    /// space, so moved boxes cannot be refitted into it. On error the tree is left unchanged.
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        *self = KdTree::build(bounds, centroids, self.options)?;
        Ok(())
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn stats(&self) -> StructureStats {
        StructureStats {
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: self.depth,
            references: self.references.len(),
            bytes: self.nodes.capacity() * size_of::<super::KdNode>()
                + (self.references.capacity() + self.shared.capacity()) * size_of::<u32>(),
        }
    }
}
