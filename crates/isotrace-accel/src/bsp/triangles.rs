//! The auto-partition of a triangle mesh on its own triangles' planes.

use super::build::{Built, PARALLEL, area};
use super::{BspNode, BspOptions, BspTree, Source, auto_depth};
use crate::error::BuildError;
use glam::DVec3;
use isotrace_geom::Aabb;

/// The coplanarity band relative to `|normal| ·` the scene's diameter: `2⁻²⁴`, the `f32` unit
/// roundoff, so that a triangle within the rounding of `f32` geometry of a plane counts as on it, and
/// traversal covers the plane's neighbourhood from both sides by as much.
const BAND_RELATIVE: f64 = 1.0 / 16_777_216.0;

/// The most coplanar triangles a node stores; a larger coplanar set (a floor, a wall) goes to both
/// children instead, where other planes divide it (a ray crossing a node tests all it stores).
pub(super) const MAX_AT_NODE: usize = 8;

/// Where a triangle lies with respect to a plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Sides {
    /// Some vertex is in front beyond the band.
    pub front: bool,
    /// Some vertex is behind beyond the band.
    pub back: bool,
}

impl Sides {
    /// Every vertex within the band: the triangle is stored at the node.
    pub(super) fn coplanar(self) -> bool {
        !self.front && !self.back
    }
}

/// Classifies a triangle by its vertices against the plane `normal · (x − point) = 0` with band `band`.
#[inline]
pub(super) fn classify_triangle(normal: DVec3, point: DVec3, band: f64, triangle: &[DVec3; 3]) -> Sides {
    let mut sides = Sides { front: false, back: false };
    for v in triangle {
        let s = normal.dot(*v - point);
        sides.front |= s > band;
        sides.back |= s < -band;
    }
    sides
}

/// A triangle's box.
pub(super) fn triangle_box(t: &[DVec3; 3]) -> Aabb {
    Aabb::new(t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// What every node of the triangle build reads.
struct TriangleBuild<'a> {
    triangles: &'a [[DVec3; 3]],
    boxes: Vec<Aabb>,
    /// `|normal|` times this is the band of a plane.
    band_scale: f64,
    options: BspOptions,
    max_depth: usize,
}

impl BspTree {
    /// The auto-partition of `triangles` on their own planes (see the module page). The vertices
    /// must be the geometry the intersection closure tests (an `f32` mesh widened to `f64` exactly);
    /// degenerate (zero-area) triangles are stored like any other but never propose a plane.
    ///
    /// # Errors
    /// [`BuildError::InvalidBounds`] for a triangle with a vertex that is not finite,
    /// [`BuildError::TooManyPrimitives`] beyond `2³² − 2` triangles, [`BuildError::InvalidOptions`].
    pub fn build_for_triangles(triangles: &[[DVec3; 3]], options: BspOptions) -> Result<Self, BuildError> {
        options.check()?;
        let n = triangles.len();
        if n > u32::MAX as usize - 1 {
            return Err(BuildError::TooManyPrimitives { count: n, limit: u32::MAX as usize - 1 });
        }
        let boxes: Vec<Aabb> = triangles.iter().map(triangle_box).collect();
        if let Some(index) = boxes.iter().position(|b| !b.is_finite()) {
            return Err(BuildError::InvalidBounds { index, bounds: boxes[index] });
        }
        let scene = boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(b));
        let built = (n > 0).then(|| {
            let context = TriangleBuild {
                triangles,
                band_scale: BAND_RELATIVE * scene.diagonal().max(f64::MIN_POSITIVE),
                boxes,
                options,
                max_depth: options.max_depth.unwrap_or_else(|| auto_depth(n)),
            };
            context.node((0..n as u32).collect(), Aabb::EVERYTHING, 0)
        });
        Ok(Self::assemble(built, options, n, Source::Triangles(triangles.to_vec())))
    }

    /// Rebuilds a tree over moved `triangles` with the options it was built with (as a triangle tree,
    /// whatever it was before).
    ///
    /// # Errors
    /// As [`BspTree::build_for_triangles`]; on error the tree is unchanged.
    pub fn rebuild_for_triangles(&mut self, triangles: &[[DVec3; 3]]) -> Result<(), BuildError> {
        *self = Self::build_for_triangles(triangles, self.options)?;
        Ok(())
    }
}

