//! The BVH behind the [`Accelerator`] interface: ray queries by its ordered traversal, pairs by
//! self-traversal, box queries and frustum culling by walking the boxes (a subtree whose box is
//! inside the query is taken whole), nearest by branch and bound.

use super::Bvh;
use super::node::BvhNode;
use crate::Ray;
use crate::error::{BuildError, ValidationError};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats, may_be_visible};
use isotrace_geom::{Aabb, Frustum, Point3, Visibility};

/// The node's `f32` box as an `f64` [`Aabb`].
fn node_box(node: &BvhNode) -> Aabb {
    Aabb::new(node.min_corner().as_dvec3(), node.max_corner().as_dvec3())
}

impl Bvh {
    /// Calls `f` for every primitive under `node`.
    fn for_each_below(&self, node: u32, f: &mut impl FnMut(u32)) {
        let mut stack = vec![node];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                self.leaf_primitives(node).iter().for_each(|&p| f(p));
            } else {
                stack.extend([node.left_child(), node.left_child() + 1]);
            }
        }
    }
}

impl Accelerator for Bvh {
    /// `"bvh2"`: the binary form (`"bvh"` names the 8-wide [`super::WideBvh`] that traversal uses).
    fn name(&self) -> &'static str {
        "bvh2"
    }

    fn primitive_count(&self) -> usize {
        self.primitive_indices.len()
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
        if self.nodes.is_empty() || query.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            if !node_box(node).overlaps(query) {
                continue;
            }
            if node.is_leaf() {
                for &p in self.leaf_primitives(node) {
                    if bounds[p as usize].overlaps(query) {
                        f(p);
                    }
                }
            } else {
                stack.extend([node.left_child(), node.left_child() + 1]);
            }
        }
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        self.nearest_impl(point, max_distance, distance)
    }

    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        if bounds.len() != centroids.len() {
            return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: centroids.len() });
        }
        Bvh::refit(self, bounds)
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn stats(&self) -> StructureStats {
        StructureStats {
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: self.depth(),
            references: self.primitive_indices.len(),
            bytes: self.nodes.capacity() * size_of::<BvhNode>() + self.primitive_indices.capacity() * size_of::<u32>(),
        }
    }

    fn overlapping_pairs(&self, bounds: &[Aabb], pairs: &mut Vec<(u32, u32)>) {
        self.self_pairs(bounds, pairs);
    }

    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        if self.nodes.is_empty() {
            return;
        }
        let start = visible.len();
        let hull = frustum.bounding_box();
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            let node_box = node_box(node);
            if hull.is_some_and(|h| !h.overlaps(&node_box)) {
                continue;
            }
            match frustum.classify_aabb(&node_box) {
                Visibility::Outside => {}
                Visibility::Inside => self.for_each_below(index, &mut |p| visible.push(p)),
                Visibility::Intersecting if node.is_leaf() => {
                    visible.extend(
                        self.leaf_primitives(node)
                            .iter()
                            .filter(|&&p| may_be_visible(frustum, hull.as_ref(), &bounds[p as usize])),
                    );
                }
                Visibility::Intersecting => stack.extend([node.left_child(), node.left_child() + 1]),
            }
        }
        visible[start..].sort_unstable();
    }
}
