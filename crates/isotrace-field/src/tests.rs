//! Field properties on random scenes: the support index agrees with brute force, every node's
//! gradient agrees with finite differences, and every node's value bounds are sound.

use crate::*;
use glam::{DQuat, DVec3};
use isotrace_geom::test_random::SplitMix;
use isotrace_geom::{Aabb, Point3};
use proptest::prelude::*;

fn vec3(range: f64) -> impl Strategy<Value = DVec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn kernel() -> impl Strategy<Value = Kernel> {
    prop_oneof![
        (0.5f64..12.0).prop_map(|b| Kernel::Blinn { blobbiness: b }),
        Just(Kernel::Metaball),
        Just(Kernel::SoftObject),
        Just(Kernel::Murakami),
        Just(Kernel::Cubic),
    ]
}

fn primitive() -> impl Strategy<Value = Primitive> {
    (vec3(1.0), vec3(1.0), 0.2f64..1.2, -0.6f64..1.5, kernel(), any::<bool>()).prop_map(|(a, b, r, s, k, seg)| {
        if seg { Primitive::segment(a, a + b * 0.6, r, s, k) } else { Primitive::ball(a, r, s, k) }
    })
}

fn blobby() -> impl Strategy<Value = Blobby> {
    (prop::collection::vec(primitive(), 1..24), 0.1f64..0.9).prop_map(|(p, t)| Blobby::from_primitives(t, p))
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (0.2f64..1.0).prop_map(|radius| Shape::Sphere { radius }),
        vec3(1.0).prop_map(|h| Shape::Box { half_extents: h.abs() + DVec3::splat(0.1) }),
        (vec3(1.0), 0.0f64..1.0).prop_map(|(h, t)| {
            let h = h.abs() + DVec3::splat(0.1);
            Shape::RoundBox { half_extents: h, rounding: t * h.min_element() }
        }),
        (0.3f64..1.0, 0.05f64..0.3).prop_map(|(major, minor)| Shape::Torus { major, minor }),
        (0.1f64..1.0, 0.1f64..1.0).prop_map(|(radius, half_height)| Shape::Cylinder { radius, half_height }),
        (vec3(1.0), vec3(1.0), 0.1f64..0.5).prop_map(|(start, end, radius)| Shape::Capsule { start, end, radius }),
        (vec3(1.0), -0.5f64..0.5).prop_filter_map("nonzero normal", |(n, offset)| {
            (n.length() > 0.1).then(|| Shape::Plane { normal: n.normalize(), offset })
        }),
    ]
}

fn transform() -> impl Strategy<Value = Transform> {
    (vec3(0.5), vec3(3.0), 0.5f64..2.0).prop_map(|(t, axis_angle, s)| Transform {
        translation: t,
        rotation: if axis_angle.length() > 1e-3 {
            DQuat::from_axis_angle(axis_angle.normalize(), axis_angle.length())
        } else {
            DQuat::IDENTITY
        },
        scale: s,
    })
}

fn leaf() -> impl Strategy<Value = Field> {
    prop_oneof![shape().prop_map(Field::Shape), blobby().prop_map(Field::Blobby)]
}

fn field() -> impl Strategy<Value = Field> {
    leaf().prop_recursive(3, 8, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone(), 0usize..3, prop_oneof![Just(0.0), 0.05f64..0.5]).prop_map(
                |(a, b, op, k)| {
                    match op {
                        0 => a.union(b, k),
                        1 => a.intersection(b, k),
                        _ => a.difference(b, k),
                    }
                }
            ),
            (inner, transform()).prop_map(|(c, t)| c.transformed(t)),
        ]
    })
}

