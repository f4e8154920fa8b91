//! Bad input is refused with clear errors, never a panic.

mod common;

use common::volume_mesh;
use isotrace_field::{Field, Shape};
use isotrace_geom::{Aabb, Point3, Vector3};
use isotrace_polygonize::{
    GridSpec, MeshOptions, Method, PolygonizeError, estimate_memory, marching_cubes, polygonize,
};

fn sphere() -> Field {
    Field::shape(Shape::Sphere { radius: 1.0 })
}

#[test]
fn too_large_grids_are_refused_before_allocating() {
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 100_000);
    let e = marching_cubes(&sphere(), &grid, &MeshOptions::default(), None).unwrap_err();
    let PolygonizeError::TooLarge { cells, bytes, limit } = e.clone() else { panic!("{e:?}") };
    assert_eq!(cells, [100_000; 3]);
    assert_eq!(bytes, estimate_memory(&grid));
    assert_eq!(limit, 16 << 30);
    let s = e.to_string();
    assert!(s.contains("resolution 100000") && s.contains("lower the resolution") && s.contains("16.0 GiB"), "{s}");
    // absurd counts are refused without overflowing: their cells are finer than f32 positions
    // resolve (the memory estimate saturates, `estimate_memory`'s own test)
    let grid = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [usize::MAX, usize::MAX, 2]);
    assert!(matches!(
        marching_cubes(&sphere(), &grid, &MeshOptions::default(), None),
        Err(PolygonizeError::BeyondF32 { .. })
    ));
    let grid = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [1 << 20, 1 << 20, 2]);
    assert!(matches!(
        marching_cubes(&sphere(), &grid, &MeshOptions::default(), None),
        Err(PolygonizeError::TooLarge { .. })
    ));
}

#[test]
fn the_limit_is_configurable_and_rechecked_with_the_exact_mesh() {
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 32);
    let options = MeshOptions::default().with_max_bytes(1000);
    assert!(matches!(marching_cubes(&sphere(), &grid, &options, None), Err(PolygonizeError::TooLarge { .. })));
    // just above the estimate, but a sphere filling the box needs more than the estimate allows for
    // its mesh only if it is large: here the estimate suffices
    let options = MeshOptions::default().with_max_bytes(estimate_memory(&grid));
    assert!(marching_cubes(&sphere(), &grid, &options, None).is_ok());
    // a field with a huge surface (many thin shells) passes the estimate but not the exact count
    let shells = (1..=14).fold(Field::shape(Shape::Sphere { radius: 0.05 }), |f, i| {
        let r = 0.08 * i as f64;
        let shell =
            Field::shape(Shape::Sphere { radius: r + 0.02 }).difference(Field::shape(Shape::Sphere { radius: r }), 0.0);
        f.union(shell, 0.0)
    });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 200);
    let options = MeshOptions::default().with_max_bytes(estimate_memory(&grid));
    match marching_cubes(&shells, &grid, &options, None) {
        Err(PolygonizeError::TooLarge { bytes, limit, .. }) => assert!(bytes > limit),
        other => panic!("expected TooLarge, got {:?}", other.map(|m| m.triangle_count())),
    }
}

#[test]
fn invalid_fields_are_refused_before_sampling() {
    let nan = Field::shape(Shape::Sphere { radius: f64::NAN });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 8);
    let e = marching_cubes(&nan, &grid, &MeshOptions::default(), None).unwrap_err();
    assert!(matches!(e, PolygonizeError::InvalidField(_)), "{e:?}");
    assert!(e.to_string().starts_with("invalid field: "), "{e}");
    // every method validates, and refuses a field nested past the depth limit
    let deep =
        (0..isotrace_field::MAX_DEPTH).fold(sphere(), |f, i| f.union(sphere().translated(Vector3::X * i as f64), 0.1));
    for &method in Method::ALL {
        let e = polygonize(&deep, &grid, method, &MeshOptions::default(), None).unwrap_err();
        assert!(e.to_string().contains("levels deep"), "{method:?}: {e}");
    }
}

#[test]
fn bad_grids_are_refused() {
    let options = MeshOptions::default();
    for bounds in [Aabb::EMPTY, Aabb::EVERYTHING, Aabb::around(Point3::ZERO, 0.0)] {
        let e = marching_cubes(&sphere(), &GridSpec::cubic(bounds, 8), &options, None).unwrap_err();
        assert_eq!(e, PolygonizeError::EmptyBounds);
    }
    let e = marching_cubes(&sphere(), &GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [4, 0, 4]), &options, None);
    assert!(matches!(e, Err(PolygonizeError::NoCells { cells: [4, 0, 4] })));
}

#[test]
fn bad_volumes_are_refused() {
    let ok = vec![0.0f32; 27];
    let e = volume_mesh(&ok, [3, 3, 2], 0.5, [1.0; 3], [0.0; 3]).unwrap_err();
    assert!(matches!(e, PolygonizeError::BadDims { dims: [3, 3, 2], len: 27, .. }), "{e}");
    assert!(e.to_string().contains("product"), "{e}");
    let e = volume_mesh(&ok[..9], [1, 3, 3], 0.5, [1.0; 3], [0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("at least 2"), "{e}");
    let e = volume_mesh(&ok, [usize::MAX, 3, 3], 0.5, [1.0; 3], [0.0; 3]).unwrap_err();
    assert!(matches!(e, PolygonizeError::BadDims { .. }));
    let e = volume_mesh(&ok, [3, 3, 3], f32::NAN, [1.0; 3], [0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("level"), "{e}");
    let e = volume_mesh(&ok, [3, 3, 3], 0.5, [1.0, 0.0, 1.0], [0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("spacing"), "{e}");
    let e = volume_mesh(&ok, [3, 3, 3], 0.5, [1.0; 3], [0.0, f32::INFINITY, 0.0]).unwrap_err();
    assert!(e.to_string().contains("origin"), "{e}");
    // the first NaN in C order, by its [i, j, k] index
    let mut v = vec![0.0f32; 2 * 3 * 4];
    let at = |i: usize, j: usize, k: usize| (i * 3 + j) * 4 + k;
    v[at(1, 2, 1)] = f32::NAN;
    v[at(1, 2, 3)] = f32::NAN;
    let e = volume_mesh(&v, [2, 3, 4], 0.5, [0.5, 1.0, 2.0], [1.0, 0.0, 0.0]).unwrap_err();
    assert_eq!(e, PolygonizeError::NonFinite { what: "the volume", index: [1, 2, 1], position: [1.5, 2.0, 2.0] });
}
