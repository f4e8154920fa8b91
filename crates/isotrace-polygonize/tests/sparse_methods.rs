//! The adaptive octree and continuation against dense marching cubes on the same grid (the same
//! mesh, vertex for vertex), what each one samples, and what each one finds or misses.

mod common;

use common::{PrimitiveSpec, assert_closed_outward, assert_same_mesh, primitive_specs};
use isotrace_field::{Blobby, Field, Kernel, Shape};
use isotrace_geom::{Aabb, Point3, Rotation, Vector3};
use isotrace_mesh::Mesh;
use isotrace_mesh::check_closed;
use isotrace_polygonize::{
    Continuation, GridSpec, MeshOptions, Octree, PolygonizeError, Polygonizer, continuation, marching_cubes, octree,
};
use proptest::prelude::*;

fn dense(field: &Field, grid: &GridSpec) -> Mesh {
    marching_cubes(field, grid, &MeshOptions::default(), None).unwrap()
}

fn blobs_of(specs: &[PrimitiveSpec], threshold: f64) -> Blobby {
    let mut blobs = Blobby::new(threshold);
    for p in specs {
        blobs.push(p.primitive());
    }
    blobs
}

fn one_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(f)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Any blobs, negative ones too, any leaf size, any brick size (small bricks: many faces
    /// between bricks, whose vertices must be shared), any grid shape: the dense mesh.
    #[test]
    fn the_octree_gives_the_dense_mesh(
        specs in primitive_specs(1..7, 0.3..1.2, 0.5..2.0, 0.25),
        threshold in 0.2..0.8f64,
        resolution in 6usize..40,
        leaf in prop::sample::select(vec![1u32, 2, 4]),
        brick in prop::sample::select(vec![4u32, 8, 64]),
    ) {
        let blobs = blobs_of(&specs, threshold);
        let support = blobs.support_bounds();
        prop_assume!(!support.is_empty());
        let grid = GridSpec::cubic(support.expanded(0.05), resolution);
        let field = Field::from(blobs);
        let expected = dense(&field, &grid);
        let mut octree = Octree::new().with_leaf_size(leaf).with_brick_size(brick);
        let mesh = octree.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
        assert_same_mesh(&mesh, &expected, "octree");
        let stats = octree.stats();
        prop_assert_eq!(stats.vertices as usize, mesh.vertex_count());
        prop_assert!(stats.surface_cells <= stats.cells_meshed);
        // each lattice point is sampled at most once per brick that holds it: the points on a face
        // between two bricks count twice
        let most: u64 = grid.cells.iter().map(|&n| (n + n.div_ceil(brick as usize)) as u64).product();
        prop_assert!(stats.evaluations <= most, "{} evaluations, {} at most", stats.evaluations, most);
        if brick >= 64 {
            prop_assert!(stats.evaluations <= grid.sample_count());
        }
        // the same buffers, reused, give the same mesh
        let again = octree.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
        prop_assert!(again == mesh);
    }

    /// Blobs strong enough that their centers are inside and larger than a cell, so that every
    /// component holds a seed's lattice point: continuation loses nothing, and gives the dense mesh.
    #[test]
    fn continuation_gives_the_dense_mesh_when_every_component_holds_a_center(
        specs in primitive_specs(1..7, 0.3..1.0, 1.0..2.0, 0.0),
        threshold in 0.3..0.9f64,
        resolution in 12usize..48,
    ) {
        let blobs = blobs_of(&specs, threshold);
        let support = blobs.support_bounds();
        // cells small enough that the lattice point nearest a center is inside its blob
        let smallest_iso = specs
            .iter()
            .filter_map(|p| p.kernel().iso_distance(p.strength, threshold, p.radius))
            .fold(f64::INFINITY, f64::min);
        prop_assume!(smallest_iso.is_finite());
        let size = support.size().max_element();
        let resolution = resolution.max((size * 3f64.sqrt() / smallest_iso * 1.1).ceil() as usize).min(96);
        let grid = GridSpec::cubic(support.expanded(size / resolution as f64), resolution);
        prop_assume!(grid.cell_size().max_element() * 3f64.sqrt() / 2.0 < smallest_iso);
        let field = Field::from(blobs);
        let expected = dense(&field, &grid);
        let mut continuation = Continuation::new();
        let mesh = continuation.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
        assert_same_mesh(&mesh, &expected, "continuation");
        let stats = continuation.stats();
        let components = mesh.connected_components() as u64;
        prop_assert!(stats.components_seeded >= 1 && stats.components_seeded <= components, "{:?}", stats);
        prop_assert_eq!(stats.seed_points, specs.iter().map(|p| if p.offset.is_some() { 3 } else { 1 }).sum::<u64>());
        prop_assert_eq!(stats.cells_visited == 0, mesh.is_empty());
        prop_assert!(stats.evaluations < grid.sample_count());
    }
}

