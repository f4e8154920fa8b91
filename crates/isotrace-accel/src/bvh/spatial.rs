//! Spatial-split BVH construction: Stich, Friedrich and Dietrich 2009, "Spatial splits in bounding
//! volume hierarchies" (the SBVH).
//!
//! A plain SAH build (see [`super::build`]) can only partition the primitives; long or large ones
//! (a floor, a wall, a column in an architectural scene) then make children whose boxes overlap
//! widely, and a ray visits both. The SBVH also tries *spatial* splits: a plane cuts the node, and a
//! primitive crossing it is referenced from both sides, each reference with the box of its own part
//! (the caller's `clip`, such as [`isotrace_geom::Triangle::split_bounds`]).
//!
//! At every node the builder finds the best binned object split (as the plain build); when its two
//! children overlap by more than `split_alpha` of the root's surface area, it also cuts the node's
//! box into [`SPATIAL_BINS`] slabs along its widest axis, clips every reference into the slabs it
//! spans, and sweeps the slab boundaries with entry and exit counts for the cheapest spatial split. The cheaper of the
//! two (or a leaf) wins; a primitive crossing the chosen plane may still go whole to one side when
//! that is cheaper ("reference unsplitting"). The references may grow by at most `split_budget`
//! times the primitive count (spread over the subtrees by their sizes), so memory is bounded.
//!
//! The result is an ordinary [`Bvh`] whose primitive index array may name a primitive more than
//! once (never twice in one leaf); every ray query is unchanged (a hit is a hit, whichever reference
//! finds it), and a leaf's box holds the part of each of its primitives that lies inside it rather
//! than the primitive's whole box. [`Bvh::validate`](crate::Accelerator::validate) refuses such a tree (it wants every primitive
//! once, inside its leaf's box); collapsed by [`super::WideBvh::build_spatial`], the wide tree is
//! marked [`super::WideBvh::is_split`] and validated in that form.

use super::Bvh;
use super::build::{BuildOptions, half_area, widest_axis};
use super::node::{BvhNode, MAX_PRIMITIVES, round_outward};
use crate::error::{BuildError, check_bounds};
use isotrace_geom::{Aabb, Vector3};

/// One reference: a primitive and the box of its part in the current node.
#[derive(Clone, Copy, Debug)]
struct Ref {
    primitive: u32,
    bounds: Aabb,
}

impl Ref {
    fn centroid(&self, axis: usize) -> f64 {
        0.5 * (self.bounds.min[axis] + self.bounds.max[axis])
    }
}

/// Subtrees with more references than this build their children in parallel.
const PARALLEL_MIN: usize = 16_384;
/// Levels below which subtrees are built in parallel (one `rayon::join` deeper on the stack each);
/// deeper ones are built by [`Builder::serial`], which keeps its own stack.
const PARALLEL_LEVELS: usize = 16;

/// Below this depth spatial splits are no longer tried (object splits always make progress).
const MAX_SPLIT_DEPTH: usize = 48;

/// Slabs of a spatial split search, on the node's widest axis only (Stich et al. search 32 on all
/// three axes): a narrower search finds trees about as good to trace at a fraction of the build
/// cost.
const SPATIAL_BINS: usize = 16;

/// A subtree: its nodes (root first, child indices relative to this vector) and its part of the
/// primitive index array (leaf ranges relative to it).
struct Subtree {
    nodes: Vec<BvhNode>,
    indices: Vec<u32>,
}

/// A chosen split: the references of either side and the extra references each subtree may make.
struct Children {
    axis: usize,
    left: Vec<Ref>,
    right: Vec<Ref>,
    left_allowance: usize,
    right_allowance: usize,
}

/// What every step of the build reads.
struct Builder<'a, C> {
    options: &'a BuildOptions,
    clip: &'a C,
    /// The root's half area times `split_alpha`: the overlap above which spatial splits are tried.
    overlap_threshold: f64,
}

/// The best object split found by binning centroids.
struct ObjectSplit {
    axis: usize,
    /// The centroid bins' origin and scale on `axis`.
    lo: f64,
    scale: f64,
    /// The number of bins; references with centroid bin `< bin` go left.
    bins: usize,
    bin: usize,
    cost: f64,
    overlap: f64,
}

