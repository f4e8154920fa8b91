//! Binned SAH construction (Wald 2007, "On fast construction of SAH-based bounding volume
//! hierarchies"), from primitive bounds and centroids only.
//!
//! Each node's primitives are sorted into `bins` equal slices of their centroids' extent along an
//! axis; a sweep over the bin boundaries evaluates the surface area heuristic
//! `cost = traversal_cost + (area_left · n_left + area_right · n_right) / area_node`
//! and the cheapest boundary wins, unless making a leaf (`cost = n`) is cheaper and the node is small
//! enough (`n <= max_leaf_size`). When every centroid of a node coincides (no binning possible), or
//! the best split would leave one side empty, the node is split at the object median by index, so
//! degenerate input still gives a tree of depth about log₂(n / max_leaf_size).
//!
//! Empty input gives the empty BVH; non-finite or inverted bounds, non-finite centroids and
//! mismatched lengths are a [`BuildError`], never a panic.
//!
//! ```
//! use isotrace_accel::{Accelerator, bvh::{Bvh, BuildOptions, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..100).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.4)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! for quality in [Quality::Fast, Quality::Medium, Quality::High] {
//!     let options = BuildOptions::from(quality);
//!     let bvh = Bvh::build(&bounds, &centroids, options).unwrap();
//!     bvh.validate(&bounds).unwrap();
//!     assert!(bvh.nodes().iter().all(|n| n.primitive_count() as usize <= options.max_leaf_size));
//! }
//! // NaN bounds are an error, not a panic.
//! let bad = [Aabb::new(Point3::splat(f64::NAN), Point3::ONE)];
//! assert!(Bvh::build(&bad, &[Point3::ZERO], Quality::Fast.into()).is_err());
//! ```

use super::Bvh;
use super::node::{BvhNode, MAX_PRIMITIVES, round_outward};
use crate::error::BuildError;
use crate::error::check_inputs;
use isotrace_geom::{Aabb, Point3};

/// Named build quality presets, from fastest build to fastest traversal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quality {
    /// 8 bins along the widest centroid axis only, leaves up to 8 primitives, no spatial splits.
    Fast,
    /// 32 bins on every axis (the usual binned SAH), leaves up to 4 primitives; with
    /// [`Bvh::build_spatial`], spatial splits where object splits overlap by more than 1% of the
    /// root's area, up to 25% more references.
    Medium,
    /// 64 bins on every axis, leaves up to 2 primitives; with [`Bvh::build_spatial`], spatial splits
    /// wherever object splits overlap (more than 10⁻⁵ of the root's area, Stich et al.'s α), up to
    /// twice the references.
    High,
}

/// Build parameters; start from a [`Quality`] preset (`BuildOptions::from(Quality::Medium)`) and
/// adjust fields.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct BuildOptions {
    /// SAH bins per axis (at least 2).
    pub bins: usize,
    /// Bin on all three axes (true) or only the widest centroid axis (false).
    pub all_axes: bool,
    /// The largest leaf: a node with more primitives is always split (at least 1).
    pub max_leaf_size: usize,
    /// The cost of visiting one node relative to testing one primitive, in the SAH.
    pub traversal_cost: f64,
    /// Primitives tested together at a leaf (1: one by one; 4 for leaves tested four at a time on
    /// SIMD lanes): the SAH then counts a leaf's cost in blocks, `⌈n / leaf_block⌉`, so it prefers
    /// full blocks.
    pub leaf_block: usize,
    /// Spatial splits ([`Bvh::build_spatial`] only): the most extra references the splits may make,
    /// as a fraction of the primitive count (0: none, the plain SAH build).
    pub split_budget: f64,
    /// Spatial splits are tried at a node when its best object split's children overlap by more
    /// than this fraction of the root's surface area (Stich et al.'s α).
    pub split_alpha: f64,
}

impl From<Quality> for BuildOptions {
    fn from(quality: Quality) -> Self {
        match quality {
            Quality::Fast => Self { bins: 8, all_axes: false, max_leaf_size: 8, split_budget: 0.0, ..Self::MEDIUM },
            Quality::Medium => Self::MEDIUM,
            Quality::High => Self { bins: 64, max_leaf_size: 2, split_budget: 1.0, split_alpha: 1e-5, ..Self::MEDIUM },
        }
    }
}

impl BuildOptions {
    const MEDIUM: Self = Self {
        bins: 32,
        all_axes: true,
        max_leaf_size: 4,
        traversal_cost: 1.0,
        leaf_block: 1,
        split_budget: 0.25,
        split_alpha: 1e-2,
    };