#[test]
fn the_octree_gives_the_dense_mesh_of_shapes_and_csg() {
    // no blobby root: bounds by Field::value_bounds through CSG and transforms
    let mut blobs = Blobby::new(0.5);
    blobs.add_segment(Point3::new(-0.8, -0.2, 0.0), Point3::new(0.6, 0.4, 0.1), 0.6, 1.0, Kernel::Cubic);
    let part = Field::shape(Shape::Box { half_extents: Vector3::new(0.9, 0.6, 0.5) })
        .difference(Field::shape(Shape::Sphere { radius: 0.7 }), 0.1)
        .union(Field::shape(Shape::Torus { major: 0.6, minor: 0.15 }).rotated(Rotation::from_rotation_x(1.0)), 0.0)
        .union(Field::from(blobs).scaled(1.3), 0.05)
        .translated(Vector3::new(0.1, -0.05, 0.2));
    let grid = GridSpec::cubic(part.bounding_box().expanded(0.2), 44);
    let expected = dense(&part, &grid);
    assert_closed_outward(&expected, "dense");
    for (leaf, brick) in [(1, 64), (2, 64), (4, 64), (2, 8), (4, 4)] {
        let mesh = Octree::new()
            .with_leaf_size(leaf)
            .with_brick_size(brick)
            .polygonize(&part, &grid, &MeshOptions::default())
            .unwrap();
        assert_same_mesh(&mesh, &expected, &format!("octree, leaves of {leaf}, bricks of {brick}"));
    }
    let mesh = continuation(&part, &grid, &MeshOptions::default(), None).unwrap();
    assert_same_mesh(&mesh, &expected, "continuation");
}

#[test]
fn the_octree_samples_far_less_than_dense_and_counts_its_work() {
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(Point3::new(-0.5, 0.0, 0.0), 1.0, 1.0, Kernel::Metaball);
    blobs.add_ball(Point3::new(0.6, 0.2, 0.0), 0.8, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs);
    let grid = GridSpec::for_depth(field.bounding_box().expanded(0.05), 6).unwrap();
    assert_eq!(grid.cells[0], 64);
    let mut octree = Octree::new();
    let mesh = octree.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    assert_same_mesh(&mesh, &dense(&field, &grid), "octree");
    let s = octree.stats();
    assert!(s.evaluations * 8 < grid.sample_count(), "{s:?} vs {} samples", grid.sample_count());
    assert!(s.surface_cells <= s.cells_meshed && s.cells_meshed <= 8 * s.leaves && s.leaves < s.cells_visited);
    assert_eq!(s.vertices as usize, mesh.vertex_count());
    // without skipping every cell is meshed (the mesh is the same) and every lattice point sampled
    let options = MeshOptions::default().with_skip_by_bounds(false);
    let all = octree.polygonize(&field, &grid, &options).unwrap();
    assert!(all == mesh);
    assert_eq!(octree.stats().evaluations, grid.sample_count());
    assert_eq!(octree.stats().cells_meshed, grid.cell_count());
}

