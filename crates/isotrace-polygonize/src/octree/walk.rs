//! The subdivision: octants bounded by the field (or, for a blobby field, by the primitives that
//! reach them, in lists handed down the tree), and the walk above the bricks that collects the
//! octants each task meshes.

use crate::field_vertex::to_f32;
use crate::{GridSpec, MeshOptions};
use glam::DVec3;
use isotrace_field::{Blobby, Field, Interval, Kernel, Primitive, Skeleton};
use isotrace_geom::Aabb;

/// Leaves whose parent's list holds at least this many primitives are bounded by Taylor's theorem
/// ([`Walk::leaf_may_cross`]), others by the sum of ranges: where several primitives overlap,
/// their ranges' extremes lie at different corners and the sum is loose, while their gradients
/// partly cancel; one or two are bounded nearly exactly by the sum, more tightly than by Taylor.
const TAYLOR_MIN_PRIMITIVES: usize = 4;

/// How octants are bounded.
pub(crate) enum Bounder<'a> {
    /// By [`Field::value_bounds`].
    Field(&'a Field),
    /// A blobby field at the root: [`isotrace_field::Blobby::sum_bounds`]'s sum of each reaching
    /// primitive's exact range, over the primitives that reach the parent octant (a list handed
    /// down the tree, as in Bloomenthal and Wyvill's polygonizers), so that no index is searched
    /// per octant. The lists keep every primitive whose support meets the octant
    /// ([`Primitive::range_if_reaching`]), so a leaf's list also serves to evaluate the field there.
    Blobby { threshold: f64, primitives: &'a [Primitive], reach: &'a [Reach] },
}

/// A primitive as the walk bounds it: a ball's numbers at hand (no skeleton to match, no
/// division), or a segment, bounded by [`Primitive::range_if_reaching`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Reach {
    /// A ball's center (unused for a segment).
    center: DVec3,
    /// The squared support radius: beyond it the primitive is exactly 0.
    support2: f64,
    /// 1 / R², as the field's evaluation computes it (so that the bound's q = s / R² is rounded
    /// as the samples' is).
    inverse_radius2: f64,
    strength: f64,
    kernel: Kernel,
    ball: bool,
    /// A Lipschitz constant of the primitive's gradient (infinite for a kernel without one).
    gradient_lipschitz: f64,
}

impl Reach {
    fn new(p: &Primitive) -> Self {
        let (center, ball) = match p.skeleton {
            Skeleton::Point(c) => (c, true),
            Skeleton::Segment(a, _) => (a, false),
        };
        let support = p.kernel.support_radius(p.radius);
        Self {
            center,
            support2: support * support,
            inverse_radius2: 1.0 / (p.radius * p.radius),
            strength: p.strength,
            kernel: p.kernel,
            ball,
            gradient_lipschitz: p
                .kernel
                .gradient_lipschitz_normalized()
                .map_or(f64::INFINITY, |l| l * p.strength.abs() / (p.radius * p.radius)),
        }
    }

    /// The primitive's (min, max) over `b`, or `None` when its support misses `b` (as
    /// [`Primitive::range_if_reaching`]; for a ball, each kernel value is taken at q = s · (1/R²),
    /// the rounding of the samples, and the kernels decrease with q).
    #[inline(always)]
    fn range(&self, b: &Aabb, primitive: &Primitive) -> Option<(f64, f64)> {
        if !self.ball {
            return primitive.range_if_reaching(b);
        }
        let s0 = b.distance_squared_to(self.center);
        if s0 >= self.support2 {
            return None;
        }
        let s1 = b.max_distance_squared_to(self.center);
        let hi = self.kernel.value_normalized(s0 * self.inverse_radius2);
        let lo = self.kernel.value_normalized(s1 * self.inverse_radius2);
        let a = self.strength;
        Some(if a >= 0.0 { (a * lo, a * hi) } else { (a * hi, a * lo) })
    }
}

