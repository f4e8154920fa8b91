//! The shared property test of every polygonizer in [`Method::ALL`]: random blobby configurations
//! (balls and segments, every kernel, negative strengths, touching and near-touching pairs) mesh
//! to watertight, manifold, outward surfaces with the right number of components.
//!
//! The right number of components comes from the lattice itself, not from another polygonizer:
//! see [`common::ExpectedComponents`]. A closed, consistent mesh of the lattice separates the
//! inside and outside components of its samples, one surface between each adjacent pair, and
//! regions and surfaces form a tree, so there are (inside + outside components − 1) surfaces.
//! Methods differ only in how they connect diagonal neighbours (marching cubes with this table:
//! inside by 6-connectivity, outside by 18; tetrahedra: along their diagonals), so the count is
//! exact wherever 6- and 26-connectivity agree on both sides (robust topology, most random
//! scenes: [`most_random_scenes_have_robust_topology`]) and bounded by them elsewhere.
//!
//! Continuation meshes only the surfaces its seeds reach (its module page): the count is checked
//! as for the others where every inside component holds a seed's lattice point and the outside is
//! one piece (most scenes, also checked); elsewhere its mesh must be whole components of the dense
//! marching cubes mesh (a random scene found a sliver of a segment barely above the threshold that
//! no seed reaches).

mod common;

use common::{ExpectedComponents, PrimitiveSpec, boundary_is_outside, primitive_specs};
use isotrace_field::{Blobby, Field};
use isotrace_geom::{Point3, Vector3};
use isotrace_mesh::check_closed;
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize, seed_points};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{TestCaseError, TestRunner};

/// A random scene: primitives, the threshold, the resolution, and a partner for the first
/// positive ball at `gap` (relative) beyond touching, in direction `direction`.
#[derive(Clone, Debug)]
struct Scene {
    primitives: Vec<PrimitiveSpec>,
    threshold: f64,
    resolution: usize,
    gap: f64,
    direction: [f64; 3],
}

fn scene() -> impl Strategy<Value = Scene> {
    (
        primitive_specs(1..6, 0.4..1.2, 0.5..2.0, 0.2),
        0.2..0.8f64,
        8usize..33,
        prop::sample::select(vec![-0.05, 0.0, 0.01, 0.05, 0.2]),
        prop::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|(primitives, threshold, resolution, gap, direction)| Scene {
            primitives,
            threshold,
            resolution,
            gap,
            direction,
        })
}

impl Scene {
    fn field(&self) -> Blobby {
        let mut blobs = Blobby::new(self.threshold);
        for p in &self.primitives {
            blobs.push(p.primitive());
        }
        // a partner for the first positive ball, touching (its iso-sphere tangent) or nearly
        let ball = self.primitives.iter().find(|p| p.offset.is_none() && p.strength > 0.0);
        let direction = Vector3::from_array(self.direction).try_normalize().unwrap_or(Vector3::X);
        if let Some(b) = ball
            && let Some(d) = b.kernel().iso_distance(b.strength, self.threshold, b.radius)
        {
            let mut partner = b.primitive();
            partner.skeleton =
                isotrace_field::Skeleton::Point(Point3::from_array(b.a) + direction * (2.0 * d * (1.0 + self.gap)));
            blobs.push(partner);
        }
        blobs
    }

    fn grid(&self, blobs: &Blobby) -> Option<GridSpec> {
        // outside the positive supports F ≤ 0 < τ: one cell of margin keeps the boundary outside
        let support = blobs.support_bounds();
        (!support.is_empty()).then(|| {
            GridSpec::cubic(support.expanded(support.size().max_element() / self.resolution as f64), self.resolution)
        })
    }
}

