//! The indexed triangle mesh [`Mesh`] and its measures: area, signed volume (divergence theorem),
//! bounds, validation, face and vertex normals, orientation reversal and exact-position welding.

use crate::MeshError;
use glam::{DVec3, Vec3};
use isotrace_geom::Aabb;
use std::collections::HashMap;

/// An indexed triangle mesh: f32 positions, triangles as three vertex indices (counter-clockwise
/// seen from outside), and optional per-vertex unit normals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// The vertex positions.
    pub positions: Vec<Vec3>,
    /// The triangles, as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex normals: as long as `positions`, or empty when the mesh has none.
    pub normals: Vec<Vec3>,
}

impl Mesh {
    /// The empty mesh.
    pub fn new() -> Self {
        Self::default()
    }

    /// A mesh of these positions and triangles, without normals.
    pub fn from_triangles(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self { positions, triangles, normals: Vec::new() }
    }

    /// The closed unit cube [0, 1]³ as 8 vertices and 12 outward-facing triangles (handy for tests).
    pub fn unit_cube() -> Self {
        let positions =
            (0..8u32).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // z = 0, facing −z
            [4, 5, 7],
            [4, 7, 6], // z = 1, facing +z
            [0, 1, 5],
            [0, 5, 4], // y = 0, facing −y
            [2, 6, 7],
            [2, 7, 3], // y = 1, facing +y
            [0, 4, 6],
            [0, 6, 2], // x = 0, facing −x
            [1, 3, 7],
            [1, 7, 5], // x = 1, facing +x
        ];
        Self::from_triangles(positions, triangles)
    }

    /// The number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// True when the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// True when the mesh carries one normal per vertex (and has vertices).
    pub fn has_normals(&self) -> bool {
        !self.normals.is_empty() && self.normals.len() == self.positions.len()
    }

    /// The three corners of triangle `t`, in f64. Panics when `t` or an index is out of range.
    pub fn triangle_corners(&self, t: usize) -> [DVec3; 3] {
        self.triangles[t].map(|i| self.positions[i as usize].as_dvec3())
    }

    /// The total surface area (in f64).
    pub fn area(&self) -> f64 {
        self.triangles_f64(DVec3::ZERO).map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length()).sum()
    }

    /// The signed enclosed volume by the divergence theorem, Σ a · (b × c) / 6: positive for a
    /// closed outward-oriented mesh, negative for an inward one, meaningless for an open one.
    /// Computed in f64 relative to the bounding box's center, which keeps it exact for far-away meshes.
    pub fn volume(&self) -> f64 {
        let b = self.bounds();
        let origin = if b.is_empty() { DVec3::ZERO } else { b.center() };
        self.triangles_f64(origin).map(|[a, b, c]| a.dot(b.cross(c))).sum::<f64>() / 6.0
    }

    /// The corners of every triangle with valid indices, in f64, relative to `origin`.
    fn triangles_f64(&self, origin: DVec3) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        let n = self.positions.len();
        self.triangles
            .iter()
            .filter(move |t| t.iter().all(|&i| (i as usize) < n))
            .map(move |t| t.map(|i| self.positions[i as usize].as_dvec3() - origin))
    }

    /// The bounding box of the vertices (all of them, referenced or not; empty for no vertices).
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.positions.iter().map(|p| p.as_dvec3()))
    }

    /// Checks that every index is in range, every position (and normal) finite and that there is
    /// one normal per vertex or none. The error names the first offender.
    pub fn validate(&self) -> Result<(), MeshError> {
        if !self.normals.is_empty() && self.normals.len() != self.positions.len() {
            return Err(MeshError::NormalsLength { normals: self.normals.len(), positions: self.positions.len() });
        }
        let n = self.positions.len();
        for (triangle, t) in self.triangles.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= n) {
                return Err(MeshError::IndexOutOfRange { triangle, index, vertex_count: n });
            }
        }
        for (what, list) in [("vertex position", &self.positions), ("vertex normal", &self.normals)] {
            if let Some(index) = list.iter().position(|p| !p.is_finite()) {
                return Err(MeshError::NonFinite { what, index, value: list[index].to_array() });
            }
        }
        Ok(())
    }

    /// The unit normal of triangle `t` by the right-hand rule (zero for a degenerate triangle).
    pub fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.triangle_corners(t);
        (b - a).cross(c - a).normalize_or_zero().as_vec3()
    }

    /// Replaces the normals by area-weighted averages of the adjacent triangles' normals
    /// (zero for a vertex with no non-degenerate triangle).
    pub fn compute_normals(&mut self) {
        let mut sum = vec![DVec3::ZERO; self.positions.len()];
        for t in self.triangles_f64(DVec3::ZERO).zip(&self.triangles) {
            let ([a, b, c], idx) = t;
            let n = (b - a).cross(c - a); // length = twice the area: area weighting
            for &i in idx {
                sum[i as usize] += n;
            }
        }
        self.normals = sum.into_iter().map(|n| n.normalize_or_zero().as_vec3()).collect();
    }

    /// Turns every triangle around (and negates the normals): inside becomes outside.
    pub fn reverse_orientation(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
        for n in &mut self.normals {
            *n = -*n;
        }
    }

    /// Appends `other`, offsetting its indices. Normals are kept only when both meshes have them
    /// (or one of them is empty).
    pub fn append(&mut self, other: &Mesh) {
        let keep_normals = match (self.positions.is_empty(), other.positions.is_empty()) {
            (true, _) => other.has_normals(),
            (_, true) => self.has_normals(),
            _ => self.has_normals() && other.has_normals(),
        };
        let offset = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + offset)));
        if keep_normals {
            self.normals.extend_from_slice(&other.normals);
        } else {
            self.normals.clear();
        }
    }

    /// A copy with vertices of bit-identical position merged (−0 and +0 count as equal), keeping
    /// the first vertex's normal. Triangles that collapse (two equal indices) are dropped.
    /// This is what turns the triangle soup of an STL file back into an indexed mesh.
    pub fn welded(&self) -> Mesh {
        let key = |p: Vec3| (p + Vec3::ZERO).to_array().map(f32::to_bits); // + 0 turns −0 into +0
        let mut map: HashMap<[u32; 3], u32> = HashMap::with_capacity(self.positions.len());
        let mut remap = Vec::with_capacity(self.positions.len());
        let mut out = Mesh::new();
        let normals = self.has_normals();
        for (i, &p) in self.positions.iter().enumerate() {
            let next = out.positions.len() as u32;
            let id = *map.entry(key(p)).or_insert(next);
            if id == next {
                out.positions.push(p);
                if normals {
                    out.normals.push(self.normals[i]);
                }
            }
            remap.push(id);
        }
        out.triangles = self
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&i| (i as usize) < remap.len()))
            .map(|t| t.map(|i| remap[i as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_measures() {
        let cube = Mesh::unit_cube();
        assert_eq!(cube.vertex_count(), 8);
        assert_eq!(cube.triangle_count(), 12);
        assert!((cube.area() - 6.0).abs() < 1e-12);
        assert!((cube.volume() - 1.0).abs() < 1e-12);
        let b = cube.bounds();
        assert_eq!(b.min, DVec3::ZERO);
        assert_eq!(b.max, DVec3::ONE);
        cube.validate().unwrap();
    }

    #[test]
    fn volume_is_translation_invariant_and_signed() {
        let mut cube = Mesh::unit_cube();
        for p in &mut cube.positions {
            *p = *p * 2.0 + Vec3::splat(1000.0);
        }
        assert!((cube.volume() - 8.0).abs() < 1e-9);
        cube.reverse_orientation();
        assert!((cube.volume() + 8.0).abs() < 1e-9);
    }

    #[test]
    fn face_normals_point_outward() {
        let cube = Mesh::unit_cube();
        for t in 0..cube.triangle_count() {
            let [a, b, c] = cube.triangle_corners(t);
            let centroid = (a + b + c) / 3.0;
            let outward = (centroid - DVec3::splat(0.5)).as_vec3();
            assert!(cube.face_normal(t).dot(outward) > 0.0, "triangle {t}");
        }
    }

    #[test]
    fn computed_normals_are_unit_and_outward() {
        let mut cube = Mesh::unit_cube();
        cube.compute_normals();
        for (p, n) in cube.positions.iter().zip(&cube.normals) {
            assert!((n.length() - 1.0).abs() < 1e-6);
            assert!(n.dot(*p - Vec3::splat(0.5)) > 0.0);
        }
    }

    #[test]
    fn validate_names_the_offender() {
        let mut m = Mesh::unit_cube();
        m.triangles[3][1] = 8;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("triangle 3") && e.contains("vertex 8"), "{e}");
        let mut m = Mesh::unit_cube();
        m.positions[5].y = f32::NAN;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("vertex position 5"), "{e}");
        let mut m = Mesh::unit_cube();
        m.normals = vec![Vec3::X; 3];
        assert!(matches!(m.validate(), Err(MeshError::NormalsLength { normals: 3, positions: 8 })));
    }

    #[test]
    fn welding_merges_equal_positions() {
        let cube = Mesh::unit_cube();
        let mut soup = Mesh::new();
        for t in &cube.triangles {
            let base = soup.positions.len() as u32;
            soup.positions.extend(t.iter().map(|&i| cube.positions[i as usize]));
            soup.triangles.push([base, base + 1, base + 2]);
        }
        assert!(!soup.is_watertight());
        let w = soup.welded();
        assert_eq!(w.vertex_count(), 8);
        assert!(w.is_watertight());
    }

    #[test]
    fn append_offsets_indices() {
        let mut a = Mesh::unit_cube();
        a.append(&Mesh::unit_cube());
        assert_eq!(a.vertex_count(), 16);
        assert_eq!(a.triangles[12], [8, 10, 11]);
        assert_eq!(a.connected_components(), 2);
        assert!((a.volume() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn empty_mesh() {
        let m = Mesh::new();
        assert!(m.is_empty());
        assert_eq!(m.area(), 0.0);
        assert_eq!(m.volume(), 0.0);
        assert!(m.bounds().is_empty());
        m.validate().unwrap();
    }
}
