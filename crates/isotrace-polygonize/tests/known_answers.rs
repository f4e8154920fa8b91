//! Known answers for every method in [`Method::ALL`]: a sphere's area and volume converge to the
//! analytic ones as h² (h the cell size), for a signed distance and for a soft-object ball; a
//! closed ring of segments has genus 1.

mod common;

use common::assert_closed_outward;
use isotrace_field::{Blobby, Field, Kernel, Shape};
use isotrace_geom::{Aabb, Point3, Rotation, Vector3};
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};
use std::f64::consts::PI;

/// The least-squares slope of log(error) against log(h).
fn convergence_order(h: &[f64], error: &[f64]) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = h.iter().zip(error).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Meshes a sphere of `radius` around `center` at three resolutions with every method and checks
/// that the relative errors of area and volume stay below `constant · (h / radius)²` and fall as
/// h² (a fitted order between 1.6 and 2.6).
fn check_sphere(field: &Field, center: Point3, radius: f64, constant: f64) {
    let (area, volume) = (4.0 * PI * radius * radius, 4.0 / 3.0 * PI * radius.powi(3));
    for &method in Method::ALL {
        let (mut hs, mut area_errors, mut volume_errors) = (Vec::new(), Vec::new(), Vec::new());
        for resolution in [12, 24, 48] {
            let grid = GridSpec::cubic(Aabb::around(center, 1.25 * radius), resolution);
            let h = grid.cell_size().max_element();
            let mesh = polygonize(field, &grid, method, &MeshOptions::default(), None).unwrap();
            assert_closed_outward(&mesh, method.name());
            assert_eq!(mesh.euler_characteristic(), 2, "{}", method.name());
            let (ea, ev) = ((mesh.area() / area - 1.0).abs(), (mesh.volume() / volume - 1.0).abs());
            let bound = constant * (h / radius).powi(2);
            assert!(
                ea < bound && ev < bound,
                "{} at h = {h}: area error {ea}, volume error {ev}, bound {bound}",
                method.name()
            );
            hs.push(h);
            area_errors.push(ea);
            volume_errors.push(ev);
        }
        for (what, errors) in [("area", &area_errors), ("volume", &volume_errors)] {
            let order = convergence_order(&hs, errors);
            assert!(
                (1.6..2.6).contains(&order),
                "{}: the {what} error falls as h^{order:.2}: {errors:?}",
                method.name()
            );
        }
    }
}

#[test]
fn a_signed_distance_sphere_converges_as_h_squared() {
    // marching cubes measured 0.31 h² (area) and 0.60 h² (volume)
    let center = Point3::new(0.1, -0.2, 0.05);
    check_sphere(&Field::shape(Shape::Sphere { radius: 1.0 }).translated(center), center, 1.0, 1.5);
}

#[test]
fn a_soft_object_ball_converges_as_h_squared() {
    // Wyvill's kernel is ½ at R/2: with R = 1.6 and τ = ½ the surface is the sphere of radius 0.8
    let center = Point3::new(-0.05, 0.12, 0.3);
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(center, 1.6, 1.0, Kernel::SoftObject);
    check_sphere(&Field::from(blobs), center, 0.8, 1.5);
}

#[test]
fn a_ring_of_segments_has_genus_one() {
    // a closed polygon of 8 segments, radius 1, in a tilted plane; tubes of iso radius 0.2
    let rotation = Rotation::from_rotation_x(0.5) * Rotation::from_rotation_z(0.2);
    let corner = |i: usize| {
        let t = 2.0 * PI * i as f64 / 8.0;
        Point3::new(0.03, -0.02, 0.01) + rotation * Vector3::new(t.cos(), t.sin(), 0.0)
    };
    let mut blobs = Blobby::new(0.5);
    for i in 0..8 {
        blobs.add_segment(corner(i), corner(i + 1), 0.4, 1.0, Kernel::SoftObject);
    }
    let field = Field::from(blobs);
    for resolution in [24, 40] {
        let grid = GridSpec::cubic(field.bounding_box().expanded(0.05), resolution);
        for &method in Method::ALL {
            let mesh = polygonize(&field, &grid, method, &MeshOptions::default(), None).unwrap();
            let what = format!("{} at resolution {resolution}", method.name());
            assert_closed_outward(&mesh, &what);
            assert_eq!(mesh.connected_components(), 1, "{what}");
            assert_eq!(mesh.euler_characteristic(), 0, "{what}: genus {}", (2 - mesh.euler_characteristic()) / 2);
        }
    }
}
