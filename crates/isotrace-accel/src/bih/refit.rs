//! Refit of the eager BIH: new bounds, same topology.
//!
//! The clip planes are bounds (the left child's primitives lie below `clip[0]`, the right child's
//! above `clip[1]`), so keeping each node's primitives and recomputing the planes bottom-up from
//! their new boxes (rounded outward) gives a valid BIH for the moved primitives: traversal stays
//! exact. The split positions no longer follow the candidate-space heuristic, so after large
//! motion the tree may be slower than a rebuild, never wrong. The scene box is recomputed too.
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bih::{Bih, BihOptions}};
//! use glam::Vec3;
//! use isotrace_geom::{Aabb, Point3};
//! let mut bounds: Vec<Aabb> = (0..10).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let mut bih = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! bounds[3] = Aabb::around(Point3::new(3.0, 7.0, 0.0), 0.5);
//! assert!(bih.validate(&bounds).is_err());
//! bih.refit(&bounds).unwrap();
//! bih.validate(&bounds).unwrap();
//! // the scene box grew with the moved primitive: a ray from above finds it
//! let ray = Ray::new(Vec3::new(3.0, 20.0, 0.0), Vec3::NEG_Y);
//! let hit = bih.closest_hit(&ray, |p, r| bounds[p as usize].ray_interval(r).map(|(near, _)| near as f32));
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((3, 12.5)));
//! ```

use super::Bih;
use crate::bvh::{round_down, round_outward, round_up};
use crate::error::{BuildError, check_bounds};
use isotrace_geom::Aabb;

impl Bih {
    /// Recomputes every clip plane and the scene box from `bounds` (one box per primitive, as at
    /// build time), keeping the tree. On error (wrong length, a non-finite or inverted box) the BIH
    /// is left unchanged.
    pub fn refit(&mut self, bounds: &[Aabb]) -> Result<(), BuildError> {
        if bounds.len() != self.primitive_indices.len() {
            return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: self.primitive_indices.len() });
        }
        for (index, b) in bounds.iter().enumerate() {
            check_bounds(index, b)?;
        }
        if self.nodes.is_empty() {
            return Ok(());
        }
        // each subtree's box; children come after their parent, so a backward pass sees them first
        let mut boxes = vec![Aabb::EMPTY; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                boxes[i] = self.primitive_indices[first..first + node.primitive_count() as usize]
                    .iter()
                    .fold(Aabb::EMPTY, |acc, &p| acc.union(&bounds[p as usize]));
            } else {
                let (left, axis) = (node.left_child() as usize, node.axis().min(2));
                boxes[i] = boxes[left].union(&boxes[left + 1]);
                self.nodes[i].clip = [round_up(boxes[left].max[axis]), round_down(boxes[left + 1].min[axis])];
            }
        }
        (self.scene_min, self.scene_max) = round_outward(&boxes[0]);
        Ok(())
    }
}