/// The box of the part of `b` on one side of the plane `normal · (x − point) = 0` (`front`: `>= 0`):
/// the box's corners on that side and its edges' crossings of the plane. For the heuristic only
/// (rounded, not conservative).
fn clip_box(b: &Aabb, normal: DVec3, point: DVec3, front: bool) -> Aabb {
    if b.is_empty() {
        return Aabb::EMPTY;
    }
    // an axis-aligned plane cuts the box along that axis
    if let Some(axis) = unit_axis(normal) {
        let mut out = *b;
        if front {
            out.min[axis] = out.min[axis].max(point[axis]);
        } else {
            out.max[axis] = out.max[axis].min(point[axis]);
        }
        return if out.min[axis] <= out.max[axis] { out } else { Aabb::EMPTY };
    }
    let corners = b.corners();
    let s = corners.map(|c| {
        let s = normal.dot(c - point);
        if front { s } else { -s }
    });
    let mut out = Aabb::EMPTY;
    for i in 0..8 {
        if s[i] >= 0.0 {
            out = out.including(corners[i]);
        }
        // the edges from corner i along each axis (corner j differs in one bit of the index)
        for bit in [1, 2, 4] {
            let j = i ^ bit;
            if j > i && (s[i] < 0.0) != (s[j] < 0.0) {
                let f = s[i] / (s[i] - s[j]);
                out = out.including(corners[i] + (corners[j] - corners[i]) * f);
            }
        }
    }
    out.intersection(b)
}

/// The axis of a unit axis normal (`(1, 0, 0)` and so on), else `None`.
fn unit_axis(normal: DVec3) -> Option<usize> {
    (0..3).find(|&a| normal[a] == 1.0 && normal[(a + 1) % 3] == 0.0 && normal[(a + 2) % 3] == 0.0)
}

/// The sorted union of two sorted disjoint lists.
pub(super) fn merge(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if j == b.len() || (i < a.len() && a[i] < b[j]) {
            out.push(a[i]);
            i += 1;
        } else {
            out.push(b[j]);
            j += 1;
        }
    }
    out
}

/// A candidate plane's classification of a node's triangles.
struct Trial {
    cost: f64,
    normal: DVec3,
    point: DVec3,
    band: f64,
    axis: u32,
}

