//! Batches of rays against a mesh on all cores, the rays made where they are traced and the
//! results written as columns: what array front ends (the Python binding) call, so that none of
//! them writes its own parallel loop over the rays.

use crate::{MeshAccel, MeshHit, Ray};
use rayon::prelude::*;

/// Rays one parallel task traces (through [`MeshAccel::intersect_range`], which chooses the
/// structure's query loop once a task).
const CHUNK: usize = 256;

/// The closest hits of a batch of rays as four columns, one entry per ray (all of one length).
/// A miss is `t = inf`, `primitive = -1`, `u = v = 0`.
pub struct HitColumns<'a> {
    /// The ray parameter of the hit.
    pub t: &'a mut [f32],
    /// The index of the triangle hit, as `i64` so that a miss is -1 and the column can go to an
    /// array library as it is.
    pub primitive: &'a mut [i64],
    /// The barycentric coordinate toward the triangle's second vertex.
    pub u: &'a mut [f32],
    /// The barycentric coordinate toward the triangle's third vertex.
    pub v: &'a mut [f32],
}

/// The columns have different lengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("hit columns of different lengths: t {t}, primitive {primitive}, u {u}, v {v}")]
pub struct ColumnLengths {
    /// The length of `t`.
    pub t: usize,
    /// The length of `primitive`.
    pub primitive: usize,
    /// The length of `u`.
    pub u: usize,
    /// The length of `v`.
    pub v: usize,
}

impl HitColumns<'_> {
    /// The number of rays, or the lengths when they differ.
    pub fn len(&self) -> Result<usize, ColumnLengths> {
        let (t, primitive, u, v) = (self.t.len(), self.primitive.len(), self.u.len(), self.v.len());
        if t == primitive && t == u && t == v { Ok(t) } else { Err(ColumnLengths { t, primitive, u, v }) }
    }

    /// Whether the columns are empty (and of one length).
    pub fn is_empty(&self) -> bool {
        self.len() == Ok(0)
    }
}

impl MeshAccel {
    /// The closest hit of every ray `ray_at(i)`, `i` below the columns' length, written into
    /// `out`, on all cores: [`MeshAccel::intersect_many`] for rays made as they are traced (no
    /// array of rays in between) and results kept as columns. Refuses columns of different
    /// lengths.
    pub fn intersect_each(
        &self,
        ray_at: impl Fn(usize) -> Ray + Sync,
        out: HitColumns<'_>,
    ) -> Result<(), ColumnLengths> {
        out.len()?;
        let HitColumns { t, primitive, u, v } = out;
        t.par_chunks_mut(CHUNK)
            .zip(primitive.par_chunks_mut(CHUNK))
            .zip(u.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
            .enumerate()
            .for_each(|(c, ((t, primitive), (u, v)))| {
                let (start, len) = (c * CHUNK, t.len());
                let sink = |i: usize, hit: Option<MeshHit>| {
                    let k = i - start;
                    (t[k], primitive[k], u[k], v[k]) = match hit {
                        Some(h) => (h.t, i64::from(h.primitive), h.u, h.v),
                        None => (f32::INFINITY, -1, 0.0, 0.0),
                    };
                };
                self.intersect_range(start..start + len, &ray_at, sink);
            });
        Ok(())
    }

    /// Whether each ray `ray_at(i)`, `i` below `out.len()`, hits anything, into `out[i]`, on all
    /// cores: [`MeshAccel::occluded_many`] for rays made as they are traced.
    pub fn occluded_each(&self, ray_at: impl Fn(usize) -> Ray + Sync, out: &mut [bool]) {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            let start = c * CHUNK;
            self.occluded_range(start..start + chunk.len(), &ray_at, |i, o| chunk[i - start] = o);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StructureKind;
    use glam::Vec3;

    /// Two triangles making the unit square at z = 0, and rays down onto a grid over it and beyond.
    fn square() -> MeshAccel {
        let positions =
            [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        MeshAccel::new(&positions, &[[0, 1, 2], [0, 2, 3]], StructureKind::default()).expect("a valid mesh")
    }

    fn ray(i: usize) -> Ray {
        // a 37 × 37 grid over [-0.4, 1.4]², from z = 1 straight down
        let (x, y) = ((i % 37) as f32 * 0.05 - 0.4, (i / 37) as f32 * 0.05 - 0.4);
        Ray::new(Vec3::new(x, y, 1.0), Vec3::new(0.0, 0.0, -1.0))
    }

    #[test]
    fn columns_agree_with_the_slice_batch_and_single_rays() {
        let accel = square();
        let n = 37 * 37;
        let rays: Vec<Ray> = (0..n).map(ray).collect();
        let mut many = vec![None; n];
        accel.intersect_many(&rays, &mut many);
        let (mut t, mut primitive, mut u, mut v) = (vec![0.0; n], vec![0; n], vec![0.0; n], vec![0.0; n]);
        accel
            .intersect_each(ray, HitColumns { t: &mut t, primitive: &mut primitive, u: &mut u, v: &mut v })
            .expect("one length");
        let mut hits = 0;
        for i in 0..n {
            assert_eq!(many[i], accel.intersect(&rays[i]), "ray {i}");
            match many[i] {
                Some(h) => {
                    hits += 1;
                    assert_eq!((t[i], primitive[i], u[i], v[i]), (h.t, i64::from(h.primitive), h.u, h.v), "ray {i}");
                }
                None => assert_eq!((t[i], primitive[i], u[i], v[i]), (f32::INFINITY, -1, 0.0, 0.0), "ray {i}"),
            }
        }
        // the grid's points inside the square (some on its edges) hit, those outside miss
        assert!(hits > 400 && hits < n - 400, "{hits} hits of {n}");
        let mut occluded = vec![false; n];
        accel.occluded_each(ray, &mut occluded);
        for i in 0..n {
            assert_eq!(occluded[i], many[i].is_some(), "ray {i}");
        }
    }

    #[test]
    fn columns_of_different_lengths_are_refused() {
        let accel = square();
        let (mut t, mut primitive, mut u, mut v) = (vec![0.0; 3], vec![0; 3], vec![0.0; 2], vec![0.0; 3]);
        let err = accel
            .intersect_each(ray, HitColumns { t: &mut t, primitive: &mut primitive, u: &mut u, v: &mut v })
            .unwrap_err();
        assert_eq!(err, ColumnLengths { t: 3, primitive: 3, u: 2, v: 3 });
        assert_eq!(t, [0.0; 3], "nothing written");
    }
}
