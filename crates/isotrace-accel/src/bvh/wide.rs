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
//!   once, and a larger box holds more to hit. On Sponza's incoherent rays this visits 3.9 instead of
//!   6.5 nodes a ray and is 1.56× faster. Closest-hit walks break ties in entry distance (common for
//!   axis-aligned geometry seen along an axis) by the same order.
//! - **Spatial splits** ([`WideBvh::build_spatial`]): the collapse of a spatial-split binary tree
//!   (Stich et al. 2009, see `spatial.rs`), where a primitive may be referenced from several
//!   leaves and a leaf's box holds only the part of each primitive inside it ([`WideBvh::split`]).
//!   Ray queries are unchanged; box queries then answer by the parts' boxes (see
//!   [`WideBvh::split`]).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bvh::{Bvh, Quality, WideBvh}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! let bounds: Vec<Aabb> = (0..100).map(|i| Aabb::around(Point3::new(2.0 * i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let wide = WideBvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! wide.validate(&bounds).unwrap();
//! assert!(wide.nodes.len() < Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap().nodes.len() / 4);
//! let ray = Ray::new(Vec3::new(40.0, -5.0, 0.0), Vec3::Y);
//! let hit = wide.closest_hit(&ray, |prim, ray| {
//!     let (near, _) = bounds[prim as usize].ray_interval(ray)?;
//!     Some(near as f32)
//! });
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((20, 4.5)));
//! ```

use super::node::round_outward;
use super::{BuildOptions, Bvh};
use crate::Ray;
use crate::error::{BuildError, check_bounds};
use crate::slab::{GAMMA3, InlineStack, ray_box_interval};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats, offer};
use glam::Vec3A;
use isotrace_geom::{Aabb, Point3};

/// The number of children of a wide node.
pub const WIDTH: usize = 8;

/// A child reference with this bit set is a leaf: the rest is its first primitive index entry.
pub const LEAF_BIT: u32 = 1 << 31;

/// The child reference of an empty lane.
pub const EMPTY_LANE: u32 = u32::MAX;

/// A padding entry of the primitive index array (after [`WideBvh::pad_leaves`]); it belongs to no leaf.
pub const PAD: u32 = u32::MAX;

/// One 8-wide node (see the module page for the layout).
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideNode {
    /// The children's box corners, one lane per child: `bounds[0..3]` the minima in x, y, z,
    /// `bounds[3..6]` the maxima.
    pub bounds: [[f32; WIDTH]; 6],
    /// Per lane: an interior child's node index, a leaf's first primitive index entry with
    /// [`LEAF_BIT`], or [`EMPTY_LANE`].
    pub child: [u32; WIDTH],
    /// Per lane: a leaf's primitive count (0 for interior and empty lanes).
    pub count: [u32; WIDTH],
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
    pub nodes: Vec<WideNode>,
    /// Primitive indices; each leaf lane holds a contiguous range.
    pub primitive_indices: Vec<u32>,
    /// The box of everything (the root's lanes together), tested first so that a ray missing the
    /// whole scene costs one slab test.
    pub bounds_min: [f32; 3],
    /// See `bounds_min`.
    pub bounds_max: [f32; 3],
    /// Built with spatial splits: a primitive may appear in several leaves (never twice in one), and
    /// a leaf's box holds the part of each of its primitives that lies inside it, not necessarily the
    /// primitive's whole box. Ray queries are exact either way. Box queries
    /// ([`Accelerator::for_each_overlapping`] and those built on it) then report, once each, the
    /// primitives whose box overlaps the query *and* one of whose parts' leaf boxes does: a primitive
    /// whose box meets the query only where none of its parts are may be left out (a
    /// [`crate::MeshAccel`] answers box queries from a tree without splits). [`Accelerator::refit`]
    /// bounds whole primitives again, so that box queries are complete after it.
    pub split: bool,
}

