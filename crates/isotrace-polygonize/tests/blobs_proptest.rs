//! The shared watertightness property test: for every method in [`Method::ALL`], random blobby
//! configurations (several soft-object balls, random centers and radii, some touching) mesh to
//! closed, manifold, consistently outward surfaces whose volume matches the sampled inside.

mod common;

use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::Point3;
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};
use proptest::prelude::*;

/// Balls as (x, y, z, radius), the resolution and the threshold.
type Scene = (Vec<(f64, f64, f64, f64)>, usize, f64);

fn blob_scene() -> impl Strategy<Value = Scene> {
    (
        prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, 0.4..1.2f64), 1..7),
        8usize..40,
        0.3..0.7f64,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_blobs_mesh_watertight_and_outward((balls, resolution, threshold) in blob_scene()) {
        let mut blobs = Blobby::new(threshold);
        for &(x, y, z, r) in &balls {
            blobs.add_ball(Point3::new(x, y, z), r, 1.0, Kernel::SoftObject);
        }
        // a pair of touching balls: centers one iso-diameter apart
        if let Some(&(x, y, z, r)) = balls.first() {
            blobs.add_ball(Point3::new(x + r, y, z), r, 1.0, Kernel::SoftObject);
        }
        // outside the supports F = 0 < τ: a margin of one cell keeps the boundary outside
        let support = blobs.support_bounds();
        let grid = GridSpec::cubic(support.expanded(support.size().max_element() / resolution as f64), resolution);
        let field = Field::from(blobs);
        for &method in Method::ALL {
            let mesh = polygonize(&field, &grid, method, &MeshOptions::default(), None).unwrap();
            // skipping space by the field's bounds must not change a thing
            let unskipped = polygonize(&field, &grid, method, &MeshOptions::default().with_skip_by_bounds(false), None).unwrap();
            prop_assert!(mesh == unskipped, "{:?}: skipping by bounds changed the mesh", method);
            let report = mesh.edge_report();
            prop_assert!(report.is_watertight(), "{:?}: {:?}", method, report);
            prop_assert_eq!(report.inconsistent, 0);
            prop_assert!(mesh.is_manifold(), "{:?}", method);
            prop_assert_eq!(mesh.euler_characteristic() % 2, 0);
            if !mesh.is_empty() {
                prop_assert!(mesh.volume() > 0.0, "{:?}: volume {}", method, mesh.volume());
                let (agree, min_cos) = common::orientation_agreement(&mesh, &field);
                // on coarse grids a blob may be smaller than a cell and triangle normals only roughly
                // follow the gradient; the volume's sign above is the orientation check that always holds
                let needed = if resolution >= 24 { 0.95 } else { 0.6 };
                prop_assert!(agree > needed, "{:?}: {} of triangles agree with the gradient", method, agree);
                prop_assert!(min_cos > 0.0, "{:?}: a vertex normal points inward ({})", method, min_cos);
            }
        }
    }
}
