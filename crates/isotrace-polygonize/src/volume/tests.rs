//! The volume front end and engine: scikit-image's options, every cell case and pair of cases,
//! random volumes against the per-cell API, slab boundaries, memory limits.

use super::*;
use crate::grid::{bookkeeping_bytes, mesh_allowance};
use glam::Vec3;
use isotrace_geom::test_random::SplitMix;
use isotrace_mesh::{check_closed, check_closed_outward};
use std::collections::HashMap;

/// The mesh of `values` at `level` with the default options (a level outside the data's range
/// allowed: it meshes to nothing).
fn mesh_at(values: &[f32], dims: [usize; 3], level: f64) -> Mesh {
    let options = VolumeOptions { level: Some(level), allow_level_outside_range: true, ..VolumeOptions::default() };
    marching_cubes_volume(values, dims, &options).unwrap().mesh
}

/// A C-order volume from a function of the array index.
fn volume(dims: [usize; 3], mut f: impl FnMut(f32, f32, f32) -> f32) -> Vec<f32> {
    let mut v = Vec::with_capacity(dims.iter().product());
    for i in 0..dims[0] {
        for j in 0..dims[1] {
            for k in 0..dims[2] {
                v.push(f(i as f32, j as f32, k as f32));
            }
        }
    }
    v
}

fn ball(dims: [usize; 3], c: [f32; 3]) -> Vec<f32> {
    volume(dims, |i, j, k| ((i - c[0]).powi(2) + (j - c[1]).powi(2) + (k - c[2]).powi(2)).sqrt())
}

/// The f32 threshold classifies every f32 exactly as the f64 level does.
#[test]
fn the_f32_threshold_agrees_with_the_f64_level() {
    for level in [0.45f64, 0.5, -3.25, 1e-40, 0.0, 1e30, f32::MAX as f64 * 0.999] {
        for strict in [false, true] {
            let l = Level::new(level, strict);
            let from = l.from;
            let near = [from.next_down().next_down(), from.next_down(), from, from.next_up(), level as f32];
            for v in near {
                let inside = if strict { v as f64 > level } else { v as f64 >= level };
                assert_eq!(l.inside(v), inside, "level {level}, strict {strict}, v {v}");
                assert_eq!(l.phi(v) <= 0.0, inside, "level {level}, strict {strict}, v {v}");
            }
        }
    }
    // no finite f32 is above f32::MAX: only +inf is inside
    let l = Level::new(f32::MAX as f64, true);
    let inside: Vec<(bool, bool)> =
        [0.0f32, f32::INFINITY, 1.0, f32::MAX].iter().map(|&v| (l.inside(v), l.phi(v) <= 0.0)).collect();
    assert_eq!(inside, [(false, false), (true, true), (false, false), (false, false)]);
}

#[test]
fn facing_increasing_reverses_every_triangle() {
    let dims = [10, 10, 10];
    let v = ball(dims, [4.5, 4.4, 4.6]);
    let dec = marching_cubes_volume(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::default() }).unwrap();
    let inc = marching_cubes_volume(
        &v,
        dims,
        &VolumeOptions { level: Some(3.0), facing: Facing::Increasing, ..VolumeOptions::default() },
    )
    .unwrap();
    // the distance grows outward: facing decreasing values means facing in (negative volume)
    assert!(dec.mesh.volume() < 0.0 && inc.mesh.volume() > 0.0);
    let reversed: Vec<[u32; 3]> = dec.mesh.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
    assert_eq!(reversed, inc.mesh.triangles);
    assert_eq!(dec.mesh.normals, inc.mesh.normals);
}