/// The best spatial split: a plane on `axis`, with the sweep's boxes and counts there.
struct SpatialSplit {
    axis: usize,
    position: f64,
    cost: f64,
    left_bounds: Aabb,
    right_bounds: Aabb,
    left_count: usize,
    right_count: usize,
}

impl Bvh {
    /// Builds a spatial-split BVH (see the module page) over primitives `0..bounds.len()`, where
    /// `clip(primitive, axis, position, part)` returns the boxes `(below, above)` of the primitive's
    /// part inside the box `part` on either side of the plane `x[axis] = position` (empty boxes
    /// where nothing is on that side; each must hold every point of the primitive in `part` on
    /// its side). With `options.split_budget == 0` no reference is split and this is the plain
    /// SAH build on box centers. The tree may reference a primitive from several leaves (see the
    /// module page); [`Bvh::validate`](crate::Accelerator::validate) then refuses it, and its box queries go by the parts' boxes and
    /// may report a primitive more than once: [`super::WideBvh::build_spatial`] gives the wide tree,
    /// which knows it is split (see [`super::WideBvh::is_split`]).
    pub fn build_spatial<C>(bounds: &[Aabb], options: BuildOptions, clip: &C) -> Result<Bvh, BuildError>
    where
        C: Fn(u32, usize, f64, &Aabb) -> (Aabb, Aabb) + Sync,
    {
        options.check()?;
        if !(options.split_budget >= 0.0 && options.split_budget.is_finite()) {
            return Err(BuildError::InvalidOptions("split_budget must be finite and non-negative"));
        }
        if options.split_alpha.is_nan() || options.split_alpha < 0.0 {
            return Err(BuildError::InvalidOptions("split_alpha must be non-negative"));
        }
        if bounds.len() > MAX_PRIMITIVES {
            return Err(BuildError::TooManyPrimitives { count: bounds.len(), limit: MAX_PRIMITIVES });
        }
        for (index, b) in bounds.iter().enumerate() {
            check_bounds(index, b)?;
        }
        if bounds.is_empty() {
            return Ok(Bvh::default());
        }
        let refs: Vec<Ref> = bounds.iter().enumerate().map(|(i, b)| Ref { primitive: i as u32, bounds: *b }).collect();
        let root = refs.iter().fold(Aabb::EMPTY, |acc, r| acc.union(&r.bounds));
        // references may reach (1 + budget) n, and the index array's counts must stay in range
        let allowance = ((options.split_budget * bounds.len() as f64) as usize).min(MAX_PRIMITIVES - bounds.len());
        let builder = Builder { options: &options, clip, overlap_threshold: half_area(&root) * options.split_alpha };
        let tree = builder.subtree(refs, allowance, 0);
        Ok(Bvh { nodes: tree.nodes, primitive_indices: tree.indices })
    }
}

