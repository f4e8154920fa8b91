//! Binary space partition with arbitrary planes.
//!
//! Two builds share one tree and one traversal:
//! - [`build_for_triangles`](BspTree::build_for_triangles): auto-partition of a triangle mesh on the
//!   triangles' own planes (Fuchs, Kedem and Naylor 1980, "On visible surface generation by a priori
//!   tree structures"). At each node a sample of the node's triangles proposes their planes; every
//!   triangle is classified by its three vertices against each candidate (front, back, both, or
//!   coplanar within a tiny band), and the plane with the lowest surface-area estimate wins (children
//!   costed by the boxes of the triangles going each way, as in Ize, Wald and Parker 2008, "Ray tracing
//!   with the BSP tree"). As Ize et al. do, axis-aligned planes through the centroids of half the
//!   sampled triangles compete too, since a convex piece is never split by a plane of its own.
//!   Triangles coplanar with the chosen plane (within a band of `2⁻²⁴` of the scene's diameter) are
//!   stored at that node, not in the children, so the recursion removes at least the splitter when
//!   it is one of the triangles; but a coplanar set of more than 8 (a floor, a wall: a ray crossing the
//!   node would test them all) goes to both children instead, where other planes divide it. The
//!   recursion stops by cost, depth or leaf size.
//! - [`build`](BspTree::build) (the [`crate::Accelerator`] build convention, bounds and centroids
//!   only): candidate planes are axis-aligned, through the box faces and centroids of a sample of the
//!   node's primitives, chosen by the surface area heuristic: then the tree is an axis-aligned BSP
//!   (a kd-tree with sampled splits). A box goes to each side it reaches strictly, both when it
//!   straddles; a box flat in the plane goes both ways. No primitive is stored at an interior node.
//!   A split that would reference more than `1.5 n` of a node's `n` primitives is not taken (piles of
//!   overlapping boxes would otherwise be cut into slivers, each repeated on both sides).
//!
//! The box build sees only boxes, so its planes are axis-aligned and a triangle straddling a plane
//! is kept on both sides by its box; the triangle build classifies the triangle itself and can split
//! on any plane, storing what lies in the plane at the node.
//!
//! Traversal starts from the ray's interval in the root box (the shared slab test; its entry moved
//! back by `4γ₃` relative, since the `f32` test may round it past a hit on the box's face), then goes
//! front to back with a stack of `(node, tmin, tmax)`: the ray's signed distance to the
//! plane and its rate `n · d` are computed in `f64` with running error bounds, so the crossing
//! parameter is known to lie in `[t − h, t + h]`; the near child gets `[tmin, t + h]`, the far child
//! `[t − h, tmax]` (a child is skipped only when the ray certainly misses its side), and `h` also covers
//! the node's coplanarity band. A ray parallel to the plane (within the error bound) goes to the side
//! it is on, or to both when it lies in the plane. Primitives stored at a node are tested when the
//! ray's interval comes within the band of the plane. A popped entry whose `tmin` is beyond the best
//! hit is skipped, so the walk ends early without trusting the order of overlapping intervals.
//! Primitives repeated in several leaves are tested once per ray (a 32-entry mailbox on the stack).
//!
//! Every node also keeps the box of the primitives below it, rounded outward to `f32`: a child's
//! interval is clipped to its box by the shared slab test (entry moved back as at the root), so empty
//! space inside a cell is skipped as a BVH skips it (on Sponza's incoherent rays this cut the
//! primitive tests a ray from 21 to 7); box queries, culling and nearest prune by the same boxes.
//! Cells are fixed in space: [`crate::Accelerator::refit`] rebuilds (by the box build, since it is
//! given only boxes; [`BspTree::rebuild_for_triangles`] rebuilds a triangle tree).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bsp::{BspOptions, BspTree}};
//! use glam::{DVec3, Vec3};
//! // two unit squares (two triangles each) facing +z, at z = 0 and z = 2
//! let square = |z: f64| {
//!     let p = |x: f64, y: f64| DVec3::new(x, y, z);
//!     [[p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)], [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]]
//! };
//! let triangles: Vec<[DVec3; 3]> = square(0.0).into_iter().chain(square(2.0)).collect();
//! let bsp = BspTree::build_for_triangles(&triangles, BspOptions::default()).unwrap();
//! bsp.validate_triangles(&triangles).unwrap();
//! // "intersection": the plane z = const of the triangle, inside the unit square
//! let ray = Ray::new(Vec3::new(0.3, 0.6, 5.0), -Vec3::Z);
//! let hit = bsp.closest_hit(&ray, |p, r| {
//!     let t = r.origin.z - triangles[p as usize][0].z as f32;
//!     (t >= r.tmin && t <= r.tmax).then_some(t)
//! });
//! assert_eq!(hit.map(|h| h.t), Some(3.0));
//! ```

mod build;
mod queries;
mod traverse;
mod triangles;
mod validate;

use glam::{DVec3, Vec3};
use isotrace_geom::Aabb;

/// The marker of a leaf in [`BspNode::front`].
pub const LEAF: u32 = u32::MAX;