/// Half the surface area of a binary node's box.
fn half_area(min: [f32; 3], max: [f32; 3]) -> f32 {
    let d = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

impl WideBvh {
    /// Builds the spatial-split binary BVH ([`Bvh::build_spatial`], which says what `clip` must do)
    /// with `options`, then collapses it; [`WideBvh::split`] is set when some primitive was split.
    pub fn build_spatial<C>(bounds: &[Aabb], options: BuildOptions, clip: &C) -> Result<Self, BuildError>
    where
        C: Fn(u32, usize, f64, &Aabb) -> (Aabb, Aabb) + Sync,
    {
        let binary = Bvh::build_spatial(bounds, options, clip)?;
        let split = binary.primitive_indices.len() > bounds.len();
        Ok(Self { split, ..Self::from_binary(&binary) })
    }

    /// Builds the binary SAH BVH with `options`, then collapses it.
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BuildOptions) -> Result<Self, BuildError> {
        Ok(Self::from_binary(&Bvh::build(bounds, centroids, options)?))
    }

    /// Collapses a binary BVH (see the module page).
    pub fn from_binary(bvh: &Bvh) -> Self {
        let mut wide =
            WideBvh { nodes: Vec::new(), primitive_indices: bvh.primitive_indices.clone(), ..WideBvh::default() };
        if bvh.nodes.is_empty() {
            return wide;
        }
        (wide.bounds_min, wide.bounds_max) = (bvh.nodes[0].min, bvh.nodes[0].max);
        // (binary node, wide node it becomes); a lone-leaf root becomes a node with one leaf lane
        let root = &bvh.nodes[0];
        let mut pending: Vec<(u32, usize)> = Vec::new();
        wide.nodes.push(WideNode::EMPTY);
        if root.is_leaf() {
            wide.nodes[0].set_lane(0, root.min, root.max, LEAF_BIT | root.first_primitive(), root.primitive_count());
            return wide;
        }
        pending.push((0, 0));
        while let Some((binary, slot)) = pending.pop() {
            let node = &bvh.nodes[binary as usize];
            let mut children: Vec<u32> = vec![node.left_child(), node.left_child() + 1];
            while children.len() < WIDTH {
                let widest = children
                    .iter()
                    .enumerate()
                    .filter(|&(_, &c)| !bvh.nodes[c as usize].is_leaf())
                    .max_by(|a, b| {
                        let (na, nb) = (&bvh.nodes[*a.1 as usize], &bvh.nodes[*b.1 as usize]);
                        half_area(na.min, na.max).total_cmp(&half_area(nb.min, nb.max))
                    })
                    .map(|(k, _)| k);
                let Some(k) = widest else { break };
                let left = bvh.nodes[children[k] as usize].left_child();
                children[k] = left;
                children.push(left + 1);
            }
            // lane order: leaves first, then by decreasing box area (the order any-hit traversal
            // visits entered lanes in)
            children.sort_by(|&a, &b| {
                let (na, nb) = (&bvh.nodes[a as usize], &bvh.nodes[b as usize]);
                nb.is_leaf().cmp(&na.is_leaf()).then(half_area(nb.min, nb.max).total_cmp(&half_area(na.min, na.max)))
            });
            let mut out = WideNode::EMPTY;
            for (lane, &c) in children.iter().enumerate() {
                let child = &bvh.nodes[c as usize];
                if child.is_leaf() {
                    out.set_lane(
                        lane,
                        child.min,
                        child.max,
                        LEAF_BIT | child.first_primitive(),
                        child.primitive_count(),
                    );
                } else {
                    let index = wide.nodes.len();
                    wide.nodes.push(WideNode::EMPTY);
                    out.set_lane(lane, child.min, child.max, index as u32, 0);
                    pending.push((c, index));
                }
            }
            wide.nodes[slot] = out;
        }
        wide
    }

    /// Lays the primitive index array out again so that every leaf starts at a multiple of
    /// `multiple` (filling the gaps with [`PAD`]): leaf-level data in blocks of that many (such as
    /// four triangles on SIMD lanes) can then be indexed by `first / multiple`. Queries are unchanged.
    pub fn pad_leaves(&mut self, multiple: usize) {
        let multiple = multiple.max(1);
        let mut padded = Vec::with_capacity(self.primitive_indices.len() * 2);
        for node in &mut self.nodes {
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE || child & LEAF_BIT == 0 {
                    continue;
                }
                let first = (child & !LEAF_BIT) as usize;
                let count = node.count[lane] as usize;
                let start = padded.len();
                padded.extend_from_slice(&self.primitive_indices[first..first + count]);
                padded.resize(start + count.div_ceil(multiple) * multiple, PAD);
                node.child[lane] = LEAF_BIT | start as u32;
            }
        }
        self.primitive_indices = padded;
    }

    /// The number of primitives: the primitive index array's entries that are not [`PAD`], or for a
    /// [`WideBvh::split`] tree (where every primitive `0..n` appears at least once) the largest
    /// entry plus one.
    pub fn primitive_count(&self) -> usize {
        let live = self.primitive_indices.iter().filter(|&&p| p != PAD);
        if self.split { live.max().map_or(0, |&p| p as usize + 1) } else { live.count() }
    }

    /// The primitive index array's entries that are not [`PAD`] (more than the primitives in a
    /// [`WideBvh::split`] tree).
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

    /// The shared traversal of the caller's per-primitive closure (with `any`, stops at the first hit).
    fn traverse<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut intersect: F,
    ) -> Option<Hit> {
        let primitives = &self.primitive_indices;
        let mut tested = TraversalStats::default();
        let hit = self.traverse_leaves(ray, any, stats, |first, count, shrunk| {
            let (mut best, mut tmax) = (None, shrunk.tmax);
            for &primitive in &primitives[first as usize..(first + count) as usize] {
                if offer(primitive, shrunk, &mut tmax, &mut best, &mut tested, &mut intersect) && any {
                    break;
                }
            }
            best.map(|h: Hit| (h.primitive, h.t))
        });
        stats.add(&tested);
        hit
    }

    /// Traversal with a callback per leaf instead of per primitive: `leaf(first, count, &ray)` is given
    /// the leaf's range of the primitive index array and the ray with `tmax` shrunk to the best hit so
    /// far, and returns the best hit in the leaf as `(id, t)` with `t` in the ray's range (the id is
    /// reported back as the hit's `primitive`). Leaf-level code can test a whole leaf at once (four
    /// triangles on SIMD lanes, from blocks laid out by [`WideBvh::pad_leaves`]). Counts nodes only.
    pub fn traverse_leaves<L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        leaf: L,
    ) -> Option<Hit> {
        if self.nodes.is_empty() || !ray.is_valid() {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected.
            return unsafe { self.traverse_avx2(ray, any, stats, leaf) };
        }
        self.traverse_lanes::<false, L>(*ray, any, stats, leaf)
    }

    /// [`WideBvh::traverse_lanes`] compiled for AVX2, so the vector lane test inlines into it.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn traverse_avx2<L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        leaf: L,
    ) -> Option<Hit> {
        self.traverse_lanes::<true, L>(*ray, any, stats, leaf)
    }

    /// The traversal loop, with the AVX2 (`AVX = true`, only called where AVX2 is present) or the
    /// scalar lane test.
    #[inline(always)]
    ///
    /// The ray comes by value, so that a caller making rays in a loop keeps them in registers.
    pub(crate) fn traverse_lanes<const AVX: bool, L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        ray: Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut leaf: L,
    ) -> Option<Hit> {
        // the ray's components read one by one into vector registers: `Ray::is_valid` on a ray the
        // caller has just stored piecewise loads y and z as one vector, which stalls store forwarding
        let origin = Vec3A::new(ray.origin.x, ray.origin.y, ray.origin.z);
        let direction = Vec3A::new(ray.direction.x, ray.direction.y, ray.direction.z);
        // `Ray::is_valid`, on the registers
        if !(origin.is_finite() && direction.is_finite() && direction != Vec3A::ZERO && ray.tmin <= ray.tmax) {
            return None;
        }
        let inverse = direction.recip();
        ray_box_interval(self.bounds_min, self.bounds_max, origin, inverse, ray.tmin, ray.tmax)?;
        let lanes = LaneRay::new(origin, inverse, ray.tmin);
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        // (child reference, count, entry distance) of the lanes still to visit
        let mut stack: InlineStack<(u32, u32, f32), 96> = InlineStack::new();
        // the entry visited next without a round trip through the stack: the nearest child hit
        let (mut child, mut count, mut entry) = (0u32, 0u32, ray.tmin);
        loop {
            if entry <= tmax {
                if child & LEAF_BIT != 0 {
                    if let Some((primitive, t)) = leaf(child & !LEAF_BIT, count, &Ray { tmax, ..ray })
                        && t >= ray.tmin
                        && t <= tmax
                    {
                        tmax = t;
                        best = Some(Hit { primitive, t });
                        if any {
                            return best;
                        }
                    }
                } else {
                    let node = &self.nodes[child as usize];
                    stats.nodes_visited += 1;
                    let mut near = [0f32; WIDTH];
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: `AVX` is true only on the AVX2 path.
                    let mask = if AVX {
                        unsafe { lanes.test_avx2(node, tmax, &mut near) }
                    } else {
                        lanes.test_scalar(node, tmax, &mut near)
                    };
                    #[cfg(not(target_arch = "x86_64"))]
                    let mask = lanes.test_scalar(node, tmax, &mut near);
                    if mask != 0 {
                        let first = mask.trailing_zeros() as usize;
                        let rest = mask & (mask - 1);
                        if rest == 0 {
                            // one lane: straight on
                            (child, count, entry) = (node.child[first], node.count[first], near[first]);
                            continue;
                        }
                        if any {
                            // any hit: the first hit found ends the walk, so no distance order; the
                            // lanes' own order (leaves first, then larger boxes, set by the collapse)
                            // is the order most likely to find one soon: the lowest lane next, the
                            // others pushed so that the lower pop first
                            let mut bits = rest;
                            while bits != 0 {
                                let lane = 31 - bits.leading_zeros() as usize;
                                bits &= !(1 << lane);
                                stack.push((node.child[lane], node.count[lane], near[lane]));
                            }
                            (child, count, entry) = (node.child[first], node.count[first], near[first]);
                            continue;
                        }
                        let second = rest.trailing_zeros() as usize;
                        if rest & (rest - 1) == 0 {
                            // two lanes: the nearer next, the other pushed
                            let (a, b) = if near[second] < near[first] { (second, first) } else { (first, second) };
                            stack.push((node.child[b], node.count[b], near[b]));
                            (child, count, entry) = (node.child[a], node.count[a], near[a]);
                            continue;
                        }
                        #[cfg(target_arch = "x86_64")]
                        if AVX {
                            // more, on AVX2: the lanes sorted near to far by a branchless network
                            // SAFETY: `AVX` is true only on the AVX2 path.
                            let sorted = unsafe { sort_lanes_avx2(&near, mask) };
                            let n = mask.count_ones() as usize;
                            for &key in sorted[1..n].iter().rev() {
                                let lane = (key & 7) as usize;
                                stack.push((node.child[lane], node.count[lane], near[lane]));
                            }
                            let lane = (sorted[0] & 7) as usize;
                            (child, count, entry) = (node.child[lane], node.count[lane], near[lane]);
                            continue;
                        }
                        // more: sorted far to near; the nearest visited next, the others pushed so that
                        // the nearer of them are popped first
                        let mut order = [(0f32, 0usize); WIDTH];
                        let mut n = 0;
                        let mut bits = mask;
                        while bits != 0 {
                            let lane = bits.trailing_zeros() as usize;
                            bits &= bits - 1;
                            let t = near[lane];
                            let mut k = n;
                            while k > 0 && order[k - 1].0 <= t {
                                order[k] = order[k - 1];
                                k -= 1;
                            }
                            order[k] = (t, lane);
                            n += 1;
                        }
                        for &(t, lane) in &order[..n - 1] {
                            stack.push((node.child[lane], node.count[lane], t));
                        }
                        let (t, lane) = order[n - 1];
                        (child, count, entry) = (node.child[lane], node.count[lane], t);
                        continue;
                    }
                }
            }
            match stack.pop() {
                Some(next) => (child, count, entry) = next,
                None => return best,
            }
        }
    }
}

