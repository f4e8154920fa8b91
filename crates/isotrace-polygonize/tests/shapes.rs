//! Marching cubes on shapes with known answers: spheres (signed distance and Wyvill's soft
//! object), a torus, a box whose faces lie exactly on lattice points, and a blend of two balls.

mod common;

use common::{assert_closed_outward, orientation_agreement, radial_error};
use isotrace_field::{Blobby, Field, Kernel, Shape};
use isotrace_geom::{Aabb, Point3, Vector3};
use isotrace_mesh::check_closed_outward;
use isotrace_polygonize::{GridSpec, MeshOptions, marching_cubes};
use std::f64::consts::PI;
use std::sync::Mutex;

fn mesh(field: &Field, grid: &GridSpec) -> isotrace_mesh::Mesh {
    marching_cubes(field, grid, &MeshOptions::default(), None).unwrap()
}

#[test]
fn sphere_sdf() {
    let center = Point3::new(0.1, -0.2, 0.05);
    let field = Field::shape(Shape::Sphere { radius: 1.0 }).translated(center);
    for resolution in [8, 20, 48] {
        let grid = GridSpec::cubic(Aabb::around(center, 1.3), resolution);
        let h = grid.cell_size().max_element();
        let m = mesh(&field, &grid);
        assert_closed_outward(&m, "sphere");
        assert_eq!(m.euler_characteristic(), 2);
        assert_eq!(m.connected_components(), 1);
        assert!(radial_error(&m, center, 1.0) < 0.5 * h, "resolution {resolution}");
        let v = 4.0 / 3.0 * PI;
        assert!((m.volume() - v).abs() < 3.0 * h * 4.0 * PI, "volume {} vs {v}", m.volume());
        let (agree, min_cos) = orientation_agreement(&m, &field);
        assert_eq!(agree, 1.0, "triangle normals vs gradient");
        assert!(min_cos > 0.999, "vertex normals vs gradient: {min_cos}");
        assert_eq!(m.normals.len(), m.positions.len());
    }
    // fine: volume and area converge
    let grid = GridSpec::cubic(Aabb::around(center, 1.1), 96);
    let m = mesh(&field, &grid);
    assert!((m.volume() / (4.0 / 3.0 * PI) - 1.0).abs() < 2e-3, "{}", m.volume());
    assert!((m.area() / (4.0 * PI) - 1.0).abs() < 1e-2, "{}", m.area());
}

#[test]
fn soft_object_ball_has_the_analytic_iso_radius() {
    // Wyvill: k(R/2) = ½, so with R = 1 and τ = ½ the surface is the sphere of radius ½
    let center = Point3::new(0.3, 0.0, -0.1);
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(center, 1.0, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs);
    for resolution in [10, 33, 64] {
        let grid = GridSpec::cubic(Aabb::around(center, 0.7), resolution);
        let h = grid.cell_size().max_element();
        let m = mesh(&field, &grid);
        assert_closed_outward(&m, "soft ball");
        assert_eq!(m.euler_characteristic(), 2);
        assert!(radial_error(&m, center, 0.5) < 0.5 * h, "resolution {resolution}: {}", radial_error(&m, center, 0.5));
        for (p, n) in m.positions.iter().zip(&m.normals) {
            let radial = (p.as_dvec3() - center).normalize();
            assert!(n.as_dvec3().dot(radial) > 0.999, "normal {n} at {p}");
        }
        let (agree, _) = orientation_agreement(&m, &field);
        assert_eq!(agree, 1.0);
    }
}

#[test]
fn torus_has_euler_characteristic_zero() {
    let field = Field::shape(Shape::Torus { major: 1.0, minor: 0.35 })
        .rotated(isotrace_geom::Rotation::from_rotation_x(0.4))
        .translated(Vector3::new(0.05, 0.1, 0.0));
    let bounds = field.bounding_box().expanded(0.2);
    for resolution in [24, 60] {
        let m = mesh(&field, &GridSpec::cubic(bounds, resolution));
        assert_closed_outward(&m, "torus");
        assert_eq!(m.euler_characteristic(), 0, "resolution {resolution}");
        assert_eq!(m.connected_components(), 1);
        let v = 2.0 * PI * PI * 1.0 * 0.35 * 0.35;
        assert!((m.volume() / v - 1.0).abs() < 0.05, "{} vs {v}", m.volume());
        let (agree, min_cos) = orientation_agreement(&m, &field);
        assert!(agree > 0.999 && min_cos > 0.99, "{agree} {min_cos}");
    }
}

/// A box whose faces pass exactly through lattice points: φ = 0 there, which counts as inside,
/// and the mesh stays closed (with zero-area triangles where vertices coincide).
#[test]
fn exact_zeros_on_lattice_points_do_not_open_holes() {
    let field = Field::shape(Shape::Box { half_extents: Vector3::new(0.5, 0.25, 0.75) });
    let grid = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [8, 8, 8]);
    let m = mesh(&field, &grid);
    check_closed_outward(&m).unwrap();
    assert_eq!(m.euler_characteristic(), 2);
    // the inside-at-zero rule puts the surface one cell outside the exact faces at most
    let b = m.bounds();
    assert!(b.max.x <= 0.75 + 1e-6 && b.max.x >= 0.5 - 1e-6, "{b:?}");
}

