//! The compact kd-tree node: 8 bytes, `#[repr(C)]`, [`bytemuck::Pod`] (the layout of Wald's thesis
//! and PBRT: one word for the split or the reference offset, one for flags and an index).
//!
//! - An **interior** node stores its split position (`f32` bits) in `word` and `axis | above << 2`
//!   in `flags` (axis 0, 1 or 2). Its *below* child (the half-space `x[axis] <= split`) is the next
//!   node in the array; its *above* child (`x[axis] >= split`) is node `above`.
//! - A **leaf** stores the offset of its first entry in the tree's reference array in `word` and
//!   `3 | count << 2` in `flags`: it references `references[word .. word + count]`.
//!
//! Child indices and leaf counts therefore have 30 bits: a tree has fewer than 2³⁰ nodes.
//!
//! ```
//! use isotrace_accel::kdtree::{KdNode, KdOptions, KdTree};
//! use isotrace_geom::{Aabb, Point3};
//! assert_eq!(std::mem::size_of::<KdNode>(), 8);
//! // two clusters along y: the root splits between them, its below child is the next node
//! let bounds: Vec<Aabb> =
//!     (0..40).map(|i| Aabb::around(Point3::new(0.0, if i < 20 { 0.0 } else { 9.0 }, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let tree = KdTree::build(&bounds, &centroids, KdOptions::default()).unwrap();
//! let root = tree.nodes()[0];
//! assert_eq!((root.is_leaf(), root.axis()), (false, 1));
//! assert!(root.split() >= 0.5 && root.split() <= 8.5 && root.above_child() > 1);
//! ```

use bytemuck::{Pod, Zeroable};

/// The most nodes a tree can hold, and one more than the most references a leaf can hold.
pub(crate) const MAX_NODES: usize = 1 << 30;

const LEAF: u32 = 3;

/// One kd-tree node (see the module page for the encoding).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct KdNode {
    /// Interior: the split position's `f32` bits; leaf: the first entry in the reference array.
    pub(crate) word: u32,
    /// Low 2 bits: the split axis (0..3) or 3 for a leaf; the rest: the above child or the count.
    pub(crate) flags: u32,
}

const _: () = assert!(std::mem::size_of::<KdNode>() == 8);

impl KdNode {
    /// An interior node splitting `axis` at `split`, whose above child is node `above` (the below
    /// child is the node after it). `above` must be below [`MAX_NODES`].
    pub(crate) fn interior(axis: usize, split: f32, above: u32) -> Self {
        debug_assert!(axis < 3 && (above as usize) < MAX_NODES);
        Self { word: split.to_bits(), flags: axis as u32 | (above << 2) }
    }

    /// A leaf referencing `count` entries of the reference array from `first`.
    pub(crate) fn leaf(first: u32, count: u32) -> Self {
        debug_assert!((count as usize) < MAX_NODES);
        Self { word: first, flags: LEAF | (count << 2) }
    }

    /// True for a leaf.
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.flags & 3 == LEAF
    }

    /// The split axis of an interior node (0 = x, 1 = y, 2 = z).
    #[inline(always)]
    pub fn axis(&self) -> usize {
        (self.flags & 3) as usize
    }

    /// The split position of an interior node.
    #[inline(always)]
    pub fn split(&self) -> f32 {
        f32::from_bits(self.word)
    }

    /// The above child of an interior node (the below child is the next node).
    #[inline(always)]
    pub fn above_child(&self) -> u32 {
        self.flags >> 2
    }

    /// The first reference of a leaf.
    #[inline(always)]
    pub fn first_reference(&self) -> u32 {
        self.word
    }

    /// The number of references of a leaf.
    #[inline(always)]
    pub fn reference_count(&self) -> u32 {
        self.flags >> 2
    }
}

#[cfg(test)]
mod tests {
    use super::KdNode;

    #[test]
    fn interior_and_leaf_encodings_round_trip() {
        let node = KdNode::interior(1, 0.5, 7);
        assert_eq!((node.is_leaf(), node.axis(), node.split(), node.above_child()), (false, 1, 0.5, 7));
        let leaf = KdNode::leaf(12, 3);
        assert_eq!((leaf.is_leaf(), leaf.first_reference(), leaf.reference_count()), (true, 12, 3));
    }
}
