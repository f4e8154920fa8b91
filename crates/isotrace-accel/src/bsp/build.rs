//! The box-plane build (axis-aligned candidate planes through sampled box faces and centroids,
//! chosen by the surface area heuristic), and the flattening both builds share.

use super::{BspNode, BspOptions, BspTree, Source, auto_depth};
use crate::bvh::round_outward;
use crate::error::{BuildError, check_inputs};
use isotrace_geom::{Aabb, Point3};

/// Nodes with more primitives than this build their children on two threads.
pub(super) const PARALLEL: usize = 2048;

/// The most references a split may make of a node's `n` primitives: `1.5 n`.
const DUPLICATION: f64 = 1.5;

/// A subtree while building (flattened once complete).
pub(super) enum Built {
    /// A leaf and its primitives (ascending), with their union box.
    Leaf { primitives: Vec<u32>, bounds: Aabb },
    /// A split: the plane (in a node whose links are filled in by flattening), the primitives stored
    /// at it (coplanar), the children and the union box of everything below.
    Interior { plane: BspNode, coplanar: Vec<u32>, front: Box<Built>, back: Box<Built>, bounds: Aabb },
}

/// The deepest a BSP tree may be built (its builder recurses once per level).
const MAX_BSP_DEPTH: usize = 64;

impl BspOptions {
    pub(super) fn check(&self) -> Result<(), BuildError> {
        if self.candidates == 0 {
            return Err(BuildError::InvalidOptions("bsp candidates must be at least 1"));
        }
        if self.leaf_size == 0 {
            return Err(BuildError::InvalidOptions("bsp leaf_size must be at least 1"));
        }
        // the builder recurses once per level
        if self.max_depth.is_some_and(|d| d > MAX_BSP_DEPTH) {
            return Err(BuildError::InvalidOptions("bsp max_depth must be at most 64"));
        }
        let costs_ok = |c: f64| c.is_finite() && c >= 0.0;
        if !costs_ok(self.traversal_cost) || !costs_ok(self.intersection_cost) || self.intersection_cost == 0.0 {
            return Err(BuildError::InvalidOptions(
                "bsp costs must be finite, non-negative, the intersection cost positive",
            ));
        }
        Ok(())
    }
}

/// The measure the surface area heuristic weighs children by: the box's surface area, or its
/// summed extents for a box flat on two axes (so lines of primitives still split).
pub(super) fn area(b: &Aabb, flat: bool) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let s = b.size();
    if flat { s.x + s.y + s.z } else { 2.0 * (s.x * s.y + s.y * s.z + s.z * s.x) }
}

/// Which sides of the axis-aligned plane `x[axis] = position` a box goes to: `(front, back)`. Each
/// side it reaches strictly; a box flat in the plane both (the traversal covers the plane itself
/// from both sides).
#[inline]
pub(super) fn classify_box(axis: usize, position: f64, b: &Aabb) -> (bool, bool) {
    let (lo, hi) = (b.min[axis], b.max[axis]);
    let in_plane = lo == position && hi == position;
    (hi > position || in_plane, lo < position || in_plane)
}

/// Flattens `built` into the arrays, preorder (a node, then its front subtree, then its back one).
pub(super) fn flatten(built: Built, nodes: &mut Vec<BspNode>, boxes: &mut Vec<Aabb>, references: &mut Vec<u32>) -> u32 {
    let index = nodes.len() as u32;
    match built {
        Built::Leaf { primitives, bounds } => {
            nodes.push(BspNode::leaf(references.len() as u32, primitives.len() as u32));
            boxes.push(bounds);
            references.extend(primitives);
        }
        Built::Interior { mut plane, coplanar, front, back, bounds } => {
            plane.first = references.len() as u32;
            plane.count = coplanar.len() as u32;
            references.extend(coplanar);
            nodes.push(plane);
            boxes.push(bounds);
            let f = flatten(*front, nodes, boxes, references);
            let b = flatten(*back, nodes, boxes, references);
            nodes[index as usize].front = f;
            nodes[index as usize].back = b;
        }
    }
    index
}