#[test]
fn two_blended_balls_and_a_carved_hole() {
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(Point3::new(-0.35, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
    blobs.add_ball(Point3::new(0.35, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs).difference(Field::shape(Shape::Cylinder { radius: 0.15, half_height: 2.0 }), 0.0);
    let m = mesh(&field, &GridSpec::cubic(Aabb::around(Point3::ZERO, 1.1), 64));
    assert_closed_outward(&m, "blend with a hole");
    assert_eq!(m.euler_characteristic(), 0, "a hole through makes genus 1");
}

#[test]
fn non_cubic_cells_and_an_offset_grid() {
    let field = Field::shape(Shape::Sphere { radius: 0.8 });
    let grid = GridSpec::new(Aabb::new(Point3::new(-1.0, -0.9, -1.3), Point3::new(1.1, 0.95, 0.9)), [17, 29, 11]);
    let m = mesh(&field, &grid);
    assert_closed_outward(&m, "anisotropic");
    assert_eq!(m.euler_characteristic(), 2);
    let h = grid.cell_size().max_element();
    assert!(radial_error(&m, Point3::ZERO, 0.8) < 0.5 * h);
}

#[test]
fn surface_cut_by_the_grid_is_open_there() {
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::new(Point3::new(-1.2, -1.2, 0.0), Point3::new(1.2, 1.2, 1.2)), 24);
    let m = mesh(&field, &grid);
    let r = m.edge_report();
    assert!(r.boundary > 0 && r.non_manifold == 0 && r.inconsistent == 0, "{r:?}");
    assert!(m.is_manifold());
}

#[test]
fn nothing_to_mesh_gives_an_empty_mesh() {
    let field = Field::shape(Shape::Sphere { radius: 0.1 }).translated(Vector3::splat(5.0));
    let m = mesh(&field, &GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 16));
    assert!(m.is_empty() && m.positions.is_empty());
    let all_inside = Field::shape(Shape::Sphere { radius: 10.0 });
    assert!(mesh(&all_inside, &GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 16)).is_empty());
}

#[test]
fn normals_can_be_skipped() {
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 16);
    let options = MeshOptions { normals: false, ..MeshOptions::default() };
    let m = marching_cubes(&field, &grid, &options, None).unwrap();
    assert!(m.normals.is_empty());
    let with = mesh(&field, &grid);
    assert_eq!(m.positions, with.positions);
    assert_eq!(m.triangles, with.triangles);
}

/// A sharp union: the gradient jumps across the seam, and every vertex normal is still a unit
/// vector agreeing with the gradient on its side.
#[test]
fn sharp_union_is_closed_with_unit_normals() {
    let field = Field::shape(Shape::Sphere { radius: 0.5 })
        .union(Field::shape(Shape::Sphere { radius: 0.5 }).translated(Vector3::X * 0.7), 0.0);
    let grid = GridSpec::cubic(Aabb::new(Point3::new(-0.7, -0.7, -0.7), Point3::new(1.4, 0.7, 0.7)), 40);
    let m = mesh(&field, &grid);
    assert_closed_outward(&m, "union");
    assert_eq!(m.euler_characteristic(), 2);
    for n in &m.normals {
        assert!((n.length() - 1.0).abs() < 1e-5);
    }
    let (agree, min_cos) = orientation_agreement(&m, &field);
    assert!(agree > 0.99 && min_cos > 0.999, "{agree} {min_cos}");
}

#[test]
fn progress_reaches_its_total() {
    let calls = Mutex::new(Vec::new());
    let progress = |done: u64, total: u64| calls.lock().unwrap().push((done, total));
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 20);
    marching_cubes(&field, &grid, &MeshOptions::default(), Some(&progress)).unwrap();
    let calls = calls.into_inner().unwrap();
    assert!(calls.len() > 20);
    let total = calls[0].1;
    assert!(calls.iter().all(|&(d, t)| t == total && d <= total));
    assert_eq!(*calls.last().unwrap(), (total, total));
}

#[test]
fn meshes_are_deterministic_across_runs() {
    let mut blobs = Blobby::new(0.5);
    for i in 0..6 {
        let a = i as f64;
        blobs.add_ball(Point3::new(a.cos() * 0.6, a.sin() * 0.6, 0.1 * a), 0.8, 1.0, Kernel::SoftObject);
    }
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.6), 48);
    let a = mesh(&field, &grid);
    let b = mesh(&field, &grid);
    assert_eq!(a, b);
    assert_closed_outward(&a, "ring of blobs");
}

/// Skipping tiles by the field's bounds gives exactly the mesh of sampling everything, on fields
/// of every kind of node (shapes, blobs of every kernel, sharp and smooth CSG, transforms).
#[test]
fn skipping_by_bounds_changes_nothing() {
    let mut blobs = Blobby::new(0.4);
    for (i, kernel) in Kernel::ALL.into_iter().enumerate() {
        let a = i as f64 * 1.3;
        blobs.add_ball(Point3::new(a.cos() * 0.7, a.sin() * 0.7, 0.2 * a - 0.5), 0.9, 1.0, kernel);
    }
    blobs.add_segment(Point3::new(-0.8, 0.0, 0.0), Point3::new(0.8, 0.3, 0.1), 0.5, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs)
        .union(
            Field::shape(Shape::Torus { major: 0.9, minor: 0.15 })
                .rotated(isotrace_geom::Rotation::from_rotation_z(0.3)),
            0.2,
        )
        .difference(Field::shape(Shape::Box { half_extents: Vector3::new(0.3, 0.3, 2.0) }), 0.05)
        .union(
            Field::shape(Shape::Capsule {
                start: Point3::new(0.0, -1.2, 0.0),
                end: Point3::new(0.0, 1.2, 0.0),
                radius: 0.1,
            })
            .scaled(1.1),
            0.0,
        );
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.8), 72);
    let a = marching_cubes(&field, &grid, &MeshOptions::default(), None).unwrap();
    let b = marching_cubes(&field, &grid, &MeshOptions::default().with_skip_by_bounds(false), None).unwrap();
    assert!(a == b, "{} vs {} triangles", a.triangle_count(), b.triangle_count());
    assert_closed_outward(&a, "mixed field");
}