/// The subdivision's fixed inputs.
pub(crate) struct Walk<'a> {
    bounder: Bounder<'a>,
    /// The lattice's lowest point and cell size (as [`GridSpec::point`] computes them).
    min: DVec3,
    h: DVec3,
    /// Cells per axis.
    cells: [u32; 3],
    /// How much to grow a box before bounding it.
    margin: f64,
    skip_by_bounds: bool,
    /// The blobby root, when every kernel has a Lipschitz gradient: leaves are then tested by a
    /// Taylor bound ([`Walk::leaf_may_cross`]).
    taylor: Option<&'a Blobby>,
}

/// The primitives reaching an octant: `arena[start..end]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct List {
    pub(crate) start: usize,
    pub(crate) end: usize,
}

impl Walk<'_> {
    /// The box of the octant of `size` cells at `origin`, clipped to the grid, grown by the margin.
    #[inline(always)]
    fn octant_box(&self, origin: [u32; 3], size: u32) -> Aabb {
        let point = |p: [u32; 3]| self.min + self.h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let hi = [0, 1, 2].map(|a| (origin[a] + size).min(self.cells[a]));
        Aabb::new(point(origin), point(hi)).expanded(self.margin)
    }

    /// Whether the leaves below an octant whose list is `parent` are tested by
    /// [`Walk::leaf_may_cross`] (and keep the parent's list).
    #[inline]
    pub(crate) fn tests_leaves_by_taylor(&self, parent: List) -> bool {
        self.skip_by_bounds && self.taylor.is_some() && parent.end - parent.start >= TAYLOR_MIN_PRIMITIVES
    }

    /// Whether the leaf of `size` cells at `origin` may hold the surface, for a blobby root
    /// whose primitives' gradients are Lipschitz: with m the box's center, h its half extents and
    /// L the sum of the gradient Lipschitz constants of `parent`'s primitives (a superset of
    /// those reaching the leaf), F lies within F(m) ± (Σₐ |∂ₐF(m)| hₐ + ½ L |h|²) over the box
    /// (Taylor's theorem with a Lipschitz gradient), widened by a rounding allowance. On boxes of
    /// a few cells this is much tighter than the sum of the primitives' ranges (whose extremes
    /// lie at different corners), so fewer leaves are sampled. The leaf keeps `parent` as its list.
    #[inline]
    pub(crate) fn leaf_may_cross(&self, origin: [u32; 3], size: u32, parent: List, arena: &[u32]) -> bool {
        let (Some(blobby), Bounder::Blobby { threshold, reach, .. }) = (self.taylor, &self.bounder) else {
            return true;
        };
        let b = self.octant_box(origin, size);
        let (m, h) = (b.center(), 0.5 * (b.max - b.min));
        let ids = &arena[parent.start..parent.end];
        let (f, g) = blobby.sum_and_gradient_over(ids, m);
        // the magnitudes F and τ are made of: the rounding is relative to them (an absolute 1 here
        // swamped fields of strength 1e-12 and sampled more leaves than at strength 1)
        let (mut lipschitz, mut scale) = (0.0, threshold.abs());
        for &id in ids {
            let r = &reach[id as usize];
            lipschitz += r.gradient_lipschitz;
            scale += r.strength.abs();
        }
        let linear = g.x.abs() * h.x + g.y.abs() * h.y + g.z.abs() * h.z;
        let rest = 0.5 * lipschitz * h.length_squared();
        // the rounding of F(m), of the samples and of this sum, generously
        let slack = 1e-12 * (scale + linear + rest);
        let reach = linear + rest + slack;
        let bounds = Interval::new(threshold - (f + reach), threshold - (f - reach));
        !(to_f32(bounds.lo) > 0.0 || to_f32(bounds.hi) <= 0.0)
    }

    /// Whether octants are tested at all (1) or not (0), for the count of tests.
    #[inline]
    pub(crate) fn tests(&self) -> bool {
        self.skip_by_bounds
    }

    /// Whether the octant of `size` cells at `origin` may hold the surface (or is not tested);
    /// for a blobby field, appends the primitives of `parent` that reach it to `arena`.
    #[inline]
    pub(crate) fn may_cross(&self, origin: [u32; 3], size: u32, parent: List, arena: &mut Vec<u32>) -> bool {
        if !self.skip_by_bounds {
            return true;
        }
        let b = self.octant_box(origin, size);
        let bounds = match self.bounder {
            Bounder::Field(field) => field.value_bounds(&b),
            Bounder::Blobby { threshold, primitives, reach } => {
                let (mut lo, mut hi) = (0.0, 0.0);
                for i in parent.start..parent.end {
                    let id = arena[i];
                    if let Some((l, h)) = reach[id as usize].range(&b, &primitives[id as usize]) {
                        lo += l;
                        hi += h;
                        arena.push(id);
                    }
                }
                Interval::new(lo, hi).subtracted_from(threshold)
            }
        };
        // in the f32 in which corners are classified (inside: φ ≤ 0), like the mesher; NaN bounds
        // prove nothing, and the samples will report the NaN
        !(to_f32(bounds.lo) > 0.0 || to_f32(bounds.hi) <= 0.0)
    }
}