#[test]
fn level_defaults_to_the_middle_and_is_checked_against_the_range() {
    let dims = [6, 6, 6];
    let v = volume(dims, |i, _, _| 2.0 + i);
    let out = marching_cubes_volume(&v, dims, &VolumeOptions::default()).unwrap();
    assert_eq!(out.level, 4.5);
    assert!(out.mesh.positions.iter().all(|p| (p.x - 2.5).abs() < 1e-6));
    let e =
        marching_cubes_volume(&v, dims, &VolumeOptions { level: Some(8.0), ..VolumeOptions::default() }).unwrap_err();
    assert_eq!(e, PolygonizeError::LevelOutsideRange { level: 8.0, min: 2.0, max: 7.0 });
    assert!(e.to_string().contains("outside [2, 7]"), "{e}");
    // the ends of the range are allowed (and give nothing to mesh at the top)
    let top = marching_cubes_volume(&v, dims, &VolumeOptions { level: Some(7.0), ..VolumeOptions::skimage() }).unwrap();
    assert!(top.mesh.is_empty());
}

#[test]
fn infinite_and_enormous_samples_give_finite_vertices_and_unit_normals() {
    // an edge from an infinite sample to a finite one crosses every finite level at the finite
    // end (the interpolation was ∞ / ∞, NaN); two infinite ends, halfway
    let dims = [2, 2, 2];
    for (corner, other) in
        [(f32::INFINITY, 0.0), (f32::NEG_INFINITY, 1.0), (3e38, 0.0), (-3e38, 1.0), (f32::INFINITY, f32::NEG_INFINITY)]
    {
        let mut v = vec![other; 8];
        v[0] = corner;
        let options = VolumeOptions { level: Some(0.5), ..VolumeOptions::skimage() };
        let out = marching_cubes_volume(&v, dims, &options).unwrap();
        assert_eq!(out.mesh.positions.len(), 3, "{corner}");
        for (p, n) in out.mesh.positions.iter().zip(&out.mesh.normals) {
            assert!(p.is_finite() && p.min_element() >= 0.0 && p.max_element() <= 1.0, "{corner}: {p}");
            // (a gradient sum past f32's range was normalized to 0, not 1)
            assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-6, "{corner}: {n}");
        }
        if corner.is_infinite() && other.is_finite() {
            // every vertex at the finite end of its edge: one unit from the corner
            assert!(out.mesh.positions.iter().all(|p| p.length() == 1.0), "{:?}", out.mesh.positions);
        }
    }
}

#[test]
fn bad_input_is_refused() {
    let dims = [3, 3, 3];
    let mut v = vec![0.0f32; 27];
    v[(2 * 3 + 1) * 3] = 1.0;
    let ok = VolumeOptions::default();
    let mask = [true; 26];
    let cases = [
        VolumeOptions { step: 0, ..ok.clone() },
        VolumeOptions { mask: Some(&mask), ..ok.clone() },
        VolumeOptions { level: Some(f64::NAN), ..ok.clone() },
        VolumeOptions { spacing: [1.0, -1.0, 1.0], ..ok.clone() },
        VolumeOptions { origin: [f32::INFINITY, 0.0, 0.0], ..ok.clone() },
    ];
    for o in &cases {
        assert!(matches!(marching_cubes_volume(&v, dims, o), Err(PolygonizeError::BadParameter { .. })), "{o:?}");
    }
    v[(3 + 2) * 3 + 1] = f32::NAN; // [1, 2, 1]
    v[(2 * 3 + 2) * 3 + 2] = f32::NAN;
    // found first (no level) or in the rows' scan (a level): the same first NaN
    for level in [None, Some(0.5)] {
        let e = marching_cubes_volume(&v, dims, &VolumeOptions { level, ..ok.clone() }).unwrap_err();
        assert!(matches!(e, PolygonizeError::NonFinite { index: [1, 2, 1], .. }), "{e}");
    }
    assert!(matches!(marching_cubes_volume(&v[..18], [2, 3, 3], &ok), Err(PolygonizeError::NonFinite { .. })));
    assert!(matches!(marching_cubes_volume(&v, [1, 3, 9], &ok), Err(PolygonizeError::BadDims { .. })));
}