impl TriangleBuild<'_> {
    /// [`classify_triangle`] of primitive `p`, from its box when the plane is axis-aligned (`axis <
    /// 3`, unit normal): then `normal · (v − point)` is `v[axis] − point[axis]` exactly (the other
    /// terms are zeros), and the rounded difference is monotone in `v[axis]`, so the box's extremes
    /// (the vertices' own) decide the same sides.
    #[inline]
    fn classify(&self, normal: DVec3, point: DVec3, band: f64, axis: u32, p: u32) -> Sides {
        if axis < 3 {
            let (b, a) = (&self.boxes[p as usize], axis as usize);
            Sides { front: b.max[a] - point[a] > band, back: b.min[a] - point[a] < -band }
        } else {
            classify_triangle(normal, point, band, &self.triangles[p as usize])
        }
    }

    fn node(&self, primitives: Vec<u32>, cell: Aabb, depth: usize) -> Built {
        let bounds = primitives.iter().fold(Aabb::EMPTY, |a, &p| a.union(&self.boxes[p as usize]));
        let n = primitives.len();
        if n <= self.options.leaf_size || depth >= self.max_depth {
            return Built::Leaf { primitives, bounds };
        }
        let region = bounds.intersection(&cell);
        let Some(best) = self.best_plane(&primitives, &region) else {
            return Built::Leaf { primitives, bounds };
        };
        let (mut coplanar, mut front, mut back) = (Vec::new(), Vec::new(), Vec::new());
        for &p in &primitives {
            let sides = self.classify(best.normal, best.point, best.band, best.axis, p);
            if sides.coplanar() {
                coplanar.push(p);
            }
            if sides.front {
                front.push(p);
            }
            if sides.back {
                back.push(p);
            }
        }
        if coplanar.len() > MAX_AT_NODE {
            // kept sorted: the three lists are in primitive order
            front = merge(&front, &coplanar);
            back = merge(&back, &coplanar);
            coplanar.clear();
        }
        if coplanar.is_empty() && front.len() == n && back.len() == n {
            return Built::Leaf { primitives, bounds };
        }
        drop(primitives);
        let front_cell = clip_box(&region, best.normal, best.point, true);
        let back_cell = clip_box(&region, best.normal, best.point, false);
        let (front, back) = if n > PARALLEL {
            rayon::join(|| self.node(front, front_cell, depth + 1), || self.node(back, back_cell, depth + 1))
        } else {
            (self.node(front, front_cell, depth + 1), self.node(back, back_cell, depth + 1))
        };
        let plane = BspNode {
            normal: best.normal.to_array(),
            point: best.point.to_array(),
            band: best.band,
            front: 0,
            back: 0,
            first: 0,
            count: 0,
            axis: best.axis,
        };
        Built::Interior { plane, coplanar, front: Box::new(front), back: Box::new(back), bounds }
    }

    /// The cheapest of the sampled triangles' planes by the surface area estimate, or `None` when a
    /// leaf is cheaper (or no sampled triangle has a plane).
    fn best_plane(&self, primitives: &[u32], region: &Aabb) -> Option<Trial> {
        let bounds = region;
        let n = primitives.len();
        let size = bounds.size();
        let flat = (0..3).filter(|&a| size[a] > 0.0).count() < 2;
        let whole = area(bounds, flat);
        let (ct, ci) = (self.options.traversal_cost, self.options.intersection_cost);
        let sample = self.options.candidates.min(n);
        let stride = n / sample;
        // the sampled triangles' own planes, and (as Ize, Wald and Parker do) axis-aligned planes
        // through the centroids of half as many, so that convex pieces, which no plane of their
        // own splits, still divide
        let mut candidates: Vec<(DVec3, DVec3, u32)> = Vec::with_capacity(sample * 3);
        for k in 0..sample {
            let t = &self.triangles[primitives[k * stride] as usize];
            candidates.push(((t[1] - t[0]).cross(t[2] - t[0]), t[0], 3));
            if k % 2 == 0 {
                let centroid = (t[0] + t[1] + t[2]) / 3.0;
                for axis in 0..3 {
                    let mut normal = DVec3::ZERO;
                    normal[axis] = 1.0;
                    candidates.push((normal, centroid, axis as u32));
                }
            }
        }
        let mut best: Option<Trial> = None;
        for (normal, point, axis) in candidates {
            let length = normal.length();
            if !(length > 0.0 && length.is_finite()) {
                continue;
            }
            let band = self.band_scale * length;
            let (mut nc, mut nf, mut nb) = (0usize, 0usize, 0usize);
            let (mut front_box, mut back_box, mut coplanar_box) = (Aabb::EMPTY, Aabb::EMPTY, Aabb::EMPTY);
            for &p in primitives {
                let sides = self.classify(normal, point, band, axis, p);
                if sides.coplanar() {
                    nc += 1;
                    coplanar_box = coplanar_box.union(&self.boxes[p as usize]);
                }
                if sides.front {
                    nf += 1;
                    front_box = front_box.union(&self.boxes[p as usize]);
                }
                if sides.back {
                    nb += 1;
                    back_box = back_box.union(&self.boxes[p as usize]);
                }
            }
            if nc > MAX_AT_NODE {
                // they go both ways
                (nf, nb) = (nf + nc, nb + nc);
                front_box = front_box.union(&coplanar_box);
                back_box = back_box.union(&coplanar_box);
            }
            // each side's primitives, within the part of the node's region on that side
            let front_box = front_box.intersection(&clip_box(bounds, normal, point, true));
            let back_box = back_box.intersection(&clip_box(bounds, normal, point, false));
            let children = if whole > 0.0 {
                (area(&front_box, flat) * nf as f64 + area(&back_box, flat) * nb as f64) / whole
            } else {
                0.5 * (nf + nb) as f64
            };
            let at_node = if nc > MAX_AT_NODE { 0.0 } else { nc as f64 };
            let cost = ct + ci * (at_node + children);
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(Trial { cost, normal, point, band, axis });
            }
        }
        best.filter(|b| b.cost < ci * n as f64)
    }
}