/// Does the finite-difference stencil at `p` straddle a crease (where the gradient jumps)?
/// Detected as the central difference disagreeing with both one-sided differences.
fn finite_difference(f: &Field, p: Point3, h: f64) -> Option<DVec3> {
    let mut g = DVec3::ZERO;
    let v0 = f.value(p);
    for axis in 0..3 {
        let mut e = DVec3::ZERO;
        e[axis] = h;
        let (vp, vm) = (f.value(p + e), f.value(p - e));
        let (fwd, bwd) = ((vp - v0) / h, (v0 - vm) / h);
        // near a crease the one-sided slopes disagree: skip such points
        if (fwd - bwd).abs() > 1e-3 * (1.0 + fwd.abs()) {
            return None;
        }
        g[axis] = (vp - vm) / (2.0 * h);
    }
    Some(g)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// The directional slope bound holds: |dφ/ds| sampled densely along the segment (by the
    /// analytic gradient) stays under it, and it is never above the box bound of the segment.
    #[test]
    fn directional_slope_bounds_hold_along_segments(
        f in field(),
        o in vec3(2.0),
        dir in vec3(1.0),
        s0 in -0.5f64..1.0,
        len in 0.0f64..2.0,
    ) {
        prop_assume!(dir.length() > 1e-3);
        let d = dir.normalize();
        let s1 = s0 + len;
        let bound = f.directional_slope_bound(o, d, s0, s1);
        for k in 0..=200 {
            let s = s0 + len * k as f64 / 200.0;
            let slope = f.gradient(o + s * d).dot(d).abs();
            prop_assert!(slope <= bound * (1.0 + 1e-9) + 1e-9, "at s = {s}: |dφ/ds| = {slope} > {bound}");
        }
        let (a, b) = (o + s0 * d, o + s1 * d);
        let boxed = f.slope_bound(&Aabb::new(a.min(b), a.max(b)));
        prop_assert!(bound <= boxed * (1.0 + 1e-9) + 1e-12, "{bound} above the box bound {boxed}");
    }

    /// φ is constant along the segment before its support entry (exactly: sampled densely), and
    /// along all of it when there is none; and for a blobby sum the entry is the first of its
    /// primitives' (so the walk through the index stops at none too early or too late).
    #[test]
    fn phi_is_constant_before_the_support_entry(
        f in field(),
        o in vec3(2.5),
        dir in vec3(1.0),
        s0 in 0.0f64..1.0,
        len in 0.0f64..5.0,
    ) {
        prop_assume!(dir.length() > 1e-3);
        let d = dir.normalize();
        let s1 = s0 + len;
        let entry = f.support_entry(o, d, s0, s1);
        if let Some(e) = entry {
            prop_assert!(e >= s0 && e <= s1, "entry {e} outside [{s0}, {s1}]");
        }
        let until = entry.unwrap_or(s1);
        let first = f.value(o + s0 * d);
        for k in 0..=400 {
            let s = s0 + (until - s0) * k as f64 / 400.0;
            if s < until || entry.is_none() {
                let v = f.value(o + s * d);
                prop_assert!(v == first, "φ({s}) = {v}, φ({s0}) = {first}, entry {entry:?}");
            }
        }
        if let Field::Blobby(b) = &f {
            let brute = b.primitives().iter().filter_map(|p| p.support_entry(o, d, s0, s1)).min_by(f64::total_cmp);
            prop_assert_eq!(entry, brute);
        }
    }

    #[test]
    fn index_agrees_with_brute_force(b in blobby(), points in prop::collection::vec(vec3(2.5), 64)) {
        for p in points {
            let (fast, slow) = (b.sum(p), b.sum_brute_force(p));
            prop_assert!((fast - slow).abs() <= 1e-12 * (1.0 + slow.abs()), "at {p}: {fast} vs {slow}");
        }
    }

    /// Sums over the primitives reaching a box (as `range_if_reaching` finds them, in increasing
    /// order) are the index's sums to the bit at every point of the box, and the ranges are
    /// `value_range`'s.
    #[test]
    fn sums_over_reaching_lists_are_the_sums_to_the_bit(
        b in blobby(),
        center in vec3(1.5),
        half in 0.001f64..0.8,
        points in prop::collection::vec(vec3(1.0), 32),
    ) {
        let bx = Aabb::around(center, half);
        let mut ids = Vec::new();
        for (id, q) in b.primitives().iter().enumerate() {
            match q.range_if_reaching(&bx) {
                Some(range) => {
                    prop_assert_eq!(range, q.value_range(&bx));
                    ids.push(id as u32);
                }
                None => prop_assert_eq!(q.value_range(&bx), (0.0, 0.0)),
            }
        }
        // points in the box, its corners among them
        let mut inside: Vec<Point3> = points.iter().map(|&u| center + u * half).collect();
        inside.extend(bx.corners());
        let mut out = vec![0.0; inside.len()];
        b.sums_over(&ids, &inside, &mut out);
        for (p, v) in inside.iter().zip(&out) {
            prop_assert_eq!(v.to_bits(), b.sum(*p).to_bits(), "at {}", p);
            let (f, g) = b.sum_and_gradient_over(&ids, *p);
            let (f0, g0) = b.sum_and_gradient(*p);
            prop_assert_eq!(f.to_bits(), f0.to_bits());
            prop_assert_eq!(g.to_array().map(f64::to_bits), g0.to_array().map(f64::to_bits));
            prop_assert_eq!(b.gradient_over(&ids, *p).to_array().map(f64::to_bits), g0.to_array().map(f64::to_bits));
        }
    }

    #[test]
    fn gradients_agree_with_finite_differences(f in field(), points in prop::collection::vec(vec3(1.8), 48)) {
        let mut checked = 0;
        for p in points {
            let Some(fd) = finite_difference(&f, p, 1e-5) else { continue };
            let (v, g) = f.value_and_gradient(p);
            prop_assert!((v - f.value(p)).abs() < 1e-12);
            prop_assert!((g - fd).length() <= 1e-4 * (1.0 + fd.length()), "at {p}: analytic {g} vs numeric {fd}");
            checked += 1;
        }
        // most points are away from creases
        prop_assert!(checked >= 12, "only {checked} points away from creases");
    }

    #[test]
    fn value_bounds_are_sound(f in field(), center in vec3(1.5), half in 0.01f64..1.2) {
        let b = Aabb::around(center, half);
        let bound = f.value_bounds(&b);
        let slope = f.slope_bound(&b);
        let n = 7;
        let c = f.value(b.center());
        for i in 0..n { for j in 0..n { for k in 0..n {
            let t = DVec3::new(i as f64, j as f64, k as f64) / (n - 1) as f64;
            let p = b.min + (b.max - b.min) * t;
            let v = f.value(p);
            let tol = 1e-9 * (1.0 + v.abs());
            prop_assert!(v >= bound.lo - tol && v <= bound.hi + tol, "φ({p}) = {v} outside [{}, {}]", bound.lo, bound.hi);
            // the slope bound is a Lipschitz constant over the box
            prop_assert!((v - c).abs() <= slope * (p - b.center()).length() * (1.0 + 1e-9) + 1e-9,
                "slope bound {slope} broken at {p}");
        }}}
    }

    #[test]
    fn structural_box_holds_the_solid(f in field(), points in prop::collection::vec(vec3(3.0), 256)) {
        let b = f.bounding_box();
        for p in points {
            if !b.contains(p) {
                prop_assert!(f.value(p) > 0.0, "{p} is inside the solid but outside its box");
            }
        }
    }
}