/// A sample exactly at the level: scikit-image's rule leaves it outside, ours puts it inside.
#[test]
fn a_sample_at_the_level_is_outside_when_strict() {
    let dims = [3, 3, 3];
    let mut v = vec![0.0f32; 27];
    v[13] = 0.5;
    let at = |strict: bool| VolumeOptions { level: Some(0.5), at_level_inside: !strict, ..VolumeOptions::default() };
    assert!(marching_cubes_volume(&v, dims, &at(true)).unwrap().mesh.is_empty());
    let inside = marching_cubes_volume(&v, dims, &at(false)).unwrap();
    assert_eq!(inside.mesh.vertex_count(), 6);
    assert!(inside.mesh.positions.iter().all(|p| *p == Vec3::ONE), "all on the sample");
    // a ring of ones around it at the level: every vertex on the centre, 8 degenerate triangles
    let mut w = vec![1.0f32; 27];
    w[13] = 0.5;
    let strict = marching_cubes_volume(&w, dims, &at(true)).unwrap();
    assert_eq!(strict.mesh.triangle_count(), 8);
    let dropped = marching_cubes_volume(&w, dims, &VolumeOptions { drop_degenerate: true, ..at(true) }).unwrap();
    assert!(dropped.mesh.is_empty());
}

/// Ties everywhere (an integer volume meshed at one of its values): dropping the degenerate
/// triangles merges the coincident vertices, and what remains is still closed.
#[test]
fn dropping_degenerate_triangles_keeps_the_mesh_closed() {
    let dims = [10, 10, 10];
    let mut rng = SplitMix(12345);
    let v = volume(dims, |i, j, k| {
        let border = [i, j, k].iter().any(|&x| x == 0.0 || x == 9.0);
        if border { 0.0 } else { (rng.next_u64() % 3) as f32 }
    });
    let opts = VolumeOptions { level: Some(1.0), ..VolumeOptions::skimage() };
    let all = marching_cubes_volume(&v, dims, &opts).unwrap();
    let kept = marching_cubes_volume(&v, dims, &VolumeOptions { drop_degenerate: true, ..opts }).unwrap();
    let degenerate = all
        .mesh
        .triangles
        .iter()
        .filter(|t| {
            let p = t.map(|i| all.mesh.positions[i as usize]);
            p[0] == p[1] || p[1] == p[2] || p[0] == p[2]
        })
        .count();
    assert!(degenerate > 50, "{degenerate}");
    assert_eq!(kept.mesh.triangle_count(), all.mesh.triangle_count() - degenerate);
    let r = kept.mesh.edge_report();
    assert_eq!(r.boundary + r.inconsistent, 0, "{r:?}");
    assert_eq!(kept.values.len(), kept.mesh.vertex_count());
    assert_eq!(kept.mesh.normals.len(), kept.mesh.vertex_count());
    for t in &kept.mesh.triangles {
        let p = t.map(|i| kept.mesh.positions[i as usize]);
        assert!(p[0] != p[1] && p[1] != p[2] && p[0] != p[2]);
    }
}

#[test]
fn a_step_meshes_the_subsampled_volume() {
    let dims = [17, 14, 15];
    let v = ball(dims, [8.2, 6.6, 7.1]);
    for step in [2, 3] {
        let sub_dims = dims.map(|d| (d - 1) / step + 1);
        let sub = subsample(&v, dims, step);
        assert_eq!(sub.len(), sub_dims.iter().product::<usize>());
        let s = step as f32;
        let a = marching_cubes_volume(
            &v,
            dims,
            &VolumeOptions { level: Some(5.0), step, spacing: [1.0, 2.0, 1.0], ..VolumeOptions::skimage() },
        )
        .unwrap();
        let b = marching_cubes_volume(
            &sub,
            sub_dims,
            &VolumeOptions { level: Some(5.0), spacing: [s, 2.0 * s, s], ..VolumeOptions::skimage() },
        )
        .unwrap();
        assert!(!a.mesh.is_empty());
        assert_eq!(a, b);
    }
    // a step that leaves one sample on an axis: nothing to mesh
    let none =
        marching_cubes_volume(&v, dims, &VolumeOptions { level: Some(5.0), step: 20, ..VolumeOptions::default() })
            .unwrap();
    assert!(none.mesh.is_empty());
}

