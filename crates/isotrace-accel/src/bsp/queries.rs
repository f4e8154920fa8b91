//! The BSP tree behind the [`Accelerator`] interface: ray queries by the interval walk, box queries
//! and culling by the node boxes (each primitive reported once), nearest by branch and bound on the
//! node boxes.

use super::{BspTree, Source};
use crate::Ray;
use crate::error::{BuildError, ValidationError};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats};
use isotrace_geom::{Aabb, Point3};

impl BspTree {
    fn nearest_impl(&self, point: Point3, max_distance: f64, mut distance: impl FnMut(u32) -> f64) -> Option<Nearest> {
        if self.nodes.is_empty() || !point.is_finite() || max_distance.is_nan() {
            return None;
        }
        let box_distance = |i: u32| self.node_box(i as usize).distance_squared_to(point).sqrt();
        let mut best: Option<Nearest> = None;
        let mut bound = max_distance;
        let mut mailbox = [u32::MAX; 64];
        let mut stack: Vec<(u32, f64)> = vec![(0, box_distance(0))];
        while let Some((index, lower)) = stack.pop() {
            // the box distance is exact up to rounding; shave a hair so rounding never prunes the answer
            if lower * (1.0 - 1e-12) >= bound {
                continue;
            }
            let node = &self.nodes[index as usize];
            for &primitive in self.node_primitives(node) {
                let slot = &mut mailbox[primitive as usize % 64];
                if *slot == primitive {
                    continue;
                }
                *slot = primitive;
                let d = distance(primitive);
                if d < bound {
                    bound = d;
                    best = Some(Nearest { primitive, distance: d });
                }
            }
            if !node.is_leaf() {
                let (df, db) = (box_distance(node.front), box_distance(node.back));
                if df <= db {
                    stack.push((node.back, db));
                    stack.push((node.front, df));
                } else {
                    stack.push((node.front, df));
                    stack.push((node.back, db));
                }
            }
        }
        best
    }
}

impl Accelerator for BspTree {
    fn name(&self) -> &'static str {
        "bsp"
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
        if self.nodes.is_empty() || query.is_empty() {
            return;
        }
        // primitives repeat across leaves: gather, then report each once
        let mut found = Vec::new();
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            if !self.node_box(index as usize).overlaps(query) {
                continue;
            }
            let node = &self.nodes[index as usize];
            found.extend(self.node_primitives(node).iter().copied().filter(|&p| bounds[p as usize].overlaps(query)));
            if !node.is_leaf() {
                stack.extend([node.front, node.back]);
            }
        }
        found.sort_unstable();
        found.dedup();
        found.into_iter().for_each(&mut f);
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        self.nearest_impl(point, max_distance, distance)
    }

    /// Rebuilds by the box build with the options the tree was built with (cells are fixed in space,
    /// and only boxes are given; a triangle tree becomes a box tree: use
    /// [`BspTree::rebuild_for_triangles`] to keep the auto-partition).
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        *self = BspTree::build(bounds, centroids, self.options)?;
        Ok(())
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        match &self.source {
            Source::Boxes => self.validate_boxes(bounds),
            Source::Triangles(triangles) => self.check_triangles(triangles).and_then(|()| self.validate_bounds(bounds)),
        }
        .map_err(|problem| problem.of(self.name()))
    }

    fn stats(&self) -> StructureStats {
        StructureStats {
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: self.depth(),
            references: self.references.len(),
            bytes: self.nodes.capacity() * size_of::<super::BspNode>()
                + self.boxes.capacity() * size_of::<[[f32; 3]; 2]>()
                + self.references.capacity() * size_of::<u32>()
                + match &self.source {
                    Source::Boxes => 0,
                    Source::Triangles(t) => t.capacity() * size_of::<[glam::DVec3; 3]>(),
                },
        }
    }
}
