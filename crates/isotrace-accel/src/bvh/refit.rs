//! Refit: new primitive bounds, same topology.
//!
//! For moving or deforming primitives whose motion is small, recomputing boxes bottom-up is much
//! cheaper than a rebuild, at the price of a tree that drifts from SAH-optimal. Children always have
//! larger indices than their parent, so one backward pass over the node array sees every child before
//! its parent. Leaf boxes are the `f64` union of their primitives' boxes rounded outward; interior
//! boxes are the exact `f32` union of their children's.
//!
//! ```
//! use isotrace_accel::{Accelerator, bvh::{Bvh, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! let mut bounds: Vec<Aabb> = (0..10).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let mut bvh = Bvh::build(&bounds, &centroids, Quality::Fast.into()).unwrap();
//! bounds[3] = Aabb::around(Point3::new(3.0, 7.0, 0.0), 0.5);
//! assert!(bvh.validate(&bounds).is_err());
//! bvh.refit(&bounds).unwrap();
//! bvh.validate(&bounds).unwrap();
//! assert_eq!(bvh.nodes()[0].max_corner().y, 7.5);
//! ```

use super::Bvh;
use super::node::round_outward;
use crate::error::{BuildError, check_bounds};
use isotrace_geom::Aabb;

impl Bvh {
    /// Recomputes every node box from `bounds` (one box per primitive, as at build time).
    ///
    /// On error (wrong length, a non-finite or inverted box) the BVH is left unchanged.
    pub fn refit(&mut self, bounds: &[Aabb]) -> Result<(), BuildError> {
        if bounds.len() != self.primitive_indices.len() {
            return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: self.primitive_indices.len() });
        }
        for (index, b) in bounds.iter().enumerate() {
            check_bounds(index, b)?;
        }
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let count = node.primitive_count() as usize;
                let leaf_bounds = self.primitive_indices[first..first + count]
                    .iter()
                    .fold(Aabb::EMPTY, |acc, &p| acc.union(&bounds[p as usize]));
                let (min, max) = round_outward(&leaf_bounds);
                self.nodes[i].min = min;
                self.nodes[i].max = max;
            } else {
                let left = self.nodes[node.left_child() as usize];
                let right = self.nodes[node.left_child() as usize + 1];
                for axis in 0..3 {
                    self.nodes[i].min[axis] = left.min[axis].min(right.min[axis]);
                    self.nodes[i].max[axis] = left.max[axis].max(right.max[axis]);
                }
            }
        }
        Ok(())
    }
}