/// The slab test's last step on eight lanes for a ray with `tmin < 0` (see [`LaneRay`] for
/// `tmin >= 0`, where the factors are folded into the inverse direction): the exit `hi` raised and
/// the entry `lo` lowered by the error factors (1 ± 2γ₃, by sign; see [`crate::slab`]), clamped to
/// `[tmin, tmax]`; returns the entries and the lanes entered (`lo <= hi`, `lo` finite).
/// `_mm256_min_ps(x, tmax)` with `x` first: a NaN (never produced here) would give `tmax`, as
/// `f32::min` does.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn widen_and_enter(
    lo: std::arch::x86_64::__m256,
    hi: std::arch::x86_64::__m256,
    tmin: std::arch::x86_64::__m256,
    tmax: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let (up, down) = (_mm256_set1_ps(UP), _mm256_set1_ps(DOWN));
    let hi_scale = _mm256_blendv_ps(down, up, _mm256_cmp_ps::<_CMP_GE_OQ>(hi, _mm256_setzero_ps()));
    let lo_scale = _mm256_blendv_ps(up, down, _mm256_cmp_ps::<_CMP_GE_OQ>(lo, _mm256_setzero_ps()));
    let (lo, hi) = (_mm256_max_ps(_mm256_mul_ps(lo, lo_scale), tmin), _mm256_min_ps(_mm256_mul_ps(hi, hi_scale), tmax));
    // SAFETY: AVX2 is enabled for this function.
    (lo, unsafe { enter(lo, hi) })
}

