//! Construction (Wächter and Keller 2006): the global heuristic on the candidate space,
//! an in-place centroid partition, and two clip planes per node from the primitives on each side.
//!
//! A node owns a *candidate space*, starting as the box of every primitive (and centroid). Its
//! split plane is the middle of the candidate space's longest axis, a choice that depends only on
//! the space, never on the primitives' own box (the paper's "global heuristic": the planes are
//! those of a regular grid refined where primitives are). Primitives are classified by centroid
//! (`centroid < plane` goes left) and reordered in place, quicksort-like; the left child's clip
//! plane is the largest coordinate of its primitives' boxes (rounded up to `f32`), the right child's
//! the smallest (rounded down). When every centroid falls on one side, no node is made: the
//! candidate space is halved towards that side and the split tried again. (The paper continues so
//! when the plane misses the box of the node's primitives; testing the centroids' box instead also
//! catches planes that cut primitives whose centroids all lie on one side, which would leave a
//! child empty.) Each retry needs only the node's centroid box, so it costs O(1), and a node costs
//! O(n) in all: the build is O(n log n).
//!
//! A node becomes a leaf when it holds at most `max_leaf_size` primitives or lies at depth
//! `max_depth` (counting splits, not the cuts below). When the centroids coincide (or the candidate
//! space cannot be halved any more in `f64`) the node is split at the median centroid (by index
//! for equal centroids), so degenerate input still terminates with a tree of logarithmic depth.
//!
//! **Empty-space cuts** (our addition, on by default, off in [`BihOptions::paper`]): a BIH node
//! bounds each child on one side only, so a leaf's region is the scene box cut by the planes of its
//! ancestors, often far larger than its primitives (on Sponza, leaves of 4 then cost 150 triangle
//! tests per incoherent ray against 5 for the SAH BVH). Before splitting (or making a leaf), when
//! the primitives leave an empty slab of at least `empty_space_cut` (default 1/4) of the node's
//! region on some side, the largest such slab is cut off by a node in the same two-plane format
//! whose other child is an empty leaf with its plane at infinity, which no ray or query ever
//! enters. A region has six sides, so at most six cuts come in a row; they do not count towards
//! the depth limit. On Sponza this brings the work per incoherent ray to about 90 nodes and 8
//! triangles (the SAH BVH: 60 and 5), at 2 nodes per primitive (16 bytes each).
//!
//! The split decision (`decide`) is shared with the lazy build, so that [`LazyBih`](super::LazyBih)
//! makes exactly the tree [`Bih::build`] makes.
//!
//! ```
//! use isotrace_accel::{Accelerator, bih::{Bih, BihOptions}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..100).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.4)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bih = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! bih.validate(&bounds).unwrap();
//! assert!(bih.nodes().iter().all(|n| n.primitive_count() <= 4));
//! // a zero leaf size is refused, not a panic
//! assert!(Bih::build(&bounds, &centroids, BihOptions::default().with_max_leaf_size(0)).is_err());
//! ```

use super::Bih;
use super::node::BihNode;
use crate::bvh::{MAX_PRIMITIVES, round_down, round_outward, round_up};
use crate::error::{BuildError, check_inputs};
use isotrace_geom::{Aabb, Point3};

/// The deepest tree the options may ask for, in splits (the root is at depth 1; empty-space cuts
/// do not count); traversal stacks hold this many entries without allocating.
pub const MAX_DEPTH: usize = 64;

/// Build parameters of [`Bih`] and [`LazyBih`](super::LazyBih).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct BihOptions {
    /// A node with at most this many primitives becomes a leaf (at least 1).
    pub max_leaf_size: usize,
    /// A node this many splits deep becomes a leaf whatever it holds (1 ..= [`MAX_DEPTH`]; the root
    /// is at 1).
    pub max_depth: usize,
    /// Empty-space cuts (module page): when the primitives of a node leave an empty slab of at
    /// least this share of the node's extent on some side, a node with one empty child cuts it off
    /// first; in `(0, 1]`, or `None` for the paper's build exactly.
    pub empty_space_cut: Option<f64>,
}