impl BspTree {
    /// Assembles a tree from a finished build.
    pub(super) fn assemble(built: Option<Built>, options: BspOptions, count: usize, source: Source) -> Self {
        let mut tree = Self {
            options,
            nodes: Vec::new(),
            boxes: Vec::new(),
            box_min: [0.0; 3],
            box_max: [0.0; 3],
            references: Vec::new(),
            primitive_count: count,
            source,
        };
        if let Some(built) = built {
            let mut boxes = Vec::new();
            flatten(built, &mut tree.nodes, &mut boxes, &mut tree.references);
            tree.boxes = boxes.iter().map(|b| round_outward(b).into()).collect();
            [tree.box_min, tree.box_max] = tree.boxes[0];
        }
        tree
    }

    /// Builds an axis-aligned BSP over primitives given by their bounds and centroids (see the
    /// module page).
    ///
    /// # Errors
    /// [`BuildError`] for mismatched lengths, non-finite or inverted boxes, non-finite centroids,
    /// more than `2³² − 1` primitives, or unusable options.
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BspOptions) -> Result<Self, BuildError> {
        options.check()?;
        check_inputs(bounds, centroids, u32::MAX as usize - 1)?;
        let n = bounds.len();
        let built = (n > 0).then(|| {
            let context =
                BoxBuild { bounds, centroids, options, max_depth: options.max_depth.unwrap_or_else(|| auto_depth(n)) };
            context.node((0..n as u32).collect(), Aabb::EVERYTHING, 0)
        });
        Ok(Self::assemble(built, options, n, Source::Boxes))
    }
}

/// What every node of the box build reads.
struct BoxBuild<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Point3],
    options: BspOptions,
    max_depth: usize,
}