#[test]
fn bounds_on_a_dense_random_box_sample() {
    // A fixed, larger scene sampled densely (the done-when criterion): 20³ points per box.
    let mut b = Blobby::new(0.5);
    let mut rng = SplitMix(12345);
    let mut rand = || rng.unit();
    for i in 0..200 {
        let c = DVec3::new(rand(), rand(), rand()) * 2.0 - 1.0;
        let k = Kernel::ALL[i % 5];
        if i % 3 == 0 {
            b.add_segment(c, c + DVec3::new(rand(), rand(), rand()) * 0.3, 0.2 + 0.2 * rand(), 1.0 - 1.5 * rand(), k);
        } else {
            b.add_ball(c, 0.2 + 0.3 * rand(), 1.0 - 1.3 * rand(), k);
        }
    }
    let f = Field::Blobby(b).difference(Field::shape(Shape::Sphere { radius: 0.4 }), 0.1);
    for _ in 0..40 {
        let center = DVec3::new(rand(), rand(), rand()) * 2.4 - 1.2;
        let half = 0.02 + 0.3 * rand();
        let bx = Aabb::around(center, half);
        let bound = f.value_bounds(&bx);
        let n = 20;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let t = DVec3::new(i as f64, j as f64, k as f64) / (n - 1) as f64;
                    let v = f.value(bx.min + (bx.max - bx.min) * t);
                    assert!(bound.contains(v) || (v - bound.lo).abs() < 1e-9 || (v - bound.hi).abs() < 1e-9);
                }
            }
        }
    }
}