#[test]
fn the_mask_switches_cells_off_by_their_highest_sample() {
    let dims = [8, 8, 8];
    let v = ball(dims, [3.5, 3.6, 3.4]);
    let opts = VolumeOptions { level: Some(2.5), ..VolumeOptions::skimage() };
    let full = marching_cubes_volume(&v, dims, &opts).unwrap();
    let on = vec![true; 512];
    assert_eq!(marching_cubes_volume(&v, dims, &VolumeOptions { mask: Some(&on), ..opts.clone() }).unwrap(), full);
    // only the cells with i ≥ 3 (highest sample i + 1 ≥ 4)
    let half: Vec<bool> = (0..512).map(|f| f / 64 >= 4).collect();
    let cut = marching_cubes_volume(&v, dims, &VolumeOptions { mask: Some(&half), ..opts.clone() }).unwrap();
    assert!(cut.mesh.triangle_count() > 0 && cut.mesh.triangle_count() < full.mesh.triangle_count());
    assert!(cut.mesh.positions.iter().all(|p| p.x >= 3.0), "vertices of switched-off cells are dropped");
    let used: std::collections::HashSet<u32> = cut.mesh.triangles.iter().flatten().copied().collect();
    assert_eq!(used.len(), cut.mesh.vertex_count());
    assert_eq!(cut.values.len(), cut.mesh.vertex_count());
    // an open surface: its boundary runs along the cut
    let r = cut.mesh.edge_report();
    assert!(r.boundary > 0 && r.inconsistent == 0 && r.non_manifold == 0, "{r:?}");
    let off = vec![false; 512];
    assert!(marching_cubes_volume(&v, dims, &VolumeOptions { mask: Some(&off), ..opts }).unwrap().mesh.is_empty());
}

/// On a linear volume every cell difference is the gradient: scikit-image's normals are exactly
/// −∇value (in index units, whatever the spacing), and every value is the cells' range.
#[test]
fn skimage_normals_and_values_of_a_linear_volume() {
    let dims = [7, 8, 9];
    let g = [0.3f32, -0.5, 0.8];
    let v = volume(dims, |i, j, k| g[0] * i + g[1] * j + g[2] * k);
    let opts = VolumeOptions { level: Some(2.05), spacing: [2.0, 1.0, 0.5], ..VolumeOptions::skimage() };
    let out = marching_cubes_volume(&v, dims, &opts).unwrap();
    let want = -Vec3::from_array(g).normalize();
    assert!(out.mesh.vertex_count() > 20);
    for n in &out.mesh.normals {
        assert!((*n - want).length() < 1e-5, "{n} vs {want}");
    }
    let range = g.iter().map(|x| x.abs()).sum::<f32>();
    for &x in &out.values {
        assert!((x - range).abs() < 1e-5, "{x} vs {range}");
    }
    // descent: triangles face increasing values
    for t in 0..out.mesh.triangle_count() {
        let n = out.mesh.face_normal(t);
        let spaced = Vec3::new(g[0] / 2.0, g[1], g[2] / 0.5);
        assert!(n.dot(spaced) > 0.0);
    }
}

/// A limit that the up-front estimate passes (it assumes a surface about as large as the box)
/// but the real mesh exceeds (white noise crosses almost every cell) is refused while meshing,
/// with the bytes it would need.
#[test]
fn a_mesh_over_the_memory_limit_is_refused_while_it_is_made() {
    let dims = [40, 40, 40];
    let mut rng = SplitMix(1);
    let v = volume(dims, |_, _, _| (rng.next_u64() % 1000) as f32 / 1000.0);
    let n = [40, 40, 40];
    let allowed = bookkeeping_bytes(n) + mesh_allowance([39, 39, 39]) + 1;
    let opts = VolumeOptions { level: Some(0.5), max_bytes: allowed, ..VolumeOptions::skimage() };
    match marching_cubes_volume(&v, dims, &opts) {
        Err(PolygonizeError::TooLarge { bytes, limit, .. }) => assert!(bytes > limit && limit == allowed),
        other => panic!("expected TooLarge, got {:?}", other.map(|m| m.mesh.triangle_count())),
    }
    // with room, the same volume meshes
    let roomy = VolumeOptions { max_bytes: 1 << 30, ..opts };
    assert!(marching_cubes_volume(&v, dims, &roomy).unwrap().mesh.triangle_count() > 50_000);
}

