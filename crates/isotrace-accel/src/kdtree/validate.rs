//! Structural validation of a kd-tree: its [`validate`](crate::Accelerator::validate) reports the
//! first violation of
//! - the tree is empty exactly when there are no primitives, and was built over `bounds.len()`;
//! - the root voxel holds every primitive's box;
//! - node 0 is the root; an interior node's below child is the next node and its above child comes
//!   after that, inside the array; every node is reached exactly once from the root;
//! - every split lies strictly inside its node's voxel (the voxels nest);
//! - every leaf's references lie inside the reference array, name primitives `0..n`, and name only
//!   primitives whose box meets the leaf's closed voxel;
//! - **coverage**, the invariant ray traversal and box queries rest on: every point of every
//!   primitive's box lies in the closed voxel of some leaf that references the primitive. Checked
//!   by descending with the box clipped to each voxel: a box reaching across a plane must be covered
//!   on both sides, one ending (starting) exactly at the plane by the below (above) side alone, and a
//!   flat box lying in the plane by either side. So every leaf whose voxel a box overlaps with
//!   positive extent across the plane references it; a box merely touching a plane is, as in Wald and
//!   Havran's classification, required only on its own side (its face is in that side's closed voxel).
//!
//! ```
//! use isotrace_accel::{Accelerator, Invariant, kdtree::{KdOptions, KdTree}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.3)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let tree = KdTree::build(&bounds, &centroids, KdOptions::default()).unwrap();
//! assert_eq!(tree.validate(&bounds), Ok(()));
//! // the same tree checked against a grown primitive: it now reaches into its neighbours' leaves
//! let mut grown = bounds.clone();
//! grown[4] = Aabb::new(Point3::new(3.1, -0.3, -0.3), Point3::new(4.9, 0.3, 0.3));
//! assert!(matches!(tree.validate(&grown).unwrap_err().problem, Invariant::NotCovered { primitive: 4, .. }));
//! // and against a moved one: it is referenced where its box no longer is
//! let mut moved = bounds.clone();
//! moved[4] = Aabb::around(Point3::new(12.0, 0.0, 0.0), 0.3);
//! let problem = tree.validate(&moved).unwrap_err().problem;
//! assert!(matches!(problem, Invariant::ReferenceOutsideNode { primitive: 4, .. }));
//! ```

use super::KdTree;
use crate::error::Invariant;
use isotrace_geom::Aabb;

