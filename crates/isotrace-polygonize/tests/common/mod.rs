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