impl BoxBuild<'_> {
    fn node(&self, primitives: Vec<u32>, cell: Aabb, depth: usize) -> Built {
        let bounds = primitives.iter().fold(Aabb::EMPTY, |a, &p| a.union(&self.bounds[p as usize]));
        let n = primitives.len();
        if n <= self.options.leaf_size || depth >= self.max_depth {
            return Built::Leaf { primitives, bounds };
        }
        let Some((axis, position)) = self.best_split(&primitives, &bounds.intersection(&cell)) else {
            return Built::Leaf { primitives, bounds };
        };
        let mut front = Vec::new();
        let mut back = Vec::new();
        for &p in &primitives {
            let (f, b) = classify_box(axis, position, &self.bounds[p as usize]);
            if f {
                front.push(p);
            }
            if b {
                back.push(p);
            }
        }
        if front.len() == n && back.len() == n {
            return Built::Leaf { primitives, bounds };
        }
        drop(primitives);
        let (mut front_cell, mut back_cell) = (cell, cell);
        front_cell.min[axis] = position;
        back_cell.max[axis] = position;
        let (front, back) = if n > PARALLEL {
            rayon::join(|| self.node(front, front_cell, depth + 1), || self.node(back, back_cell, depth + 1))
        } else {
            (self.node(front, front_cell, depth + 1), self.node(back, back_cell, depth + 1))
        };
        let mut normal = [0.0; 3];
        normal[axis] = 1.0;
        let mut point = [0.0; 3];
        point[axis] = position;
        let plane = BspNode { normal, point, band: 0.0, front: 0, back: 0, first: 0, count: 0, axis: axis as u32 };
        Built::Interior { plane, coplanar: Vec::new(), front: Box::new(front), back: Box::new(back), bounds }
    }

    /// The cheapest split by the surface area heuristic among planes through the box faces and
    /// centroids of a sample of `primitives`, or `None` when a leaf is cheaper.
    fn best_split(&self, primitives: &[u32], node_box: &Aabb) -> Option<(usize, f64)> {
        let n = primitives.len();
        let size = node_box.size();
        let flat = (0..3).filter(|&a| size[a] > 0.0).count() < 2;
        let whole = area(node_box, flat);
        if whole.is_nan() || whole <= 0.0 {
            return None;
        }
        let (ct, ci) = (self.options.traversal_cost, self.options.intersection_cost);
        let mut best: Option<(f64, usize, f64)> = None;
        // small nodes try every primitive's planes (exact surface area heuristic near the leaves)
        let sample =
            if n <= 4 * self.options.candidates { n } else { self.options.candidates.max((n as f64).sqrt() as usize) };
        let stride = n / sample;
        for axis in 0..3 {
            let mut positions: Vec<f64> = Vec::with_capacity(3 * sample);
            for k in 0..sample {
                let p = primitives[k * stride] as usize;
                positions.extend([self.bounds[p].min[axis], self.bounds[p].max[axis], self.centroids[p][axis]]);
            }
            positions.retain(|&x| x > node_box.min[axis] && x < node_box.max[axis]);
            if positions.is_empty() {
                continue;
            }
            positions.sort_unstable_by(f64::total_cmp);
            positions.dedup();
            // front(j) = #{max > c_j}: a primitive counts for j < (number of c below its max);
            // back(j) = #{min < c_j}: for j >= (number of c at or below its min)
            let m = positions.len();
            let mut front_hist = vec![0u32; m + 1];
            let mut back_hist = vec![0u32; m + 1];
            for &p in primitives {
                let b = &self.bounds[p as usize];
                front_hist[positions.partition_point(|&c| c < b.max[axis])] += 1;
                back_hist[positions.partition_point(|&c| c <= b.min[axis])] += 1;
            }
            let mut front = vec![0u32; m];
            let mut running = 0;
            for j in (0..m).rev() {
                running += front_hist[j + 1];
                front[j] = running;
            }
            let mut back = 0;
            for (j, &c) in positions.iter().enumerate() {
                back += back_hist[j];
                let (mut lo_box, mut hi_box) = (*node_box, *node_box);
                lo_box.max[axis] = c;
                hi_box.min[axis] = c;
                let (nf, nb) = (f64::from(front[j]), f64::from(back));
                if nf + nb > DUPLICATION * n as f64 {
                    // overlapping boxes: the heuristic would cut piles of them into slivers, each
                    // repeated on both sides (on flat scenes without end), for little gain
                    continue;
                }
                let mut cost = ct + ci * (area(&hi_box, flat) * nf + area(&lo_box, flat) * nb) / whole;
                if nf == 0.0 || nb == 0.0 {
                    // cutting off empty space pays (the usual kd-tree bonus)
                    cost *= 0.8;
                }
                if best.is_none_or(|(b, _, _)| cost < b) {
                    best = Some((cost, axis, c));
                }
            }
        }
        let (cost, axis, position) = best?;
        (cost < ci * n as f64).then_some((axis, position))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Accelerator;
    use glam::DVec3;

    fn boxes(n: usize, flat: bool) -> (Vec<Aabb>, Vec<Point3>) {
        let bounds: Vec<Aabb> = (0..n)
            .map(|i| {
                let f = i as f64;
                let c = DVec3::new(
                    (f * 0.37).sin() * 10.0,
                    (f * 0.71).cos() * 10.0,
                    if flat { 0.0 } else { (f * 1.3).sin() * 10.0 },
                );
                Aabb::new(
                    c - DVec3::new(0.3, 0.2, if flat { 0.0 } else { 0.4 }),
                    c + DVec3::new(0.3, 0.2, if flat { 0.0 } else { 0.4 }),
                )
            })
            .collect();
        let centroids = bounds.iter().map(Aabb::center).collect();
        (bounds, centroids)
    }

    #[test]
    fn the_box_build_splits_and_validates() {
        for flat in [false, true] {
            let (bounds, centroids) = boxes(3000, flat);
            let bsp = BspTree::build(&bounds, &centroids, BspOptions::default()).unwrap();
            bsp.validate(&bounds).unwrap();
            let stats = bsp.stats();
            assert!(stats.depth > 8 && stats.leaves > 300, "flat {flat}: {stats:?}");
            // the flat scene's boxes overlap about twice over, so small leaves repeat them
            assert!(stats.references < if flat { 8 } else { 2 } * bounds.len(), "{stats:?}");
        }
    }

    #[test]
    fn equal_boxes_make_one_leaf() {
        let bounds = vec![Aabb::around(DVec3::ONE, 1.0); 50];
        let centroids = vec![DVec3::ONE; 50];
        let bsp = BspTree::build(&bounds, &centroids, BspOptions::default()).unwrap();
        assert_eq!(bsp.stats().nodes, 1);
        bsp.validate(&bounds).unwrap();
    }

    #[test]
    fn bad_options_are_refused() {
        let (bounds, centroids) = boxes(10, false);
        for o in [
            BspOptions::default().with_candidates(0),
            BspOptions::default().with_leaf_size(0),
            BspOptions { intersection_cost: 0.0, ..BspOptions::default() },
            BspOptions { traversal_cost: f64::NAN, ..BspOptions::default() },
        ] {
            assert!(matches!(BspTree::build(&bounds, &centroids, o), Err(BuildError::InvalidOptions(_))));
        }
        assert!(matches!(
            BspTree::build(&bounds, &centroids[1..], BspOptions::default()),
            Err(BuildError::LengthMismatch { .. })
        ));
    }
}