#[test]
fn blobby_as_csg_operand_and_batch() {
    let mut b = Blobby::new(0.5);
    b.add_ball(DVec3::ZERO, 1.0, 1.0, Kernel::SoftObject);
    // the iso surface of one Wyvill ball with R = 1, τ = ½ is the sphere of radius ½
    let f = Field::Blobby(b.clone());
    assert!(f.value(DVec3::new(0.5, 0.0, 0.0)).abs() < 1e-12);
    assert!(f.value(DVec3::ZERO) < 0.0 && f.value(DVec3::X) > 0.0);
    // normals point outward
    assert!(f.gradient(DVec3::new(0.5, 0.0, 0.0)).x > 0.0);
    let points: Vec<DVec3> = (0..10_000).map(|i| DVec3::new(i as f64 * 1e-4, 0.1, 0.0)).collect();
    let mut out = vec![0.0; points.len()];
    b.sums(&points, &mut out);
    for (p, v) in points.iter().zip(&out) {
        assert_eq!(*v, b.sum(*p));
    }
    let mut grads = vec![DVec3::ZERO; points.len()];
    f.gradients(&points, &mut grads);
    assert_eq!(grads[77], f.gradient(points[77]));
    assert_eq!(f.surface_bounds(6).map(|s| s.max.x > 0.5 && s.max.x < 0.6), Some(true));
}

#[test]
fn validation_messages() {
    let mut b = Blobby::new(0.5);
    b.add_ball(DVec3::ZERO, -1.0, 1.0, Kernel::Cubic);
    assert!(b.validate().unwrap_err().contains("radius must be a positive"));
    let b = Blobby::new(0.0);
    assert!(b.validate().unwrap_err().contains("threshold"));
    let s = Shape::RoundBox { half_extents: DVec3::ONE, rounding: 2.0 };
    assert!(s.validate().unwrap_err().contains("rounding"));
    let f = Field::shape(Shape::Sphere { radius: f64::NAN });
    assert!(f.validate().is_err());
    // a plane makes the solid unbounded
    let plane = Field::shape(Shape::Plane { normal: DVec3::Y, offset: 0.0 });
    assert_eq!(plane.surface_bounds(4), None);
    let clipped = plane.intersection(Field::shape(Shape::Sphere { radius: 1.0 }), 0.0);
    assert!(clipped.surface_bounds(4).is_some());
}

/// A chain `levels` deep alternating smooth unions and transforms over blobby and shape leaves:
/// the costliest frames the evaluators recurse through.
fn chain(levels: usize) -> Field {
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(DVec3::ZERO, 1.0, 1.0, Kernel::SoftObject);
    let mut f = Field::from(blobs);
    for i in 1..levels {
        f = if i % 2 == 0 {
            f.union(Field::shape(Shape::Sphere { radius: 0.1 }), 0.05)
        } else {
            // a rotation each time, so that transforms do not merge
            Field::Transformed {
                transform: Transform { rotation: DQuat::from_rotation_z(0.01), ..Transform::default() },
                child: std::sync::Arc::new(f),
            }
        };
    }
    f
}