/// The walk above the bricks: collects the bricks (octants of `brick` cells) that may hold the
/// surface, in Morton order, with the primitives reaching each; returns the octants tested.
struct TopWalk<'a, 'w> {
    walk: &'a Walk<'w>,
    brick: u32,
    nodes: &'a mut Vec<([u32; 3], List)>,
    lists: &'a mut Vec<u32>,
}

/// Collects into `nodes` the bricks (octants of `brick` cells) below the root of `root` cells a
/// side that may hold the surface, in Morton order, with the primitives reaching each in `lists`
/// (`arena` holds the root's list); returns the octants tested.
pub(crate) fn find_bricks(
    walk: &Walk<'_>,
    brick: u32,
    root: u32,
    arena: &mut Vec<u32>,
    nodes: &mut Vec<([u32; 3], List)>,
    lists: &mut Vec<u32>,
) -> u64 {
    nodes.clear();
    lists.clear();
    let root_list = List { start: 0, end: arena.len() };
    TopWalk { walk, brick, nodes, lists }.descend([0; 3], root, root_list, arena)
}

impl TopWalk<'_, '_> {
    fn descend(&mut self, origin: [u32; 3], size: u32, parent: List, arena: &mut Vec<u32>) -> u64 {
        if origin.iter().zip(&self.walk.cells).any(|(o, n)| o >= n) {
            return 0;
        }
        let tested = self.walk.tests() as u64;
        let start = arena.len();
        if !self.walk.may_cross(origin, size, parent, arena) {
            arena.truncate(start);
            return tested;
        }
        let list = List { start, end: arena.len() };
        if size <= self.brick {
            let first = self.lists.len();
            self.lists.extend_from_slice(&arena[list.start..list.end]);
            self.nodes.push((origin, List { start: first, end: self.lists.len() }));
            arena.truncate(start);
            return tested;
        }
        let half = size / 2;
        let mut below = 0;
        for c in 0..8 {
            let child = [
                origin[0] + half * (c & 1) as u32,
                origin[1] + half * ((c >> 1) & 1) as u32,
                origin[2] + half * (c >> 2) as u32,
            ];
            below += self.descend(child, half, list, arena);
        }
        arena.truncate(start);
        tested + below
    }
}

impl<'a> Walk<'a> {
    /// Refills the walk's inputs for `field`: for a blobby field the bounding form of each
    /// primitive (`reach`) and the root's list, every primitive (`arena`); for others, an empty
    /// arena.
    pub(crate) fn prepare(field: &Field, reach: &mut Vec<Reach>, arena: &mut Vec<u32>) {
        arena.clear();
        if let Field::Blobby(b) = field {
            arena.extend(0..b.primitives().len() as u32);
            reach.clear();
            reach.extend(b.primitives().iter().map(Reach::new));
        }
    }