/// A corner-sign octree, the naive variant the octree must beat (test only): from coarse cells of
/// `coarse` lattice cells a side, subdivide a cell only when its eight corner samples differ in
/// sign; returns the unit cells reached.
fn corner_sign_octree(field: &Field, grid: &GridSpec, coarse: usize) -> Vec<[usize; 3]> {
    fn descend(field: &Field, grid: &GridSpec, o: [usize; 3], size: usize, out: &mut Vec<[usize; 3]>) {
        let signs: Vec<bool> = (0..8)
            .map(|c| {
                let p = [o[0] + size * (c & 1), o[1] + size * ((c >> 1) & 1), o[2] + size * (c >> 2)];
                field.value(grid.point(p[0], p[1], p[2])) <= 0.0
            })
            .collect();
        if signs.iter().all(|&s| s == signs[0]) {
            return;
        }
        if size == 1 {
            out.push(o);
            return;
        }
        let h = size / 2;
        for c in 0..8 {
            descend(field, grid, [o[0] + h * (c & 1), o[1] + h * ((c >> 1) & 1), o[2] + h * (c >> 2)], h, out);
        }
    }
    let mut out = Vec::new();
    for k in (0..grid.cells[2]).step_by(coarse) {
        for j in (0..grid.cells[1]).step_by(coarse) {
            for i in (0..grid.cells[0]).step_by(coarse) {
                descend(field, grid, [i, j, k], coarse, &mut out);
            }
        }
    }
    out
}

#[test]
fn a_blob_thinner_than_a_coarse_cell_is_found_where_corner_signs_lose_it() {
    // over [-2, 2]³ at 32 cells (h = 1/8): a large blob, and inside two coarse cells of 8 × 8 × 8
    // (side 1), missing all their corners, a small ball (iso radius 0.25, two cells) and a thin rod
    // (iso radius 0.15, about a cell, along a lattice line)
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(Point3::new(-0.6, -0.4, -0.5), 2.4, 1.0, Kernel::SoftObject);
    blobs.add_ball(Point3::new(1.5, 1.5, 1.5), 0.5, 1.0, Kernel::SoftObject);
    blobs.add_segment(Point3::new(1.2, -1.5, 1.5), Point3::new(1.8, -1.5, 1.5), 0.3, 1.0, Kernel::SoftObject);
    let field = Field::from(blobs);
    let grid = GridSpec::new(Aabb::around(Point3::ZERO, 2.0), [32, 32, 32]);
    let expected = dense(&field, &grid);
    assert_eq!(expected.connected_components(), 3);
    let mut tree = Octree::new();
    let mesh = tree.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    assert_same_mesh(&mesh, &expected, "octree");
    assert_eq!(mesh.connected_components(), 3);
    assert!(tree.stats().evaluations * 4 < grid.sample_count(), "{:?}", tree.stats());

    // the corner-sign octree finds the large blob and nothing of the small ones
    let naive = corner_sign_octree(&field, &grid, 8);
    let near = |cell: &[usize; 3], center: Point3, reach: f64| {
        (grid.point(cell[0], cell[1], cell[2]) - center).length() < reach
    };
    assert!(naive.iter().any(|c| near(c, Point3::new(-0.6, -0.4, -0.5), 2.0)));
    assert!(!naive.iter().any(|c| near(c, Point3::new(1.5, 1.5, 1.5), 0.6)), "the small ball was found");
    assert!(!naive.iter().any(|c| near(c, Point3::new(1.5, -1.5, 1.5), 0.6)), "the rod was found");
    let small = |p: &glam::Vec3| (p.as_dvec3() - Point3::new(1.5, 1.5, 1.5)).length() < 0.4;
    assert!(mesh.positions.iter().any(small), "the octree lost the small ball");
}

#[test]
fn octree_and_continuation_do_not_depend_on_the_number_of_threads() {
    let mut blobs = Blobby::new(0.4);
    for i in 0..12 {
        let t = i as f64 * 0.7;
        blobs.add_ball(Point3::new(t.cos() * 1.5, t.sin() * 1.2, (t * 0.5).sin()), 0.7, 1.0, Kernel::Murakami);
    }
    let field = Field::from(blobs);
    // large enough for the parallel paths (8 bricks of 64 cells, batches of 2048 samples)
    let grid = GridSpec::cubic(field.bounding_box().expanded(0.05), 96);
    let options = MeshOptions::default();
    let many = (octree(&field, &grid, &options, None).unwrap(), continuation(&field, &grid, &options, None).unwrap());
    let one = one_thread(|| {
        (octree(&field, &grid, &options, None).unwrap(), continuation(&field, &grid, &options, None).unwrap())
    });
    assert!(many.0 == one.0, "octree");
    assert!(many.1 == one.1, "continuation");
    assert_same_mesh(&many.0, &dense(&field, &grid), "octree");
}

