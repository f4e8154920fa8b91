//! Vertex refinement on the true field ([`Refinement`]): vertices of shapes with an analytic
//! surface land on it to within the tolerance (plus the f32 rounding of stored positions), far
//! closer than linear interpolation; the triangles do not change; bad settings are refused.

mod common;

use common::radial_error;
use isotrace_field::{Blobby, Field, Kernel, Shape};
use isotrace_geom::{Aabb, Point3};
use isotrace_mesh::Mesh;
use isotrace_mesh::check_closed;
use isotrace_polygonize::{GridSpec, MeshOptions, PolygonizeError, Refinement, marching_cubes};

/// The largest distance f32 rounding can add to a point whose coordinates are below `extent`
/// in magnitude: half an f32 step on each axis.
fn rounding(extent: f64) -> f64 {
    let step = (extent as f32).next_up() as f64 - extent;
    0.5 * step * 3f64.sqrt()
}

fn pair(field: &Field, grid: &GridSpec, refinement: Refinement) -> (Mesh, Mesh) {
    let plain = marching_cubes(field, grid, &MeshOptions::default(), None).unwrap();
    let refined = marching_cubes(field, grid, &MeshOptions::default().with_refinement(refinement), None).unwrap();
    (plain, refined)
}

#[test]
fn sphere_sdf_vertices_land_on_the_sphere() {
    let center = Point3::new(0.05, -0.03, 0.02);
    let field = Field::shape(Shape::Sphere { radius: 0.5 }).translated(center);
    let grid = GridSpec::cubic(Aabb::around(center, 0.7), 14);
    let r = Refinement::new(1e-7, 32);
    let (plain, refined) = pair(&field, &grid, r);
    let bound = r.tolerance + rounding(0.6);
    let (before, after) = (radial_error(&plain, center, 0.5), radial_error(&refined, center, 0.5));
    assert!(after <= bound, "refined: {after} > {bound}");
    assert!(before > 1000.0 * after, "linear {before} vs refined {after}");
    // the same mesh otherwise: triangles, vertex count, outward normals
    assert_eq!(plain.triangles, refined.triangles);
    assert_eq!(plain.vertex_count(), refined.vertex_count());
    check_closed(&refined).unwrap();
    for (p, n) in refined.positions.iter().zip(&refined.normals) {
        assert!(n.as_dvec3().dot((p.as_dvec3() - center).normalize()) > 0.999_999);
    }
}

#[test]
fn wyvill_ball_vertices_land_on_the_iso_sphere() {
    // Wyvill's soft object with R = 1 is ½ at r = ½: with τ = ½ the surface is the sphere of radius ½
    let center = Point3::new(-0.1, 0.2, 0.0);
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(center, 1.0, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(Aabb::around(center, 0.7), 12);
    let r = Refinement::default();
    let (plain, refined) = pair(&field, &grid, r);
    let extent = center.abs().max_element() + 0.6;
    let bound = r.tolerance + rounding(extent);
    let (before, after) = (radial_error(&plain, center, 0.5), radial_error(&refined, center, 0.5));
    assert!(after <= bound, "refined: {after} > {bound}");
    assert!(before > 1000.0 * after, "linear {before} vs refined {after}");
    assert_eq!(plain.triangles, refined.triangles);
    // the field itself is (nearly) zero at every refined vertex: |φ| ≤ |∇φ| · distance
    for p in &refined.positions {
        assert!(field.value(p.as_dvec3()).abs() < 2.0 * bound, "φ = {} at {p}", field.value(p.as_dvec3()));
    }
}

#[test]
fn a_coarse_tolerance_stops_early_but_stays_within_it() {
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.3), 10);
    let (plain, refined) = pair(&field, &grid, Refinement::new(1e-3, 32));
    let after = radial_error(&refined, Point3::ZERO, 1.0);
    assert!(after <= 1e-3 + rounding(1.3), "{after}");
    assert!(radial_error(&plain, Point3::ZERO, 1.0) > after);
    // one iteration is a single Newton step from the linear guess: already better
    let (_, once) = pair(&field, &grid, Refinement::new(1e-12, 1));
    assert!(radial_error(&once, Point3::ZERO, 1.0) < radial_error(&plain, Point3::ZERO, 1.0));
}

#[test]
fn bad_refinements_are_refused() {
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.3), 8);
    for (tolerance, iterations) in [(0.0, 8), (-1e-6, 8), (f64::NAN, 8), (f64::INFINITY, 8), (1e-6, 0)] {
        let options = MeshOptions::default().with_refinement(Refinement::new(tolerance, iterations));
        let e = marching_cubes(&field, &grid, &options, None).unwrap_err();
        assert!(matches!(e, PolygonizeError::BadParameter { .. }), "{tolerance} {iterations}: {e:?}");
        assert!(e.to_string().contains("refinement"), "{e}");
    }
    assert_eq!(MeshOptions::default().refine, None);
    assert_eq!(MeshOptions::default().with_refinement(None).refine, None);
}