    /// These options with spatial splits making at most `budget` times the primitive count of extra
    /// references, tried where object splits overlap by more than `alpha` of the root's area (see
    /// [`Bvh::build_spatial`]).
    pub fn with_spatial_splits(self, budget: f64, alpha: f64) -> Self {
        Self { split_budget: budget, split_alpha: alpha, ..self }
    }

    /// Refuses unusable options.
    pub(super) fn check(&self) -> Result<(), BuildError> {
        if self.bins < 2 {
            return Err(BuildError::InvalidOptions("bins must be at least 2"));
        }
        if self.max_leaf_size == 0 {
            return Err(BuildError::InvalidOptions("max_leaf_size must be at least 1"));
        }
        if self.leaf_block == 0 {
            return Err(BuildError::InvalidOptions("leaf_block must be at least 1"));
        }
        if !(self.traversal_cost >= 0.0 && self.traversal_cost.is_finite()) {
            return Err(BuildError::InvalidOptions("traversal_cost must be finite and non-negative"));
        }
        Ok(())
    }

    /// These options with `bins` SAH bins per axis.
    pub fn with_bins(self, bins: usize) -> Self {
        Self { bins, ..self }
    }

    /// These options binning on all axes (`true`) or the widest only (`false`).
    pub fn with_all_axes(self, all_axes: bool) -> Self {
        Self { all_axes, ..self }
    }

    /// These options with leaves of at most `max_leaf_size` primitives.
    pub fn with_max_leaf_size(self, max_leaf_size: usize) -> Self {
        Self { max_leaf_size, ..self }
    }

    /// These options with leaf costs counted in blocks of `leaf_block` primitives (see the field).
    pub fn with_leaf_block(self, leaf_block: usize) -> Self {
        Self { leaf_block, ..self }
    }

    /// These options with SAH node traversal cost `traversal_cost` (relative to one primitive test).
    pub fn with_traversal_cost(self, traversal_cost: f64) -> Self {
        Self { traversal_cost, ..self }
    }
}

impl Default for BuildOptions {
    fn default() -> Self {
        Quality::Medium.into()
    }
}

/// One SAH bin: the box of its primitives and how many there are.
#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: usize,
}

/// Half the surface area of a box (the SAH only compares ratios); 0 for an empty box.
pub(super) fn half_area(b: &Aabb) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let d = b.size();
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// The chosen split of a node: primitives with centroid bin `< bin` go left, on `axis`.
struct Split {
    axis: usize,
    bin: usize,
    cost: f64,
}

impl Bvh {
    /// Builds a BVH over primitives `0..bounds.len()` from their boxes and centroids.
    ///
    /// The builder never sees the primitives: only `bounds[i]` (must be finite and not inverted)
    /// and `centroids[i]` (any finite point; usually the box center, sometimes a better one such as
    /// a triangle's vertex mean). Empty input gives the empty BVH.
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BuildOptions) -> Result<Bvh, BuildError> {
        options.check()?;
        check_inputs(bounds, centroids, MAX_PRIMITIVES)?;
        if bounds.is_empty() {
            return Ok(Bvh::default());
        }

        let mut indices: Vec<u32> = (0..bounds.len() as u32).collect();
        let inputs = Inputs { bounds, centroids, options: &options };
        let nodes = inputs.subtree(&mut indices, 0, 0);
        Ok(Bvh { nodes, primitive_indices: indices })
    }
}

/// Subtrees with more primitives than this build their two children in parallel (rayon::join).
const PARALLEL_MIN: usize = 16_384;
/// Levels below which subtrees are built in parallel (each level one `rayon::join` deeper on the
/// stack); below them, [`Inputs::subtree_serial`] builds with its own stack, so that a tree made
/// n levels deep by adversarial boxes (every split equally costly, one primitive peeled off a
/// level) builds without overflowing a thread's stack.
const PARALLEL_LEVELS: usize = 16;

/// What every step of the build reads.
struct Inputs<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Point3],
    options: &'a BuildOptions,
}

/// A node's decision: a leaf, or an interior node splitting its range at `mid` on `axis`.
enum Decision {
    Leaf,
    Split { axis: usize, mid: usize },
}

