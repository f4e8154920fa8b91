//! Both BIH kinds behind the [`Accelerator`] interface; the queries are written once over
//! [`Tree`](super::tree::Tree) (ray traversal, box queries, nearest) and the provided methods
//! (batches, pairs) come from the trait; culling is overridden (see `box_queries`).

use super::lazy::{Expansion, LazyBih};
use super::node::BihNode;
use super::{Bih, box_queries, traverse};
use crate::Ray;
use crate::error::{BuildError, ValidationError};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats};
use isotrace_geom::{Aabb, Frustum, Point3};

impl Accelerator for Bih {
    fn name(&self) -> &'static str {
        "bih"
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
        traverse::traverse(self, ray, any, stats, intersect)
    }

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, f: F) {
        box_queries::for_each_overlapping(self, bounds, query, f);
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        box_queries::nearest(self, point, max_distance, distance)
    }

    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        if bounds.len() != centroids.len() {
            return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: centroids.len() });
        }
        Bih::refit(self, bounds)
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        let start = visible.len();
        box_queries::cull(self, bounds, frustum, visible);
        visible[start..].sort_unstable();
    }

    fn stats(&self) -> StructureStats {
        StructureStats {
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: self.depth(),
            references: self.primitive_indices.len(),
            bytes: self.nodes.capacity() * size_of::<BihNode>() + self.primitive_indices.capacity() * size_of::<u32>(),
        }
    }
}

impl Accelerator for LazyBih {
    fn name(&self) -> &'static str {
        "lazy-bih"
    }

    fn primitive_count(&self) -> usize {
        LazyBih::primitive_count(self)
    }

    fn traverse_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        traverse::traverse(self, ray, any, stats, intersect)
    }

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, f: F) {
        box_queries::for_each_overlapping(self, bounds, query, f);
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        box_queries::nearest(self, point, max_distance, distance)
    }

    /// Starts over from an unexpanded root over the new bounds (see [`LazyBih::refit`]).
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        LazyBih::refit(self, bounds, centroids)
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        let start = visible.len();
        box_queries::cull(self, bounds, frustum, visible);
        visible[start..].sort_unstable();
    }

    /// The part built so far: nodes that exist, expanded leaves, the depth of the existing nodes,
    /// and the heap bytes held now (copies of the inputs included). Expands nothing.
    fn stats(&self) -> StructureStats {
        let mut stats = StructureStats {
            references: LazyBih::primitive_count(self),
            bytes: self.bytes(),
            ..StructureStats::default()
        };
        let mut stack: Vec<_> = self.root_node().into_iter().map(|n| (n, 1usize)).collect();
        while let Some((node, depth)) = stack.pop() {
            stats.nodes += 1;
            stats.depth = stats.depth.max(depth);
            match node.expansion.get() {
                Some(Expansion::Interior { children, .. }) => stack.extend(children.iter().map(|c| (c, depth + 1))),
                Some(Expansion::Leaf(_)) => stats.leaves += 1,
                None => {}
            }
        }
        stats
    }
}
