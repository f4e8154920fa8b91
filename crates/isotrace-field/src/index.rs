//! A uniform grid over the primitives' supports, so that a field evaluation visits only the
//! primitives whose support may contain the point.
//!
//! The grid is the acceleration crate's [`UniformGrid`] (Cleary and Wyvill 1988), built over the
//! support boxes with cubes of half the median support radius and refined
//! ([`UniformGrid::build_refined`]): a primitive is listed in a cell only when its skeleton comes
//! within its radius of the cell. A point outside the grid has no primitive.
//!
//! Each cell's list holds a [`Packed`] copy of its primitives (skeleton, reciprocal radius,
//! strength, kernel), contiguous in memory, so that an evaluation streams through one array with
//! no indirection and no division.

use crate::{Kernel, Primitive, Skeleton};
use glam::DVec3;
use isotrace_accel::grid::{GridOptions, UniformGrid};
use isotrace_accel::{Accelerator, Ray, TraversalStats};
use isotrace_geom::{Aabb, Point3, Vector3};

/// A primitive laid out for evaluation: a ball is a segment of zero length.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Packed {
    start: DVec3,
    axis: DVec3,
    /// 1 / |axis|², or 0 for a ball (so that t = 0 and the closest point is `start`).
    inverse_axis_length2: f64,
    radius2: f64,
    inverse_radius2: f64,
    strength: f64,
    kernel: Kernel,
}

impl Packed {
    fn new(p: &Primitive) -> Self {
        let (start, end) = match p.skeleton {
            Skeleton::Point(c) => (c, c),
            Skeleton::Segment(a, b) => (a, b),
        };
        let axis = end - start;
        let len2 = axis.length_squared();
        Self {
            start,
            axis,
            inverse_axis_length2: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
            radius2: p.radius * p.radius,
            inverse_radius2: 1.0 / (p.radius * p.radius),
            strength: p.strength,
            kernel: p.kernel,
        }
    }

    /// p minus its closest point on the skeleton.
    #[inline(always)]
    fn offset(&self, p: Point3) -> Vector3 {
        let d = p - self.start;
        // balls skip the projection (a well-predicted branch: scenes are mostly one kind)
        if self.inverse_axis_length2 == 0.0 {
            return d;
        }
        let t = (d.dot(self.axis) * self.inverse_axis_length2).clamp(0.0, 1.0);
        d - self.axis * t
    }

    /// The primitive's field at p.
    #[inline(always)]
    pub(crate) fn value(&self, p: Point3) -> f64 {
        let s = self.offset(p).length_squared();
        if s >= self.radius2 {
            return 0.0;
        }
        self.strength * self.kernel.value_normalized(s * self.inverse_radius2)
    }

    /// The primitive's gradient at p: [`Packed::value_and_gradient`]'s, without the value.
    #[inline(always)]
    pub(crate) fn gradient(&self, p: Point3) -> Vector3 {
        let d = self.offset(p);
        let s = d.length_squared();
        if s >= self.radius2 {
            return Vector3::ZERO;
        }
        let slope = self.strength * self.kernel.derivative_normalized(s * self.inverse_radius2) * self.inverse_radius2;
        at_offset(d, s, slope)
    }

    /// The primitive's field and gradient at p.
    #[inline(always)]
    pub(crate) fn value_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        let d = self.offset(p);
        let s = d.length_squared();
        if s >= self.radius2 {
            return (0.0, Vector3::ZERO);
        }
        let q = s * self.inverse_radius2;
        let value = self.strength * self.kernel.value_normalized(q);
        let slope = self.strength * self.kernel.derivative_normalized(q) * self.inverse_radius2;
        (value, at_offset(d, s, slope))
    }
}

/// The gradient `2 · slope · d` of a primitive at offset `d` (|d|² = `s`) from its skeleton, where
/// the slope is dk/d(r²) times the strength: 0 on the skeleton itself, whatever the slope (a
/// strength over a squared radius past f64's range made it ∞ · 0, NaN), with the sign the product
/// has for a finite slope.
#[inline(always)]
pub(crate) fn at_offset(d: Vector3, s: f64, slope: f64) -> Vector3 {
    if s == 0.0 { d * 0.0f64.copysign(slope) } else { d * (2.0 * slope) }
}

/// Most cells the grid may have, whatever the primitives: 4M cells is 16 MiB of row starts.
const MAX_CELLS: f64 = 4.0e6;

/// The support grid: the acceleration crate's [`UniformGrid`] over the supports, refined by the
/// exact distance from each cell to each skeleton, and a packed copy of each cell's primitives in
/// the grid's reference order.
#[derive(Clone, Debug, Default)]
pub(crate) struct SupportGrid {
    /// `None` for no primitives, or if the grid could not be built (then every primitive is a
    /// candidate everywhere: slow, still right).
    grid: Option<Box<UniformGrid>>,
    /// `packed[k]` is primitive `grid.references()[k]`, packed.
    packed: Vec<Packed>,
    /// Every primitive packed once, by id (for sums over a caller's list of primitives).
    by_id: Vec<Packed>,
}