/// Box minus a large sphere: the six axis rays from the center (the seed of both shapes) stay in
/// the carved-out hole, so continuation falls back on the diagonals, which reach the eight
/// corner pieces.
#[test]
fn continuation_falls_back_on_diagonal_rays() {
    let field = Field::shape(Shape::Box { half_extents: Vector3::splat(1.0) })
        .difference(Field::shape(Shape::Sphere { radius: 1.5 }), 0.0);
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 48);
    let expected = dense(&field, &grid);
    assert_eq!(expected.connected_components(), 8);
    let mut c = Continuation::new();
    let mesh = c.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    assert_same_mesh(&mesh, &expected, "continuation");
    let s = c.stats();
    assert_eq!(s.seed_points, 2);
    assert_eq!(s.rays, 2 * 26);
    assert_eq!(s.components_seeded, 8);
}

/// A slab minus a sphere leaves four corner pieces that no ray from the seeds (the common center)
/// meets: continuation misses them, as documented, and finds them from seeds given by hand.
#[test]
fn continuation_misses_what_no_ray_meets_and_extra_seeds_find_it() {
    let field = Field::shape(Shape::Box { half_extents: Vector3::new(1.0, 0.6, 0.3) })
        .difference(Field::shape(Shape::Sphere { radius: 1.05 }), 0.0);
    let grid = GridSpec::cubic(Aabb::new(Point3::new(-1.2, -0.8, -0.5), Point3::new(1.2, 0.8, 0.5)), 48);
    let expected = dense(&field, &grid);
    assert_eq!(expected.connected_components(), 4);
    let mut c = Continuation::new();
    assert!(c.polygonize(&field, &grid, &MeshOptions::default()).unwrap().is_empty());
    assert_eq!((c.stats().seed_cells, c.stats().components_seeded), (0, 0));
    let mut c = Continuation::new().with_seeds([Point3::new(0.95, 0.0, 0.0), Point3::new(-0.95, 0.0, 0.0)]);
    let mesh = c.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    assert_same_mesh(&mesh, &expected, "continuation with seeds");
    assert_eq!(c.stats().components_seeded, 4);
}

/// A hollow ball: a ray from the center crosses the inner surface, then the outer one; both are
/// found (a ray does not stop at its first sign change).
#[test]
fn continuation_finds_every_surface_a_ray_crosses() {
    let field =
        Field::shape(Shape::Sphere { radius: 1.0 }).difference(Field::shape(Shape::Sphere { radius: 0.6 }), 0.0);
    let grid = GridSpec::cubic(Aabb::around(Point3::new(0.01, 0.02, 0.03), 1.2), 40);
    let expected = dense(&field, &grid);
    assert_eq!(expected.connected_components(), 2);
    let mesh = continuation(&field, &grid, &MeshOptions::default(), None).unwrap();
    assert_same_mesh(&mesh, &expected, "continuation");
    assert_closed_outward(&mesh, "hollow ball");
}