impl Default for BihOptions {
    /// Leaves of up to 4 primitives, depth up to [`MAX_DEPTH`], empty-space cuts at 1/4.
    fn default() -> Self {
        Self { max_leaf_size: 4, max_depth: MAX_DEPTH, empty_space_cut: Some(0.25) }
    }
}

impl BihOptions {
    /// The paper's build exactly: the defaults without empty-space cuts.
    pub fn paper() -> Self {
        Self { empty_space_cut: None, ..Self::default() }
    }

    /// These options with leaves of at most `max_leaf_size` primitives.
    pub fn with_max_leaf_size(self, max_leaf_size: usize) -> Self {
        Self { max_leaf_size, ..self }
    }

    /// These options with the depth limit `max_depth`.
    pub fn with_max_depth(self, max_depth: usize) -> Self {
        Self { max_depth, ..self }
    }

    /// These options with empty-space cuts at `fraction` (see the field), or none.
    pub fn with_empty_space_cut(self, empty_space_cut: Option<f64>) -> Self {
        Self { empty_space_cut, ..self }
    }

    /// Refuses a zero leaf size and a depth limit outside `1..=MAX_DEPTH`.
    pub fn check(&self) -> Result<(), BuildError> {
        if self.max_leaf_size == 0 {
            return Err(BuildError::InvalidOptions("max_leaf_size must be at least 1"));
        }
        if !(1..=MAX_DEPTH).contains(&self.max_depth) {
            return Err(BuildError::InvalidOptions("max_depth must be between 1 and 64"));
        }
        if self.empty_space_cut.is_some_and(|f| !(f > 0.0 && f <= 1.0)) {
            return Err(BuildError::InvalidOptions("empty_space_cut must be in (0, 1]"));
        }
        Ok(())
    }
}

/// What a node is split by: its candidate space, the boxes of its primitives' centroids and of
/// the primitives themselves, and its path box (the scene box cut by the planes above it).
#[derive(Clone, Copy, Debug)]
pub(super) struct Region {
    pub candidate: Aabb,
    pub centroids: Aabb,
    pub objects: Aabb,
    pub path: Aabb,
}

impl Region {
    /// The root's region: the box of all primitives and centroids, and the centroids' box.
    pub fn root(bounds: &[Aabb], centroids: &[Point3]) -> Self {
        let centroid_box = Aabb::from_points(centroids.iter().copied());
        let objects = bounds.iter().fold(Aabb::EMPTY, |acc, b| acc.union(b));
        let (min, max) = round_outward(&objects);
        let path = Aabb::new(glam::Vec3::from_array(min).as_dvec3(), glam::Vec3::from_array(max).as_dvec3());
        Self { candidate: objects.union(&centroid_box), centroids: centroid_box, objects, path }
    }

    /// The regions of the children under clip planes `clip` on `axis`, whose centroid and object
    /// boxes are given.
    fn children(
        &self,
        axis: usize,
        clip: [f32; 2],
        left_space: Aabb,
        right_space: Aabb,
        sides: [(Aabb, Aabb); 2],
    ) -> (Region, Region) {
        let (mut left_path, mut right_path) = (self.path, self.path);
        left_path.max[axis] = left_path.max[axis].min(f64::from(clip[0]));
        right_path.min[axis] = right_path.min[axis].max(f64::from(clip[1]));
        (
            Region { candidate: left_space, centroids: sides[0].0, objects: sides[0].1, path: left_path },
            Region { candidate: right_space, centroids: sides[1].0, objects: sides[1].1, path: right_path },
        )
    }
}

/// What to make of a node.
#[allow(clippy::large_enum_variant, reason = "a transient return value, never stored in bulk")]
pub(super) enum Decision {
    /// A leaf of all its primitives (none for the empty side of an empty-space cut).
    Leaf,
    /// Two children: the first `left_count` primitives (reordered) go left. `cut`: an empty-space
    /// cut (one child empty), which does not count towards the depth limit.
    Split { axis: usize, left_count: usize, clip: [f32; 2], left: Region, right: Region, cut: bool },
}