impl KdTree {
    /// Checks every invariant listed on the module page against `bounds` (the primitives' current
    /// boxes), returning the first violation.
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        let count = self.primitive_count;
        if count != bounds.len() {
            return Err(Invariant::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        if self.nodes.is_empty() != (count == 0) {
            return Err(Invariant::EmptyMismatch { nodes: self.nodes.len(), primitives: count });
        }
        if count == 0 {
            return Ok(());
        }
        let root = self.root().to_aabb();
        if let Some(p) =
            (0..count).find(|&p| !(root.min.cmple(bounds[p].min).all() && root.max.cmpge(bounds[p].max).all()))
        {
            return Err(Invariant::OutsideRoot { primitive: p as u32 });
        }
        // structure, walked from the root with the voxels
        let len = self.nodes.len();
        let mut reached = vec![false; len];
        // per leaf, its references sorted (for the coverage check): (start, end) into `sorted`
        let mut leaf_range = vec![(0usize, 0usize); len];
        let mut sorted = Vec::with_capacity(self.references.len());
        let mut stack = vec![(0usize, self.root())];
        reached[0] = true;
        while let Some((index, voxel)) = stack.pop() {
            let node = &self.nodes[index];
            if node.is_leaf() {
                let (first, n) = (node.first_reference() as usize, node.reference_count() as usize);
                if first + n > self.references.len() {
                    return Err(Invariant::BadLeafRange { node: index, first, count: n, len: self.references.len() });
                }
                let start = sorted.len();
                for &primitive in &self.references[first..first + n] {
                    let b = bounds.get(primitive as usize).ok_or(Invariant::ReferenceOutOfRange {
                        node: index,
                        primitive,
                        count,
                    })?;
                    if !b.overlaps(&voxel.to_aabb()) {
                        return Err(Invariant::ReferenceOutsideNode { node: index, primitive });
                    }
                    sorted.push(primitive);
                }
                sorted[start..].sort_unstable();
                leaf_range[index] = (start, sorted.len());
                continue;
            }
            let (below, above) = (index + 1, node.above_child() as usize);
            if above <= below || above >= len {
                return Err(Invariant::BadChild { node: index, child: above, nodes: len });
            }
            let (axis, split) = (node.axis(), node.split());
            if !(voxel.min[axis] < split && split < voxel.max[axis]) {
                return Err(Invariant::SplitOutsideVoxel {
                    node: index,
                    axis,
                    split,
                    min: voxel.min[axis],
                    max: voxel.max[axis],
                });
            }
            let (low, high) = voxel.split(axis, split);
            for (child, v) in [(below, low), (above, high)] {
                if reached[child] {
                    return Err(Invariant::NodeShared { node: child });
                }
                reached[child] = true;
                stack.push((child, v));
            }
        }
        if let Some(node) = reached.iter().position(|&r| !r) {
            return Err(Invariant::NodeUnreachable { node });
        }
        let references = |leaf: usize| &sorted[leaf_range[leaf].0..leaf_range[leaf].1];
        for (p, b) in bounds.iter().enumerate() {
            self.covered(0, *b, p as u32, &references)
                .map_err(|node| Invariant::NotCovered { primitive: p as u32, node })?;
        }
        Ok(())
    }

    /// Whether the subtree of `node` covers the box `b` (clipped to its voxel) of `primitive`;
    /// otherwise the first leaf found missing it.
    fn covered<'a>(
        &self,
        node: usize,
        b: Aabb,
        primitive: u32,
        references: &impl Fn(usize) -> &'a [u32],
    ) -> Result<(), usize> {
        let n = &self.nodes[node];
        if n.is_leaf() {
            return if references(node).binary_search(&primitive).is_ok() { Ok(()) } else { Err(node) };
        }
        let (axis, split) = (n.axis(), f64::from(n.split()));
        let (below, above) = (node + 1, n.above_child() as usize);
        let (lo, hi) = (b.min[axis], b.max[axis]);
        let (mut low, mut high) = (b, b);
        low.max[axis] = hi.min(split);
        high.min[axis] = lo.max(split);
        if hi < split || (hi == split && lo < split) {
            self.covered(below, b, primitive, references)
        } else if lo > split || (lo == split && hi > split) {
            self.covered(above, b, primitive, references)
        } else if lo < split && hi > split {
            self.covered(below, low, primitive, references)?;
            self.covered(above, high, primitive, references)
        } else {
            // flat in the plane: either side
            self.covered(below, b, primitive, references).or_else(|_| self.covered(above, b, primitive, references))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{KdNode, KdOptions};
    use super::*;
    use isotrace_geom::Point3;

    /// A scene with straddling boxes: a row of small cubes and long bars across them.
    fn scene() -> Vec<Aabb> {
        let mut bounds: Vec<Aabb> = (0..60)
            .map(|i| Aabb::around(Point3::new((i % 10) as f64 * 2.0, (i / 10) as f64 * 2.0, 0.0), 0.5))
            .collect();
        bounds.extend((0..6).map(|j| {
            Aabb::new(Point3::new(-0.5, j as f64 * 2.0 - 0.2, 0.6), Point3::new(18.5, j as f64 * 2.0 + 0.2, 0.9))
        }));
        bounds
    }

    fn tree(bounds: &[Aabb]) -> KdTree {
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let tree = KdTree::build(bounds, &centroids, KdOptions::default()).unwrap();
        tree.check(bounds).unwrap();
        assert!(tree.references.len() > bounds.len(), "the bars straddle planes");
        tree
    }

    fn first_leaf_with_references(tree: &KdTree) -> usize {
        tree.nodes.iter().position(|n| n.is_leaf() && n.reference_count() > 0).unwrap()
    }

    #[test]
    fn a_missing_reference_is_caught() {
        let bounds = scene();
        let mut broken = tree(&bounds);
        // drop one reference of a leaf: whichever primitive it was now misses that voxel
        let leaf = first_leaf_with_references(&broken);
        let node = broken.nodes[leaf];
        let first = node.first_reference() as usize;
        let dropped = broken.references[first];
        broken.references.remove(first);
        broken.nodes[leaf] = KdNode::leaf(node.first_reference(), node.reference_count() - 1);
        for n in &mut broken.nodes {
            if n.is_leaf() && n.first_reference() as usize > first {
                *n = KdNode::leaf(n.first_reference() - 1, n.reference_count());
            }
        }
        assert_eq!(broken.check(&bounds), Err(Invariant::NotCovered { primitive: dropped, node: leaf }));
    }

    #[test]
    fn a_reference_to_a_primitive_elsewhere_is_caught() {
        let bounds = scene();
        let mut broken = tree(&bounds);
        let leaf = first_leaf_with_references(&broken);
        let first = broken.nodes[leaf].first_reference() as usize;
        // a primitive far from this leaf's voxel (its own references elsewhere stay)
        let far = (0..bounds.len() as u32).max_by(|&a, &b| {
            let here = bounds[broken.references[first] as usize].center();
            (bounds[a as usize].center() - here).length().total_cmp(&(bounds[b as usize].center() - here).length())
        });
        let replaced = broken.references[first];
        broken.references[first] = far.unwrap();
        let result = broken.check(&bounds);
        let caught = match result {
            // the far primitive does not meet this voxel ...
            Err(Invariant::ReferenceOutsideNode { node, primitive }) => node == leaf && Some(primitive) == far,
            // ... or, if it does, the replaced one is now missing here
            Err(Invariant::NotCovered { primitive, .. }) => primitive == replaced,
            _ => false,
        };
        assert!(caught, "{result:?}");
    }

    #[test]
    fn bad_indices_and_splits_are_caught() {
        let bounds = scene();
        let good = tree(&bounds);
        let interior = good.nodes.iter().position(|n| !n.is_leaf()).unwrap();
        let node = good.nodes[interior];

        let mut broken = good.clone();
        broken.nodes[interior] = KdNode::interior(node.axis(), node.split(), broken.nodes.len() as u32);
        assert!(matches!(broken.check(&bounds), Err(Invariant::BadChild { .. })));

        let mut broken = good.clone();
        broken.nodes[interior] = KdNode::interior(node.axis(), node.split(), interior as u32 + 1);
        assert!(matches!(broken.check(&bounds), Err(Invariant::BadChild { .. })));

        for split in [1e6, -1e6, f32::NAN, good.root_min[node.axis()]] {
            let mut broken = good.clone();
            broken.nodes[interior] = KdNode::interior(node.axis(), split, node.above_child());
            assert!(matches!(broken.check(&bounds), Err(Invariant::SplitOutsideVoxel { .. })), "split {split}");
        }

        let leaf = first_leaf_with_references(&good);
        let mut broken = good.clone();
        broken.nodes[leaf] = KdNode::leaf(broken.references.len() as u32, 1);
        assert!(matches!(broken.check(&bounds), Err(Invariant::BadLeafRange { .. })));

        let mut broken = good.clone();
        let first = broken.nodes[leaf].first_reference() as usize;
        broken.references[first] = bounds.len() as u32;
        assert!(matches!(broken.check(&bounds), Err(Invariant::ReferenceOutOfRange { .. })));

        // the root made smaller than the boxes
        let mut broken = good.clone();
        broken.root_max[1] -= 0.25;
        assert!(matches!(broken.check(&bounds), Err(Invariant::OutsideRoot { .. })));

        // other bounds than the tree was built over
        assert!(matches!(good.check(&bounds[1..]), Err(Invariant::PrimitiveCountMismatch { .. })));
        let mut broken = good.clone();
        broken.nodes.clear();
        assert!(matches!(broken.check(&bounds), Err(Invariant::EmptyMismatch { .. })));

        // a node shared by two parents: point the above child of the root at the below subtree's
        // node so some node is reached twice (or another unreached)
        let mut broken = good.clone();
        let root = broken.nodes[0];
        broken.nodes[0] = KdNode::interior(root.axis(), root.split(), root.above_child() + 1);
        assert!(broken.check(&bounds).is_err());
    }
}