#[test]
fn sparse_methods_refuse_bad_input() {
    let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
    let nan = Field::shape(Shape::Sphere { radius: f64::NAN });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.5), 16);
    let options = MeshOptions::default();
    for e in [octree(&nan, &grid, &options, None).unwrap_err(), continuation(&nan, &grid, &options, None).unwrap_err()]
    {
        assert!(matches!(e, PolygonizeError::InvalidField(_)), "{e:?}");
    }
    // more cells than the packed lattice keys hold
    let huge = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [1 << 20, 4, 4]);
    for e in
        [octree(&sphere, &huge, &options, None).unwrap_err(), continuation(&sphere, &huge, &options, None).unwrap_err()]
    {
        assert!(matches!(e, PolygonizeError::BadParameter { name: "cells per axis", .. }), "{e:?}");
        assert!(e.to_string().contains("1048575"), "{e}");
    }
    // invalid grids, memory limits, leaf sizes and depths
    let flat = GridSpec::new(Aabb::new(Point3::ZERO, Point3::new(1.0, 1.0, 0.0)), [4, 4, 4]);
    assert_eq!(octree(&sphere, &flat, &options, None).unwrap_err(), PolygonizeError::EmptyBounds);
    assert_eq!(continuation(&sphere, &flat, &options, None).unwrap_err(), PolygonizeError::EmptyBounds);
    let tight = MeshOptions::default().with_max_bytes(1000);
    assert!(matches!(octree(&sphere, &grid, &tight, None), Err(PolygonizeError::TooLarge { .. })));
    assert!(matches!(continuation(&sphere, &grid, &tight, None), Err(PolygonizeError::TooLarge { .. })));
    let unskipped = MeshOptions::default().with_skip_by_bounds(false);
    let big = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.5), 100_000);
    assert!(matches!(octree(&sphere, &big, &unskipped, None), Err(PolygonizeError::TooLarge { .. })));
    let e = Octree::new().with_leaf_size(3).polygonize(&sphere, &grid, &options).unwrap_err();
    assert!(matches!(e, PolygonizeError::BadParameter { name: "octree leaf size", .. }), "{e:?}");
    for brick in [2, 48, 512] {
        let e = Octree::new().with_brick_size(brick).polygonize(&sphere, &grid, &options).unwrap_err();
        assert!(matches!(e, PolygonizeError::BadParameter { name: "octree brick size", .. }), "{e:?}");
    }
    let e = GridSpec::for_depth(Aabb::around(Point3::ZERO, 1.0), 20).unwrap_err();
    assert!(e.to_string().contains("depth must be at most 19"), "{e}");
    // an empty field is no error: an empty mesh
    let nothing = Field::from(Blobby::new(0.5));
    assert!(octree(&nothing, &grid, &options, None).unwrap().is_empty());
    assert!(continuation(&nothing, &grid, &options, None).unwrap().is_empty());
}

#[test]
fn progress_is_reported_to_the_end() {
    use std::sync::Mutex;
    let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.5), 16);
    for method in [isotrace_polygonize::Method::Octree, isotrace_polygonize::Method::Continuation] {
        let seen = Mutex::new(Vec::new());
        let report = |done: u64, total: u64| seen.lock().unwrap().push((done, total));
        isotrace_polygonize::polygonize(&sphere, &grid, method, &MeshOptions::default(), Some(&report)).unwrap();
        let seen = seen.into_inner().unwrap();
        let &(done, total) = seen.last().unwrap();
        assert!(done == total && total > 0, "{method:?}: {seen:?}");
        assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0), "{method:?}: {seen:?}");
    }
}

/// Many small blobs of both signs at about the cell size: a field full of ambiguous faces and
/// tunnels, so the decider and interior vertices are exercised. The octree and continuation give
/// the dense mesh, with and without vertex refinement on the field.
#[test]
fn ambiguous_cells_interior_vertices_and_refinement_match_the_dense_mesh() {
    let mut blobs = Blobby::new(0.5);
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for n in 0..600 {
        let c = Point3::new(rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0);
        let strength = if n % 2 == 0 { -1.0 } else { 1.0 };
        blobs.add_ball(c, 0.1 + 0.1 * rnd(), strength, Kernel::SoftObject);
    }
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.3), 24);
    // the cells with ambiguous faces, and the interior vertices, by the public cell API
    let (mut ambiguous, mut interior) = (0, 0);
    let n = grid.samples();
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                let phi: [f32; 8] = std::array::from_fn(|c| {
                    field.value(grid.point(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))) as f32
                });
                let cell = isotrace_polygonize::cell_triangles(&phi, 0.0).unwrap();
                ambiguous += (cell.ambiguous_faces() != 0) as usize;
                interior += cell.interior.len();
            }
        }
    }
    assert!(ambiguous > 0 && interior > 0, "the field should have ambiguous cells and tunnels");
    for refine in [None, Some(isotrace_polygonize::Refinement::default())] {
        let options = MeshOptions::default().with_refinement(refine);
        let expected = marching_cubes(&field, &grid, &options, None).unwrap();
        check_closed(&expected).unwrap();
        for (leaf, brick) in [(1, 64), (2, 64), (4, 64), (1, 4), (2, 8)] {
            let mesh =
                Octree::new().with_leaf_size(leaf).with_brick_size(brick).polygonize(&field, &grid, &options).unwrap();
            assert_same_mesh(&mesh, &expected, &format!("octree, leaves of {leaf}, bricks of {brick}, {refine:?}"));
        }
        let mesh = continuation(&field, &grid, &options, None).unwrap();
        assert_same_mesh(&mesh, &expected, &format!("continuation, {refine:?}"));
    }
}
