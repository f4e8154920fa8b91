//! Numerical extremes: the same scene at unit scale and mapped far from the origin (1e6), shrunk
//! (radii of 1e-6), grown (radii of 1e6) and with strengths of 1e-12 (the threshold alike), meshed
//! by every method and compared after mapping back to unit scale; and the cases a mesh of `f32`
//! positions cannot hold, refused with an error naming the numbers.
//!
//! Why the comparison can be tight. Fields are evaluated in `f64` (relative precision 2⁻⁵³ ≈ 1e-16):
//! at coordinates of 1e6 a point, and the difference p − c inside a kernel, err by about 1e-10,
//! and a lattice point of the mapped grid is the mapped lattice point of the unit grid to that
//! precision. φ at the mapped point is φ at the unit point (a blobby sum depends only on r² / R²;
//! a scaled distance shape scales φ by the factor, a strength scale scales it alike), so every
//! sample has the same sign and the same interpolation fraction t to about 1e-9 (samples are kept
//! in `f32`, whose relative precision 2⁻²⁴ ≈ 6e-8 is the same at 1e-12 as at 1), and therefore the
//! same triangles, index for index. What differs is the rounding of each stored position to
//! `f32`: half an ulp of its magnitude, 2⁻²⁴ · |p| (0.03 at 1e6). Mapped back, a vertex must lie
//! within that rounding of both meshes plus the `f32` interpolation error of t (2⁻²⁴ of a cell),
//! which [`tolerance`] adds up with a factor of 4 to spare.

mod common;

use common::assert_closed_outward;
use isotrace_field::{Blobby, Field, Kernel, Primitive, Shape, Skeleton};
use isotrace_geom::{Aabb, Point3, Vector3};
use isotrace_mesh::Mesh;
use isotrace_polygonize::{
    Continuation, GridSpec, MeshOptions, Method, Octree, PolygonizeError, Polygonizer, polygonize,
};

/// A map from unit-scale space to the extreme one: p ↦ offset + factor · p.
#[derive(Clone, Copy, Debug)]
struct Map {
    offset: Vector3,
    factor: f64,
}

impl Map {
    const UNIT: Map = Map { offset: Vector3::ZERO, factor: 1.0 };

    fn scaled(factor: f64) -> Self {
        Map { offset: Vector3::ZERO, factor }
    }

    fn apply(&self, p: Point3) -> Point3 {
        self.offset + self.factor * p
    }

    fn back(&self, p: Point3) -> Point3 {
        (p - self.offset) / self.factor
    }

    fn aabb(&self, b: &Aabb) -> Aabb {
        Aabb::new(self.apply(b.min), self.apply(b.max))
    }
}

/// The unit-scale blobs: a cluster of three soft-object balls and a segment (one component with
/// a handle-free peanut shape) and a ball on its own (a second component), threshold ½.
fn unit_primitives() -> Vec<Primitive> {
    let k = Kernel::SoftObject;
    vec![
        Primitive::ball(Point3::new(-0.45, 0.05, 0.0), 0.9, 1.0, k),
        Primitive::ball(Point3::new(0.35, -0.1, 0.12), 0.8, 1.0, k),
        Primitive::ball(Point3::new(0.0, 0.4, -0.2), 0.7, 0.9, k),
        Primitive::segment(Point3::new(-0.5, -0.45, 0.0), Point3::new(0.55, -0.5, 0.1), 0.5, 1.1, k),
        Primitive::ball(Point3::new(1.45, 0.7, 0.6), 0.6, 1.0, k),
    ]
}

const THRESHOLD: f64 = 0.5;

/// The blobs with every position and radius mapped and every strength and the threshold times
/// `strength` (the primitives themselves carry the extreme numbers).
fn mapped_blobs(map: Map, strength: f64) -> Field {
    let primitives = unit_primitives()
        .into_iter()
        .map(|p| {
            let skeleton = match p.skeleton {
                Skeleton::Point(c) => Skeleton::Point(map.apply(c)),
                Skeleton::Segment(a, b) => Skeleton::Segment(map.apply(a), map.apply(b)),
            };
            Primitive { skeleton, radius: p.radius * map.factor, strength: p.strength * strength, ..p }
        })
        .collect();
    Field::from(Blobby::from_primitives(THRESHOLD * strength, primitives))
}

