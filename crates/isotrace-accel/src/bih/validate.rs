//! Structural validation of both BIH kinds, as public API.
//!
//! [`Bih`]'s [`validate`](crate::Accelerator::validate) checks, and reports the first violation of:
//! - node 0 is the root; an interior node's axis is 0, 1 or 2 and its children `left, left + 1`
//!   exist and come after it; every node is reached exactly once from the root;
//! - leaves are non-empty and their ranges lie inside the primitive index array;
//! - every primitive `0..n` appears exactly once in the primitive index array, and in exactly one leaf;
//! - every leaf's primitives' boxes (`f64`, compared exactly) lie inside the scene box and the clip
//!   planes on the path to the leaf (below the left max in a left subtree, above the right min in
//!   a right one): the region traversal clips rays to.
//!
//! [`LazyBih`]'s checks the same of the part built so far, counting an unexpanded node's
//! pending primitives as its own (every primitive in exactly one leaf or pending node, inside the
//! planes on its path); it expands nothing.
//!
//! ```
//! use isotrace_accel::{Accelerator, Invariant, bih::{Bih, BihOptions}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bih = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! assert_eq!(bih.validate(&bounds), Ok(()));
//! // checked against a moved primitive: it now pokes out of the planes on its leaf's path
//! let mut moved = bounds.clone();
//! moved[3] = Aabb::around(Point3::new(12.0, 0.0, 0.0), 0.5);
//! assert!(matches!(bih.validate(&moved).unwrap_err().problem, Invariant::PrimitiveOutsideClip { .. }));
//! ```

use super::Bih;
use super::lazy::{Expansion, LazyBih, LazyNode};
use super::tree::Tree;
use crate::error::{Invariant, check_index_permutation};
use isotrace_geom::Aabb;

/// The region a node's primitives must lie in: the scene box cut by the planes on its path.
#[derive(Clone, Copy)]
pub(super) struct PathBox {
    min: [f32; 3],
    max: [f32; 3],
}

impl PathBox {
    fn scene(min: [f32; 3], max: [f32; 3]) -> Self {
        Self { min, max }
    }

    /// The left and right children's regions under clip planes `clip` on `axis`.
    fn split(&self, axis: usize, clip: [f32; 2]) -> (Self, Self) {
        let (mut left, mut right) = (*self, *self);
        left.max[axis] = left.max[axis].min(clip[0]);
        right.min[axis] = right.min[axis].max(clip[1]);
        // a NaN plane must fail the containment test, not vanish in `min`/`max`
        if clip[0].is_nan() {
            left.max[axis] = f32::NAN;
        }
        if clip[1].is_nan() {
            right.min[axis] = f32::NAN;
        }
        (left, right)
    }

    fn holds(&self, b: &Aabb) -> bool {
        (0..3).all(|a| f64::from(self.min[a]) <= b.min[a] && b.max[a] <= f64::from(self.max[a]))
    }
}

impl Bih {
    /// Checks every invariant on the module page against `bounds`, returning the first violation.
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        check_index_permutation(&self.primitive_indices, self.nodes.len(), bounds.len())?;
        let count = self.primitive_indices.len();
        let mut region: Vec<Option<PathBox>> = vec![None; self.nodes.len()];
        if let Some(r) = region.first_mut() {
            *r = Some(PathBox::scene(self.scene_min, self.scene_max));
        }
        let mut covered = vec![0usize; count];
        // children come after parents (checked), so a forward pass sees each parent first
        for (i, node) in self.nodes.iter().enumerate() {
            let path = region[i].ok_or(Invariant::NodeUnreachable { node: i })?;
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let leaf_count = node.primitive_count() as usize;
                if first + leaf_count > count {
                    return Err(Invariant::BadLeafRange { node: i, first, count: leaf_count, len: count });
                }
                for c in &mut covered[first..first + leaf_count] {
                    *c += 1;
                }
                for &primitive in &self.primitive_indices[first..first + leaf_count] {
                    if !path.holds(&bounds[primitive as usize]) {
                        return Err(Invariant::PrimitiveOutsideClip { node: i, primitive });
                    }
                }
            } else {
                let axis = node.axis();
                if axis > 2 {
                    return Err(Invariant::BadAxis { node: i, axis });
                }
                let left = node.left_child() as usize;
                if left <= i || left + 1 >= self.nodes.len() {
                    return Err(Invariant::BadChild { node: i, child: left, nodes: self.nodes.len() });
                }
                let (left_box, right_box) = path.split(axis, node.clip);
                for (child, child_box) in [(left, left_box), (left + 1, right_box)] {
                    if region[child].is_some() {
                        return Err(Invariant::NodeShared { node: child });
                    }
                    region[child] = Some(child_box);
                }
            }
        }
        if let Some((entry, &leaves)) = covered.iter().enumerate().find(|&(_, &c)| c != 1) {
            return Err(Invariant::EntryCoverage { entry, leaves });
        }
        Ok(())
    }
}

impl LazyBih {
    /// Checks the invariants of the module page on the part built so far (expands nothing).
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        let count = self.primitive_count();
        if count != bounds.len() {
            return Err(Invariant::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        let Some(root) = self.root_node() else {
            return if count == 0 { Ok(()) } else { Err(Invariant::EmptyMismatch { nodes: 0, primitives: count }) };
        };
        let (scene_min, scene_max) = self.scene();
        let mut seen = vec![false; count];
        let mut stack: Vec<(&LazyNode, PathBox)> = vec![(root, PathBox::scene(scene_min, scene_max))];
        let mut number = 0;
        while let Some((node, path)) = stack.pop() {
            let check = |primitives: &[u32], seen: &mut [bool]| -> Result<(), Invariant> {
                for (entry, &primitive) in primitives.iter().enumerate() {
                    let slot = seen.get_mut(primitive as usize).ok_or(Invariant::PrimitiveOutOfRange {
                        entry,
                        primitive,
                        count,
                    })?;
                    if *slot {
                        return Err(Invariant::PrimitiveRepeated { primitive });
                    }
                    *slot = true;
                    if !path.holds(&bounds[primitive as usize]) {
                        return Err(Invariant::PrimitiveOutsideClip { node: number, primitive });
                    }
                }
                Ok(())
            };
            match node.peek() {
                Ok(Expansion::Leaf(primitives)) => check(primitives, &mut seen)?,
                Ok(Expansion::Interior { axis, clip, children, .. }) => {
                    let axis = usize::from(*axis);
                    if axis > 2 {
                        return Err(Invariant::BadAxis { node: number, axis });
                    }
                    let (left_box, right_box) = path.split(axis, *clip);
                    stack.push((&children[1], right_box));
                    stack.push((&children[0], left_box));
                }
                Err(pending) => check(&pending, &mut seen)?,
            }
            number += 1;
        }
        if let Some(primitive) = seen.iter().position(|&s| !s) {
            return Err(Invariant::Unreferenced { primitive: primitive as u32 });
        }
        Ok(())
    }
}