/// Checks every method on one scene (the property below, and the fixed cases after it).
fn check_scene(scene: &Scene) -> Result<(), TestCaseError> {
    let blobs = scene.field();
    let Some(grid) = scene.grid(&blobs) else { return Ok(()) };
    let field = Field::from(blobs);
    prop_assert!(boundary_is_outside(&field, &grid));
    let expected = ExpectedComponents::of(&field, &grid);
    // continuation meshes the surfaces its seeds reach (its module page): all of them when
    // every inside component holds a seed's lattice point and the outside is one piece; else
    // some whole components of the dense mesh
    let seeded = common::seeds_reach_every_surface(&field, &grid, &seed_points(&field));
    let dense = polygonize(&field, &grid, Method::MarchingCubes, &MeshOptions::default(), None).unwrap();
    for &method in Method::ALL {
        let mesh = polygonize(&field, &grid, method, &MeshOptions::default(), None).unwrap();
        // skipping space by the field's bounds must not change a thing
        let unskipped =
            polygonize(&field, &grid, method, &MeshOptions::default().with_skip_by_bounds(false), None).unwrap();
        prop_assert!(mesh == unskipped, "{:?}: skipping by bounds changed the mesh", method);
        if let Err(problem) = check_closed(&mesh) {
            return Err(TestCaseError::fail(format!("{method:?}: {problem}")));
        }
        prop_assert_eq!(mesh.euler_characteristic() % 2, 0);
        let components = mesh.connected_components();
        if method == Method::Continuation && !seeded {
            let (all, some) = (common::canonical_triangles(&dense), common::canonical_triangles(&mesh));
            prop_assert!(
                some.iter().all(|t| all.binary_search(t).is_ok()),
                "continuation: triangles the dense mesh lacks"
            );
            prop_assert!(components <= dense.connected_components(), "continuation: {} components", components);
        } else {
            prop_assert!(
                expected.admits(components),
                "{:?}: {} components, expected {:?}",
                method,
                components,
                expected
            );
        }
        if !mesh.is_empty() {
            prop_assert!(mesh.volume() > 0.0, "{:?}: volume {}", method, mesh.volume());
            // only where the grid resolves the surface can a triangle follow the gradient (see
            // `resolved_orientation_agreement`): components thinner than two cells, such as a
            // segment whose strength barely exceeds the threshold, are checked by the closedness
            // and volume above
            // and below 24 cells a side, a tetrahedral split leans enough triangles of even
            // resolved blobs (about 0.95 of the area seen at 14) that only the volume's sign is kept
            let (agree, min_cos) =
                common::resolved_orientation_agreement(&mesh, &field, grid.cell_size().max_element());
            if scene.resolution >= 24 {
                prop_assert!(agree > 0.95, "{:?}: {} of the resolved area agrees with the gradient", method, agree);
            }
            prop_assert!(min_cos > 0.0, "{:?}: a vertex normal points inward ({})", method, min_cos);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn every_method_meshes_random_blobs_closed_outward_with_the_right_components(scene in scene()) {
        check_scene(&scene)?;
    }
}

/// One segment whose strength barely exceeds the threshold, on a diagonal: a closed tube about a
/// fifth of a cell thick whose axis-aligned extent spans the grid. Its triangles cannot follow
/// the gradient (about 0.8 of the area agrees, by method), which the check used to demand of any
/// mesh wider than four cells, so about one run in eleven failed; it is now exempt by its
/// thickness, and checked for being closed, manifold and of positive volume.
#[test]
fn a_thin_diagonal_sliver_is_checked_for_closedness_not_orientation() {
    let sliver = |offset: [f64; 3], strength: f64, threshold: f64| Scene {
        primitives: vec![PrimitiveSpec {
            a: [0.0; 3],
            offset: Some(offset),
            radius: 0.4,
            strength,
            kernel: 0,
            blobbiness: 2.0,
        }],
        threshold,
        resolution: 24,
        gap: -0.05,
        direction: [0.0; 3],
    };
    // the case of the issue, and the one a random run shrank to
    for scene in [
        sliver([-0.8, -0.56, 0.32], 0.6330, 0.6275),
        sliver([0.6633825872103257, -0.6616694783844738, -0.5640825909903311], 0.6968264616654475, 0.6870345338427211),
    ] {
        let blobs = scene.field();
        let grid = scene.grid(&blobs).unwrap();
        let field = Field::from(blobs);
        let mesh = polygonize(&field, &grid, Method::MarchingCubes, &MeshOptions::default(), None).unwrap();
        // a real sliver: closed, and its triangles do not follow the gradient
        assert!(!mesh.is_empty());
        check_closed(&mesh).unwrap();
        let (whole, _) = common::orientation_agreement(&mesh, &field);
        assert!(whole < 0.95, "{whole}");
        let thickness = 3.0 * mesh.volume() / mesh.area();
        assert!(thickness < grid.cell_size().max_element(), "{thickness}");
        check_scene(&scene).unwrap();
    }
}

/// The orientation check is a real one: on most random scenes at resolution 24 and above, some
/// component is resolved, and a mesh with its triangles reversed on it fails.
#[test]
fn the_resolved_orientation_check_sees_most_scenes() {
    let mut runner = TestRunner::deterministic();
    let strategy = scene();
    let (mut meshed, mut checked) = (0, 0);
    for _ in 0..64 {
        let scene = strategy.new_tree(&mut runner).unwrap().current();
        let blobs = scene.field();
        let Some(grid) = scene.grid(&blobs) else { continue };
        if scene.resolution < 24 {
            continue;
        }
        let field = Field::from(blobs);
        let mut mesh = polygonize(&field, &grid, Method::MarchingCubes, &MeshOptions::default(), None).unwrap();
        if mesh.is_empty() {
            continue;
        }
        meshed += 1;
        let cell = grid.cell_size().max_element();
        let resolved = mesh.components().iter().any(|c| 3.0 * c.volume.abs() >= 2.0 * cell * c.area);
        if resolved {
            checked += 1;
            mesh.reverse_orientation();
            assert!(common::resolved_orientation_agreement(&mesh, &field, cell).0 < 0.05);
        }
    }
    assert!(meshed >= 10 && checked * 4 >= meshed * 3, "{checked} of {meshed} meshes have a resolved component");
}

/// The component check above is exact only for scenes of robust topology: make sure those are
/// most of the scenes it sees, so that it is a real test.
#[test]
fn most_random_scenes_have_robust_topology() {
    let mut runner = TestRunner::deterministic();
    let strategy = scene();
    let (mut meshed, mut exact, mut seeded) = (0, 0, 0);
    for _ in 0..64 {
        let scene = strategy.new_tree(&mut runner).unwrap().current();
        let blobs = scene.field();
        let Some(grid) = scene.grid(&blobs) else { continue };
        let field = Field::from(blobs);
        let expected = ExpectedComponents::of(&field, &grid);
        if expected.at_most == 0 {
            continue;
        }
        meshed += 1;
        exact += expected.is_exact() as usize;
        seeded += common::seeds_reach_every_surface(&field, &grid, &seed_points(&field)) as usize;
    }
    assert!(meshed >= 40, "{meshed} of 64 scenes have a surface");
    assert!(exact * 4 >= meshed * 3, "only {exact} of {meshed} scenes have robust topology");
    // and continuation's count is checked exactly in most of them
    assert!(seeded * 4 >= meshed * 3, "only {seeded} of {meshed} scenes have every surface reached by the seeds");
}
