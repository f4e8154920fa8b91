//! Structural validation of a grid, as public API.
//!
//! [`UniformGrid::validate`](crate::Accelerator::validate)(crate::Accelerator::validate) checks, and reports the first violation of:
//! - the primitive count matches the bounds given; `offsets` has one entry per cell plus one, starts
//!   at 0, never decreases and ends at the length of `references`;
//! - every primitive box lies inside the grid box;
//! - every reference names an existing primitive, ascending and without repeats within its cell;
//! - every primitive is listed in every cell its box (enlarged by the slack) overlaps, and only in
//!   those: the invariant traversal's correctness rests on (for a grid from
//!   [`UniformGrid::build_refined`], only in those: its predicate decided the rest).
//!
//! ```
//! use isotrace_accel::{Accelerator, grid::{GridOptions, UniformGrid}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let grid = UniformGrid::build(&bounds, &centroids, GridOptions::default()).unwrap();
//! assert_eq!(grid.validate(&bounds), Ok(()));
//! let mut moved = bounds.clone();
//! moved[3] = Aabb::around(Point3::new(15.0, 0.0, 0.0), 0.5);
//! assert!(grid.validate(&moved).is_err());
//! ```

use super::UniformGrid;
use crate::error::Invariant;
use isotrace_geom::Aabb;

impl UniformGrid {
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        let count = self.primitive_count;
        if bounds.len() != count {
            return Err(Invariant::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        let cells = if count == 0 { 0 } else { self.resolution.iter().map(|&r| r as usize).product() };
        if self.offsets.len() != cells + 1 || self.offsets[0] != 0 {
            return Err(Invariant::BadOffsets { entry: 0 });
        }
        if let Some(entry) = (0..cells).find(|&c| self.offsets[c] > self.offsets[c + 1]) {
            return Err(Invariant::BadOffsets { entry: entry + 1 });
        }
        if self.offsets[cells] as usize != self.references.len() {
            return Err(Invariant::BadOffsets { entry: cells });
        }
        for (p, b) in bounds.iter().enumerate() {
            let inside = (0..3).all(|a| self.scene_box.min[a] <= b.min[a] && b.max[a] <= self.scene_box.max[a]);
            if !inside {
                return Err(Invariant::OutsideRoot { primitive: p as u32 });
            }
        }
        let ranges: Vec<([u32; 3], [u32; 3])> = bounds.iter().map(|b| self.cell_range(b)).collect();
        let mut listed = vec![0u64; count];
        let [rx, ry, _] = self.resolution;
        for c in 0..cells {
            let cell = [c as u32 % rx, (c as u32 / rx) % ry, c as u32 / (rx * ry)];
            let slice = &self.references[self.offsets[c] as usize..self.offsets[c + 1] as usize];
            if slice.windows(2).any(|w| w[0] >= w[1]) {
                return Err(Invariant::UnsortedCell { cell: c });
            }
            for &primitive in slice {
                let Some((lo, hi)) = ranges.get(primitive as usize) else {
                    return Err(Invariant::ReferenceOutOfRange { node: c, primitive, count });
                };
                if (0..3).any(|a| cell[a] < lo[a] || cell[a] > hi[a]) {
                    return Err(Invariant::ReferenceOutsideNode { node: c, primitive });
                }
                listed[primitive as usize] += 1;
            }
        }
        // each listing is in range and unique within its cell: equal counts mean every cell is covered
        // (a refined grid lists a primitive only where its predicate kept it: nothing more to check)
        for (p, &(lo, hi)) in ranges.iter().enumerate().filter(|_| !self.refined) {
            let overlapped: u64 = (0..3).map(|a| u64::from(hi[a] - lo[a] + 1)).product();
            if listed[p] != overlapped {
                return Err(Invariant::NotCovered { primitive: p as u32, node: self.cell_missing(p as u32, lo, hi) });
            }
        }
        Ok(())
    }

    /// The first cell of the range `lo..=hi` whose (ascending) list lacks `primitive`, as a linear
    /// index: where a primitive listed in fewer cells than its box overlaps is missing.
    fn cell_missing(&self, primitive: u32, lo: [u32; 3], hi: [u32; 3]) -> usize {
        let [rx, ry, _] = self.resolution.map(|r| r as usize);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = x as usize + rx * (y as usize + ry * z as usize);
                    let slice = &self.references[self.offsets[c] as usize..self.offsets[c + 1] as usize];
                    if slice.binary_search(&primitive).is_err() {
                        return c;
                    }
                }
            }
        }
        // unreachable when the counts differ: every listing was in range and unique
        lo[0] as usize + rx * (lo[1] as usize + ry * lo[2] as usize)
    }
}
