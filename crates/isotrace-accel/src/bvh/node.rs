//! The compact BVH node: 32 bytes, `#[repr(C)]`, [`bytemuck::Pod`], so a node array can be handed
//! to a GPU buffer or a file as it is.
//!
//! Layout: `min: [f32; 3]`, `index: u32`, `max: [f32; 3]`, `count_or_axis: u32`.
//! - A **leaf** has `count_or_axis = count` (the high bit clear) and `index` = its first entry in the
//!   BVH's primitive index array; it holds `primitive_indices[index .. index + count]`.
//! - An **interior** node has `count_or_axis = INTERIOR_FLAG | axis` (its split axis, 0..3) and `index`
//!   = its left child; the right child is `index + 1`. Children always come after their parent.
//!
//! The box is the `f64` box rounded *outward* to `f32` (rounded down and up), so it always
//! contains the exact box: a conservative traversal never misses what the `f64` box holds.
//!
//! ```
//! use isotrace_accel::bvh::{Bvh, BvhNode, Quality};
//! use isotrace_geom::{Aabb, Point3};
//! assert_eq!(std::mem::size_of::<BvhNode>(), 32);
//! let bounds = [Aabb::around(Point3::ZERO, 0.5), Aabb::around(Point3::new(4.0, 0.0, 0.0), 0.5)];
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! let leaf = bvh.nodes().iter().find(|n| n.is_leaf()).unwrap();
//! assert_eq!(leaf.primitive_count(), 1);
//! let bytes: &[u8] = bytemuck::cast_slice(bvh.nodes());
//! assert_eq!(bytes.len(), 32 * bvh.nodes().len());
//! ```

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use isotrace_geom::Aabb;

/// The high bit of [`BvhNode::count_or_axis`] marks an interior node.
pub(crate) const INTERIOR_FLAG: u32 = 1 << 31;

/// The largest primitive count a leaf (and a BVH) can hold: counts must leave the high bit free.
pub(crate) const MAX_PRIMITIVES: usize = (INTERIOR_FLAG - 1) as usize;

/// One BVH node (see the module page for the encoding).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct BvhNode {
    /// The lower corner of the node's box, rounded down from `f64`.
    pub(crate) min: [f32; 3],
    /// Leaf: first entry in the primitive index array; interior: index of the left child.
    pub(crate) index: u32,
    /// The upper corner of the node's box, rounded up from `f64`.
    pub(crate) max: [f32; 3],
    /// Leaf: primitive count; interior: [`INTERIOR_FLAG`] | split axis.
    pub(crate) count_or_axis: u32,
}

const _: () = assert!(std::mem::size_of::<BvhNode>() == 32);
const _: () = assert!(std::mem::align_of::<BvhNode>() == 4);

impl BvhNode {
    /// A leaf holding `count` primitive index entries from `first`.
    pub(crate) fn leaf(min: [f32; 3], max: [f32; 3], first: u32, count: u32) -> Self {
        debug_assert!(count & INTERIOR_FLAG == 0);
        Self { min, index: first, max, count_or_axis: count }
    }

    /// An interior node whose children are `left_child` and `left_child + 1`, split on `axis`.
    pub(crate) fn interior(min: [f32; 3], max: [f32; 3], left_child: u32, axis: u32) -> Self {
        debug_assert!(axis < 3);
        Self { min, index: left_child, max, count_or_axis: INTERIOR_FLAG | axis }
    }

    /// True for a leaf.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count_or_axis & INTERIOR_FLAG == 0
    }

    /// The first primitive index entry of a leaf (meaningless for an interior node).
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

    /// The split axis of an interior node (0 = x, 1 = y, 2 = z).
    #[inline]
    pub fn axis(&self) -> usize {
        (self.count_or_axis & 3) as usize
    }

    /// The lower corner as a vector.
    #[inline]
    pub fn min_corner(&self) -> Vec3 {
        Vec3::from_array(self.min)
    }

    /// The upper corner as a vector.
    #[inline]
    pub fn max_corner(&self) -> Vec3 {
        Vec3::from_array(self.max)
    }

    /// True when the node's box contains the `f64` box `b` (compared exactly, in `f64`).
    pub fn contains_box(&self, b: &Aabb) -> bool {
        (0..3).all(|a| f64::from(self.min[a]) <= b.min[a] && f64::from(self.max[a]) >= b.max[a])
    }

    /// True when the node's box contains `other`'s box.
    pub fn contains_node(&self, other: &BvhNode) -> bool {
        (0..3).all(|a| self.min[a] <= other.min[a] && self.max[a] >= other.max[a])
    }
}

/// The largest `f32` not above `x` (so `f64::from(round_down(x)) <= x`); NaN stays NaN.
pub(crate) fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x { f.next_down() } else { f }
}

/// The smallest `f32` not below `x` (so `f64::from(round_up(x)) >= x`); NaN stays NaN.
pub(crate) fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) < x { f.next_up() } else { f }
}

/// The `f64` box rounded outward to `f32` corners.
pub(crate) fn round_outward(b: &Aabb) -> ([f32; 3], [f32; 3]) {
    (
        [round_down(b.min.x), round_down(b.min.y), round_down(b.min.z)],
        [round_up(b.max.x), round_up(b.max.y), round_up(b.max.z)],
    )
}

#[cfg(test)]
mod tests {
    use super::BvhNode;

    #[test]
    fn interior_and_leaf_encodings_round_trip() {
        let leaf = BvhNode::leaf([0.0; 3], [1.0; 3], 5, 2);
        assert!(leaf.is_leaf());
        assert_eq!((leaf.first_primitive(), leaf.primitive_count()), (5, 2));
        let node = BvhNode::interior([0.0; 3], [1.0; 3], 9, 2);
        assert_eq!((node.is_leaf(), node.left_child(), node.axis()), (false, 9, 2));
        assert_eq!(bytemuck::bytes_of(&leaf).len(), 32);
    }
}
