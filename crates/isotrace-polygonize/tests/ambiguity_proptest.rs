//! Property test for the ambiguity rule: volumes of random values (so ambiguous faces and
//! tunnels are everywhere), at random levels and spacings, mesh to closed, manifold, outward
//! surfaces, with exactly the triangles the cell API gives each cell.

mod common;

use common::volume_mesh;
use isotrace_mesh::{check_closed, check_closed_outward};
use isotrace_polygonize::cell_triangles;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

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
        let mesh = volume_mesh(&v, [d; 3], level, [spacing.0, spacing.1, spacing.2], [0.0; 3]).unwrap();
        let check = if mesh.is_empty() { check_closed } else { check_closed_outward };
        check(&mesh).map_err(TestCaseError::fail)?;
        prop_assert_eq!(mesh.euler_characteristic() % 2, 0);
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

/// The triangles the cell API gives every cell of a C-order volume `v` of these dimensions.
fn cell_api_triangles(v: &[f32], dims: [usize; 3], level: f32) -> usize {
    let mut triangles = 0;
    for i in 0..dims[0] - 1 {
        for j in 0..dims[1] - 1 {
            for k in 0..dims[2] - 1 {
                let cell: [f32; 8] = std::array::from_fn(|c| {
                    let (x, y, z) = (k + (c & 1), j + ((c >> 1) & 1), i + ((c >> 2) & 1));
                    (level - v[(z * dims[1] + y) * dims[2] + x]).clamp(-f32::MAX, f32::MAX)
                });
                triangles += cell_triangles(&cell, 0.0).unwrap().triangles.len();
            }
        }
    }
    triangles
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// Rows longer than one 64-sample word of the engine's bit masks (crossings on and across
    /// the word boundaries), in volumes of one or several slabs: still closed, manifold, and the
    /// cell API's triangles.
    #[test]
    fn long_rows_across_mask_words_mesh_like_the_cell_api(
        nx in prop::sample::select(vec![62usize, 63, 64, 65, 66, 127, 128, 129, 130]),
        seed in any::<u64>(),
        level in -0.5f32..0.5,
        density in 0.0f64..1.0,
        nz in 1usize..40,
    ) {
        // nz × 3 random rows padded with outside, so that the mesh closes (more than 16 planes
        // cross the engine's slabs)
        let dims = [nz + 2, 5, nx + 2];
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut v = vec![level - 1.0; dims.iter().product()];
        for i in 1..=nz {
            for j in 1..4 {
                for k in 1..=nx {
                    // runs of inside samples of random lengths: crossings near and on the word ends
                    let inside = next() < density;
                    let magnitude = next() as f32;
                    v[(i * dims[1] + j) * dims[2] + k] = if inside { level + magnitude } else { level - magnitude };
                }
            }
        }
        let mesh = volume_mesh(&v, dims, level, [1.0; 3], [0.0; 3]).unwrap();
        check_closed(&mesh).map_err(TestCaseError::fail)?;
        prop_assert_eq!(mesh.triangle_count(), cell_api_triangles(&v, dims, level));
    }
}