/// How a [`BspTree`] is built.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct BspOptions {
    /// Primitives a node samples for candidate planes (each gives one plane for triangles, its faces
    /// and centroid on each axis for boxes); at least 1. The box build samples `max(candidates, √n)`
    /// of a node's `n`, and all of them when `n <= 4 · candidates`.
    pub candidates: usize,
    /// A node with at most this many primitives becomes a leaf; at least 1.
    pub leaf_size: usize,
    /// The deepest a node may be, at most 64; `None` for `8 + 1.3 log₂ N` (the usual kd-tree bound).
    pub max_depth: Option<usize>,
    /// The cost of visiting a node, relative to `intersection_cost` (surface area heuristic).
    pub traversal_cost: f64,
    /// The cost of one primitive test.
    pub intersection_cost: f64,
}

impl Default for BspOptions {
    /// 16 candidates, leaves of at most 2, automatic depth, costs 1 : 1.5.
    fn default() -> Self {
        Self { candidates: 16, leaf_size: 2, max_depth: None, traversal_cost: 1.0, intersection_cost: 1.5 }
    }
}

impl BspOptions {
    /// These options with `candidates` sampled primitives a node.
    pub fn with_candidates(self, candidates: usize) -> Self {
        Self { candidates, ..self }
    }

    /// These options with leaves of at most `leaf_size` primitives.
    pub fn with_leaf_size(self, leaf_size: usize) -> Self {
        Self { leaf_size, ..self }
    }

    /// These options with a depth limit.
    pub fn with_max_depth(self, max_depth: usize) -> Self {
        Self { max_depth: Some(max_depth), ..self }
    }
}

/// One node: a plane `normal · (x − point) = 0` with its front (`> 0`) and back children, or a leaf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspNode {
    /// The plane's normal (not necessarily unit); for an axis-aligned plane the unit axis.
    pub normal: [f64; 3],
    /// A point of the plane.
    pub point: [f64; 3],
    /// The coplanarity band: primitives within `|normal · (x − point)| <= band` of the plane are stored
    /// here; 0 for axis-aligned planes.
    pub band: f64,
    /// The front child, or [`LEAF`].
    pub front: u32,
    /// The back child (unused in a leaf).
    pub back: u32,
    /// First entry in the reference array: a leaf's primitives, or an interior node's coplanar ones.
    pub first: u32,
    /// Number of entries from `first`.
    pub count: u32,
    /// `0..3` for an axis-aligned plane on that axis (unit normal), 3 for a general plane.
    pub axis: u32,
}

impl BspNode {
    /// True for a leaf.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.front == LEAF
    }

    fn leaf(first: u32, count: u32) -> Self {
        Self { normal: [0.0; 3], point: [0.0; 3], band: 0.0, front: LEAF, back: LEAF, first, count, axis: 0 }
    }
}

/// What the tree was built over (validation and refit need it).
#[derive(Clone, Debug, PartialEq)]
enum Source {
    /// Boxes (the box-plane build).
    Boxes,
    /// Triangles (the auto-partition), kept for validation.
    Triangles(Vec<[DVec3; 3]>),
}

/// A built BSP tree (see the module page).
#[derive(Clone, Debug, PartialEq)]
pub struct BspTree {
    options: BspOptions,
    /// Nodes, root first (empty for no primitives); a node's children come after it.
    nodes: Vec<BspNode>,
    /// `boxes[i]`: the union of the boxes of every primitive stored in node `i`'s subtree, rounded
    /// outward to `f32` (`[min, max]`); traversal clips the ray to it.
    boxes: Vec<[[f32; 3]; 2]>,
    /// The root box rounded outward to `f32`, for the slab clip.
    box_min: [f32; 3],
    /// See `box_min`.
    box_max: [f32; 3],
    /// Primitive references of leaves and of coplanar sets.
    references: Vec<u32>,
    primitive_count: usize,
    source: Source,
}

impl BspTree {
    /// The nodes, root first.
    pub fn nodes(&self) -> &[BspNode] {
        &self.nodes
    }

    /// The primitives stored at `node` (a leaf's, or an interior node's coplanar ones).
    pub fn node_primitives(&self, node: &BspNode) -> &[u32] {
        &self.references[node.first as usize..(node.first + node.count) as usize]
    }

    /// Node `i`'s box (holding every primitive box stored in its subtree).
    pub fn node_box(&self, i: usize) -> Aabb {
        let [min, max] = self.boxes[i];
        Aabb::new(Vec3::from_array(min).as_dvec3(), Vec3::from_array(max).as_dvec3())
    }

    /// True when built by [`BspTree::build_for_triangles`].
    pub fn is_triangle_tree(&self) -> bool {
        matches!(self.source, Source::Triangles(_))
    }

    /// The depth (0 when empty, 1 for a lone leaf).
    pub fn depth(&self) -> usize {
        let mut depth = vec![0usize; self.nodes.len()];
        let mut deepest = 0;
        if let Some(d) = depth.first_mut() {
            *d = 1;
        }
        for i in 0..self.nodes.len() {
            deepest = deepest.max(depth[i]);
            let node = self.nodes[i];
            if !node.is_leaf() {
                let next = depth[i] + 1;
                for child in [node.front, node.back] {
                    if let Some(d) = depth.get_mut(child as usize) {
                        *d = next;
                    }
                }
            }
        }
        deepest
    }
}

/// The default depth limit for `n` primitives.
fn auto_depth(n: usize) -> usize {
    (8.0 + 1.3 * (n.max(1) as f64).log2()).round() as usize
}
