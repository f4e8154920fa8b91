//! The BIH node: 16 bytes, `#[repr(C)]`, [`bytemuck::Pod`].
//!
//! Layout: `clip: [f32; 2]`, `index: u32`, `count_or_axis: u32`.
//! - An **interior** node has `count_or_axis = INTERIOR_FLAG | axis` (0..3), `index` = its left
//!   child (the right child is `index + 1`, children after their parent), and two clip planes on
//!   `axis`: `clip[0]` is the largest coordinate of the left child's primitives (rounded up to `f32`),
//!   `clip[1]` the smallest of the right child's (rounded down). The planes may overlap
//!   (`clip[0] > clip[1]`: primitives straddle the split) or leave a gap (empty space cut off).
//! - A **leaf** has `count_or_axis = count` (high bit clear) and `index` = its first entry in the
//!   primitive index array; `clip` is unused (zero).
//!
//! ```
//! use isotrace_accel::bih::{Bih, BihNode, BihOptions};
//! use isotrace_geom::{Aabb, Point3};
//! assert_eq!(std::mem::size_of::<BihNode>(), 16);
//! // two clusters along z: the root splits them on axis 2, the gap between its planes
//! let bounds: Vec<Aabb> =
//!     (0..20).map(|i| Aabb::around(Point3::new(0.0, 0.0, if i < 10 { 0.0 } else { 8.0 }), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bih = Bih::build(&bounds, &centroids, BihOptions::paper()).unwrap();
//! let root = bih.nodes()[0];
//! assert!(!root.is_leaf());
//! assert_eq!((root.left_child(), root.axis(), root.clip()), (1, 2, [0.5, 7.5]));
//! let leaves = bih.nodes().iter().filter(|n| n.is_leaf());
//! assert_eq!(leaves.map(|n| n.primitive_count()).sum::<u32>(), 20);
//! ```

use crate::bvh::INTERIOR_FLAG;
use bytemuck::{Pod, Zeroable};

/// One BIH node (see the module page for the encoding).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BihNode {
    /// Interior: the left child's upper plane and the right child's lower plane on the split axis.
    pub(crate) clip: [f32; 2],
    /// Leaf: first entry in the primitive index array; interior: index of the left child.
    pub(crate) index: u32,
    /// Leaf: primitive count; interior: [`INTERIOR_FLAG`] | split axis.
    pub(crate) count_or_axis: u32,
}

const _: () = assert!(std::mem::size_of::<BihNode>() == 16);

impl BihNode {
    /// A leaf holding `count` primitive index entries from `first`.
    pub(crate) fn leaf(first: u32, count: u32) -> Self {
        debug_assert!(count & INTERIOR_FLAG == 0);
        Self { clip: [0.0; 2], index: first, count_or_axis: count }
    }

    /// An interior node split on `axis` with children `left_child` and `left_child + 1` and clip
    /// planes `[left max, right min]`.
    pub(crate) fn interior(axis: u32, left_child: u32, clip: [f32; 2]) -> Self {
        debug_assert!(axis < 3);
        Self { clip, index: left_child, count_or_axis: INTERIOR_FLAG | axis }
    }

    /// True for a leaf.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count_or_axis & INTERIOR_FLAG == 0
    }

    /// The first primitive index entry of a leaf.
    #[inline]
    pub fn first_primitive(&self) -> u32 {
        self.index
    }

    /// The number of primitives in a leaf (0 for an interior node).
    #[inline]
    pub fn primitive_count(&self) -> u32 {
        if self.is_leaf() { self.count_or_axis } else { 0 }
    }

    /// The left child of an interior node; the right child is this plus one.
    #[inline]
    pub fn left_child(&self) -> u32 {
        self.index
    }

    /// The split axis of an interior node as stored (0 = x, 1 = y, 2 = z; 3 is invalid and
    /// reported by `validate`).
    #[inline]
    pub fn axis(&self) -> usize {
        (self.count_or_axis & 3) as usize
    }

    /// Interior: the left child's upper plane and the right child's lower plane on the split axis
    /// (unused in a leaf).
    #[inline]
    pub fn clip(&self) -> [f32; 2] {
        self.clip
    }
}

#[cfg(test)]
mod tests {
    use super::BihNode;

    #[test]
    fn interior_and_leaf_encodings_round_trip() {
        let node = BihNode::interior(2, 1, [0.5, 0.25]);
        assert!(!node.is_leaf());
        assert_eq!((node.left_child(), node.axis(), node.clip()), (1, 2, [0.5, 0.25]));
        let leaf = BihNode::leaf(7, 3);
        assert_eq!((leaf.is_leaf(), leaf.first_primitive(), leaf.primitive_count()), (true, 7, 3));
    }
}
