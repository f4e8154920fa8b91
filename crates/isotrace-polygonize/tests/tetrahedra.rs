//! Marching tetrahedra (six and five a cube) on shapes with known answers: a signed-distance
//! sphere, Wyvill's soft-object ball, a torus; and its options, limits and errors.

mod common;

use common::{assert_closed_outward, orientation_agreement, radial_error};
use isotrace_field::{Blobby, Field, Kernel, Shape};
use isotrace_geom::{Aabb, Point3, Vector3};
use isotrace_mesh::check_closed_outward;
use isotrace_polygonize::{
    Decomposition, GridSpec, MeshOptions, Method, PolygonizeError, estimate_tetrahedra_memory, marching_cubes,
    marching_tetrahedra, polygonize,
};
use std::f64::consts::PI;

const BOTH: [Decomposition; 2] = [Decomposition::Six, Decomposition::Five];

fn mesh(field: &Field, grid: &GridSpec, d: Decomposition) -> isotrace_mesh::Mesh {
    marching_tetrahedra(field, grid, d, &MeshOptions::default(), None).unwrap()
}

#[test]
fn sphere_sdf() {
    let center = Point3::new(0.1, -0.2, 0.05);
    let field = Field::shape(Shape::Sphere { radius: 1.0 }).translated(center);
    for d in BOTH {
        for resolution in [8, 21, 40] {
            let grid = GridSpec::cubic(Aabb::around(center, 1.3), resolution);
            let h = grid.cell_size().max_element();
            let m = mesh(&field, &grid, d);
            assert_closed_outward(&m, "sphere");
            assert_eq!(m.euler_characteristic(), 2, "{d:?} {resolution}");
            assert_eq!(m.connected_components(), 1);
            assert!(radial_error(&m, center, 1.0) < 0.5 * h, "{d:?} resolution {resolution}");
            let (agree, min_cos) = orientation_agreement(&m, &field);
            assert_eq!(agree, 1.0, "{d:?}: triangle normals vs gradient");
            assert!(min_cos > 0.999, "{d:?}: vertex normals vs gradient: {min_cos}");
            // one vertex per crossed edge: no two vertices coincide
            assert_eq!(m.welded().vertex_count(), m.vertex_count(), "{d:?}: duplicate vertices");
        }
        let grid = GridSpec::cubic(Aabb::around(center, 1.1), 64);
        let m = mesh(&field, &grid, d);
        assert!((m.volume() / (4.0 / 3.0 * PI) - 1.0).abs() < 5e-3, "{d:?}: {}", m.volume());
        assert!((m.area() / (4.0 * PI) - 1.0).abs() < 2e-2, "{d:?}: {}", m.area());
    }
}

#[test]
fn soft_object_ball_has_the_analytic_iso_radius() {
    // Wyvill: k(R/2) = ½, so with R = 1 and τ = ½ the surface is the sphere of radius ½
    let center = Point3::new(0.3, 0.0, -0.1);
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(center, 1.0, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs);
    for d in BOTH {
        for resolution in [10, 33] {
            let grid = GridSpec::cubic(Aabb::around(center, 0.7), resolution);
            let h = grid.cell_size().max_element();
            let m = mesh(&field, &grid, d);
            assert_closed_outward(&m, "soft ball");
            assert_eq!(m.euler_characteristic(), 2);
            let e = radial_error(&m, center, 0.5);
            assert!(e < 0.5 * h, "{d:?} resolution {resolution}: {e}");
            for (p, n) in m.positions.iter().zip(&m.normals) {
                let radial = (p.as_dvec3() - center).normalize();
                assert!(n.as_dvec3().dot(radial) > 0.999, "normal {n} at {p}");
            }
        }
    }
}