/// The lanes entered: `lo <= hi` with a finite entry (an axis-parallel ray outside a slab has
/// `lo = +inf` when `tmax` is infinite).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn enter(lo: std::arch::x86_64::__m256, hi: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let entered = _mm256_cmp_ps::<_CMP_LE_OQ>(lo, hi);
    let finite = _mm256_cmp_ps::<_CMP_NEQ_OQ>(lo, _mm256_set1_ps(f32::INFINITY));
    _mm256_and_ps(entered, finite)
}

/// The error factors of the slab test, `1 − 2γ₃` and `1 + 2γ₃` (see [`crate::slab`]).
pub(crate) const DOWN: f32 = 1.0 - 2.0 * GAMMA3;
/// See [`DOWN`].
pub(crate) const UP: f32 = 1.0 + 2.0 * GAMMA3;

/// The inverse direction component `inv` the near and the far planes are scaled by, for a ray with
/// `tmin >= 0`: `inv · (1 − 2γ₃)` and `inv · (1 + 2γ₃)`, so that the lane test needs no error step of
/// its own (see [`LaneRay`]); `(inv, inv)` otherwise.
#[inline(always)]
pub(crate) fn plane_scales(inv: f32, nonnegative: bool) -> (f32, f32) {
    if nonnegative { (inv * DOWN, inv * UP) } else { (inv, inv) }
}

/// The eight lanes of the bit mask `mask` as a vector mask: all ones in lane `k` where bit `k` is set.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn lane_mask(mask: u32) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits)
}

/// The lanes of `mask` ordered by their entries in `near`, nearest first, as keys whose low three
/// bits are the lane (the rest of the bits `mask` leaves out come after them): Batcher's odd-even
/// merge sort for eight, 19 comparators in six layers, on one vector without a branch. The keys are
/// the entries' bit patterns, which order as the values for entries `>= 0` (the usual `tmin >= 0`);
/// negative entries (a negative `tmin`) order after them, which costs time, never a hit.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sort_lanes_avx2(near: &[f32; WIDTH], mask: u32) -> [u32; WIDTH] {
    use std::arch::x86_64::*;
    // SAFETY: 8 f32 / 8 u32 arrays, unaligned access.
    unsafe {
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let hit = lane_mask(mask);
        let keys = _mm256_or_si256(
            _mm256_andnot_si256(_mm256_set1_epi32(7), _mm256_castps_si256(_mm256_loadu_ps(near.as_ptr()))),
            lanes,
        );
        let mut v = _mm256_blendv_epi8(_mm256_set1_epi32(-1), keys, hit);
        // each layer: the partner of every lane, and the lanes that keep the smaller key
        macro_rules! layer {
            ($p0:expr, $p1:expr, $p2:expr, $p3:expr, $p4:expr, $p5:expr, $p6:expr, $p7:expr; $low:expr) => {{
                let partner = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32($p0, $p1, $p2, $p3, $p4, $p5, $p6, $p7));
                let (lo, hi) = (_mm256_min_epu32(v, partner), _mm256_max_epu32(v, partner));
                let low = lane_mask($low);
                v = _mm256_blendv_epi8(hi, lo, low);
            }};
        }
        layer!(1, 0, 3, 2, 5, 4, 7, 6; 0b0101_0101); // (0,1) (2,3) (4,5) (6,7)
        layer!(2, 3, 0, 1, 6, 7, 4, 5; 0b0011_0011); // (0,2) (1,3) (4,6) (5,7)
        layer!(0, 2, 1, 3, 4, 6, 5, 7; 0b0010_0011 | 0b0001_0001); // (1,2) (5,6); 0, 3, 4, 7 alone
        layer!(4, 5, 6, 7, 0, 1, 2, 3; 0b0000_1111); // (0,4) (1,5) (2,6) (3,7)
        layer!(0, 1, 4, 5, 2, 3, 6, 7; 0b0000_1111 | 0b1100_0011); // (2,4) (3,5); 0, 1, 6, 7 alone
        layer!(0, 2, 1, 4, 3, 6, 5, 7; 0b0010_1011 | 0b1000_0001); // (1,2) (3,4) (5,6); 0, 7 alone
        let mut out = [0u32; WIDTH];
        _mm256_storeu_si256(out.as_mut_ptr().cast(), v);
        out
    }
}