/// The index of the largest component (the first of equals).
fn longest(v: glam::DVec3) -> usize {
    if v.x >= v.y && v.x >= v.z {
        0
    } else if v.y >= v.z {
        1
    } else {
        2
    }
}

/// The empty-space cut for a node, if one is worth it: the side of the path box with the largest
/// empty slab between it and the primitives' box, when that slab is at least `fraction` of the path
/// box's extent on its axis.
fn empty_space_cut(region: &Region, count: usize, fraction: f64) -> Option<Decision> {
    let (path, objects) = (&region.path, &region.objects);
    // (share of the extent, axis, upper side, plane)
    let mut best: Option<(f64, usize, bool, f32)> = None;
    for axis in 0..3 {
        let extent = path.max[axis] - path.min[axis];
        if extent <= 0.0 {
            continue;
        }
        let lower_plane = round_down(objects.min[axis]);
        let upper_plane = round_up(objects.max[axis]);
        for (gap, upper, plane) in [
            (objects.min[axis] - path.min[axis], false, lower_plane),
            (path.max[axis] - objects.max[axis], true, upper_plane),
        ] {
            // the cut must shrink the region in `f32` (else rounding could repeat it forever)
            let shrinks = if upper { f64::from(plane) < path.max[axis] } else { f64::from(plane) > path.min[axis] };
            let share = gap / extent;
            if shrinks && share >= fraction && best.is_none_or(|(b, ..)| share > b) {
                best = Some((share, axis, upper, plane));
            }
        }
    }
    let (_, axis, upper, plane) = best?;
    let none = Region { candidate: Aabb::EMPTY, centroids: Aabb::EMPTY, objects: Aabb::EMPTY, path: Aabb::EMPTY };
    let mut kept = *region;
    Some(if upper {
        // the empty side is the right child: its plane at +inf, never entered
        kept.path.max[axis] = f64::from(plane);
        Decision::Split { axis, left_count: count, clip: [plane, f32::INFINITY], left: kept, right: none, cut: true }
    } else {
        kept.path.min[axis] = f64::from(plane);
        Decision::Split { axis, left_count: 0, clip: [f32::NEG_INFINITY, plane], left: none, right: kept, cut: true }
    })
}

/// Decides node `primitives` at `depth` (root 1), reordering `primitives` so the left child's come
/// first. Deterministic: the same primitives in the same order give the same decision and order.
pub(super) fn decide(
    primitives: &mut [u32],
    region: &Region,
    depth: usize,
    bounds: &[Aabb],
    centroids: &[Point3],
    options: &BihOptions,
) -> Decision {
    if primitives.is_empty() || depth >= options.max_depth {
        return Decision::Leaf;
    }
    if let Some(fraction) = options.empty_space_cut
        && let Some(cut) = empty_space_cut(region, primitives.len(), fraction)
    {
        return cut;
    }
    if primitives.len() <= options.max_leaf_size {
        return Decision::Leaf;
    }
    let k = region.centroids;
    let mut space = region.candidate;
    // the plane in the middle of the longest axis; a side with no centroid halves the space
    let found = loop {
        if k.min == k.max {
            break None;
        }
        let axis = longest(space.size());
        let (lo, hi) = (space.min[axis], space.max[axis]);
        // halves separately: no overflow for huge coordinates
        let plane = 0.5 * lo + 0.5 * hi;
        if !(plane > lo && plane < hi) {
            break None;
        }
        if k.max[axis] < plane {
            space.max[axis] = plane;
        } else if k.min[axis] >= plane {
            space.min[axis] = plane;
        } else {
            break Some((axis, plane));
        }
    };
    let Some((axis, plane)) = found else {
        return median_split(primitives, region, &space, bounds, centroids);
    };

    // Hoare-style partition; both sides are non-empty since the centroid box straddles the plane.
    let (mut left, mut right) = (0, primitives.len());
    let mut sides = [(Aabb::EMPTY, Aabb::EMPTY); 2];
    while left < right {
        let p = primitives[left] as usize;
        let c = centroids[p];
        let side = if c[axis] < plane {
            left += 1;
            &mut sides[0]
        } else {
            right -= 1;
            primitives.swap(left, right);
            &mut sides[1]
        };
        side.0 = side.0.including(c);
        side.1 = side.1.union(&bounds[p]);
    }
    let (mut left_space, mut right_space) = (space, space);
    left_space.max[axis] = plane;
    right_space.min[axis] = plane;
    let clip = [round_up(sides[0].1.max[axis]), round_down(sides[1].1.min[axis])];
    let (left_region, right_region) = region.children(axis, clip, left_space, right_space, sides);
    Decision::Split { axis, left_count: left, clip, left: left_region, right: right_region, cut: false }
}