impl<C> Builder<'_, C>
where
    C: Fn(u32, usize, f64, &Aabb) -> (Aabb, Aabb) + Sync,
{
    /// The subtree over `refs`, children built in parallel for large ones; the layout is root, left
    /// root, right root, the rest of the left subtree, the rest of the right (independent of the
    /// thread count).
    fn subtree(&self, refs: Vec<Ref>, allowance: usize, depth: usize) -> Subtree {
        if refs.len() <= PARALLEL_MIN || depth >= PARALLEL_LEVELS {
            let mut tree = Subtree { nodes: vec![BvhNode::leaf([0.0; 3], [0.0; 3], 0, 0)], indices: Vec::new() };
            self.serial(refs, allowance, depth, 0, &mut tree);
            return tree;
        }
        let (min, max, split) = match self.decide(refs, allowance, depth) {
            (min, max, Ok(split)) => (min, max, split),
            (min, max, Err(refs)) => {
                let indices = refs.iter().map(|r| r.primitive).collect();
                return Subtree { nodes: vec![BvhNode::leaf(min, max, 0, refs.len() as u32)], indices };
            }
        };
        let Children { axis, left, right, left_allowance, right_allowance } = split;
        let (left, right) = rayon::join(
            || self.subtree(left, left_allowance, depth + 1),
            || self.subtree(right, right_allowance, depth + 1),
        );
        let (left_len, right_len, shift) = (left.nodes.len(), right.nodes.len(), left.indices.len() as u32);
        let place_left = |j: u32| if j == 0 { 1 } else { 2 + j };
        let place_right = move |j: u32| if j == 0 { 2 } else { 2 + (left_len as u32 - 1) + j };
        let moved = |n: &BvhNode, place: &dyn Fn(u32) -> u32, shift: u32| {
            if n.is_leaf() {
                BvhNode::leaf(n.min, n.max, n.first_primitive() + shift, n.primitive_count())
            } else {
                BvhNode::interior(n.min, n.max, place(n.left_child()), n.axis() as u32)
            }
        };
        let mut nodes = Vec::with_capacity(1 + left_len + right_len);
        nodes.push(BvhNode::interior(min, max, 1, axis as u32));
        nodes.push(moved(&left.nodes[0], &place_left, 0));
        nodes.push(moved(&right.nodes[0], &place_right, shift));
        nodes.extend(left.nodes[1..].iter().map(|n| moved(n, &place_left, 0)));
        nodes.extend(right.nodes[1..].iter().map(|n| moved(n, &place_right, shift)));
        let mut indices = left.indices;
        indices.extend_from_slice(&right.indices);
        Subtree { nodes, indices }
    }

    /// The subtree over `refs` on this thread, into node `slot` of `tree`, depth first, left first,
    /// with its own stack of the subtrees still to build (a tree of any depth builds in constant
    /// thread stack).
    fn serial(&self, refs: Vec<Ref>, allowance: usize, depth: usize, slot: usize, tree: &mut Subtree) {
        let mut work = vec![(refs, allowance, depth, slot)];
        while let Some((refs, allowance, depth, slot)) = work.pop() {
            let (min, max, decision) = self.decide(refs, allowance, depth);
            match decision {
                Err(refs) => {
                    tree.nodes[slot] = BvhNode::leaf(min, max, tree.indices.len() as u32, refs.len() as u32);
                    tree.indices.extend(refs.iter().map(|r| r.primitive));
                }
                Ok(Children { axis, left, right, left_allowance, right_allowance }) => {
                    let first = tree.nodes.len();
                    let placeholder = BvhNode::leaf([0.0; 3], [0.0; 3], 0, 0);
                    tree.nodes.extend([placeholder, placeholder]);
                    tree.nodes[slot] = BvhNode::interior(min, max, first as u32, axis as u32);
                    // the left subtree is built (and its primitives listed) before the right
                    work.push((right, right_allowance, depth + 1, first + 1));
                    work.push((left, left_allowance, depth + 1, first));
                }
            }
        }
    }

    /// The node's box (rounded outward) and its decision: a leaf (`Err`, its references given back)
    /// or the two sides.
    fn decide(
        &self,
        mut refs: Vec<Ref>,
        allowance: usize,
        depth: usize,
    ) -> ([f32; 3], [f32; 3], Result<Children, Vec<Ref>>) {
        let options = self.options;
        // the node's box and the box of its references' centers, in one pass
        let (node_bounds, centers) = refs
            .iter()
            .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), r| (b.union(&r.bounds), c.including(r.bounds.center())));
        let (min, max) = round_outward(&node_bounds);
        let count = refs.len();
        if count == 1 {
            return (min, max, Err(refs));
        }
        let object = self.object_split(&refs, &centers);
        let spatial = if depth < MAX_SPLIT_DEPTH
            && allowance > 0
            && object.as_ref().is_none_or(|o| o.overlap > self.overlap_threshold)
        {
            self.spatial_split(&refs, &node_bounds, allowance)
        } else {
            None
        };
        let best_cost = match (&object, &spatial) {
            (Some(o), Some(s)) => o.cost.min(s.cost),
            (Some(o), None) => o.cost,
            (None, Some(s)) => s.cost,
            (None, None) => f64::INFINITY,
        };
        let leaf_cost = count.div_ceil(options.leaf_block) as f64;
        if count <= options.max_leaf_size
            && options.traversal_cost + best_cost / half_area(&node_bounds).max(f64::MIN_POSITIVE) >= leaf_cost
        {
            return (min, max, Err(refs));
        }
        if let Some(s) = spatial.filter(|s| object.as_ref().is_none_or(|o| s.cost < o.cost))
            && let Some(children) = self.split_spatially(&refs, &s, allowance)
        {
            return (min, max, Ok(children));
        }
        let (axis, mid) = match object.and_then(|o| partition(&mut refs, &o)) {
            Some(found) => found,
            None => median(&mut refs),
        };
        let right = refs.split_off(mid);
        let (left_allowance, right_allowance) = share(allowance, refs.len(), right.len());
        (min, max, Ok(Children { axis, left: refs, right, left_allowance, right_allowance }))
    }

    /// The cheapest binned object split over the references' box centers (the configured axes),
    /// with the overlap of its two sides' boxes; `None` when the centers coincide.
    fn object_split(&self, refs: &[Ref], centers: &Aabb) -> Option<ObjectSplit> {
        let options = self.options;
        let extent = centers.size();
        let widest = widest_axis(centers);
        let axes: &[usize] = if options.all_axes { &[0, 1, 2] } else { std::slice::from_ref(&[0, 1, 2][widest]) };
        let nbins = options.bins;
        // every axis's bins filled in one pass over the references
        let (lo, scale) = (centers.min, Vector3::splat(nbins as f64) / extent);
        let mut bins = vec![Bin::EMPTY; 3 * nbins];
        let live: Vec<usize> = axes.iter().copied().filter(|&axis| extent[axis] > 0.0).collect();
        for r in refs {
            let center = r.bounds.center();
            for &axis in &live {
                let bin = &mut bins[axis * nbins + bin_of(center[axis], lo[axis], scale[axis], nbins)];
                bin.bounds = bin.bounds.union(&r.bounds);
                bin.entries += 1;
                bin.exits += 1;
            }
        }
        let mut right_sweep = vec![(Aabb::EMPTY, 0usize); nbins];
        let mut best: Option<ObjectSplit> = None;
        for &axis in &live {
            let (lo, scale) = (lo[axis], scale[axis]);
            sweep(
                &bins[axis * nbins..(axis + 1) * nbins],
                &mut right_sweep,
                |k, left, left_count, right, right_count| {
                    let cost = self.sah(left, left_count, right, right_count);
                    if best.as_ref().is_none_or(|b| cost < b.cost) {
                        let overlap = half_area(&left.intersection(right));
                        best = Some(ObjectSplit { axis, lo, scale, bins: nbins, bin: k, cost, overlap });
                    }
                },
            );
        }
        best
    }

    /// The SAH cost (unnormalized) of two sides, counting leaves in blocks of `leaf_block`.
    fn sah(&self, left: &Aabb, left_count: usize, right: &Aabb, right_count: usize) -> f64 {
        let block = self.options.leaf_block;
        half_area(left) * left_count.div_ceil(block) as f64 + half_area(right) * right_count.div_ceil(block) as f64
    }

    /// The cheapest spatial split: the node's box cut into [`SPATIAL_BINS`] equal slabs along its
    /// widest axis, each reference clipped into the slabs it spans, the boundaries swept with entry
    /// and exit counts. Planes that would duplicate more references than `allowance` are skipped.
    fn spatial_split(&self, refs: &[Ref], node_bounds: &Aabb, allowance: usize) -> Option<SpatialSplit> {
        let nbins = SPATIAL_BINS;
        let axis = widest_axis(node_bounds);
        let count = refs.len();
        // per slab: the box of the parts clipped into it, references starting in it, ending in it
        let mut bins = vec![Bin::EMPTY; nbins];
        let mut right_sweep = vec![(Aabb::EMPTY, 0usize); nbins];
        let (lo, extent) = (node_bounds.min[axis], node_bounds.size()[axis]);
        // (finite: the references' boxes are)
        if extent <= 0.0 {
            return None;
        }
        let width = extent / nbins as f64;
        let plane = |k: usize| if k == nbins { node_bounds.max[axis] } else { lo + width * k as f64 };
        let slab = |x: f64| (((x - lo) / width).max(0.0) as usize).min(nbins - 1);
        for r in refs {
            let (first, last) = (slab(r.bounds.min[axis]), slab(r.bounds.max[axis]));
            bins[first].entries += 1;
            bins[last].exits += 1;
            let mut rest = r.bounds;
            for (k, bin) in bins.iter_mut().enumerate().take(last).skip(first) {
                let (below, above) = (self.clip)(r.primitive, axis, plane(k + 1), &rest);
                bin.bounds = bin.bounds.union(&below);
                rest = above;
            }
            bins[last].bounds = bins[last].bounds.union(&rest);
        }
        let mut best: Option<SpatialSplit> = None;
        sweep(&bins, &mut right_sweep, |k, left, left_count, right, right_count| {
            if left_count + right_count - count > allowance {
                return;
            }
            let cost = self.sah(left, left_count, right, right_count);
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(SpatialSplit {
                    axis,
                    position: plane(k),
                    cost,
                    left_bounds: *left,
                    right_bounds: *right,
                    left_count,
                    right_count,
                });
            }
        });
        best
    }

    /// The references of either side of spatial split `s`: whole where they lie on one side, split
    /// (or left whole on the cheaper side, Stich et al.'s unsplitting) where they cross the plane.
    /// `None` when a side comes out empty or the duplicates exceed `allowance`.
    fn split_spatially(&self, refs: &[Ref], s: &SpatialSplit, allowance: usize) -> Option<Children> {
        let (axis, position) = (s.axis, s.position);
        let (mut left, mut right) = (Vec::with_capacity(s.left_count), Vec::with_capacity(s.right_count));
        let (la, ra) = (half_area(&s.left_bounds), half_area(&s.right_bounds));
        let block = self.options.leaf_block;
        let blocks = |n: usize| n.div_ceil(block) as f64;
        let (nl, nr) = (s.left_count, s.right_count);
        for r in refs {
            if r.bounds.max[axis] <= position {
                left.push(*r);
            } else if r.bounds.min[axis] >= position {
                right.push(*r);
            } else {
                let (below, above) = (self.clip)(r.primitive, axis, position, &r.bounds);
                if below.is_empty() {
                    right.push(Ref { bounds: above, ..*r });
                    continue;
                }
                if above.is_empty() {
                    left.push(Ref { bounds: below, ..*r });
                    continue;
                }
                let split = la * blocks(nl) + ra * blocks(nr);
                let whole_left =
                    half_area(&s.left_bounds.union(&r.bounds)) * blocks(nl) + ra * blocks(nr.saturating_sub(1));
                let whole_right =
                    la * blocks(nl.saturating_sub(1)) + half_area(&s.right_bounds.union(&r.bounds)) * blocks(nr);
                if whole_left < split && whole_left <= whole_right {
                    left.push(*r);
                } else if whole_right < split {
                    right.push(*r);
                } else {
                    left.push(Ref { bounds: below, ..*r });
                    right.push(Ref { bounds: above, ..*r });
                }
            }
        }
        let duplicates = (left.len() + right.len()).checked_sub(refs.len())?;
        if left.is_empty() || right.is_empty() || duplicates > allowance {
            return None;
        }
        let (left_allowance, right_allowance) = share(allowance - duplicates, left.len(), right.len());
        Some(Children { axis, left, right, left_allowance, right_allowance })
    }
}

