//! `marching_cubes_volume` on numpy-style volumes (C order, k fastest), checked against analytic
//! shapes, with scikit-image's conventions: vertices at (i, j, k) · spacing + origin, the object
//! where values exceed the level, triangles and normals toward decreasing values.

mod common;

use common::{radial_error, volume_mesh};
use isotrace_geom::Point3;
use isotrace_mesh::check_closed;
use std::f64::consts::PI;

/// A volume of `f(x, y, z)` sampled at origin + (i, j, k) · spacing, in C order.
fn volume(dims: [usize; 3], spacing: [f32; 3], origin: [f32; 3], f: impl Fn(f64, f64, f64) -> f64) -> Vec<f32> {
    let mut v = Vec::with_capacity(dims.iter().product());
    for i in 0..dims[0] {
        for j in 0..dims[1] {
            for k in 0..dims[2] {
                let [x, y, z] = [(0, i), (1, j), (2, k)].map(|(d, n)| origin[d] as f64 + n as f64 * spacing[d] as f64);
                v.push(f(x, y, z) as f32);
            }
        }
    }
    v
}

#[test]
fn sphere_density_volume() {
    // like numpy: r = sqrt(x² + y² + z²) on a grid; the object is 1 − r ≥ 0.2, the ball of radius 0.8
    let (dims, spacing, origin) = ([41, 41, 41], [0.05f32; 3], [-1.0f32; 3]);
    let v = volume(dims, spacing, origin, |x, y, z| 1.0 - (x * x + y * y + z * z).sqrt());
    let m = volume_mesh(&v, dims, 0.2, spacing, origin).unwrap();
    check_closed(&m).unwrap();
    assert_eq!(m.euler_characteristic(), 2);
    assert!(radial_error(&m, Point3::ZERO, 0.8) < 0.5 * 0.05);
    let exact = 4.0 / 3.0 * PI * 0.8f64.powi(3);
    assert!((m.volume() / exact - 1.0).abs() < 0.01, "{} vs {exact}", m.volume());
    for (p, n) in m.positions.iter().zip(&m.normals) {
        assert!(n.dot(p.normalize()) > 0.99, "descent normals point outward here");
    }
}

#[test]
fn distance_volume_faces_decreasing_values() {
    // a plain distance volume: "the object" (values ≥ level) is the outside, so the mesh faces the center
    let (dims, spacing, origin) = ([30, 30, 30], [0.07f32; 3], [-1.0f32; 3]);
    let v = volume(dims, spacing, origin, |x, y, z| (x * x + y * y + z * z).sqrt());
    let m = volume_mesh(&v, dims, 0.7, spacing, origin).unwrap();
    check_closed(&m).unwrap();
    assert!(m.volume() < 0.0);
    for (p, n) in m.positions.iter().zip(&m.normals) {
        assert!(n.dot(p.normalize()) < -0.99);
    }
}

/// An off-center ellipsoid with different extents, spacings and sizes per axis: catches any mix-up
/// between array axes and x, y, z.
#[test]
fn anisotropic_ellipsoid_lands_where_it_should() {
    let (dims, spacing, origin) = ([50, 34, 23], [0.04f32, 0.05, 0.09], [-1.0f32, -0.8, -1.0]);
    let (c, r) = ([0.1, -0.05, 0.02], [0.8, 0.6, 0.9]);
    let f = move |x: f64, y: f64, z: f64| {
        let q = ((x - c[0]) / r[0]).powi(2) + ((y - c[1]) / r[1]).powi(2) + ((z - c[2]) / r[2]).powi(2);
        1.0 - q
    };
    let v = volume(dims, spacing, origin, f);
    let m = volume_mesh(&v, dims, 0.0, spacing, origin).unwrap();
    check_closed(&m).unwrap();
    let b = m.bounds();
    for d in 0..3 {
        assert!((b.min[d] - (c[d] - r[d])).abs() < spacing[d] as f64, "axis {d}: {b:?}");
        assert!((b.max[d] - (c[d] + r[d])).abs() < spacing[d] as f64, "axis {d}: {b:?}");
    }
    for p in &m.positions {
        let p = p.as_dvec3();
        assert!(f(p.x, p.y, p.z).abs() < 0.1, "{p} is off the surface");
    }
    let exact = 4.0 / 3.0 * PI * r[0] * r[1] * r[2];
    assert!((m.volume() / exact - 1.0).abs() < 0.02, "{} vs {exact}", m.volume());
}

#[test]
fn infinite_values_are_treated_as_very_large() {
    let (dims, spacing, origin) = ([12, 12, 12], [0.2f32; 3], [-1.1f32; 3]);
    let mut v = volume(dims, spacing, origin, |x, y, z| 0.8 - (x * x + y * y + z * z).sqrt());
    let center = (6 * 12 + 6) * 12 + 6;
    v[center] = f32::INFINITY;
    v[0] = f32::NEG_INFINITY;
    let m = volume_mesh(&v, dims, 0.0, spacing, origin).unwrap();
    check_closed(&m).unwrap();
    assert!(m.positions.iter().all(|p| p.is_finite()));
    assert!(m.normals.iter().all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-4));
}

#[test]
fn flat_plateaus_get_unit_normals() {
    // a step volume: central differences vanish along some edges; normals fall back and stay unit
    let dims = [8, 8, 8];
    let v = volume(dims, [1.0; 3], [0.0; 3], |x, y, z| {
        if (2.0..=5.0).contains(&x) && (2.0..=5.0).contains(&y) && (2.0..=5.0).contains(&z) { 1.0 } else { 0.0 }
    });
    let m = volume_mesh(&v, dims, 0.5, [1.0; 3], [0.0; 3]).unwrap();
    check_closed(&m).unwrap();
    // the level-½ surface of a 4 × 4 × 4 block of ones: a 4³ cube with chamfered edges and corners
    assert!((m.volume() - 176.0 / 3.0).abs() < 1e-4, "{}", m.volume());
    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
}

/// Values alternating along the first axis have zero central differences at every interior
/// sample: those vertices take the average normal of their triangles instead.
#[test]
fn zero_gradients_fall_back_to_triangle_normals() {
    let dims = [7, 4, 5];
    let v = volume(dims, [1.0; 3], [0.0; 3], |x, _, _| (x as i64 % 2) as f64);
    let m = volume_mesh(&v, dims, 0.5, [1.0; 3], [0.0; 3]).unwrap();
    assert!(!m.is_empty());
    let mut by_faces = m.clone();
    by_faces.compute_normals();
    for ((p, n), f) in m.positions.iter().zip(&m.normals).zip(&by_faces.normals) {
        assert!((n.length() - 1.0).abs() < 1e-5, "{n} at {p}");
        assert!(n.dot(*f) > 0.99, "{n} vs the triangles' {f} at {p}");
        // toward decreasing values: +x from an odd (1) sample, −x from an even (0) one
        let from_odd = (p.x.floor() as i64) % 2 == 1;
        assert_eq!(n.x > 0.0, from_odd, "{n} at {p}");
    }
}