/// The engine cuts the volume into slabs of planes along the first axis, each meshed on its own
/// and joined (vertices on the planes between slabs are shared, their normals and values are
/// sums and maxima over both sides). Padding the volume below moves every slab boundary
/// relative to the surface; the mesh, normals and values must stay the same.
#[test]
fn slab_boundaries_change_nothing() {
    let dims = [53, 30, 70];
    let bumpy = |i: f32, j: f32, k: f32| {
        let r = ((i - 26.3).powi(2) + (j - 14.6).powi(2) + (k - 34.2).powi(2)).sqrt();
        // a ball with ripples, so that ambiguous cells and tunnels appear along the way
        9.0 - r + 1.3 * (0.9 * i).sin() * (0.7 * j).cos() + 0.8 * (1.1 * k).sin()
    };
    let v = volume(dims, bumpy);
    let opts = VolumeOptions { level: Some(0.2), ..VolumeOptions::skimage() };
    let base = marching_cubes_volume(&v, dims, &opts).unwrap();
    check_closed(&base.mesh).unwrap();
    for pad in [1usize, 5, 8, 13] {
        let padded_dims = [dims[0] + pad, dims[1], dims[2]];
        let plane = dims[1] * dims[2];
        let mut padded = vec![-100.0f32; pad * plane];
        padded.extend_from_slice(&v);
        let shifted = VolumeOptions { origin: [-(pad as f32), 0.0, 0.0], ..opts.clone() };
        let out = marching_cubes_volume(&padded, padded_dims, &shifted).unwrap();
        assert_eq!(out.mesh.triangle_count(), base.mesh.triangle_count(), "pad {pad}");
        // per vertex position (exact: the same arithmetic), its normal and value
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let mut at: HashMap<[u32; 3], (Vec3, f32)> = HashMap::new();
        for ((p, n), x) in base.mesh.positions.iter().zip(&base.mesh.normals).zip(&base.values) {
            at.insert(key(*p), (*n, *x));
        }
        for ((p, n), x) in out.mesh.positions.iter().zip(&out.mesh.normals).zip(&out.values) {
            let (n0, x0) = at.get(&key(*p)).unwrap_or_else(|| panic!("pad {pad}: vertex {p} is new"));
            assert!((*n - *n0).length() < 1e-5, "pad {pad}: normal at {p}: {n} vs {n0}");
            assert_eq!(x, x0, "pad {pad}: value at {p}");
        }
        // the same triangles, as position triples
        let triangles = |m: &Mesh| {
            let mut t: Vec<[[u32; 3]; 3]> = m
                .triangles
                .iter()
                .map(|t| {
                    let c = t.map(|v| key(m.positions[v as usize]));
                    let r = (0..3).min_by_key(|&i| c[i]).expect("three");
                    [c[r], c[(r + 1) % 3], c[(r + 2) % 3]]
                })
                .collect();
            t.sort();
            t
        };
        assert!(triangles(&out.mesh) == triangles(&base.mesh), "pad {pad}: the triangles differ");
    }
}

#[test]
fn skimage_conventions_keep_a_ball_closed_and_outward() {
    let dims = [20, 21, 22];
    let v = volume(dims, |i, j, k| 10.0 - ((i - 9.3).powi(2) + (j - 10.1).powi(2) + (k - 10.7).powi(2)).sqrt());
    // a density (high inside): descent faces toward increasing values, into the ball
    let out = marching_cubes_volume(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::skimage() }).unwrap();
    check_closed(&out.mesh).unwrap();
    assert!(out.mesh.volume() < 0.0);
    let c = Vec3::new(9.3, 10.1, 10.7);
    for (p, n) in out.mesh.positions.iter().zip(&out.mesh.normals) {
        assert!(n.dot((*p - c).normalize()) > 0.97, "normals point outward, toward lower density");
    }
}

