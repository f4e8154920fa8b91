//! The wide BVH's [`Accelerator`] implementation: ray queries by [`WideBvh::traverse_leaves`], box
//! and nearest-point queries by branch and bound over the lanes' boxes, and refitting.

use super::{EMPTY_LANE, LEAF_BIT, WIDTH, WideBvh, WideNode};
use crate::Ray;
use crate::bvh::round_outward;
use crate::error::{BuildError, ValidationError, check_bounds};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats};
use isotrace_geom::{Aabb, Point3};

impl Accelerator for WideBvh {
    fn name(&self) -> &'static str {
        "bvh"
    }

    fn primitive_count(&self) -> usize {
        WideBvh::primitive_count(self)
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

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, f: F) {
        if self.nodes.is_empty() || query.is_empty() {
            return;
        }
        if self.split {
            // a primitive may be met in several leaves: report each once
            let mut found = Vec::new();
            self.overlapping_entries(bounds, query, |p| found.push(p));
            found.sort_unstable();
            found.dedup();
            found.into_iter().for_each(f);
            return;
        }
        self.overlapping_entries(bounds, query, f);
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        self.nearest_entry(point, max_distance, distance)
    }

    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        self.refit_boxes(bounds, centroids)
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn stats(&self) -> StructureStats {
        let leaves =
            self.nodes.iter().map(|n| n.child.iter().filter(|&&c| c != EMPTY_LANE && c & LEAF_BIT != 0).count()).sum();
        StructureStats {
            nodes: self.nodes.len(),
            leaves,
            depth: self.depth(),
            references: self.reference_count(),
            bytes: self.nodes.capacity() * size_of::<WideNode>() + self.primitive_indices.capacity() * size_of::<u32>(),
        }
    }
}

impl WideBvh {
    /// Every leaf entry whose lane box and primitive box overlap `query` (repeated entries of a
    /// split tree as often as they are met).
    fn overlapping_entries<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, mut f: F) {
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE || !node.lane_box(lane).overlaps(query) {
                    continue;
                }
                if child & LEAF_BIT != 0 {
                    self.leaf(child, node.count[lane])
                        .iter()
                        .filter(|&&p| bounds[p as usize].overlaps(query))
                        .for_each(|&p| f(p));
                } else {
                    stack.push(child);
                }
            }
        }
    }

    /// Branch and bound over the lanes' boxes, nearest first (a repeated entry of a split tree
    /// costs a second distance, never a wrong answer: the part holding the nearest point is in some
    /// leaf whose box is no farther).
    fn nearest_entry<F: FnMut(u32) -> f64>(
        &self,
        point: Point3,
        max_distance: f64,
        mut distance: F,
    ) -> Option<Nearest> {
        if self.nodes.is_empty() || !point.is_finite() || max_distance.is_nan() {
            return None;
        }
        let mut best: Option<Nearest> = None;
        let mut bound = max_distance;
        // (child reference, count, lower bound)
        let mut stack: Vec<(u32, u32, f64)> = vec![(0, 0, 0.0)];
        while let Some((child, count, lower)) = stack.pop() {
            if lower >= bound {
                continue;
            }
            if child & LEAF_BIT != 0 {
                for &primitive in self.leaf(child, count) {
                    let d = distance(primitive);
                    if d < bound {
                        bound = d;
                        best = Some(Nearest { primitive, distance: d });
                    }
                }
                continue;
            }
            let node = &self.nodes[child as usize];
            let mut lanes: Vec<(u32, u32, f64)> = (0..WIDTH)
                .filter(|&lane| node.child[lane] != EMPTY_LANE)
                .map(|lane| (node.child[lane], node.count[lane], node.lane_box(lane).distance_squared_to(point).sqrt()))
                .collect();
            // nearest last, so popped first
            lanes.sort_by(|a, b| b.2.total_cmp(&a.2));
            stack.extend(lanes);
        }
        best
    }

    /// New leaf boxes from `bounds` (whole primitives, also in a split tree), interior boxes from
    /// their lanes, bottom up.
    fn refit_boxes(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        if bounds.len() != WideBvh::primitive_count(self) || centroids.len() != bounds.len() {
            return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: centroids.len() });
        }
        for (index, b) in bounds.iter().enumerate() {
            check_bounds(index, b)?;
        }
        // children come after their parents: one backward pass sees every child first
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE {
                    continue;
                }
                let (min, max) = if child & LEAF_BIT != 0 {
                    round_outward(
                        &self
                            .leaf(child, node.count[lane])
                            .iter()
                            .fold(Aabb::EMPTY, |acc, &p| acc.union(&bounds[p as usize])),
                    )
                } else {
                    let c = &self.nodes[child as usize];
                    let mut min = [f32::INFINITY; 3];
                    let mut max = [f32::NEG_INFINITY; 3];
                    for l in (0..WIDTH).filter(|&l| c.child[l] != EMPTY_LANE) {
                        for axis in 0..3 {
                            min[axis] = min[axis].min(c.bounds[axis][l]);
                            max[axis] = max[axis].max(c.bounds[3 + axis][l]);
                        }
                    }
                    (min, max)
                };
                self.nodes[i].set_lane(lane, min, max, child, node.count[lane]);
            }
        }
        if let Some(root) = self.nodes.first() {
            for axis in 0..3 {
                let live = (0..WIDTH).filter(|&l| root.child[l] != EMPTY_LANE);
                self.bounds_min[axis] = live.clone().map(|l| root.bounds[axis][l]).fold(f32::INFINITY, f32::min);
                self.bounds_max[axis] = live.map(|l| root.bounds[3 + axis][l]).fold(f32::NEG_INFINITY, f32::max);
            }
        }
        Ok(())
    }
}