impl Inputs<'_> {
    /// The box (rounded outward) of `range`, and whether it becomes a leaf or how it splits
    /// (reordering `range` so the left child's primitives come first).
    fn decide(
        &self,
        range: &mut [u32],
        bins: &mut [Bin],
        right_sweep: &mut [(f64, usize)],
    ) -> ([f32; 3], [f32; 3], Decision) {
        let node_bounds = range.iter().fold(Aabb::EMPTY, |acc, &i| acc.union(&self.bounds[i as usize]));
        let (min, max) = round_outward(&node_bounds);
        let count = range.len();
        let centroid_bounds = Aabb::from_points(range.iter().map(|&i| self.centroids[i as usize]));
        let options = self.options;
        let split = if count == 1 {
            None
        } else {
            best_split(range, self.bounds, self.centroids, &centroid_bounds, options, bins, right_sweep)
        };
        let leaf_cost = count.div_ceil(options.leaf_block) as f64;
        let make_leaf = count == 1
            || (count <= options.max_leaf_size
                && split.as_ref().is_none_or(|s| {
                    options.traversal_cost + s.cost / half_area(&node_bounds).max(f64::MIN_POSITIVE) >= leaf_cost
                }));
        if make_leaf {
            return (min, max, Decision::Leaf);
        }
        let (axis, mid) = match split.and_then(|s| partition(range, self.centroids, &centroid_bounds, options, &s)) {
            Some(found) => found,
            None => median_split(range, self.centroids, &centroid_bounds),
        };
        (min, max, Decision::Split { axis, mid })
    }

    /// The subtree over `range` (whose first entry is entry `start` of the whole index array), root
    /// first, child indices relative to this vector. Large subtrees build their children in
    /// parallel and are joined as: root, left root, right root, the rest of the left subtree, the
    /// rest of the right; the layout (and so the result) does not depend on the thread count.
    fn subtree(&self, range: &mut [u32], start: usize, level: usize) -> Vec<BvhNode> {
        let mut bins = vec![Bin { bounds: Aabb::EMPTY, count: 0 }; self.options.bins];
        let mut right_sweep = vec![(0.0f64, 0usize); self.options.bins];
        if range.len() <= PARALLEL_MIN || level >= PARALLEL_LEVELS {
            return self.subtree_serial(range, start, &mut bins, &mut right_sweep);
        }
        let (min, max, decision) = self.decide(range, &mut bins, &mut right_sweep);
        let Decision::Split { axis, mid } = decision else {
            return vec![BvhNode::leaf(min, max, start as u32, range.len() as u32)];
        };
        drop((bins, right_sweep));
        let (left_range, right_range) = range.split_at_mut(mid);
        let (left, right) = rayon::join(
            || self.subtree(left_range, start, level + 1),
            || self.subtree(right_range, start + mid, level + 1),
        );
        let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
        nodes.push(BvhNode::interior(min, max, 1, axis as u32));
        // where node j of each child subtree lands
        let (left_len, right_len) = (left.len(), right.len());
        let place_left = |j: u32| if j == 0 { 1 } else { 2 + j };
        let place_right = move |j: u32| if j == 0 { 2 } else { 2 + (left_len as u32 - 1) + j };
        let moved = |n: &BvhNode, place: &dyn Fn(u32) -> u32| {
            if n.is_leaf() { *n } else { BvhNode::interior(n.min, n.max, place(n.left_child()), n.axis() as u32) }
        };
        nodes.push(moved(&left[0], &place_left));
        nodes.push(moved(&right[0], &place_right));
        nodes.extend(left[1..].iter().map(|n| moved(n, &place_left)));
        nodes.extend(right[1..].iter().map(|n| moved(n, &place_right)));
        debug_assert_eq!(nodes.len(), 1 + left_len + right_len);
        nodes
    }

    /// [`Inputs::subtree`] on one thread: depth first, left subtree laid out first.
    fn subtree_serial(
        &self,
        range: &mut [u32],
        start: usize,
        bins: &mut [Bin],
        right_sweep: &mut [(f64, usize)],
    ) -> Vec<BvhNode> {
        // A binary tree with n leaves has 2n - 1 nodes; leaves hold at least one primitive.
        let mut nodes: Vec<BvhNode> = Vec::with_capacity(2 * range.len() - 1);
        nodes.push(BvhNode::zeroed_placeholder());
        // (node, start, end) ranges of `range` still to be made into subtrees.
        let mut work = vec![(0usize, 0usize, range.len())];
        while let Some((node, lo, hi)) = work.pop() {
            let (min, max, decision) = self.decide(&mut range[lo..hi], bins, right_sweep);
            match decision {
                Decision::Leaf => nodes[node] = BvhNode::leaf(min, max, (start + lo) as u32, (hi - lo) as u32),
                Decision::Split { axis, mid } => {
                    let left = nodes.len();
                    nodes.push(BvhNode::zeroed_placeholder());
                    nodes.push(BvhNode::zeroed_placeholder());
                    nodes[node] = BvhNode::interior(min, max, left as u32, axis as u32);
                    // Right pushed first so the left subtree is built (and laid out) first.
                    work.push((left + 1, lo + mid, hi));
                    work.push((left, lo, lo + mid));
                }
            }
        }
        nodes
    }
}