#[test]
fn torus_has_euler_characteristic_zero() {
    let field = Field::shape(Shape::Torus { major: 1.0, minor: 0.35 })
        .rotated(isotrace_geom::Rotation::from_rotation_x(0.4))
        .translated(Vector3::new(0.05, 0.1, 0.0));
    let bounds = field.bounding_box().expanded(0.2);
    for d in BOTH {
        for resolution in [20, 48] {
            let m = mesh(&field, &GridSpec::cubic(bounds, resolution), d);
            assert_closed_outward(&m, "torus");
            assert_eq!(m.euler_characteristic(), 0, "{d:?} resolution {resolution}");
            assert_eq!(m.connected_components(), 1);
            let v = 2.0 * PI * PI * 0.35 * 0.35;
            assert!((m.volume() / v - 1.0).abs() < 0.06, "{d:?}: {} vs {v}", m.volume());
        }
    }
}

/// More vertices and triangles than marching cubes on the same grid (the tetrahedral mesh has
/// more edges), but the same solid to within the cell size.
#[test]
fn tetrahedra_agree_with_marching_cubes() {
    let mut blobs = Blobby::new(0.5);
    for i in 0..5 {
        let a = i as f64 * 1.25;
        blobs.add_ball(Point3::new(a.cos() * 0.5, a.sin() * 0.5, 0.1 * a - 0.2), 0.8, 1.0, Kernel::SoftObject);
    }
    blobs.add_segment(Point3::new(-0.6, 0.0, 0.0), Point3::new(0.6, 0.2, 0.1), 0.4, 1.0, Kernel::Metaball);
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(field.bounding_box().expanded(0.1), 40);
    let mc = marching_cubes(&field, &grid, &MeshOptions::default(), None).unwrap();
    for d in BOTH {
        let m = mesh(&field, &grid, d);
        assert_closed_outward(&m, "blobs");
        assert_eq!(m.connected_components(), mc.connected_components());
        assert_eq!(m.euler_characteristic(), mc.euler_characteristic());
        assert!(m.vertex_count() > mc.vertex_count() && m.triangle_count() > mc.triangle_count());
        assert!((m.volume() / mc.volume() - 1.0).abs() < 0.02, "{d:?}: {} vs {}", m.volume(), mc.volume());
        let (agree, min_cos) = orientation_agreement(&m, &field);
        assert!(agree > 0.999 && min_cos > 0.9, "{d:?}: {agree} {min_cos}");
    }
}

#[test]
fn methods_are_named_and_dispatched() {
    assert_eq!(Method::from_name("mt6"), Some(Method::Tetrahedra6));
    assert_eq!(Method::from_name("mt5"), Some(Method::Tetrahedra5));
    assert_eq!(Method::Tetrahedra5.name(), "mt5");
    let field = Field::shape(Shape::Sphere { radius: 0.7 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 12);
    for (method, d) in [(Method::Tetrahedra6, Decomposition::Six), (Method::Tetrahedra5, Decomposition::Five)] {
        let a = polygonize(&field, &grid, method, &MeshOptions::default(), None).unwrap();
        assert_eq!(a, mesh(&field, &grid, d));
    }
    let six = mesh(&field, &grid, Decomposition::Six);
    let five = mesh(&field, &grid, Decomposition::Five);
    assert_ne!(six.triangle_count(), five.triangle_count(), "two different splits");
}

#[test]
fn options_and_limits() {
    let field = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 16);
    for d in BOTH {
        let m = marching_tetrahedra(&field, &grid, d, &MeshOptions::default().with_normals(false), None).unwrap();
        assert!(m.normals.is_empty());
        let with = mesh(&field, &grid, d);
        assert_eq!((&m.positions, &m.triangles), (&with.positions, &with.triangles));
        let unskipped =
            marching_tetrahedra(&field, &grid, d, &MeshOptions::default().with_skip_by_bounds(false), None).unwrap();
        assert_eq!(unskipped, with);
        // the estimate, then the exact count
        let e = marching_tetrahedra(&field, &grid, d, &MeshOptions::default().with_max_bytes(1000), None).unwrap_err();
        assert!(matches!(e, PolygonizeError::TooLarge { .. }), "{e}");
        let limit = estimate_tetrahedra_memory(&grid);
        assert!(marching_tetrahedra(&field, &grid, d, &MeshOptions::default().with_max_bytes(limit), None).is_ok());
        let huge = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 100_000);
        let e = marching_tetrahedra(&field, &huge, d, &MeshOptions::default(), None).unwrap_err();
        assert!(matches!(e, PolygonizeError::TooLarge { cells: [100_000, 100_000, 100_000], .. }), "{e}");
        assert!(e.to_string().contains("lower the resolution"), "{e}");
    }
    // a surface far larger than the allowance passes the estimate but not the exact count
    let shells = (1..=14).fold(Field::shape(Shape::Sphere { radius: 0.05 }), |f, i| {
        let r = 0.08 * i as f64;
        let shell =
            Field::shape(Shape::Sphere { radius: r + 0.02 }).difference(Field::shape(Shape::Sphere { radius: r }), 0.0);
        f.union(shell, 0.0)
    });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 120);
    let options = MeshOptions::default().with_max_bytes(estimate_tetrahedra_memory(&grid));
    match marching_tetrahedra(&shells, &grid, Decomposition::Six, &options, None) {
        Err(PolygonizeError::TooLarge { bytes, limit, .. }) => assert!(bytes > limit),
        other => panic!("expected TooLarge, got {:?}", other.map(|m| m.triangle_count())),
    }
}