#[test]
fn a_field_at_the_depth_limit_evaluates_within_a_mebibyte_of_stack() {
    let f = chain(MAX_DEPTH);
    assert_eq!(f.size().depth, MAX_DEPTH);
    assert!(f.validate().is_ok());
    // every recursive evaluator, on a thread with half of a rayon worker's 2 MiB stack
    std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(move || {
            let b = Aabb::around(Point3::new(0.3, 0.2, 0.1), 0.4);
            let p = Point3::new(0.3, 0.2, 0.1);
            assert!(f.value(p).is_finite() && f.value_and_gradient(p).1.is_finite());
            assert!(f.value_bounds(&b).lo <= f.value(p));
            assert!(f.slope_bound(&b).is_finite());
            assert!(f.directional_slope_bound(p, DVec3::X, 0.0, 1.0).is_finite());
            assert!(f.support_entry(p, DVec3::X, 0.0, 1.0).is_some());
            assert!(f.bounding_box().is_finite() && f.surface_bounds(2).is_some());
            f.prepare();
            assert!(f.validate().is_ok());
            assert_eq!(f.clone(), f);
        })
        .unwrap()
        .join()
        .unwrap();
    let e = chain(MAX_DEPTH + 1).validate().unwrap_err();
    assert!(e.starts_with("the field nests 1001 levels deep"), "{e}");
}

#[test]
fn deep_fields_are_measured_and_dropped_without_recursion() {
    // far past the limit, on a small stack: built, measured, refused and dropped with loops
    std::thread::Builder::new()
        .stack_size(256 << 10)
        .spawn(|| {
            let mut f = Field::shape(Shape::Sphere { radius: 1.0 });
            for i in 0..200_000 {
                f = f.union(Field::shape(Shape::Sphere { radius: 0.5 }).translated(DVec3::X * i as f64), 0.0);
            }
            let size = f.size();
            assert_eq!((size.depth, size.nodes), (200_002, 600_001));
            // printed to a bounded depth, compared with a loop
            assert!(format!("{f:?}").matches("Csg").count() <= DEBUG_DEPTH);
            let copy = (0..200_000).fold(Field::shape(Shape::Sphere { radius: 1.0 }), |g, i| {
                g.union(Field::shape(Shape::Sphere { radius: 0.5 }).translated(DVec3::X * i as f64), 0.0)
            });
            assert!(f == copy && f == f.clone());
            assert!(f != copy.clone().union(Field::shape(Shape::Sphere { radius: 1.0 }), 0.0));
            assert!(f.validate().unwrap_err().contains("200002 levels deep"));
            drop(f);
        })
        .unwrap()
        .join()
        .unwrap();
}

#[test]
fn shared_nodes_are_counted_once_in_memory_and_at_every_use_for_evaluation() {
    let mut f = Field::shape(Shape::Sphere { radius: 1.0 });
    for _ in 0..40 {
        let shared = std::sync::Arc::new(f);
        f = Field::Csg { op: CsgOp::Union, smoothness: 0.0, a: shared.clone(), b: shared };
    }
    let size = f.size();
    assert_eq!((size.depth, size.nodes, size.distinct), (41, (1 << 41) - 1, 41));
    assert!(f.validate().unwrap_err().contains("2199023255551 nodes"));
    // under the limit, the shared nodes evaluate to the unshared tree's values
    let mut g = Field::shape(Shape::Sphere { radius: 1.0 });
    let mut copied = g.clone();
    for i in 0..8 {
        let shared = std::sync::Arc::new(g.translated(DVec3::X * 0.1 * i as f64));
        g = Field::Csg { op: CsgOp::Union, smoothness: 0.2, a: shared.clone(), b: shared };
        let c = copied.translated(DVec3::X * 0.1 * i as f64);
        copied = c.clone().union(c, 0.2);
    }
    assert!(g.validate().is_ok());
    assert_eq!(g.size().nodes, copied.size().nodes);
    assert!(g.size().distinct < copied.size().distinct);
    for k in 0..50 {
        let p = DVec3::new(0.1 * k as f64 - 1.0, 0.3, 0.0);
        assert_eq!(g.value_and_gradient(p), copied.value_and_gradient(p));
    }
}