/// Every one of the 256 cases, alone in a 2 × 2 × 2 lattice (one cell) padded to 4 × 4 × 4 with
/// outside values, meshes to a closed, outward surface (the padding closes it).
#[test]
fn every_case_in_a_padded_block_is_closed_and_outward() {
    for case in 0..=255u32 {
        let dims = [4usize, 4, 4];
        let mut v = vec![-1.0f32; 64]; // volume: value −1 < level 0 is outside
        for c in 0..8 {
            if case >> c & 1 == 1 {
                let (x, y, z) = (1 + (c & 1), 1 + ((c >> 1) & 1), 1 + ((c >> 2) & 1));
                v[(x * 4 + y) * 4 + z] = 1.0;
            }
        }
        let mesh = mesh_at(&v, dims, 0.0);
        assert_eq!(mesh.is_empty(), case == 0, "case {case}");
        check_closed(&mesh).unwrap_or_else(|e| panic!("case {case}: {e}"));
        if case != 0 {
            assert!(mesh.volume() > 0.0, "case {case}: volume {}", mesh.volume());
        }
    }
}

/// Every pair of face-adjacent cells, each in any case that agrees on the shared face (16 face
/// patterns × 16 × 16 other corners, on each axis), padded with outside: closed and manifold.
/// Mesh edges are only ever shared between cells that share a face, so this covers every way
/// two cells' triangulations can conflict (for instance by both choosing the same diagonal).
#[test]
fn every_pair_of_adjacent_cells_meshes_closed() {
    for axis in 0..3 {
        let mut dims = [4usize, 4, 4];
        dims[axis] = 5;
        for bits in 0..(1u32 << 12) {
            // the 3 × 2 × 2 points of the two cells, numbered with `axis` running 0..3
            let mut v = vec![-1.0f32; dims.iter().product()];
            for p in 0..12 {
                if bits >> p & 1 == 1 {
                    let (s, u, w) = (p % 3, (p / 3) % 2, p / 6);
                    let ijk = match axis {
                        0 => [1 + s, 1 + u, 1 + w],
                        1 => [1 + u, 1 + s, 1 + w],
                        _ => [1 + u, 1 + w, 1 + s],
                    };
                    v[(ijk[0] * dims[1] + ijk[1]) * dims[2] + ijk[2]] = 1.0;
                }
            }
            let mesh = mesh_at(&v, dims, 0.0);
            check_closed(&mesh).unwrap_or_else(|e| panic!("axis {axis}, corners {bits:012b}: {e}"));
        }
    }
}

/// A volume of `n`³ random values (density: inside where value ≥ 0) inside a layer of outside
/// values, in C order.
fn random_volume(rng: &mut SplitMix, n: usize) -> (Vec<f32>, [usize; 3]) {
    let d = n + 2;
    let mut v = vec![-1.0f32; d * d * d];
    for i in 1..=n {
        for j in 1..=n {
            for k in 1..=n {
                v[(i * d + j) * d + k] = rng.unit_f32() * 2.0 - 1.0;
            }
        }
    }
    (v, [d; 3])
}

