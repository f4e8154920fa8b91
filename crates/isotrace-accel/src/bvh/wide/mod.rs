//! The 8-wide BVH for CPU ray traversal: the binary SAH tree collapsed so that every node has up to
//! eight children, whose boxes one AVX2 instruction sequence tests against a ray at once.
//!
//! Wide BVHs (Dammertz, Hanika and Keller 2008, "Shallow bounding volume hierarchies for fast SIMD
//! ray tracing of incoherent rays"; Ernst and Greiner 2008; Wald, Benthin and Boulos 2008) trade
//! depth for width: a primary ray through Sponza meets a few 8-wide nodes instead of a dozen binary
//! ones, and each test is one pass over 8 lanes instead of 8 dependent scalar tests.
//!
//! - **Collapse** ([`WideBvh::from_binary`]): starting from a binary node's two children, the
//!   interior child of largest surface area is replaced by its two children until there are eight or
//!   only leaves remain (the greedy rule of Wald et al.). Leaves of the binary tree stay leaves, so
//!   the primitive index array is shared unchanged. Nodes are stored depth first, children after
//!   their parent.
//! - **Layout** ([`WideNode`]): structure of arrays, 8 lanes per box coordinate (`f32`, the binary
//!   tree's outward-rounded boxes), child references, leaf counts; 256 bytes, aligned to 32. An empty
//!   lane has the inverted box `min = +∞, max = −∞`, which no ray enters (no NaN arises from it).
//! - **Traversal**: the lanes' entry and exit distances by the near/far corners chosen from the ray's
//!   direction signs, with the same robustness as the binary slab test of [`crate::slab`]: the far
//!   distance enlarged by `1 + 2γ₃` and the near one lowered by `1 − 2γ₃` (for `tmin >= 0`, the
//!   usual case, by scaling the inverse direction once per ray, so that no error step follows the
//!   products; see `LaneRay`), and an axis-parallel ray with its origin on a slab plane
//!   (`0 · ∞ = NaN`) unconstrained on that axis. On x86-64 with AVX2 (detected at run time) the 8 lanes
//!   are one vector; elsewhere a scalar loop with the same semantics. For the closest hit, hit
//!   lanes are visited nearest first (a small sort), the rest pushed with their entry distance.
//! - **Lane order**: the collapse puts each node's leaves in its first lanes, then its interior
//!   children by decreasing box area. An any-hit walk (a shadow ray) visits entered lanes in that
//!   order instead of by distance, since the first hit found ends it: a leaf entered may end it at
//!   once, and a larger box holds more to hit, so fewer nodes are visited before the first hit.
//!   Closest-hit walks break ties in entry distance (common for
//!   axis-aligned geometry seen along an axis) by the same order.
//! - **Spatial splits** ([`WideBvh::build_spatial`]): the collapse of a spatial-split binary tree
//!   (Stich et al. 2009, see `spatial.rs`), where a primitive may be referenced from several
//!   leaves and a leaf's box holds only the part of each primitive inside it ([`WideBvh::is_split`]).
//!   Ray queries are unchanged; box queries then answer by the parts' boxes (see
//!   [`WideBvh::is_split`]).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bvh::{Bvh, Quality, WideBvh}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! let bounds: Vec<Aabb> = (0..100).map(|i| Aabb::around(Point3::new(2.0 * i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let wide = WideBvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! wide.validate(&bounds).unwrap();
//! assert!(wide.nodes().len() < Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap().nodes().len() / 4);
//! let ray = Ray::new(Vec3::new(40.0, -5.0, 0.0), Vec3::Y);
//! let hit = wide.closest_hit(&ray, |prim, ray| {
//!     let (near, _) = bounds[prim as usize].ray_interval(ray)?;
//!     Some(near as f32)
//! });
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((20, 4.5)));
//! ```

use isotrace_geom::{Aabb, Point3};

/// The number of children of a wide node.
pub(crate) const WIDTH: usize = 8;

/// A child reference with this bit set is a leaf: the rest is its first primitive index entry.
pub(crate) const LEAF_BIT: u32 = 1 << 31;

/// The child reference of an empty lane.
pub(crate) const EMPTY_LANE: u32 = u32::MAX;

/// A padding entry of the primitive index array (after [`WideBvh::pad_leaves`]); it belongs to no leaf.
pub(crate) const PAD: u32 = u32::MAX;

/// One 8-wide node (see the module page for the layout).
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideNode {
    /// The children's box corners, one lane per child: `bounds[0..3]` the minima in x, y, z,
    /// `bounds[3..6]` the maxima.
    pub(crate) bounds: [[f32; WIDTH]; 6],
    /// Per lane: an interior child's node index, a leaf's first primitive index entry with
    /// [`LEAF_BIT`], or [`EMPTY_LANE`].
    pub(crate) child: [u32; WIDTH],
    /// Per lane: a leaf's primitive count (0 for interior and empty lanes).
    pub(crate) count: [u32; WIDTH],
}

