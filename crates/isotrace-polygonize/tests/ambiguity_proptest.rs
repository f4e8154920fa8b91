//! Property test for the ambiguity rule: volumes of random values (so ambiguous faces and
//! tunnels are everywhere), at random levels and spacings, mesh to closed, manifold, outward
//! surfaces, with exactly the triangles the cell API gives each cell.

use isotrace_polygonize::{cell_triangles, marching_cubes_volume};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_volumes_mesh_closed_and_manifold(
        n in 2usize..6,
        values in prop::collection::vec(-1.0f32..1.0, 216),
        level in -0.5f32..0.5,
        spacing in (0.2f32..2.0, 0.2f32..2.0, 0.2f32..2.0),
    ) {
        // an n³ block of the random values inside a layer below the level (outside)
        let d = n + 2;
        let mut v = vec![level - 1.0; d * d * d];
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    v[((i + 1) * d + j + 1) * d + k + 1] = values[(i * 6 + j) * 6 + k];
                }
            }
        }
        let mesh = marching_cubes_volume(&v, [d; 3], level, [spacing.0, spacing.1, spacing.2], [0.0; 3]).unwrap();
        let report = mesh.edge_report();
        prop_assert!(report.is_watertight(), "{:?}", report);
        prop_assert_eq!(report.inconsistent, 0);
        prop_assert!(mesh.is_manifold());
        prop_assert_eq!(mesh.euler_characteristic() % 2, 0);
        if !mesh.is_empty() {
            prop_assert!(mesh.volume() > 0.0, "volume {}", mesh.volume());
        }
        // the dense driver and the cell API agree on every cell's triangle count (φ = level − value)
        let mut triangles = 0;
        for i in 0..d - 1 {
            for j in 0..d - 1 {
                for k in 0..d - 1 {
                    let cell: [f32; 8] = std::array::from_fn(|c| {
                        let (x, y, z) = (k + (c & 1), j + ((c >> 1) & 1), i + ((c >> 2) & 1));
                        (level - v[(z * d + y) * d + x]).clamp(-f32::MAX, f32::MAX)
                    });
                    triangles += cell_triangles(&cell, 0.0).unwrap().triangles.len();
                }
            }
        }
        prop_assert_eq!(mesh.triangle_count(), triangles);
    }
}
