//! Closed test meshes crossed by rays where the watertight ray-triangle test's `f32` edge functions
//! cancel: for the tests of every implementation of that test (scalar, four-wide, packets), through
//! the `test-support` feature.
//!
//! The shared edge `PQ` of two triangles has `P = (1 + m·ε, 1 + 2m·ε)` and `Q = (−1, −(1 + m·ε))` in
//! the ray's frame (ε = 2⁻²³, the ray along +z through the origin). Its edge function at the ray,
//! `Q.x·P.y − Q.y·P.x = m²ε²`, is not zero, but both products round to the same `f32`
//! (`1 + 2m·ε`), so the `f32` difference is exactly zero. Treated as zero, the ray would be on the
//! edge and hit both triangles; the exact sign puts it in exactly one. Scaling by powers of two,
//! permuting the axes and flipping the ray keep every coordinate and the cancellation exact.

use crate::Ray;
use glam::Vec3;

/// A closed mesh and a ray that crosses its surface exactly twice (in through the base, out through
/// a side), entering through a shared edge whose `f32` edge function cancels to zero.
pub struct CancellingCase {
    /// What varies: the ε multiple, the scale, the ray's axis and sign.
    pub name: String,
    /// The mesh's triangles (a square pyramid; the base's diagonal is the cancelling edge).
    pub triangles: Vec<[Vec3; 3]>,
    /// The ray, from the origin along a signed coordinate axis.
    pub ray: Ray,
}

/// Every case: ε multiples 1, 3 and 100; scales 2⁻⁴, 1 and 2⁵; the ray along ±x, ±y and ±z.
pub fn edge_cancelling_pyramids() -> Vec<CancellingCase> {
    let epsilon = f32::EPSILON;
    let mut cases = Vec::new();
    for m in [1.0f32, 3.0, 100.0] {
        let e = m * epsilon;
        // in the ray's frame: the ray is +z from the origin, the base at z = 1, the apex above
        let (p, q) = (Vec3::new(1.0 + e, 1.0 + 2.0 * e, 1.0), Vec3::new(-1.0, -(1.0 + e), 1.0));
        let (r1, r2) = (Vec3::new(-1.0, 1.0, 1.0), Vec3::new(1.0, -1.0, 1.0));
        let apex = Vec3::new(0.25, 0.125, 3.0);
        let frame = [[p, q, r1], [q, p, r2], [p, r1, apex], [r1, q, apex], [q, r2, apex], [r2, p, apex]];
        for scale in [0.0625f32, 1.0, 32.0] {
            for axis in 0..3 {
                for sign in [1.0f32, -1.0] {
                    // frame (x, y, z) to world: z on `axis` (signed), x and y on the next two axes
                    let world = |v: Vec3| {
                        let mut w = [0.0; 3];
                        w[axis] = sign * v.z * scale;
                        w[(axis + 1) % 3] = v.x * scale;
                        w[(axis + 2) % 3] = v.y * scale;
                        Vec3::from_array(w)
                    };
                    let mut direction = [0.0; 3];
                    direction[axis] = sign;
                    cases.push(CancellingCase {
                        name: format!("m {m}, scale {scale}, axis {axis}, sign {sign}"),
                        triangles: frame.iter().map(|t| t.map(world)).collect(),
                        ray: Ray::new(Vec3::ZERO, Vec3::from_array(direction)),
                    });
                }
            }
        }
    }
    cases
}