const _: () = assert!(size_of::<WideNode>() == 256);

impl WideNode {
    const EMPTY: WideNode = WideNode {
        bounds: [
            [f32::INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
        ],
        child: [EMPTY_LANE; WIDTH],
        count: [0; WIDTH],
    };

    /// Lane `lane`'s box as an `f64` [`Aabb`] (inverted for an empty lane).
    pub fn lane_box(&self, lane: usize) -> Aabb {
        let b = &self.bounds;
        Aabb::new(
            Point3::new(b[0][lane].into(), b[1][lane].into(), b[2][lane].into()),
            Point3::new(b[3][lane].into(), b[4][lane].into(), b[5][lane].into()),
        )
    }

    fn set_lane(&mut self, lane: usize, min: [f32; 3], max: [f32; 3], child: u32, count: u32) {
        for axis in 0..3 {
            self.bounds[axis][lane] = min[axis];
            self.bounds[3 + axis][lane] = max[axis];
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }
}

/// A BVH of 8-wide nodes (root at 0) over the binary tree's primitive index array.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WideBvh {
    /// The nodes, root first, children after their parents; empty for no primitives.
    pub(crate) nodes: Vec<WideNode>,
    /// Primitive indices; each leaf lane holds a contiguous range.
    pub(crate) primitive_indices: Vec<u32>,
    /// The box of everything (the root's lanes together), tested first so that a ray missing the
    /// whole scene costs one slab test.
    pub(crate) bounds_min: [f32; 3],
    /// See `bounds_min`.
    pub(crate) bounds_max: [f32; 3],
    /// Built with spatial splits: a primitive may appear in several leaves (never twice in one), and
    /// a leaf's box holds the part of each of its primitives that lies inside it, not necessarily the
    /// primitive's whole box. Ray queries are exact either way. Box queries
    /// ([`crate::Accelerator::for_each_overlapping`] and those built on it) then report, once each, the
    /// primitives whose box overlaps the query *and* one of whose parts' leaf boxes does: a primitive
    /// whose box meets the query only where none of its parts are may be left out (a
    /// [`crate::MeshAccel`] answers box queries from a tree without splits). [`crate::Accelerator::refit`]
    /// bounds whole primitives again, so that box queries are complete after it.
    pub(crate) split: bool,
}

mod collapse;
mod queries;
#[cfg(target_arch = "x86_64")]
mod simd;
#[cfg(test)]
mod tests;
mod traverse;
mod validate;

#[cfg(target_arch = "x86_64")]
pub(crate) use simd::{enter, lane_mask, widen_and_enter};
pub(crate) use traverse::{DOWN, LaneTest, ScalarLanes, UP};

impl WideBvh {
    /// The nodes, root first, children after their parents; empty for no primitives.
    pub fn nodes(&self) -> &[WideNode] {
        &self.nodes
    }

    /// Whether the tree was built with spatial splits (see the `split` field's rules on the module
    /// page): a primitive may then be referenced from several leaves, and box queries answer by the
    /// boxes of its parts.
    pub fn is_split(&self) -> bool {
        self.split
    }

    /// The number of primitives: the primitive index array's entries that are not `PAD` (padding), or for a
    /// [`WideBvh::is_split`] tree (where every primitive `0..n` appears at least once) the largest
    /// entry plus one.
    pub fn primitive_count(&self) -> usize {
        let live = self.primitive_indices.iter().filter(|&&p| p != PAD);
        if self.split { live.max().map_or(0, |&p| p as usize + 1) } else { live.count() }
    }

    /// The primitive index array's entries that are not `PAD` (padding) (more than the primitives in a
    /// [`WideBvh::is_split`] tree).
    pub fn reference_count(&self) -> usize {
        self.primitive_indices.iter().filter(|&&p| p != PAD).count()
    }

    /// The primitives of a leaf lane.
    fn leaf(&self, child: u32, count: u32) -> &[u32] {
        let first = (child & !LEAF_BIT) as usize;
        &self.primitive_indices[first..first + count as usize]
    }

    /// The depth in wide nodes (1 for a root holding only leaves, 0 when empty).
    pub fn depth(&self) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        let mut depth = vec![0usize; self.nodes.len()];
        depth[0] = 1;
        for i in 0..self.nodes.len() {
            for &c in &self.nodes[i].child {
                if c != EMPTY_LANE && c & LEAF_BIT == 0 {
                    depth[c as usize] = depth[i] + 1;
                }
            }
        }
        depth.into_iter().max().unwrap_or(0)
    }
}