/// The ray in the form the lane test takes: origin, per axis the factors of the near and the far
/// planes' distances, the rows of the node's bounds holding the near and the far planes (the max row
/// for a negative direction, `-0.0` included), and whether `tmin >= 0`.
///
/// The distance to a plane is `(b − o) · s`. For `tmin >= 0`, `s` is the inverse direction times
/// `1 − 2γ₃` for near planes and `1 + 2γ₃` for far ones ([`plane_scales`]): each distance then carries
/// four roundings (the subtraction, the reciprocal, the scaling and the product), `(1 + u)⁴ (1 − 2γ₃)
/// < 1 < (1 − u)⁴ (1 + 2γ₃)`, so a near distance `>= 0` is never above the true one and a far
/// distance `>= 0` never below it: the interval `[max(near, tmin), min(far, tmax)]` holds the true
/// one, with no error step after the products (a negative near distance is below `tmin` either way,
/// and a negative far distance, true or computed, rules the box out either way). For `tmin < 0` the
/// factors depend on the sign of the result and come after ([`widen_and_enter`]).
struct LaneRay {
    origin: [f32; 3],
    near_scale: [f32; 3],
    far_scale: [f32; 3],
    near_row: [usize; 3],
    far_row: [usize; 3],
    tmin: f32,
    nonnegative: bool,
}

impl LaneRay {
    #[inline(always)]
    fn new(origin: Vec3A, inverse: Vec3A, tmin: f32) -> Self {
        let inverse = inverse.to_array();
        let nonnegative = tmin >= 0.0;
        let near_is_max = [inverse[0] < 0.0, inverse[1] < 0.0, inverse[2] < 0.0];
        let near_row = [0, 1, 2].map(|axis| if near_is_max[axis] { 3 + axis } else { axis });
        let far_row = [0, 1, 2].map(|axis| if near_is_max[axis] { axis } else { 3 + axis });
        let scales = inverse.map(|inv| plane_scales(inv, nonnegative));
        Self {
            origin: origin.to_array(),
            near_scale: scales.map(|s| s.0),
            far_scale: scales.map(|s| s.1),
            near_row,
            far_row,
            tmin,
            nonnegative,
        }
    }

    /// The lanes the ray enters within `[tmin, tmax]` as a bit mask, their entry distances in `near`.
    fn test_scalar(&self, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        let mut mask = 0;
        for (lane, entry) in near.iter_mut().enumerate() {
            let (mut lo, mut hi) = (self.tmin, if self.nonnegative { tmax } else { f32::INFINITY });
            for axis in 0..3 {
                let tn = (node.bounds[self.near_row[axis]][lane] - self.origin[axis]) * self.near_scale[axis];
                let tf = (node.bounds[self.far_row[axis]][lane] - self.origin[axis]) * self.far_scale[axis];
                // a NaN (origin on the plane of an axis the ray is parallel to) constrains nothing,
                // as `maxps`/`minps` with the accumulator second do
                if !tn.is_nan() {
                    lo = lo.max(tn);
                }
                if !tf.is_nan() {
                    hi = hi.min(tf);
                }
            }
            if !self.nonnegative {
                hi = (hi * if hi >= 0.0 { UP } else { DOWN }).min(tmax);
                lo = (lo * if lo >= 0.0 { DOWN } else { UP }).max(self.tmin);
            }
            if lo <= hi && lo != f32::INFINITY {
                *entry = lo;
                mask |= 1 << lane;
            }
        }
        mask
    }

    /// [`LaneRay::test_scalar`] on all 8 lanes at once.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn test_avx2(&self, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        // `_mm256_max_ps(a, b)` / `_mm256_min_ps(a, b)` return `b` when either is NaN, so with the
        // accumulator as `b` a NaN distance leaves it unchanged: the scalar loop's rule.
        let tmin = _mm256_set1_ps(self.tmin);
        let mut lo = tmin;
        let mut hi = _mm256_set1_ps(if self.nonnegative { tmax } else { f32::INFINITY });
        for axis in 0..3 {
            let o = _mm256_set1_ps(self.origin[axis]);
            // SAFETY: the node is 32-byte aligned and each row is 8 f32 = 32 bytes at a multiple of 32.
            let (bn, bf) = unsafe {
                (
                    _mm256_load_ps(node.bounds[self.near_row[axis]].as_ptr()),
                    _mm256_load_ps(node.bounds[self.far_row[axis]].as_ptr()),
                )
            };
            let tn = _mm256_mul_ps(_mm256_sub_ps(bn, o), _mm256_set1_ps(self.near_scale[axis]));
            let tf = _mm256_mul_ps(_mm256_sub_ps(bf, o), _mm256_set1_ps(self.far_scale[axis]));
            lo = _mm256_max_ps(tn, lo);
            hi = _mm256_min_ps(tf, hi);
        }
        // SAFETY: AVX2 is enabled for this function.
        let (lo, entered) = unsafe {
            if self.nonnegative { (lo, enter(lo, hi)) } else { widen_and_enter(lo, hi, tmin, _mm256_set1_ps(tmax)) }
        };
        // SAFETY: `near` is 8 f32; unaligned store.
        unsafe { _mm256_storeu_ps(near.as_mut_ptr(), lo) };
        _mm256_movemask_ps(entered) as u32
    }
}

impl Accelerator for WideBvh {
    type Invalid = WideValidationError;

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