impl SupportGrid {
    /// Builds the grid over `primitives`.
    pub(crate) fn build(primitives: &[Primitive]) -> Self {
        let by_id: Vec<Packed> = primitives.iter().map(Packed::new).collect();
        if primitives.is_empty() {
            return Self { grid: None, packed: Vec::new(), by_id };
        }
        let bounds: Vec<Aabb> = primitives.iter().map(Primitive::support_bounds).collect();
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let mut radii: Vec<f64> = primitives.iter().map(|p| p.radius).collect();
        radii.sort_by(f64::total_cmp);
        // Cells half the median radius: a point then meets about 3× the primitives that reach it
        // (1× would need infinitely small cells; the median radius gave 6× and ran 1.6× slower);
        // coarser when the cells would pass the budget.
        let options = GridOptions::default()
            .with_cell_size(0.5 * radii[radii.len() / 2])
            .with_max_cells(MAX_CELLS.min(64.0 * primitives.len() as f64 + 4096.0) as usize);
        // a segment is listed only in the cells within its radius (a ball's box already is its
        // cells' test, give or take the corners)
        let keep = |id: u32, cell: &Aabb| {
            let p = &primitives[id as usize];
            p.skeleton.distance_squared_range(cell).0 < p.radius * p.radius
        };
        match UniformGrid::build_refined(&bounds, &centroids, options, keep) {
            Ok(grid) => {
                let packed = grid.references().iter().map(|&id| by_id[id as usize]).collect();
                Self { grid: Some(Box::new(grid)), packed, by_id }
            }
            Err(_) => Self { grid: None, packed: Vec::new(), by_id },
        }
    }

    /// The grid, if one was built.
    pub(crate) fn grid(&self) -> Option<&UniformGrid> {
        self.grid.as_deref()
    }

    /// Primitive `id`, packed for evaluation.
    #[inline(always)]
    pub(crate) fn packed(&self, id: u32) -> &Packed {
        &self.by_id[id as usize]
    }

    /// The primitives whose support may contain `p`.
    #[inline]
    pub(crate) fn candidates(&self, p: Point3) -> &[Packed] {
        match &self.grid {
            Some(grid) => &self.packed[grid.span_at(p)],
            None => &self.by_id,
        }
    }

    /// The least of `entry(id, best)` over the primitives listed in the cells that the segment
    /// `o + s·d`, `s` in `[s0, s1]`, crosses, walked in order (the grid's DDA) and stopped once no
    /// later cell can hold a nearer entry; `entry` gets the best so far and returns a primitive's
    /// first `s` on the segment, if any. All primitives without a grid.
    pub(crate) fn first_along(
        &self,
        o: Point3,
        d: Vector3,
        (s0, s1): (f64, f64),
        mut entry: impl FnMut(u32, f64) -> Option<f64>,
    ) -> Option<f64> {
        let mut best = f64::INFINITY;
        let Some(grid) = &self.grid else {
            for id in 0..self.by_id.len() as u32 {
                if let Some(s) = entry(id, best) {
                    best = best.min(s);
                }
            }
            return best.is_finite().then_some(best);
        };
        // the walk's single-precision range a little wider than the segment (the entries are
        // computed in f64 on the segment itself)
        let ray =
            Ray::with_range(o.as_vec3(), d.as_vec3(), (s0 - 1e-6 * s0.abs()) as f32, (s1 + 1e-6 * s1.abs()) as f32);
        grid.traverse_with_stats(&ray, false, &mut TraversalStats::default(), |id, r| {
            let s = entry(id, best)?;
            best = best.min(s);
            Some((s as f32).clamp(r.tmin, r.tmax))
        });
        best.is_finite().then_some(best)
    }

    /// Calls `f` with every primitive whose support may meet the box `b`, each once, in
    /// increasing order. A box within one cell (the common case for the small boxes of
    /// polygonizers) reads that cell's list as it is; a larger box collects, sorts and dedups the
    /// lists in a per-thread buffer, so that neither allocates once warm.
    #[inline]
    pub(crate) fn for_each_candidate_in(&self, b: &Aabb, mut f: impl FnMut(u32)) {
        thread_local! {
            static SCRATCH: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let Some(grid) = &self.grid else {
            (0..self.by_id.len() as u32).for_each(f);
            return;
        };
        let Some((lo, hi)) = grid.cells_overlapping(b) else {
            return;
        };
        if lo == hi {
            grid.references()[grid.cell_span(lo)].iter().for_each(|&id| f(id));
            return;
        }
        SCRATCH.with(|scratch| match scratch.try_borrow_mut() {
            Ok(mut ids) => {
                grid.listed_in(lo, hi, &mut ids);
                ids.iter().for_each(|&id| f(id));
            }
            // re-entered from `f` itself: fall back to a buffer of its own
            Err(_) => {
                let mut ids = Vec::new();
                grid.listed_in(lo, hi, &mut ids);
                ids.iter().for_each(|&id| f(id));
            }
        });
    }
}