/// The fallback split at the median centroid along the centroids' longest axis (the candidate
/// space's when the centroids coincide); both children keep the candidate space.
fn median_split(
    primitives: &mut [u32],
    region: &Region,
    space: &Aabb,
    bounds: &[Aabb],
    centroids: &[Point3],
) -> Decision {
    let extent = region.centroids.size();
    let axis = if extent == glam::DVec3::ZERO { longest(space.size()) } else { longest(extent) };
    let mid = primitives.len() / 2;
    primitives.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
    });
    let (lower, upper) = primitives.split_at(mid);
    let side = |half: &[u32]| {
        half.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(c, o), &p| {
            (c.including(centroids[p as usize]), o.union(&bounds[p as usize]))
        })
    };
    let sides = [side(lower), side(upper)];
    let clip = [round_up(sides[0].1.max[axis]), round_down(sides[1].1.min[axis])];
    let (left, right) = region.children(axis, clip, *space, *space, sides);
    Decision::Split { axis, left_count: mid, clip, left, right, cut: false }
}

/// A node of the eager build still to be made: its node slot, its range of the index array, its
/// region and depth.
struct Work {
    node: usize,
    start: usize,
    end: usize,
    region: Region,
    depth: usize,
}

impl Bih {
    /// Builds a BIH over primitives `0..bounds.len()` from their boxes and centroids (any finite
    /// points; usually the box centers). Empty input gives the empty BIH; bad input or options are
    /// a [`BuildError`].
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BihOptions) -> Result<Bih, BuildError> {
        options.check()?;
        check_inputs(bounds, centroids, MAX_PRIMITIVES)?;
        if bounds.is_empty() {
            return Ok(Bih::default());
        }
        let scene = bounds.iter().fold(Aabb::EMPTY, |acc, b| acc.union(b));
        let (scene_min, scene_max) = round_outward(&scene);
        let mut indices: Vec<u32> = (0..bounds.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * bounds.len().div_ceil(options.max_leaf_size));
        nodes.push(BihNode::default());
        let mut work =
            vec![Work { node: 0, start: 0, end: bounds.len(), region: Region::root(bounds, centroids), depth: 1 }];
        while let Some(Work { node, start, end, region, depth }) = work.pop() {
            match decide(&mut indices[start..end], &region, depth, bounds, centroids, &options) {
                Decision::Leaf => nodes[node] = BihNode::leaf(start as u32, (end - start) as u32),
                Decision::Split { axis, left_count, clip, left, right, cut } => {
                    let depth = depth + usize::from(!cut);
                    let child = nodes.len();
                    nodes.extend([BihNode::default(); 2]);
                    nodes[node] = BihNode::interior(axis as u32, child as u32, clip);
                    // right pushed first, so the left subtree is made (and laid out) first
                    let mid = start + left_count;
                    work.push(Work { node: child + 1, start: mid, end, region: right, depth });
                    work.push(Work { node: child, start, end: mid, region: left, depth });
                }
            }
        }
        Ok(Bih { nodes, primitive_indices: indices, scene_min, scene_max })
    }
}
