//! Unit tests of marching tetrahedra: the tetrahedron cases, the cube decompositions, the parity
//! of the five-tetrahedron split, and the driver against brute force on raw lattices.

use super::*;
use isotrace_geom::test_random::SplitMix;
use isotrace_mesh::check_closed;
use std::collections::{HashMap, HashSet};

const BOTH: [Decomposition; 2] = [Decomposition::Six, Decomposition::Five];

/// Meshes raw lattice values (x fastest) with lattice coordinates as positions, no normals.
fn mesh_lattice(values: &[f32], n: [usize; 3], d: Decomposition) -> Mesh {
    let rows: Vec<Row> = (0..n[1] * n[2]).map(|r| Row::scan(n[0] - 1, |i| values[n[0] * r + i] <= 0.0)).collect();
    let point = |p: [usize; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let lattice = Lattice { values, n, point: &point, gradient: None, max_bytes: u64::MAX, held_bytes: 0 };
    extract(&lattice, d, &rows, &Reporter::new(None, 0)).unwrap()
}

/// The lattice points of a cube with lower corner `p`, by corner index.
fn cube_points(p: [usize; 3]) -> [[usize; 3]; 8] {
    std::array::from_fn(|c| [p[0] + (c & 1), p[1] + ((c >> 1) & 1), p[2] + ((c >> 2) & 1)])
}

#[test]
fn tetrahedron_cases_have_the_expected_shapes() {
    let cases = tetrahedron_cases();
    for (case, tris) in cases.iter().enumerate() {
        let inside = (case as u32).count_ones();
        let expected = match inside {
            0 | 4 => 0,
            1 | 3 => 1,
            _ => 2,
        };
        assert_eq!(tris.len(), expected, "case {case:04b}");
        // complementary cases use the same edges, turned around
        let complement = &cases[15 - case];
        let key = |t: &[[u8; 3]]| {
            let mut e: Vec<u8> = t.iter().flatten().copied().collect();
            e.sort_unstable();
            e.dedup();
            e
        };
        assert_eq!(key(tris), key(complement), "case {case:04b}");
    }
}

/// Every sign case of every tetrahedron of every cube configuration, with random magnitudes:
/// each triangle, at the real interpolated positions, faces the gradient of the linear
/// interpolant (toward φ > 0) and has positive area.
#[test]
fn every_tetrahedron_case_is_oriented_outward() {
    let cases = tetrahedron_cases();
    let mut rng = SplitMix(0x9e37_79b9_7f4a_7c15);
    for (config, cube) in CUBES.iter().enumerate() {
        for t in &cube.tetrahedra {
            let v = t.map(corner);
            for (case, triangles) in cases.iter().enumerate() {
                for _ in 0..20 {
                    let phi: [f64; 4] = std::array::from_fn(|u| {
                        let m = 0.01 + rng.unit();
                        if (case >> u) & 1 == 1 { -m } else { m }
                    });
                    // ∇ of the linear interpolant: solve [v_u − v_0] · g = φ_u − φ_0
                    let rows = [v[1] - v[0], v[2] - v[0], v[3] - v[0]];
                    let m = glam::DMat3::from_cols(rows[0], rows[1], rows[2]).transpose();
                    let g = m.inverse() * DVec3::new(phi[1] - phi[0], phi[2] - phi[0], phi[3] - phi[0]);
                    let at = |e: u8| {
                        let [a, b] = TET_EDGES[e as usize];
                        let s = phi[a] / (phi[a] - phi[b]);
                        v[a] + s * (v[b] - v[a])
                    };
                    for tri in triangles {
                        let [p, q, r] = tri.map(at);
                        let n = (q - p).cross(r - p);
                        assert!(n.length() > 1e-12, "config {config}, tetrahedron {t:?}, case {case:04b}: degenerate");
                        assert!(n.dot(g) > 0.0, "config {config}, tetrahedron {t:?}, case {case:04b}: faces inward");
                    }
                }
            }
        }
    }
}

#[test]
fn decompositions_tile_the_cube() {
    for (config, (cube, tets, edges)) in
        CUBES.iter().zip([(6, 19), (5, 18), (5, 18)]).map(|(c, (t, e))| (c, t, e)).enumerate()
    {
        assert_eq!(cube.tetrahedra.len(), tets, "config {config}");
        assert_eq!(
            cube.edges.len(),
            edges,
            "config {config}: 12 lattice edges, 6 face diagonals (and one body diagonal)"
        );
        let mut volume = 0.0;
        for t in &cube.tetrahedra {
            let [a, b, c, d] = t.map(corner);
            let six_v = (b - a).dot((c - a).cross(d - a));
            assert!(six_v > 0.0, "config {config}: {t:?} is not positively oriented");
            volume += six_v / 6.0;
        }
        assert!((volume - 1.0).abs() < 1e-12, "config {config}: volume {volume}");
        // every face of the cube is cut along exactly one diagonal
        let diagonals = cube.edges.iter().filter(|e| (e.ends[0] ^ e.ends[1]).count_ones() == 2).count();
        assert_eq!(diagonals, 6, "config {config}");
        // each triangle count is at most two per tetrahedron
        assert!(cube.triangles.iter().all(|(_, n)| *n as usize <= 2 * tets));
    }
}

/// Five: the central tetrahedron alternates, and two cubes sharing a face cut it along the same
/// diagonal (both join the face's lattice points of even i + j + k). Six: the same holds with
/// one configuration everywhere.
#[test]
fn neighbouring_cubes_share_face_diagonals() {
    let diagonal = |d: Decomposition, p: [usize; 3], axis: usize, side: usize| -> HashSet<[usize; 3]> {
        let cube = &CUBES[cube_of(d, p[0], p[1], p[2])];
        let points = cube_points(p);
        let on_face = |c: u8| ((c as usize >> axis) & 1) == side;
        let e = cube
            .edges
            .iter()
            .filter(|e| (e.ends[0] ^ e.ends[1]).count_ones() == 2 && on_face(e.ends[0]) && on_face(e.ends[1]))
            .collect::<Vec<_>>();
        assert_eq!(e.len(), 1, "one diagonal per face");
        e[0].ends.iter().map(|&c| points[c as usize]).collect()
    };
    for d in BOTH {
        for p in [[3usize, 4, 5], [2, 2, 2], [1, 0, 0], [0, 0, 0]] {
            for axis in 0..3 {
                let mut q = p;
                q[axis] += 1;
                let mine = diagonal(d, p, axis, 1);
                let theirs = diagonal(d, q, axis, 0);
                assert_eq!(mine, theirs, "{d:?}: cube {p:?} and its +{axis} neighbour");
                if d == Decomposition::Five {
                    assert_ne!(cube_of(d, p[0], p[1], p[2]), cube_of(d, q[0], q[1], q[2]), "parity alternates");
                    assert!(mine.iter().all(|x| (x[0] + x[1] + x[2]) % 2 == 0), "{mine:?} joins even points");
                }
            }
        }
    }
    // the two parities really are different splits: their central tetrahedra share no corner
    let central = |c: &Cube| {
        c.tetrahedra.iter().find(|t| t.iter().all(|&x| x.count_ones() % 2 == t[0].count_ones() % 2)).copied()
    };
    let (even, odd) = (central(&CUBES[1]).unwrap(), central(&CUBES[2]).unwrap());
    assert!(even.iter().all(|c| !odd.contains(c)), "{even:?} vs {odd:?}");
}

/// The values of one cube (`mask` inside, at lower corner `at`) in a lattice of outside values.
fn padded(n: [usize; 3], cells: &[([usize; 3], u32)]) -> Vec<f32> {
    let mut v = vec![1.0f32; n.iter().product()];
    for &(at, mask) in cells {
        for (c, p) in cube_points(at).iter().enumerate() {
            if (mask >> c) & 1 == 1 {
                v[p[0] + n[0] * (p[1] + n[1] * p[2])] = -1.0;
            }
        }
    }
    v
}

/// Every one of the 256 corner masks, in a cube of either parity, padded with outside points:
/// closed, manifold, outward.
#[test]
fn every_cube_case_in_a_padded_block_is_closed_and_outward() {
    for d in BOTH {
        for at in [[1usize, 1, 1], [1, 1, 2]] {
            for mask in 0..256u32 {
                let n = [4, 4, 5];
                let m = mesh_lattice(&padded(n, &[(at, mask)]), n, d);
                assert_eq!(m.is_empty(), mask == 0, "{d:?} {at:?} case {mask}");
                check_closed(&m).unwrap_or_else(|e| panic!("{d:?} {at:?} case {mask}: {e}"));
                if mask != 0 {
                    assert!(m.volume() > 0.0, "{d:?} {at:?} case {mask}: volume {}", m.volume());
                }
            }
        }
    }
}

/// Every pair of face-adjacent cubes in any agreeing corner pattern (12 points, on each axis, at
/// both parities for five): closed and manifold. This is where neighbours would disagree about
/// a face diagonal.
#[test]
fn every_pair_of_adjacent_cubes_meshes_closed() {
    for d in BOTH {
        let offsets: &[usize] = if d == Decomposition::Five { &[1, 2] } else { &[1] };
        for &offset in offsets {
            for axis in 0..3 {
                let mut n = [4usize, 4, 4];
                n[axis] = 5;
                n[(axis + 1) % 3] += offset - 1;
                for bits in 0..(1u32 << 12) {
                    let mut v = vec![1.0f32; n.iter().product()];
                    for p in 0..12 {
                        if (bits >> p) & 1 == 1 {
                            let (s, u, w) = (p % 3, (p / 3) % 2, p / 6);
                            let mut ijk = [0usize; 3];
                            ijk[axis] = 1 + s;
                            ijk[(axis + 1) % 3] = offset + u;
                            ijk[(axis + 2) % 3] = 1 + w;
                            v[ijk[0] + n[0] * (ijk[1] + n[1] * ijk[2])] = -1.0;
                        }
                    }
                    let m = mesh_lattice(&v, n, d);
                    check_closed(&m)
                        .unwrap_or_else(|e| panic!("{d:?} axis {axis} offset {offset} corners {bits:012b}: {e}"));
                }
            }
        }
    }
}

/// All the tetrahedra of a lattice of `n` points, as lattice points.
fn all_tetrahedra(n: [usize; 3], d: Decomposition) -> Vec<[[usize; 3]; 4]> {
    let mut out = Vec::new();
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                let points = cube_points([i, j, k]);
                for t in &CUBES[cube_of(d, i, j, k)].tetrahedra {
                    out.push(t.map(|c| points[c as usize]));
                }
            }
        }
    }
    out
}