/// Random volumes are full of ambiguous faces and tunnels: their meshes are closed and
/// manifold, and every cell has exactly the triangles and interior vertices
/// [`crate::cell_triangles`] gives it.
#[test]
fn random_volumes_mesh_closed_with_the_cell_api_triangles() {
    let mut rng = SplitMix(2024);
    let (mut tubes, mut interior) = (0, 0);
    for round in 0..24 {
        let (v, dims) = random_volume(&mut rng, 5);
        let mesh = mesh_at(&v, dims, 0.0);
        check_closed_outward(&mesh).unwrap_or_else(|e| panic!("round {round}: {e}"));
        // the same count cell by cell through the public API (φ = level − value)
        let d = dims[0];
        let (mut triangles, mut vertices) = (0, 0u64);
        for i in 0..d - 1 {
            for j in 0..d - 1 {
                for k in 0..d - 1 {
                    // lattice corner (x, y, z) is array index (z, y, x) here
                    let phi: [f32; 8] = std::array::from_fn(|c| {
                        let (x, y, z) = (k + (c & 1), j + ((c >> 1) & 1), i + ((c >> 2) & 1));
                        -v[(z * d + y) * d + x]
                    });
                    let cell = crate::cell_triangles(&phi, 0.0).unwrap();
                    triangles += cell.triangles.len();
                    vertices += cell.interior.len() as u64;
                    tubes += cell.tube.is_some() as usize;
                    interior += cell.interior.len();
                }
            }
        }
        let crossed = (0..v.len())
            .flat_map(|p| {
                let (i, j, k) = (p / (d * d), (p / d) % d, p % d);
                [(i + 1 < d).then(|| p + d * d), (j + 1 < d).then(|| p + d), (k + 1 < d).then(|| p + 1)]
                    .into_iter()
                    .flatten()
                    .map(move |q| (p, q))
            })
            .filter(|&(p, q)| (v[p] >= 0.0) != (v[q] >= 0.0))
            .count() as u64;
        assert_eq!(mesh.triangle_count(), triangles, "round {round}");
        assert_eq!(mesh.vertex_count() as u64, crossed + vertices, "round {round}");
    }
    assert!(tubes > 0 && interior > 0, "{tubes} tubes, {interior} interior vertices");
}

/// One cell whose tunnel needs interior vertices (MC33 10.1.2): the dense driver places them
/// where [`crate::CellTriangulation::interior_position`] says and emits the API's triangles.
#[test]
fn the_dense_driver_and_the_cell_api_agree_on_a_tunnel() {
    // corners 2, 3 and 4, 5 inside; the faces x = 0 and x = 1 keep them apart (0.1 < 0.25), the
    // plane x = ½ joins them (0.55² > 0.25): the tunnel of two opposite edges
    let phi: [f32; 8] = [0.5, 0.5, -1.0, -0.1, -0.1, -1.0, 0.5, 0.5];
    let cell = crate::cell_triangles(&phi, 0.0).unwrap();
    assert!(cell.tube.is_some() && !cell.interior.is_empty());
    // as a 2 × 2 × 2 volume: lattice corner (x, y, z) at array index (z, y, x), value −φ
    let v: Vec<f32> = (0..8)
        .map(|a| {
            let (i, j, k) = (a >> 2, (a >> 1) & 1, a & 1);
            -phi[k | (j << 1) | (i << 2)]
        })
        .collect();
    let options = VolumeOptions { level: Some(0.0), normals: VolumeNormals::None, ..VolumeOptions::default() };
    let mesh = marching_cubes_volume(&v, [2, 2, 2], &options).unwrap().mesh;
    assert_eq!(mesh.triangle_count(), cell.triangles.len());
    // the API's vertices in world coordinates (x and z swap)
    let edge: [[f32; 3]; 12] = std::array::from_fn(|e| {
        let [a, b] = crate::table::EDGES[e].map(usize::from);
        let t = if (cell.crossed >> e) & 1 == 1 { phi[a] / (phi[a] - phi[b]) } else { 0.0 };
        let p: [f32; 3] = std::array::from_fn(|d| {
            let (ca, cb) = (crate::table::CORNERS[a][d] as f32, crate::table::CORNERS[b][d] as f32);
            ca + t * (cb - ca)
        });
        p
    });
    let world = |p: [f32; 3]| Vec3::new(p[2], p[1], p[0]);
    let vertex = |i: u8| {
        if i < 12 { world(edge[i as usize]) } else { world(cell.interior_position(i as usize - 12, &edge)) }
    };
    for t in cell.triangles {
        // the reflection reverses the order
        let expected = [vertex(t[0]), vertex(t[2]), vertex(t[1])];
        let found = mesh.triangles.iter().any(|m| {
            let p = m.map(|i| mesh.positions[i as usize]);
            (0..3).any(|r| (0..3).all(|k| p[(k + r) % 3].distance(expected[k]) < 1e-6))
        });
        assert!(found, "triangle {t:?} at {expected:?}");
    }
}