/// One bin of a split search: the box of what falls in it, and how many references a boundary
/// after it counts on its left (`entries`: those starting in it) and a boundary before it on its
/// right (`exits`: those ending in it); both are the references in it for object bins.
#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    entries: usize,
    exits: usize,
}

impl Bin {
    const EMPTY: Bin = Bin { bounds: Aabb::EMPTY, entries: 0, exits: 0 };
}

/// The SAH sweep over the boundaries between `bins`: `boundary(k, left box, left count, right box,
/// right count)` for each boundary `k` (before bin `k`) with references on both sides;
/// `right_sweep` (as long as `bins`) holds the right sides, made first from the last bin down.
fn sweep(bins: &[Bin], right_sweep: &mut [(Aabb, usize)], mut boundary: impl FnMut(usize, &Aabb, usize, &Aabb, usize)) {
    let (mut acc, mut n) = (Aabb::EMPTY, 0);
    for k in (1..bins.len()).rev() {
        acc = acc.union(&bins[k].bounds);
        n += bins[k].exits;
        right_sweep[k] = (acc, n);
    }
    let (mut left, mut left_count) = (Aabb::EMPTY, 0);
    for k in 1..bins.len() {
        left = left.union(&bins[k - 1].bounds);
        left_count += bins[k - 1].entries;
        let (right, right_count) = right_sweep[k];
        if left_count > 0 && right_count > 0 {
            boundary(k, &left, left_count, &right, right_count);
        }
    }
}