/// On random lattices (random signs, and rows of long runs that exercise the trimming), the mesh
/// has one vertex per crossed edge of the tetrahedral mesh, at the interpolated position, and
/// as many triangles as the tetrahedra produce one by one; it is closed where the boundary of
/// the lattice is outside.
#[test]
fn one_vertex_per_crossed_edge_against_brute_force() {
    let cases = tetrahedron_cases();
    let mut rng = SplitMix(12345);
    for trial in 0..40 {
        let n = [3 + trial % 7, 2 + trial % 5, 2 + trial % 4];
        let runs = trial % 2 == 1;
        let mut values = vec![0f32; n.iter().product()];
        let mut state = 1.0;
        for (idx, v) in values.iter_mut().enumerate() {
            let p = [idx % n[0], (idx / n[0]) % n[1], idx / (n[0] * n[1])];
            let border = (0..3).any(|a| p[a] == 0 || p[a] == n[a] - 1);
            if !runs || rng.unit() < 0.15 {
                state = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
            }
            let magnitude = 0.05 + rng.unit() as f32;
            *v = if border && trial % 4 < 2 { magnitude } else { state as f32 * magnitude };
        }
        for d in BOTH {
            let m = mesh_lattice(&values, n, d);
            let at = |p: [usize; 3]| values[p[0] + n[0] * (p[1] + n[1] * p[2])];
            let mut edges: HashMap<([usize; 3], [usize; 3]), DVec3> = HashMap::new();
            let mut triangles = 0;
            for t in all_tetrahedra(n, d) {
                let case = (0..4).filter(|&u| at(t[u]) <= 0.0).fold(0, |c, u| c | 1 << u);
                triangles += cases[case].len();
                for [u, w] in TET_EDGES {
                    // the ends in the driver's order: by corner index, z slowest
                    let key = |p: [usize; 3]| [p[2], p[1], p[0]];
                    let (a, b) = if key(t[u]) < key(t[w]) { (t[u], t[w]) } else { (t[w], t[u]) };
                    if (at(a) <= 0.0) != (at(b) <= 0.0) {
                        let (fa, fb) = (at(a) as f64, at(b) as f64);
                        let pa = DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
                        let pb = DVec3::new(b[0] as f64, b[1] as f64, b[2] as f64);
                        edges.insert((a, b), pa + fa / (fa - fb) * (pb - pa));
                    }
                }
            }
            assert_eq!(m.vertex_count(), edges.len(), "{d:?} trial {trial}");
            assert_eq!(m.triangle_count(), triangles, "{d:?} trial {trial}");
            let mut expected: Vec<[u32; 3]> =
                edges.values().map(|p| p.as_vec3().to_array().map(f32::to_bits)).collect();
            let mut got: Vec<[u32; 3]> = m.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
            expected.sort_unstable();
            got.sort_unstable();
            assert_eq!(got, expected, "{d:?} trial {trial}: vertex positions");
            let r = m.edge_report();
            assert_eq!(r.degenerate_triangles + r.non_manifold + r.inconsistent, 0, "{d:?} trial {trial}: {r:?}");
            if trial % 4 < 2 {
                check_closed(&m).unwrap_or_else(|e| panic!("{d:?} trial {trial}: {e}"));
                if !m.is_empty() {
                    assert!(m.volume() > 0.0, "{d:?} trial {trial}");
                }
            }
        }
    }
}

#[test]
fn slots_match_the_cube_edges_for_both_parities() {
    for (slot, &mask) in SLOT_MASK.iter().enumerate() {
        assert_eq!(slot_of_mask(mask), slot);
        for odd in [false, true] {
            let [a, b] = slot_ends(Decomposition::Five, slot, odd);
            assert_eq!(a ^ b, mask, "slot {slot}: the ends span the slot's axes");
            assert_eq!(slot_ends(Decomposition::Six, slot, odd), [0, mask]);
        }
    }
    assert_eq!(slot_count(Decomposition::Five), 6);
}