    fn validate(&self, bounds: &[Aabb]) -> Result<(), WideValidationError> {
        self.check(bounds)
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

    /// The invariants: every node reached once from the root, children after their parents, lane
    /// boxes inside their parent lane's box, leaf ranges in the index array, every primitive in
    /// exactly one leaf and inside its leaf's box; for a [`WideBvh::split`] tree, every primitive in
    /// at least one leaf, never twice in one, and each leaf's box meeting the box of each of its
    /// primitives (its part's box is not known after the build).
    fn check(&self, bounds: &[Aabb]) -> Result<(), WideValidationError> {
        let n = WideBvh::primitive_count(self);
        let entries = self.primitive_indices.len();
        if bounds.len() != n {
            return Err(WideValidationError(format!("{n} primitives indexed but {} bounds given", bounds.len())));
        }
        if self.nodes.is_empty() {
            return if n == 0 { Ok(()) } else { Err(WideValidationError(format!("no nodes for {n} primitives"))) };
        }
        let mut reached = vec![false; self.nodes.len()];
        let mut seen = vec![false; n];
        let mut covered = 0usize;
        reached[0] = true;
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(WideValidationError(format!("node {i} is not reached from the root")));
            }
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE {
                    continue;
                }
                let lane_box = node.lane_box(lane);
                if child & LEAF_BIT != 0 {
                    let first = (child & !LEAF_BIT) as usize;
                    let count = node.count[lane] as usize;
                    if count == 0 || first + count > entries {
                        return Err(WideValidationError(format!(
                            "node {i} lane {lane}: leaf range {first}+{count} of {entries}"
                        )));
                    }
                    let entries = &self.primitive_indices[first..first + count];
                    for (k, &p) in entries.iter().enumerate() {
                        let p = p as usize;
                        if p >= n || (!self.split && std::mem::replace(&mut seen[p], true)) {
                            return Err(WideValidationError(format!("primitive {p} is out of range or in two leaves")));
                        }
                        seen[p] = true;
                        let b = &bounds[p];
                        if self.split {
                            if entries[..k].contains(&(p as u32)) {
                                return Err(WideValidationError(format!(
                                    "node {i} lane {lane}: primitive {p} twice in one leaf"
                                )));
                            }
                            if !lane_box.overlaps(b) {
                                return Err(WideValidationError(format!(
                                    "node {i} lane {lane}: box {lane_box:?} does not meet primitive {p}'s {b:?}"
                                )));
                            }
                        } else if !(lane_box.min.cmple(b.min).all() && lane_box.max.cmpge(b.max).all()) {
                            return Err(WideValidationError(format!(
                                "node {i} lane {lane}: box {lane_box:?} does not hold primitive {p}'s {b:?}"
                            )));
                        }
                    }
                    covered += count;
                } else {
                    let c = child as usize;
                    if c <= i || c >= self.nodes.len() || std::mem::replace(&mut reached[c], true) {
                        return Err(WideValidationError(format!(
                            "node {i} lane {lane}: child {c} is out of order, out of range or shared"
                        )));
                    }
                    for l in (0..WIDTH).filter(|&l| self.nodes[c].child[l] != EMPTY_LANE) {
                        let inner = self.nodes[c].lane_box(l);
                        if !(lane_box.min.cmple(inner.min).all() && lane_box.max.cmpge(inner.max).all()) {
                            return Err(WideValidationError(format!(
                                "node {i} lane {lane}: box does not hold child {c} lane {l}"
                            )));
                        }
                    }
                }
            }
        }
        if self.split {
            if let Some(p) = seen.iter().position(|&s| !s) {
                return Err(WideValidationError(format!("primitive {p} is in no leaf")));
            }
        } else if covered != n {
            return Err(WideValidationError(format!("leaves hold {covered} entries, {n} expected")));
        }
        Ok(())
    }
}