/// A distance-shape scene: a box with a smooth-blended sphere and a capsule carved out.
fn unit_shapes() -> Field {
    let plate = Field::shape(Shape::RoundBox { half_extents: Vector3::new(1.0, 0.35, 0.8), rounding: 0.1 });
    let boss = Field::shape(Shape::Sphere { radius: 0.5 }).translated(Vector3::new(0.2, 0.4, 0.1));
    let slot = Field::shape(Shape::Capsule {
        start: Point3::new(-0.6, 0.0, -0.3),
        end: Point3::new(0.5, 0.0, 0.35),
        radius: 0.18,
    });
    plate.union(boss, 0.15).difference(slot, 0.0)
}

/// The region meshed at unit scale and its grid (a few cells of margin around both scenes).
fn unit_grid(resolution: usize) -> GridSpec {
    GridSpec::cubic(Aabb::new(Point3::new(-1.6, -1.3, -1.2), Point3::new(2.3, 1.5, 1.4)), resolution)
}

/// The unit grid mapped: the same cells over the mapped box.
fn mapped_grid(map: Map, resolution: usize) -> GridSpec {
    let unit = unit_grid(resolution);
    GridSpec::new(map.aabb(&unit.bounds), unit.cells)
}

/// How far a vertex of the mapped mesh, mapped back, may lie from the unit mesh's: the `f32`
/// rounding of each mesh's stored positions (half an ulp, 2⁻²⁴ |p|, of the largest coordinate of
/// each, the mapped one divided by the factor) and of the interpolation fraction (2⁻²⁴ of a
/// cell), times 4 (see the module page).
fn tolerance(map: Map, grid: &GridSpec) -> f64 {
    let half_ulp = 2f64.powi(-24);
    let unit = unit_grid(grid.cells[0]);
    let unit_magnitude = unit.bounds.min.abs().max(unit.bounds.max.abs()).max_element();
    let mapped_magnitude = grid.bounds.min.abs().max(grid.bounds.max.abs()).max_element() / map.factor;
    let cell = unit.cell_size().max_element();
    4.0 * half_ulp * (unit_magnitude + mapped_magnitude + cell)
}

/// Meshes `field` over `grid` with `method`.
fn mesh(field: &Field, grid: &GridSpec, method: Method) -> Result<Mesh, PolygonizeError> {
    polygonize(field, grid, method, &MeshOptions::default(), None)
}

/// Asserts that `mapped`, meshed over the mapped grid, gives the unit mesh of `unit` with every
/// method: the same triangles, each vertex within [`tolerance`] once mapped back, the same
/// normals to `f32` precision, closed and outward, with the same components.
fn assert_same_mesh(unit: &Field, mapped: &Field, map: Map, resolution: usize, what: &str) {
    let unit_grid = unit_grid(resolution);
    let grid = mapped_grid(map, resolution);
    let tolerance = tolerance(map, &grid);
    for &method in Method::ALL {
        let what = format!("{what}, {}", method.name());
        let expected = mesh(unit, &unit_grid, method).unwrap_or_else(|e| panic!("{what}: the unit scene: {e}"));
        let got = mesh(mapped, &grid, method).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(expected.triangle_count() > 500, "{what}: the unit mesh has {} triangles", expected.triangle_count());
        assert_closed_outward(&got, &what);
        assert_eq!(got.vertex_count(), expected.vertex_count(), "{what}: vertex count");
        assert_eq!(got.triangles, expected.triangles, "{what}: the triangles differ");
        let mut worst = 0.0f64;
        for (a, b) in got.positions.iter().zip(&expected.positions) {
            worst = worst.max((map.back(a.as_dvec3()) - b.as_dvec3()).abs().max_element());
        }
        assert!(worst <= tolerance, "{what}: a vertex lies {worst} from the unit mesh's (tolerance {tolerance})");
        for (a, b) in got.normals.iter().zip(&expected.normals) {
            assert!((*a - *b).abs().max_element() < 1e-5, "{what}: normal {a} against {b}");
        }
        let (c, e) = (got.components(), expected.components());
        assert_eq!(c.len(), e.len(), "{what}: components");
        for (c, e) in c.iter().zip(&e) {
            assert_eq!(c.euler_characteristic, e.euler_characteristic, "{what}: Euler characteristic");
            // a surface whose points move by at most δ changes the enclosed volume by at most area · δ
            let volume = c.volume / map.factor.powi(3);
            let slack = 2.0 * e.area * tolerance;
            assert!((volume - e.volume).abs() <= slack, "{what}: volume {volume} against {} ± {slack}", e.volume);
        }
    }
}