impl BvhNode {
    /// A node to be overwritten once its subtree is decided.
    fn zeroed_placeholder() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

/// The bin of centroid coordinate `c` on an axis whose centroid extent starts at `lo` with
/// `scale = bins / extent`.
#[inline]
fn bin_of(c: f64, lo: f64, scale: f64, bins: usize) -> usize {
    (((c - lo) * scale) as usize).min(bins - 1)
}

/// The cheapest SAH split of `range` over the configured axes, or `None` when the centroids
/// coincide on every axis considered.
fn best_split(
    range: &[u32],
    bounds: &[Aabb],
    centroids: &[Point3],
    centroid_bounds: &Aabb,
    options: &BuildOptions,
    bins: &mut [Bin],
    right_sweep: &mut [(f64, usize)],
) -> Option<Split> {
    let extent = centroid_bounds.size();
    let widest = widest_axis(centroid_bounds);
    let axes: &[usize] = if options.all_axes { &[0, 1, 2] } else { std::slice::from_ref(&[0, 1, 2][widest]) };
    let nbins = options.bins;
    let mut best: Option<Split> = None;
    for &axis in axes {
        // Centroids are finite, so the extent is too.
        if extent[axis] <= 0.0 {
            continue;
        }
        let lo = centroid_bounds.min[axis];
        let scale = nbins as f64 / extent[axis];
        bins.fill(Bin { bounds: Aabb::EMPTY, count: 0 });
        for &i in range {
            let b = &mut bins[bin_of(centroids[i as usize][axis], lo, scale, nbins)];
            b.bounds = b.bounds.union(&bounds[i as usize]);
            b.count += 1;
        }
        // right_sweep[k] = (area, count) of bins k.. (right of the boundary before bin k).
        let mut acc = Aabb::EMPTY;
        let mut right_counts = 0usize;
        for k in (1..nbins).rev() {
            acc = acc.union(&bins[k].bounds);
            right_counts += bins[k].count;
            right_sweep[k] = (half_area(&acc), right_counts);
        }
        let mut left = Aabb::EMPTY;
        let mut left_count = 0usize;
        for k in 1..nbins {
            left = left.union(&bins[k - 1].bounds);
            left_count += bins[k - 1].count;
            let (right_area, right_count) = right_sweep[k];
            if left_count == 0 || right_count == 0 {
                continue;
            }
            let block = options.leaf_block;
            let cost =
                half_area(&left) * left_count.div_ceil(block) as f64 + right_area * right_count.div_ceil(block) as f64;
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(Split { axis, bin: k, cost });
            }
        }
    }
    best
}

/// Reorders `range` so the primitives left of `split` come first; returns the axis and the count
/// on the left, or `None` when one side came out empty (rounding at a bin boundary).
fn partition(
    range: &mut [u32],
    centroids: &[Point3],
    centroid_bounds: &Aabb,
    options: &BuildOptions,
    split: &Split,
) -> Option<(usize, usize)> {
    let axis = split.axis;
    let lo = centroid_bounds.min[axis];
    let scale = options.bins as f64 / centroid_bounds.size()[axis];
    let mut mid = 0;
    for k in 0..range.len() {
        if bin_of(centroids[range[k] as usize][axis], lo, scale, options.bins) < split.bin {
            range.swap(k, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < range.len()).then_some((axis, mid))
}

/// Splits `range` in half by centroid along the widest centroid axis (by index order when all
/// centroids coincide, which `select_nth_unstable_by` leaves as a valid arbitrary split).
fn median_split(range: &mut [u32], centroids: &[Point3], centroid_bounds: &Aabb) -> (usize, usize) {
    let axis = widest_axis(centroid_bounds);
    let mid = range.len() / 2;
    range.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
    });
    (axis, mid)
}

/// The axis along which `b` is widest (the first of equals).
pub(super) fn widest_axis(b: &Aabb) -> usize {
    let extent = b.size();
    if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    }
}