/// The first broken invariant [`WideBvh`]'s `validate` found, described.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("wide BVH: {0}")]
pub struct WideValidationError(pub String);

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    use isotrace_geom::test_random::SplitMix as Rng;

    fn unit(rng: &mut Rng) -> f32 {
        rng.unit_f32()
    }

    #[test]
    fn the_avx2_lane_test_equals_the_scalar_one() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut s = Rng(3);
            // coordinates on a coarse lattice so rays start on planes and run along faces
            let coordinate = |s: &mut Rng| (unit(s) * 8.0).floor() * 0.5 - 2.0;
            for case in 0..20_000 {
                let mut node = WideNode::EMPTY;
                for lane in 0..WIDTH - (case % 3) {
                    let a = [coordinate(&mut s), coordinate(&mut s), coordinate(&mut s)];
                    let b = [coordinate(&mut s), coordinate(&mut s), coordinate(&mut s)];
                    let min = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
                    let max = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
                    node.set_lane(lane, min, max, 0, 0);
                }
                let o = Vec3::new(coordinate(&mut s), coordinate(&mut s), coordinate(&mut s));
                let pick = |s: &mut Rng| [-1.0, -0.0, 0.0, 1.0, 0.3, -2.5][(unit(s) * 6.0) as usize];
                let d = Vec3::new(pick(&mut s), pick(&mut s), pick(&mut s));
                // tmin negative too: the general error factors, not the fast path for tmin >= 0
                let tmin = [0.0, 0.5, -1.0, 0.0, -0.0][case % 5];
                let ray = Ray::with_range(o, d, tmin, f32::INFINITY);
                if !ray.is_valid() {
                    continue;
                }
                let lanes = LaneRay::new(Vec3A::from(o), Vec3A::from(d).recip(), tmin);
                let tmax = if case % 7 == 0 { 1.5 } else { f32::INFINITY };
                let (mut a, mut b) = ([0f32; WIDTH], [0f32; WIDTH]);
                let scalar = lanes.test_scalar(&node, tmax, &mut a);
                // SAFETY: AVX2 detected above.
                let vector = unsafe { lanes.test_avx2(&node, tmax, &mut b) };
                assert_eq!(scalar, vector, "case {case}: {ray:?} {node:?}");
                for lane in (0..WIDTH).filter(|l| scalar & (1 << l) != 0) {
                    assert_eq!(a[lane], b[lane], "case {case} lane {lane}");
                }
            }
        }
    }

    #[test]
    fn the_lane_test_never_misses_a_box_the_ray_meets() {
        // Against the slab test in f64 (where the f32 differences are exact and the quotients
        // nearly so): every box whose exact interval within [tmin, tmax] is not empty is entered,
        // at an entry no later than the exact one. Boxes grazed (an interval of one point), rays on
        // face planes and along faces, both tmin signs, random and lattice coordinates.
        let mut s = Rng(29);
        let coordinate = |s: &mut Rng, lattice: bool| {
            if lattice { (unit(s) * 8.0).floor() * 0.5 - 2.0 } else { unit(s) * 8.0 - 4.0 }
        };
        let mut entered_cases = 0;
        for case in 0..40_000 {
            let lattice = case % 2 == 0;
            let mut node = WideNode::EMPTY;
            for lane in 0..WIDTH {
                let a = [0; 3].map(|_| coordinate(&mut s, lattice));
                let b = [0; 3].map(|_| coordinate(&mut s, lattice));
                node.set_lane(lane, [0, 1, 2].map(|k| a[k].min(b[k])), [0, 1, 2].map(|k| a[k].max(b[k])), 0, 0);
            }
            let o = Vec3::new(coordinate(&mut s, lattice), coordinate(&mut s, lattice), coordinate(&mut s, lattice));
            let d = if case % 3 == 0 {
                // aimed at a corner or an edge midpoint of lane 0's box: grazing rays
                let b = node.lane_box(0);
                let target = if case % 2 == 0 {
                    b.min
                } else {
                    (b.min + b.max) * 0.5 * glam::DVec3::new(1.0, 1.0, 0.0) + b.max * glam::DVec3::Z
                };
                (target.as_vec3() - o).normalize_or(Vec3::X)
            } else {
                let pick = |s: &mut Rng| [-1.0, -0.0, 0.0, 1.0, 0.3, -2.5, 0.7][(unit(s) * 7.0) as usize];
                Vec3::new(pick(&mut s), pick(&mut s), pick(&mut s))
            };
            let tmin = [0.0, 0.25, -1.0][case % 3];
            let tmax = if case % 5 == 0 { 2.0 } else { f32::INFINITY };
            let ray = Ray::with_range(o, d, tmin, tmax);
            if !ray.is_valid() {
                continue;
            }
            let lanes = LaneRay::new(Vec3A::from(o), Vec3A::from(d).recip(), tmin);
            let mut near = [0f32; WIDTH];
            let mask = lanes.test_scalar(&node, tmax, &mut near);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut vector_near = [0f32; WIDTH];
                // SAFETY: AVX2 detected.
                assert_eq!(unsafe { lanes.test_avx2(&node, tmax, &mut vector_near) }, mask);
            }
            for (lane, &entry) in near.iter().enumerate() {
                // the exact interval: an axis the ray is parallel to constrains by the origin's side
                let b = node.lane_box(lane);
                let (mut lo, mut hi) = (f64::from(tmin), f64::from(tmax));
                for k in 0..3 {
                    let (ok, dk) = (f64::from(o[k]), f64::from(d[k]));
                    if dk == 0.0 {
                        if ok < b.min[k] || ok > b.max[k] {
                            (lo, hi) = (1.0, 0.0);
                        }
                        continue;
                    }
                    let (t1, t2) = ((b.min[k] - ok) / dk, (b.max[k] - ok) / dk);
                    lo = lo.max(t1.min(t2));
                    hi = hi.min(t1.max(t2));
                }
                // (a relative slack for the f64 quotients' own rounding)
                let slack = 1e-12 * lo.abs().max(hi.abs()).max(1.0);
                if lo <= hi - slack {
                    entered_cases += 1;
                    assert!(mask & (1 << lane) != 0, "case {case} lane {lane}: {ray:?} misses {b:?} ({lo}, {hi})");
                    assert!(f64::from(entry) <= lo + slack, "case {case} lane {lane}: entry {entry} after {lo}");
                } else if lo <= hi + slack && mask & (1 << lane) == 0 {
                    // grazing: an interval of (about) one point must be entered too
                    panic!("case {case} lane {lane}: {ray:?} grazes {b:?} at {lo} but is not entered");
                }
            }
        }
        assert!(entered_cases > 10_000, "{entered_cases}");
    }

    #[test]
    fn the_lane_sorting_network_orders_the_hit_lanes_by_entry() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut s = Rng(9);
            for case in 0..20_000 {
                let mask = (unit(&mut s) * 256.0) as u32 & 0xff;
                // entries with ties, zeros and infinities among them
                let near: [f32; WIDTH] = std::array::from_fn(|_| match (unit(&mut s) * 10.0) as u32 {
                    0 => 0.0,
                    1 => 1.5,
                    2 => f32::INFINITY,
                    _ => unit(&mut s) * 100.0,
                });
                // SAFETY: AVX2 detected above.
                let sorted = unsafe { sort_lanes_avx2(&near, mask) };
                let n = mask.count_ones() as usize;
                let lanes: Vec<usize> = sorted[..n].iter().map(|&k| (k & 7) as usize).collect();
                let mut want: Vec<usize> = (0..WIDTH).filter(|l| mask & (1 << l) != 0).collect();
                want.sort_by_key(|&l| near[l].to_bits() & !7);
                let mut got = lanes.clone();
                got.sort_unstable();
                assert_eq!(
                    got,
                    {
                        let mut w = want.clone();
                        w.sort_unstable();
                        w
                    },
                    "case {case}: every hit lane once"
                );
                for w in lanes.windows(2) {
                    assert!(near[w[0]].to_bits() & !7 <= near[w[1]].to_bits() & !7, "case {case}: {near:?} {lanes:?}");
                }
            }
        }
    }

    #[test]
    fn collapse_keeps_every_leaf_and_fills_lanes() {
        let bounds: Vec<Aabb> = (0..1000)
            .map(|i| Aabb::around(Point3::new((i % 10) as f64, (i / 10 % 10) as f64, (i / 100) as f64), 0.4))
            .collect();
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let binary = Bvh::build(&bounds, &centroids, BuildOptions::default()).unwrap();
        let wide = WideBvh::from_binary(&binary);
        wide.validate(&bounds).unwrap();
        let binary_leaves = binary.nodes.iter().filter(|n| n.is_leaf()).count();
        assert_eq!(wide.stats().leaves, binary_leaves);
        let lanes: usize = wide.nodes.iter().map(|n| n.child.iter().filter(|&&c| c != EMPTY_LANE).count()).sum();
        assert!(lanes as f64 / wide.nodes.len() as f64 > 4.0, "{lanes} lanes in {} nodes", wide.nodes.len());
        // the lane order: leaves first, then interior children by decreasing area, empty lanes last
        for node in &wide.nodes {
            let used: Vec<usize> = (0..WIDTH).filter(|&l| node.child[l] != EMPTY_LANE).collect();
            assert_eq!(used, (0..used.len()).collect::<Vec<_>>(), "empty lanes last");
            let key = |l: usize| {
                let s = node.lane_box(l).size();
                (node.count[l] == 0, s.x * s.y + s.y * s.z + s.z * s.x)
            };
            for w in used.windows(2) {
                let ((interior_a, area_a), (interior_b, area_b)) = (key(w[0]), key(w[1]));
                assert!(!interior_a || interior_b, "lanes {w:?}: a leaf after an interior child");
                assert!(
                    interior_a != interior_b || area_a >= area_b * (1.0 - 1e-6),
                    "lanes {w:?}: area {area_a} before {area_b}"
                );
            }
        }
        // a broken box is caught
        let mut broken = wide.clone();
        broken.nodes[0].bounds[3][0] = broken.nodes[0].bounds[0][0];
        assert!(broken.validate(&bounds).is_err());
    }

    /// Box primitives: the parts of a box on either side of a plane, exactly.
    fn clip_box(_: u32, axis: usize, position: f64, part: &Aabb) -> (Aabb, Aabb) {
        part.split(axis, position)
    }

    #[test]
    fn a_spatial_split_tree_repeats_references_validates_and_reports_each_primitive_once() {
        // long bars across a field of small boxes: object splits overlap, spatial ones cut the bars
        let mut rng = Rng(5);
        let mut bounds: Vec<Aabb> = (0..400).map(|_| Aabb::around(rng.point(-10.0, 10.0), 0.3)).collect();
        for _ in 0..40 {
            let c = rng.point(-10.0, 10.0);
            let mut bar = Aabb::around(c, 0.2);
            let axis = rng.next_u64() as usize % 3;
            (bar.min[axis], bar.max[axis]) = (-10.0, 10.0);
            bounds.push(bar);
        }
        let wide = WideBvh::build_spatial(&bounds, crate::bvh::Quality::High.into(), &clip_box).unwrap();
        assert!(wide.split && wide.reference_count() > bounds.len(), "{} references", wide.reference_count());
        assert_eq!(WideBvh::primitive_count(&wide), bounds.len());
        wide.validate(&bounds).unwrap();
        // the parts of a box are the whole box: box queries are complete, and report each primitive once
        for _ in 0..200 {
            let query = Aabb::around(rng.point(-11.0, 11.0), rng.range(0.1, 4.0));
            let mut got = Vec::new();
            wide.for_each_overlapping(&bounds, &query, |p| got.push(p));
            let want: Vec<u32> = (0..bounds.len() as u32).filter(|&p| bounds[p as usize].overlaps(&query)).collect();
            assert_eq!(got, want);
        }
        // rays: the nearest box entry, as brute force finds it
        for _ in 0..500 {
            let origin = rng.point(-12.0, 12.0).as_vec3();
            let ray = Ray::new(origin, (rng.point(-1.0, 1.0) + Point3::splat(1e-3)).as_vec3());
            let entry = |p: u32, ray: &Ray| bounds[p as usize].ray_interval(ray).map(|(near, _)| near as f32);
            let want = (0..bounds.len() as u32).filter_map(|p| entry(p, &ray)).min_by(f32::total_cmp);
            assert_eq!(wide.closest_hit(&ray, entry).map(|h| h.t), want, "{ray:?}");
        }
        // broken split trees are caught: a primitive in no leaf, or twice in one
        let leaf = wide
            .nodes
            .iter()
            .flat_map(|n| (0..WIDTH).map(move |l| (n.child[l], n.count[l])))
            .find(|&(c, n)| c != EMPTY_LANE && c & LEAF_BIT != 0 && n >= 2);
        let (child, _) = leaf.expect("a leaf of two");
        let first = (child & !LEAF_BIT) as usize;
        let mut twice = wide.clone();
        twice.primitive_indices[first + 1] = twice.primitive_indices[first];
        assert!(twice.validate(&bounds).is_err());
        let mut lost = wide.clone();
        for p in lost.primitive_indices.iter_mut().filter(|p| **p == 0) {
            *p = 1;
        }
        assert!(lost.validate(&bounds).is_err());
    }
}