#[test]
fn bad_input_is_refused() {
    let nan = Field::shape(Shape::Sphere { radius: f64::NAN });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 8);
    for d in BOTH {
        let e = marching_tetrahedra(&nan, &grid, d, &MeshOptions::default(), None).unwrap_err();
        assert!(matches!(e, PolygonizeError::InvalidField(_)), "{e:?}");
        let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
        let e = marching_tetrahedra(&sphere, &GridSpec::cubic(Aabb::EMPTY, 8), d, &MeshOptions::default(), None);
        assert_eq!(e, Err(PolygonizeError::EmptyBounds));
        let e = marching_tetrahedra(
            &sphere,
            &GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [3, 0, 3]),
            d,
            &MeshOptions::default(),
            None,
        );
        assert!(matches!(e, Err(PolygonizeError::NoCells { .. })));
    }
}

/// A box whose faces pass through lattice points (φ = 0 there counts as inside) and a surface
/// cut open by the grid: closed in the first case, open but manifold and consistent in the second.
#[test]
fn exact_zeros_and_cut_surfaces() {
    let field = Field::shape(Shape::Box { half_extents: Vector3::new(0.5, 0.25, 0.75) });
    let grid = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [8, 8, 8]);
    let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
    let half = GridSpec::cubic(Aabb::new(Point3::new(-1.2, -1.2, 0.0), Point3::new(1.2, 1.2, 1.2)), 16);
    for d in BOTH {
        let m = mesh(&field, &grid, d);
        check_closed_outward(&m).unwrap();
        assert_eq!(m.euler_characteristic(), 2);
        let m = mesh(&sphere, &half, d);
        let r = m.edge_report();
        assert!(r.boundary > 0 && r.non_manifold == 0 && r.inconsistent == 0, "{r:?}");
        assert!(m.is_manifold());
    }
}

#[test]
fn empty_and_progress() {
    let far = Field::shape(Shape::Sphere { radius: 0.1 }).translated(Vector3::splat(5.0));
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 12);
    let calls = std::sync::Mutex::new(Vec::new());
    let progress = |done: u64, total: u64| calls.lock().unwrap().push((done, total));
    for d in BOTH {
        assert!(mesh(&far, &grid, d).is_empty());
        let sphere = Field::shape(Shape::Sphere { radius: 0.8 });
        marching_tetrahedra(&sphere, &grid, d, &MeshOptions::default(), Some(&progress)).unwrap();
    }
    let calls = calls.into_inner().unwrap();
    assert!(calls.iter().all(|&(done, total)| done <= total));
    assert!(calls.iter().filter(|&&(done, total)| done == total).count() >= 2, "each run reaches its total");
}