    /// The walk over the lattice of `grid` (`cells` a side) for `field`, whose primitives
    /// [`Walk::prepare`] put in `reach`.
    pub(crate) fn new(field: &'a Field, grid: &GridSpec, options: &MeshOptions, reach: &'a [Reach]) -> Self {
        let (bounder, blobby) = match field {
            Field::Blobby(b) => {
                let bounder = Bounder::Blobby { threshold: b.threshold(), primitives: b.primitives(), reach };
                (bounder, options.skip_by_bounds.then_some(b))
            }
            other => (Bounder::Field(other), None),
        };
        Walk {
            bounder,
            min: grid.bounds.min,
            h: grid.cell_size(),
            cells: grid.cells.map(|c| c as u32),
            margin: 1e-3 * grid.cell_size().min_element(),
            skip_by_bounds: options.skip_by_bounds,
            taylor: blobby.filter(|_| reach.iter().all(|r| r.gradient_lipschitz.is_finite())),
        }
    }

    /// The blobby root whose primitive lists the walk hands down (so leaves evaluate over them):
    /// a blobby field when octants are tested.
    pub(crate) fn blobby(&self, field: &'a Field) -> Option<&'a Blobby> {
        match field {
            Field::Blobby(b) if self.skip_by_bounds => Some(b),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::Point3;
    use isotrace_geom::test_random::SplitMix;

    /// The Taylor test of leaves never discards a leaf with a sign change: on random blobby fields
    /// (balls and segments, both signs, every kernel with a Lipschitz gradient) and random leaves
    /// of 1, 2 and 4 cells, whenever the test says "no surface", the field sampled densely in the
    /// leaf's box has one sign (in f32, as the mesher classifies it), and agrees with the bounds.
    #[test]
    fn the_taylor_leaf_test_is_sound() {
        let mut rng = SplitMix(0x9e37_79b9_7f4a_7c15);
        let kernels = [Kernel::Metaball, Kernel::SoftObject, Kernel::Murakami, Kernel::Cubic];
        let (mut discarded, mut kept) = (0, 0);
        for round in 0..60 {
            let mut blobs = Blobby::new(0.2 + 0.6 * rng.unit());
            for _ in 0..1 + (rng.unit() * 8.0) as usize {
                let c = Point3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
                let radius = 0.2 + 0.6 * rng.unit();
                let strength = if rng.unit() < 0.25 { -0.5 } else { 0.5 + rng.unit() };
                let kernel = kernels[(rng.unit() * 4.0) as usize];
                if rng.unit() < 0.3 {
                    let d = Point3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * 0.6;
                    blobs.add_segment(c, c + d, radius, strength, kernel);
                } else {
                    blobs.add_ball(c, radius, strength, kernel);
                }
            }
            let field = Field::from(blobs);
            let Field::Blobby(b) = &field else { unreachable!() };
            let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 8 + (rng.unit() * 40.0) as usize);
            let reach: Vec<Reach> = b.primitives().iter().map(Reach::new).collect();
            let cells = grid.cells.map(|c| c as u32);
            let walk = Walk {
                bounder: Bounder::Blobby { threshold: b.threshold(), primitives: b.primitives(), reach: &reach },
                min: grid.bounds.min,
                h: grid.cell_size(),
                cells,
                margin: 1e-3 * grid.cell_size().min_element(),
                skip_by_bounds: true,
                taylor: Some(b),
            };
            let arena: Vec<u32> = (0..b.primitives().len() as u32).collect();
            let all = List { start: 0, end: arena.len() };
            for _ in 0..1500 {
                let size = [1u32, 2, 4][(rng.unit() * 3.0) as usize];
                let origin = cells.map(|c| (rng.unit() * c as f64) as u32);
                let crosses = walk.leaf_may_cross(origin, size, all, &arena);
                if crosses {
                    kept += 1;
                    continue;
                }
                discarded += 1;
                let b = walk.octant_box(origin, size);
                let sign = |p: Point3| to_f32(field.value(p)) <= 0.0;
                let first = sign(b.min);
                for _ in 0..100 {
                    let p = b.min + (b.max - b.min) * Point3::new(rng.unit(), rng.unit(), rng.unit());
                    assert_eq!(sign(p), first, "round {round}: a sign change in a discarded leaf at {p}");
                }
                for p in b.corners() {
                    assert_eq!(sign(p), first, "round {round}: a sign change at a corner {p}");
                }
            }
        }
        assert!(discarded > 10_000 && kept > 10_000, "{discarded} discarded, {kept} kept");
    }
}