/// `allowance` shared between two subtrees in proportion to their reference counts.
fn share(allowance: usize, left: usize, right: usize) -> (usize, usize) {
    let l = (allowance as u128 * left as u128 / (left + right).max(1) as u128) as usize;
    (l, allowance - l)
}

/// The centroid bin of coordinate `c` (see `build::bin_of`).
#[inline]
fn bin_of(c: f64, lo: f64, scale: f64, bins: usize) -> usize {
    (((c - lo) * scale) as usize).min(bins - 1)
}

/// Reorders `refs` so that those left of object split `o` come first; `None` when a side is empty.
fn partition(refs: &mut [Ref], o: &ObjectSplit) -> Option<(usize, usize)> {
    let mut mid = 0;
    for k in 0..refs.len() {
        if bin_of(refs[k].centroid(o.axis), o.lo, o.scale, o.bins) < o.bin {
            refs.swap(k, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < refs.len()).then_some((o.axis, mid))
}

/// Splits `refs` in half by box center along the widest axis of the centers.
fn median(refs: &mut [Ref]) -> (usize, usize) {
    let centers = refs.iter().fold(Aabb::EMPTY, |acc, r| acc.including(r.bounds.center()));
    let axis = widest_axis(&centers);
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        a.centroid(axis).total_cmp(&b.centroid(axis)).then(a.primitive.cmp(&b.primitive))
    });
    (axis, mid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Quality;
    use isotrace_geom::Point3;
    use isotrace_geom::test_random::SplitMix as Rng;

    /// Box primitives: the parts of a box on either side of a plane, exactly.
    fn clip_box(_: u32, axis: usize, position: f64, part: &Aabb) -> (Aabb, Aabb) {
        part.split(axis, position)
    }

    /// Small boxes and long bars across them, `n` in all.
    fn bars(seed: u64, n: usize) -> Vec<Aabb> {
        let mut rng = Rng(seed);
        (0..n)
            .map(|i| {
                let mut b = Aabb::around(rng.point(-10.0, 10.0), 0.2);
                if i % 10 == 0 {
                    let axis = i / 10 % 3;
                    (b.min[axis], b.max[axis]) = (-10.0, 10.0);
                }
                b
            })
            .collect()
    }

    #[test]
    fn without_a_budget_it_is_the_plain_build_on_box_centers() {
        // 40,000 boxes: the top levels go through the parallel path
        for n in [1, 2, 7, 300, 40_000] {
            let bounds = bars(3, n);
            let centers: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
            for quality in [Quality::Fast, Quality::Medium, Quality::High] {
                let options = BuildOptions::from(quality).with_spatial_splits(0.0, 0.0);
                let plain = Bvh::build(&bounds, &centers, options).unwrap();
                assert_eq!(Bvh::build_spatial(&bounds, options, &clip_box).unwrap(), plain, "{n} boxes, {quality:?}");
            }
        }
    }

    #[test]
    fn splits_stay_within_the_budget_and_do_not_depend_on_the_thread_count() {
        let bounds = bars(7, 30_000);
        for budget in [0.01, 0.1, 0.5] {
            let options = BuildOptions::from(Quality::Medium).with_spatial_splits(budget, 1e-5);
            let bvh = Bvh::build_spatial(&bounds, options, &clip_box).unwrap();
            let references = bvh.primitive_indices.len();
            assert!(references > bounds.len(), "budget {budget}: nothing split");
            assert!(
                references <= bounds.len() + (budget * bounds.len() as f64) as usize,
                "budget {budget}: {references}"
            );
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            assert_eq!(one.install(|| Bvh::build_spatial(&bounds, options, &clip_box).unwrap()), bvh);
        }
    }

    #[test]
    fn bad_input_is_refused_and_no_input_is_the_empty_tree() {
        let options = BuildOptions::from(Quality::Medium);
        assert_eq!(Bvh::build_spatial(&[], options, &clip_box).unwrap(), Bvh::default());
        let bad = [Aabb::new(Point3::ZERO, Point3::ONE), Aabb::new(Point3::splat(f64::NAN), Point3::ONE)];
        assert!(matches!(
            Bvh::build_spatial(&bad, options, &clip_box),
            Err(BuildError::InvalidBounds { index: 1, .. })
        ));
        let good = bars(1, 10);
        for options in
            [options.with_spatial_splits(-1.0, 1e-5), options.with_spatial_splits(f64::NAN, 1e-5), options.with_bins(1)]
        {
            assert!(matches!(Bvh::build_spatial(&good, options, &clip_box), Err(BuildError::InvalidOptions(_))));
        }
    }
}