#[test]
fn blobs_with_tiny_and_huge_radii_mesh_as_at_unit_scale() {
    let unit = mapped_blobs(Map::UNIT, 1.0);
    for factor in [1e-6, 1e6] {
        assert_same_mesh(
            &unit,
            &mapped_blobs(Map::scaled(factor), 1.0),
            Map::scaled(factor),
            40,
            &format!("radii × {factor:e}"),
        );
    }
}

#[test]
fn blobs_of_strength_1e_minus_12_mesh_as_at_strength_1() {
    let unit = mapped_blobs(Map::UNIT, 1.0);
    for strength in [1e-12, 1e12] {
        assert_same_mesh(&unit, &mapped_blobs(Map::UNIT, strength), Map::UNIT, 40, &format!("strength × {strength:e}"));
    }
}

#[test]
fn transformed_fields_mesh_as_at_unit_scale() {
    let (blobs, shapes) = (mapped_blobs(Map::UNIT, 1.0), unit_shapes());
    for factor in [1e-6, 1e6] {
        let map = Map::scaled(factor);
        assert_same_mesh(&blobs, &blobs.clone().scaled(factor), map, 40, &format!("blobs scaled by {factor:e}"));
        assert_same_mesh(&shapes, &shapes.clone().scaled(factor), map, 40, &format!("shapes scaled by {factor:e}"));
    }
}

#[test]
fn scenes_far_from_the_origin_mesh_as_at_the_origin_when_f32_can_hold_them() {
    // a scene a thousand units across, a million from the origin: cells of about 100 units, where
    // f32 positions step by 1/16
    let map = Map { offset: Vector3::new(1e6, -1e6, 0.5e6), factor: 1e3 };
    let (blobs, shapes) = (mapped_blobs(Map::UNIT, 1.0), unit_shapes());
    assert_same_mesh(&blobs, &mapped_blobs(map, 1.0), map, 40, "blobs at 1e6");
    let far = |f: &Field| f.clone().scaled(map.factor).translated(map.offset);
    assert_same_mesh(&blobs, &far(&blobs), map, 40, "blobs translated to 1e6");
    assert_same_mesh(&shapes, &far(&shapes), map, 40, "shapes translated to 1e6");
}

#[test]
fn a_unit_scene_far_from_the_origin_is_refused_not_meshed_wrong() {
    // cells of 0.1 where f32 steps by 1/16: meshed, a fifth of the triangles were degenerate
    let map = Map { offset: Vector3::new(1e6, -1e6, 0.5e6), factor: 1.0 };
    let grid = mapped_grid(map, 40);
    for field in [mapped_blobs(map, 1.0), unit_shapes().translated(map.offset)] {
        for &method in Method::ALL {
            let e = mesh(&field, &grid, method).unwrap_err();
            assert!(matches!(e, PolygonizeError::BeyondF32 { step: 0.0625, .. }), "{}: {e:?}", method.name());
            let text = e.to_string();
            assert!(text.contains("f32") && text.contains("nearer the origin"), "{text}");
        }
    }
}

#[test]
fn the_octree_and_continuation_do_the_same_work_at_every_scale() {
    // the octree's leaf test allows for rounding relative to the field's magnitudes: an absolute
    // allowance there sampled 4% more leaves at strength 1e-12 than at strength 1
    let far = Map { offset: Vector3::new(1e6, -1e6, 0.5e6), factor: 1e3 };
    let work = |field: &Field, map: Map| {
        let grid = mapped_grid(map, 64);
        let (mut octree, mut continuation) = (Octree::new(), Continuation::new());
        octree.polygonize(field, &grid, &MeshOptions::default()).unwrap();
        continuation.polygonize(field, &grid, &MeshOptions::default()).unwrap();
        (octree.stats(), continuation.stats())
    };
    let unit = work(&mapped_blobs(Map::UNIT, 1.0), Map::UNIT);
    assert!(unit.0.evaluations < mapped_grid(Map::UNIT, 64).sample_count() / 4, "{unit:?}");
    for (what, field, map) in [
        ("strength 1e-12", mapped_blobs(Map::UNIT, 1e-12), Map::UNIT),
        ("strength 1e12", mapped_blobs(Map::UNIT, 1e12), Map::UNIT),
        ("radii 1e-6", mapped_blobs(Map::scaled(1e-6), 1.0), Map::scaled(1e-6)),
        ("radii 1e6", mapped_blobs(Map::scaled(1e6), 1.0), Map::scaled(1e6)),
        ("at 1e6", mapped_blobs(far, 1.0), far),
    ] {
        assert_eq!(work(&field, map), unit, "{what}");
    }
}
