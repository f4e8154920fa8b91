//! Shared checks for the polygonizer tests.
#![allow(dead_code)]

use isotrace_field::Field;
use isotrace_geom::Point3;
use isotrace_mesh::Mesh;

/// Asserts the mesh is closed, consistently oriented, manifold and encloses positive volume.
pub fn assert_closed_outward(mesh: &Mesh, what: &str) {
    mesh.validate().unwrap();
    let r = mesh.edge_report();
    assert!(r.is_watertight(), "{what}: not watertight: {r:?}");
    assert!(mesh.is_manifold(), "{what}: not manifold ({} bad vertices)", mesh.non_manifold_vertices());
    assert!(mesh.volume() > 0.0, "{what}: volume {}", mesh.volume());
}

/// The fraction of non-degenerate triangles whose normal agrees with the field's gradient at
/// their centroid, and the smallest cosine between vertex normals and the gradient at the vertex.
pub fn orientation_agreement(mesh: &Mesh, field: &Field) -> (f64, f64) {
    let mut agree = 0usize;
    let mut total = 0usize;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        let n = (b - a).cross(c - a);
        if n.length() < 1e-12 {
            continue;
        }
        total += 1;
        let g = field.gradient((a + b + c) / 3.0);
        if n.dot(g) > 0.0 {
            agree += 1;
        }
    }
    let mut min_cos: f64 = 1.0;
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        let g = field.gradient(p.as_dvec3()).normalize();
        min_cos = min_cos.min(n.as_dvec3().dot(g));
    }
    (agree as f64 / total.max(1) as f64, min_cos)
}

/// The largest |distance from `center` − `radius`| over the vertices.
pub fn radial_error(mesh: &Mesh, center: Point3, radius: f64) -> f64 {
    mesh.positions.iter().map(|p| ((p.as_dvec3() - center).length() - radius).abs()).fold(0.0, f64::max)
}

/// The mesh's triangles by their corner positions (bit patterns), each rotated to start at its
/// smallest corner (keeping its orientation), sorted: equal for two meshes exactly when they have
/// the same oriented triangles, however their vertices are numbered.
pub fn canonical_triangles(mesh: &Mesh) -> Vec<[[u32; 3]; 3]> {
    let mut out: Vec<[[u32; 3]; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            let c = t.map(|v| mesh.positions[v as usize].to_array().map(f32::to_bits));
            let first = (0..3).min_by_key(|&i| c[i]).expect("three corners");
            [c[first], c[(first + 1) % 3], c[(first + 2) % 3]]
        })
        .collect();
    out.sort_unstable();
    out
}

/// Asserts two meshes have the same oriented triangles at the same positions and, vertex by
/// vertex, the same normals (to rounding).
pub fn assert_same_mesh(a: &Mesh, b: &Mesh, what: &str) {
    assert_eq!(a.triangle_count(), b.triangle_count(), "{what}: triangle counts");
    assert_eq!(a.vertex_count(), b.vertex_count(), "{what}: vertex counts");
    assert!(canonical_triangles(a) == canonical_triangles(b), "{what}: the triangles differ");
    let normal_of = |m: &Mesh| {
        let mut v: Vec<([u32; 3], [f32; 3])> =
            m.positions.iter().zip(&m.normals).map(|(p, n)| (p.to_array().map(f32::to_bits), n.to_array())).collect();
        v.sort_unstable_by_key(|e| e.0);
        v
    };
    assert_eq!(a.normals.len(), b.normals.len(), "{what}: normal counts");
    for (x, y) in normal_of(a).iter().zip(normal_of(b)) {
        assert_eq!(x.0, y.0, "{what}: vertex positions differ");
        let d = (0..3).map(|k| (x.1[k] - y.1[k]).abs()).fold(0.0, f32::max);
        assert!(d < 1e-5, "{what}: normals differ by {d}");
    }
}
