//! Triangle meshes as render shapes: rays go through the 8-wide BVH of `isotrace-accel`
//! ([`MeshAccel`], with the watertight ray-triangle test of Woop, Benthin and Wald 2013, so no
//! ray slips between two triangles), hits carry the triangle's geometric normal (its winding:
//! `(b − a) × (c − a)`), and a mesh can be an area light: a triangle is drawn in proportion to its
//! area from a cumulative table (binary search), a point on it uniformly by the square-root map of
//! barycentrics (Osada et al. 2002, "Shape distributions").

use crate::RenderError;
use crate::shape::{ShapeHit, SurfacePoint};
use glam::{Vec2, Vec3};
use isotrace_accel::bvh::Quality;
use isotrace_accel::{MeshAccel, Ray};
use isotrace_geom::{Aabb, Point3};

/// A triangle mesh ready for rendering.
#[derive(Debug)]
pub struct TriangleMesh {
    accel: MeshAccel,
    vertices: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
    normals: Vec<Vec3>,
    /// Running sums of the triangles' areas (the last is the whole area).
    cdf: Vec<f64>,
    bounds: Aabb,
}

impl PartialEq for TriangleMesh {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.faces == other.faces
    }
}

impl TriangleMesh {
    /// The mesh of `faces` (vertex indices) over `vertices`; refuses an empty mesh, faces that
    /// refer to missing vertices, and non-finite vertices, naming which.
    pub fn new(vertices: &[Vec3], faces: &[[u32; 3]]) -> Result<Self, RenderError> {
        if faces.is_empty() {
            return Err(RenderError::Shape("a triangle mesh needs at least one face".into()));
        }
        let accel = MeshAccel::new(vertices, faces, Quality::Medium)
            .map_err(|e| RenderError::Shape(format!("triangle mesh: {e}")))?;
        let corners = |f: &[u32; 3]| f.map(|i| vertices[i as usize]);
        let normals = faces.iter().map(|f| {
            let [a, b, c] = corners(f);
            (b - a).cross(c - a).normalize_or_zero()
        });
        let mut total = 0.0f64;
        let cdf = faces
            .iter()
            .map(|f| {
                let [a, b, c] = corners(f);
                total += 0.5 * f64::from((b - a).cross(c - a).length());
                total
            })
            .collect();
        let bounds = Aabb::from_points(faces.iter().flat_map(corners).map(|v| Point3::from(v.as_dvec3())));
        Ok(Self { accel, vertices: vertices.to_vec(), faces: faces.to_vec(), normals: normals.collect(), cdf, bounds })
    }

    /// The vertices.
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// The triangles, as indices into [`TriangleMesh::vertices`] (wound so that `(b − a) × (c − a)`
    /// is the outward normal).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// The number of triangles.
    pub fn len(&self) -> usize {
        self.faces.len()
    }

    /// Whether the mesh has no triangles (never: [`TriangleMesh::new`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// The box of its triangles.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The total area (`None` when every triangle is degenerate).
    pub fn area(&self) -> Option<f32> {
        let a = *self.cdf.last()? as f32;
        (a > 0.0).then_some(a)
    }

    /// The nearest hit in `[tmin, tmax]`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<ShapeHit> {
        let h = self.accel.intersect(ray)?;
        Some(ShapeHit { t: h.t, normal: self.normals[h.primitive as usize] })
    }

    /// Whether anything lies on the ray within `[tmin, tmax]`.
    #[inline]
    pub fn occludes(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }

    /// A point uniform over the surface by area (`pick` chooses the triangle, `u` the point).
    pub fn sample(&self, u: Vec2, pick: f32) -> Option<SurfacePoint> {
        let total = *self.cdf.last()?;
        if total <= 0.0 {
            return None;
        }
        let target = f64::from(pick) * total;
        let k = self.cdf.partition_point(|&c| c <= target).min(self.faces.len() - 1);
        let [a, b, c] = self.faces[k].map(|i| self.vertices[i as usize]);
        let s = u.x.sqrt();
        let point = (1.0 - s) * a + s * (1.0 - u.y) * b + s * u.y * c;
        Some(SurfacePoint { point, normal: self.normals[k] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) * 2.0 - 1.0)
            .collect();
        // outward-wound faces of the cube [-1, 1]³
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let f = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        (v, f)
    }

    #[test]
    fn a_mesh_cube_is_hit_with_outward_normals_and_sampled_by_area() {
        let (v, f) = cube();
        let mesh = TriangleMesh::new(&v, &f).unwrap();
        assert!((mesh.area().unwrap() - 24.0).abs() < 1e-4);
        let hit = mesh.intersect(&Ray::new(Vec3::new(0.3, 0.2, 5.0), -Vec3::Z)).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-6 && (hit.normal - Vec3::Z).length() < 1e-6);
        assert!(mesh.occludes(&Ray::new(Vec3::new(0.3, 0.2, 5.0), -Vec3::Z)));
        // samples: on the surface, normals outward, faces in proportion to their area
        let mut per_face = [0u32; 6];
        for i in 0..6000 {
            let p = mesh
                .sample(Vec2::new((i % 77) as f32 / 77.0, (i % 13) as f32 / 13.0), (i as f32 + 0.5) / 6000.0)
                .unwrap();
            assert!((p.point.abs().max_element() - 1.0).abs() < 1e-5);
            let axis = p.normal.abs().max_position();
            assert!((p.point[axis] - p.normal[axis]).abs() < 1e-5, "outward");
            per_face[axis * 2 + usize::from(p.normal[axis] > 0.0)] += 1;
        }
        assert!(per_face.iter().all(|&n| (n as i32 - 1000).abs() < 30), "{per_face:?}");
    }

    #[test]
    fn bad_meshes_are_refused() {
        assert!(TriangleMesh::new(&[Vec3::ZERO], &[]).is_err());
        assert!(TriangleMesh::new(&[Vec3::ZERO, Vec3::X], &[[0, 1, 2]]).unwrap_err().to_string().contains("vertex 2"));
        assert!(TriangleMesh::new(&[Vec3::ZERO, Vec3::X, Vec3::splat(f32::NAN)], &[[0, 1, 2]]).is_err());
        // all degenerate: no area to sample
        let flat = TriangleMesh::new(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0], &[[0, 1, 2]]).unwrap();
        assert_eq!(flat.area(), None);
        assert!(flat.sample(Vec2::splat(0.5), 0.5).is_none());
    }
}
