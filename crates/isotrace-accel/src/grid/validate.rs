//! Structural validation of a grid, as public API.
//!
//! [`UniformGrid::validate`](crate::Accelerator::validate) checks, and reports the first violation of:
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
use isotrace_geom::Aabb;

/// The first broken invariant a grid's `validate` found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridValidationError {
    /// The grid was built over a different number of primitives.
    #[error("the grid indexes {indexed} primitives but {given} bounds were given")]
    PrimitiveCountMismatch {
        /// Primitives built over.
        indexed: usize,
        /// Bounds given.
        given: usize,
    },
    /// `offsets` has the wrong length, does not start at 0, decreases or does not end at the
    /// number of references.
    #[error("cell offsets are malformed at entry {entry}")]
    BadOffsets {
        /// The first bad entry.
        entry: usize,
    },
    /// A primitive box pokes out of the grid box.
    #[error("primitive {primitive}'s box is outside the grid box")]
    OutsideGrid {
        /// The primitive.
        primitive: u32,
    },
    /// A reference names a primitive that does not exist.
    #[error("cell {cell} lists primitive {primitive}, beyond {count} primitives")]
    PrimitiveOutOfRange {
        /// The cell (linear index).
        cell: usize,
        /// The reference.
        primitive: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A cell's list is not strictly ascending (a repeat or disorder).
    #[error("cell {cell}'s list is not strictly ascending")]
    UnsortedCell {
        /// The cell.
        cell: usize,
    },
    /// A primitive is listed in a cell its box does not overlap.
    #[error("cell {cell:?} lists primitive {primitive}, whose box does not overlap it")]
    ListedOutside {
        /// The cell.
        cell: [u32; 3],
        /// The primitive.
        primitive: u32,
    },
    /// A primitive is missing from some cell its box overlaps.
    #[error("primitive {primitive} is listed in {listed} cells, its box overlaps {overlapped}")]
    MissingFromCell {
        /// The primitive.
        primitive: u32,
        /// Cells listing it.
        listed: u64,
        /// Cells its box overlaps.
        overlapped: u64,
    },
}

impl UniformGrid {
    pub(super) fn validate_impl(&self, bounds: &[Aabb]) -> Result<(), GridValidationError> {
        let count = self.primitive_count;
        if bounds.len() != count {
            return Err(GridValidationError::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        let cells = if count == 0 { 0 } else { self.resolution.iter().map(|&r| r as usize).product() };
        if self.offsets.len() != cells + 1 || self.offsets[0] != 0 {
            return Err(GridValidationError::BadOffsets { entry: 0 });
        }
        if let Some(entry) = (0..cells).find(|&c| self.offsets[c] > self.offsets[c + 1]) {
            return Err(GridValidationError::BadOffsets { entry: entry + 1 });
        }
        if self.offsets[cells] as usize != self.references.len() {
            return Err(GridValidationError::BadOffsets { entry: cells });
        }
        for (p, b) in bounds.iter().enumerate() {
            let inside = (0..3).all(|a| self.scene_box.min[a] <= b.min[a] && b.max[a] <= self.scene_box.max[a]);
            if !inside {
                return Err(GridValidationError::OutsideGrid { primitive: p as u32 });
            }
        }
        let ranges: Vec<([u32; 3], [u32; 3])> = bounds.iter().map(|b| self.cell_range(b)).collect();
        let mut listed = vec![0u64; count];
        let [rx, ry, _] = self.resolution;
        for c in 0..cells {
            let cell = [c as u32 % rx, (c as u32 / rx) % ry, c as u32 / (rx * ry)];
            let slice = &self.references[self.offsets[c] as usize..self.offsets[c + 1] as usize];
            if slice.windows(2).any(|w| w[0] >= w[1]) {
                return Err(GridValidationError::UnsortedCell { cell: c });
            }
            for &primitive in slice {
                let Some((lo, hi)) = ranges.get(primitive as usize) else {
                    return Err(GridValidationError::PrimitiveOutOfRange { cell: c, primitive, count });
                };
                if (0..3).any(|a| cell[a] < lo[a] || cell[a] > hi[a]) {
                    return Err(GridValidationError::ListedOutside { cell, primitive });
                }
                listed[primitive as usize] += 1;
            }
        }
        // each listing is in range and unique within its cell: equal counts mean every cell is covered
        // (a refined grid lists a primitive only where its predicate kept it: nothing more to check)
        for (p, &(lo, hi)) in ranges.iter().enumerate().filter(|_| !self.refined) {
            let overlapped: u64 = (0..3).map(|a| u64::from(hi[a] - lo[a] + 1)).product();
            if listed[p] != overlapped {
                return Err(GridValidationError::MissingFromCell {
                    primitive: p as u32,
                    listed: listed[p],
                    overlapped,
                });
            }
        }
        Ok(())
    }
}
