//! Exhaustive checks of the generated table: every case, under every combination of decisions on
//! its ambiguous faces, in every variant, alone and beside every face neighbour that agrees on the
//! shared face.

use super::*;
use crate::triangulate::quality;
use std::collections::{HashMap, HashSet};

/// Every (case, configuration, variant).
fn all() -> impl Iterator<Item = (u8, &'static Configuration, &'static Variant)> {
    table().cases.iter().enumerate().flat_map(|(c, case)| {
        case.configurations.iter().flat_map(move |cfg| cfg.variants.iter().map(move |v| (c as u8, cfg, v)))
    })
}

/// The directed sides of a loop.
fn sides(lp: &[u8]) -> impl Iterator<Item = (u8, u8)> + '_ {
    (0..lp.len()).map(move |k| (lp[k], lp[(k + 1) % lp.len()]))
}

/// The vertex positions of a variant in the midpoint geometry, doubled (edge midpoints, interior
/// vertices as their weighted means).
fn points(v: &Variant) -> Vec<[f64; 3]> {
    let mut p: Vec<[f64; 3]> = (0..12).map(|e| midpoint2(e).map(f64::from)).collect();
    for w in &v.interior {
        let mut q = [0.0; 3];
        for (e, &we) in w.iter().enumerate() {
            for d in 0..3 {
                q[d] += we as f64 * p[e][d];
            }
        }
        p.push(q);
    }
    p
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Directed edge counts of triangles.
fn directed<T: Copy + Eq + std::hash::Hash>(tris: &[[T; 3]]) -> HashMap<(T, T), i32> {
    let mut d = HashMap::new();
    for t in tris {
        for k in 0..3 {
            *d.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    d
}

/// Whether every vertex's link (the far sides of its triangles) is one path or one cycle.
fn links_are_disks<T: Copy + Eq + std::hash::Hash + std::fmt::Debug>(tris: &[[T; 3]]) -> Result<(), String> {
    let mut link: HashMap<T, Vec<(T, T)>> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            link.entry(t[k]).or_default().push((t[(k + 1) % 3], t[(k + 2) % 3]));
        }
    }
    for (v, edges) in link {
        // follow the link from some start: one chain covering every edge
        let next: HashMap<T, T> = edges.iter().copied().collect();
        if next.len() != edges.len() {
            return Err(format!("vertex {v:?}: a link vertex starts two link edges"));
        }
        let heads: HashSet<T> = edges.iter().map(|e| e.1).collect();
        let starts: Vec<T> = edges.iter().map(|e| e.0).filter(|a| !heads.contains(a)).collect();
        if starts.len() > 1 {
            return Err(format!("vertex {v:?}: the link falls apart into {} paths", starts.len()));
        }
        let start = starts.first().copied().unwrap_or(edges[0].0);
        let (mut x, mut steps) = (start, 0);
        while let Some(&y) = next.get(&x) {
            steps += 1;
            x = y;
            if x == start || steps > edges.len() {
                break;
            }
        }
        if steps != edges.len() {
            return Err(format!("vertex {v:?}: the link is not one path or cycle ({steps} of {})", edges.len()));
        }
    }
    Ok(())
}

#[test]
fn edges_and_faces_are_consistent() {
    for (e, [a, b]) in EDGES.iter().enumerate() {
        assert_eq!(b - a, 1 << edge_axis(e), "edge {e}");
        for f in edge_faces(e) {
            let c = face_corners(f);
            assert!(c.contains(&(*a as usize)) && c.contains(&(*b as usize)));
        }
    }
    assert_eq!(EDGES[0], [0, 1]);
    assert_eq!(EDGES[4], [0, 2]);
    assert_eq!(EDGES[8], [0, 4]);
    assert_eq!(EDGES[11], [3, 7]);
    for f in 0..6 {
        let c = face_corners(f);
        for k in 0..4 {
            assert_eq!((c[k] ^ c[(k + 1) % 4]).count_ones(), 1, "face {f}: corners {k} and {} adjacent", k + 1);
            assert_eq!((c[k] >> (f / 2)) & 1, f % 2, "face {f} lies at x_{} = {}", f / 2, f % 2);
        }
    }
}

#[test]
fn every_combination_of_decisions_has_its_configuration() {
    let mut total = 0;
    for (c, case) in table().cases.iter().enumerate() {
        let c = c as u8;
        assert_eq!(case.ambiguous, ambiguous_faces(c));
        assert_eq!(case.configurations.len(), 1 << case.ambiguous.count_ones(), "case {c}");
        for (index, cfg) in case.configurations.iter().enumerate() {
            assert_eq!(pack(cfg.decisions, case.ambiguous), index, "case {c}");
            assert_eq!(cfg.decisions & !case.ambiguous, 0, "case {c}");
            assert_eq!(case.configuration(cfg.decisions | !case.ambiguous & 0x3f), cfg, "case {c}: stray bits ignored");
            assert_eq!(cfg.variants[0].tube, None);
            assert_eq!(cfg.variants[0].regions, cfg.patches, "case {c}: disks leave the patches apart");
            total += 1;
        }
    }
    // the checkerboard cases (two of them) have 6 ambiguous faces; 656 configurations in all
    assert_eq!(table().cases.iter().filter(|c| c.ambiguous == 0x3f).count(), 2);
    assert_eq!(total, 656);
    assert!(table().cases[0].configurations[0].variants[0].triangles.is_empty());
    assert!(table().cases[255].configurations[0].variants[0].triangles.is_empty());
}

#[test]
fn loops_cover_the_crossed_edges_once_and_are_made_of_face_segments() {
    for (c, case) in table().cases.iter().enumerate() {
        for cfg in &case.configurations {
            let mut seen = 0u16;
            for lp in &cfg.loops {
                assert!(lp.len() >= 3, "case {c}");
                for &e in lp {
                    assert_eq!(seen & (1 << e), 0, "case {c}: edge {e} in two loops");
                    seen |= 1 << e;
                }
            }
            assert_eq!(seen, case.crossed, "case {c}");
            let mut all: Vec<(u8, u8)> =
                (0..6).flat_map(|f| face_segments(c as u8, f, cfg.decisions & (1 << f) != 0)).collect();
            all.sort();
            let mut segments: Vec<(u8, u8)> = cfg.loops.iter().flat_map(|l| sides(l)).collect();
            segments.sort();
            assert_eq!(all, segments, "case {c}, decisions {:06b}", cfg.decisions);
        }
    }
}

/// The triangles of every variant form disks and tubes whose boundaries are exactly the loops,
/// traversed in loop order; inner edges are shared by two triangles in opposite directions; every
/// vertex's triangles form one fan; the Euler characteristic is one per disk, zero per tube.
#[test]
fn every_variant_tiles_its_loops_as_disks_and_tubes() {
    let mut tubes = 0;
    for (c, cfg, v) in all() {
        let what = format!("case {c}, decisions {:06b}, tube {:?}", cfg.decisions, v.tube);
        let n_vertices = FIRST_INTERIOR as usize + v.interior.len();
        for t in &v.triangles {
            for &e in t {
                assert!((e as usize) < n_vertices, "{what}: index {e}");
                if e < FIRST_INTERIOR {
                    assert!(table().cases[c as usize].crossed & (1 << e) != 0, "{what}: uncrossed edge {e}");
                }
            }
            assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "{what}");
        }
        let d = directed(&v.triangles);
        for (&(a, b), &n) in &d {
            assert_eq!(n, 1, "{what}: directed edge {a}->{b} used {n} times");
        }
        let mut boundary: Vec<(u8, u8)> = d.keys().filter(|&&(a, b)| !d.contains_key(&(b, a))).copied().collect();
        boundary.sort();
        let mut segments: Vec<(u8, u8)> = cfg.loops.iter().flat_map(|l| sides(l)).collect();
        segments.sort();
        assert_eq!(boundary, segments, "{what}");
        links_are_disks(&v.triangles).unwrap_or_else(|e| panic!("{what}: {e}"));
        // χ = V − E + F: every crossed edge and interior vertex, each undirected edge once
        let used: HashSet<u8> = v.triangles.iter().flatten().copied().collect();
        assert_eq!(used.len(), (table().cases[c as usize].crossed.count_ones() as usize) + v.interior.len(), "{what}");
        let edges = d.keys().filter(|&&(a, b)| a < b || !d.contains_key(&(b, a))).count() as i64;
        let chi = used.len() as i64 - edges + v.triangles.len() as i64;
        let expected = cfg.loops.len() as i64 - if v.tube.is_some() { 2 } else { 0 };
        assert_eq!(chi, expected, "{what}");
        // every interior vertex is used, and its weights are a mean of crossed edges
        for (k, w) in v.interior.iter().enumerate() {
            assert!(used.contains(&(FIRST_INTERIOR + k as u8)), "{what}");
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{what}: weights {w:?}");
            for (e, &we) in w.iter().enumerate() {
                assert!(we >= 0.0 && (we == 0.0 || table().cases[c as usize].crossed & (1 << e) != 0), "{what}");
            }
        }
        tubes += v.tube.is_some() as usize;
    }
    assert!(tubes > 300, "{tubes} tube variants");
}

/// No chord of any variant joins two edges of one face (the neighbour might draw it too); the
/// only mesh edges between two edges of one face are face segments.
#[test]
fn no_chord_joins_two_edges_of_one_face() {
    for (c, cfg, v) in all() {
        let segments: HashSet<(u8, u8)> =
            cfg.loops.iter().flat_map(|l| sides(l)).flat_map(|(a, b)| [(a, b), (b, a)]).collect();
        for t in &v.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a < FIRST_INTERIOR && b < FIRST_INTERIOR && !segments.contains(&(a, b)) {
                    assert!(!share_a_face(a as usize, b as usize), "case {c}, {:06b}: chord {a}-{b}", cfg.decisions);
                }
            }
        }
    }
}

/// No sliver: every triangle, in the geometry of edge midpoints, has quality above a floor; the
/// plain disks (no interior vertex) keep the floor of the fixed-rule table.
#[test]
fn triangles_are_not_slivers() {
    let mut worst = f64::INFINITY;
    for (c, cfg, v) in all() {
        let p = points(v);
        for t in &v.triangles {
            let [a, b, cc] = t.map(|e| p[e as usize]);
            let (u, w, x) = (sub3(b, a), sub3(cc, a), sub3(cc, b));
            let area = 0.5 * dot3(cross3(u, w), cross3(u, w)).sqrt();
            let q = 4.0 * 3f64.sqrt() * area / (dot3(u, u) + dot3(w, w) + dot3(x, x));
            if v.interior.is_empty() && t.iter().all(|&e| e < FIRST_INTERIOR) {
                assert!((q - quality(t[0] as usize, t[1] as usize, t[2] as usize)).abs() < 1e-12);
            }
            let floor = if v.interior.is_empty() { 0.1 } else { 0.05 };
            assert!(q > floor, "case {c}, {:06b}, tube {:?}: sliver {t:?} of quality {q}", cfg.decisions, v.tube);
            worst = worst.min(q);
        }
    }
    assert!(worst > 0.05);
}

/// The surface's area vector (the sum of triangle area vectors) points from the inside corners
/// toward the outside ones wherever the two centroids differ, in every variant.
#[test]
fn area_vectors_point_outward() {
    for (c, cfg, v) in all() {
        let p = points(v);
        let mut area = [0.0; 3];
        for t in &v.triangles {
            let [a, b, cc] = t.map(|e| p[e as usize]);
            let n = cross3(sub3(b, a), sub3(cc, a));
            for d in 0..3 {
                area[d] += n[d];
            }
        }
        let (mut s_in, mut s_out, mut n_in) = ([0.0; 3], [0.0; 3], 0.0);
        for k in 0..8 {
            let q = corner2(k).map(f64::from);
            let s = if inside(c, k) {
                n_in += 1.0;
                &mut s_in
            } else {
                &mut s_out
            };
            for d in 0..3 {
                s[d] += q[d];
            }
        }
        let dir = [0, 1, 2].map(|d| s_out[d] * n_in - s_in[d] * (8.0 - n_in));
        if dir != [0.0; 3] && n_in > 0.0 && n_in < 8.0 {
            assert!(dot3(area, dir) > 0.0, "case {c}, {:06b}: area {area:?} vs {dir:?}", cfg.decisions);
        }
    }
}

/// A single inside corner is cut off by one triangle whose normal points away from it.
#[test]
fn single_corner_triangles_face_away_from_the_corner() {
    for corner in 0..8 {
        for (mask, sign) in [(1u8 << corner, 1), (!(1u8 << corner), -1)] {
            let v = &table().cases[mask as usize].configurations[0].variants;
            assert_eq!(v.len(), 1);
            assert_eq!(v[0].triangles.len(), 1);
            let t = v[0].triangles[0].map(|e| midpoint2(e as usize));
            let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
            let away = sub(t[0], corner2(corner));
            assert!(sign * dot(n, away) > 0, "corner {corner}, mask {mask}");
        }
    }
}

/// The watertightness invariant on faces: two cells sharing a face (one's side-1 face, the other's
/// side-0 face on the same axis) with the same signs and decision on it put the same segments on
/// it, in opposite directions.
#[test]
fn shared_faces_are_split_identically_and_traversed_oppositely() {
    for axis in 0..3 {
        let (lo, hi) = (face_corners(2 * axis), face_corners(2 * axis + 1));
        let shift = 1usize << axis;
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                if (0..4).any(|k| inside(a, hi[k]) != inside(b, lo[k])) {
                    continue;
                }
                let to_b = |e: u8| {
                    let [p, q] = EDGES[e as usize];
                    edge_between(p as usize - shift, q as usize - shift) as u8
                };
                for joined in [false, true] {
                    let mut sa: Vec<(u8, u8)> =
                        face_segments(a, 2 * axis + 1, joined).into_iter().map(|(p, q)| (to_b(q), to_b(p))).collect();
                    let mut sb = face_segments(b, 2 * axis, joined);
                    sa.sort();
                    sb.sort();
                    assert_eq!(sa, sb, "axis {axis}, cases {a} and {b}, joined {joined}");
                }
            }
        }
    }
}

/// Complementary cases cross the same edges; under the opposite decisions (joining the inside of
/// one is keeping apart the inside of the other) their loops are each other's reversed, their
/// patches the same, and their tubes the same pairs of loops.
#[test]
fn complements_under_opposite_decisions_reverse_the_loops() {
    let canon = |l: &[u8]| {
        let k = (0..l.len()).min_by_key(|&k| l[k]).expect("non-empty");
        let mut v = l[k..].to_vec();
        v.extend_from_slice(&l[..k]);
        v
    };
    for c in 0..=255u8 {
        let (ca, cb) = (&table().cases[c as usize], &table().cases[!c as usize]);
        assert_eq!(ca.crossed, cb.crossed, "case {c}");
        assert_eq!(ca.ambiguous, cb.ambiguous, "case {c}");
        for a in &ca.configurations {
            let b = cb.configuration(!a.decisions & ca.ambiguous);
            let mut la: Vec<Vec<u8>> =
                a.loops.iter().map(|l| canon(&l.iter().rev().copied().collect::<Vec<_>>())).collect();
            let mut lb: Vec<Vec<u8>> = b.loops.iter().map(|l| canon(l)).collect();
            la.sort();
            lb.sort();
            assert_eq!(la, lb, "case {c}, decisions {:06b}", a.decisions);
            assert_eq!(a.patches, b.patches, "case {c}");
            let mut ra: Vec<Partition> = a.variants.iter().map(|v| v.regions).collect();
            let mut rb: Vec<Partition> = b.variants.iter().map(|v| v.regions).collect();
            ra.sort();
            rb.sort();
            assert_eq!(ra, rb, "case {c}");
        }
    }
}

/// A tube joins two patches of one sign across a patch of the other; its partition has one class
/// fewer than the patches.
#[test]
fn tubes_merge_two_patches_of_one_sign() {
    for (c, cfg, v) in all() {
        let Some([i, j]) = v.tube else { continue };
        let classes = |p: &Partition| p.iter().collect::<HashSet<_>>().len();
        assert_eq!(classes(&v.regions), classes(&cfg.patches) - 1, "case {c}");
        // the merged class is one sign
        for k in 0..8 {
            for l in 0..8 {
                if v.regions[k] == v.regions[l] {
                    assert_eq!(inside(c, k), inside(c, l), "case {c}: a region of two signs");
                }
            }
        }
        assert!(i < j && (j as usize) < cfg.loops.len());
    }
}

/// Every pair of face-adjacent cells, in any two cases that agree on the shared face, under every
/// combination of decisions that agree on it and in every variant: the union of their triangles
/// is a manifold surface whose only open edges are the face segments of the outer faces.
/// Mesh edges are only ever shared between cells that share a face, so this covers every way two
/// cells' triangulations could conflict.
#[test]
fn every_pair_of_adjacent_cells_fits_under_every_decision() {
    // vertex ids of the pair: cell a's edges 0..12 and interior vertices 12..16; cell b's edges
    // 16..28 (those on the shared face take a's ids) and interior vertices 28..32
    const N: usize = 32;
    let mut pairs = 0usize;
    for axis in 0..3 {
        let (lo, hi) = (face_corners(2 * axis), face_corners(2 * axis + 1));
        let shift = 1usize << axis;
        let b_id: [u8; 16] = std::array::from_fn(|e| {
            if e >= 12 {
                return 16 + e as u8;
            }
            let [p, q] = EDGES[e].map(usize::from);
            if (p >> axis) & 1 == 0 && (q >> axis) & 1 == 0 {
                edge_between(p + shift, q + shift) as u8
            } else {
                16 + e as u8
            }
        });
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                if (0..4).any(|k| inside(a, hi[k]) != inside(b, lo[k])) {
                    continue;
                }
                let (case_a, case_b) = (&table().cases[a as usize], &table().cases[b as usize]);
                let ambiguous_shared = case_b.ambiguous & (1 << (2 * axis)) != 0;
                for cfg_a in &case_a.configurations {
                    for cfg_b in &case_b.configurations {
                        // the same decision on the shared face (a's face 2·axis + 1 is b's face 2·axis)
                        if ambiguous_shared
                            && ((cfg_a.decisions >> (2 * axis + 1)) & 1) != ((cfg_b.decisions >> (2 * axis)) & 1)
                        {
                            continue;
                        }
                        // the open edges: face segments of the outer faces
                        let mut open = [[false; N]; N];
                        for (case, cfg, id, shared) in
                            [(a, cfg_a, None, 2 * axis + 1), (b, cfg_b, Some(&b_id), 2 * axis)]
                        {
                            for f in (0..6).filter(|&f| f != shared) {
                                for (p, q) in face_segments(case, f, cfg.decisions & (1 << f) != 0) {
                                    let m = |e: u8| id.map_or(e, |id| id[e as usize]) as usize;
                                    open[m(p)][m(q)] = true;
                                }
                            }
                        }
                        for va in &cfg_a.variants {
                            for vb in &cfg_b.variants {
                                let what = || {
                                    format!(
                                        "axis {axis}, cases {a} ({:06b}, {:?}) and {b} ({:06b}, {:?})",
                                        cfg_a.decisions, va.tube, cfg_b.decisions, vb.tube
                                    )
                                };
                                let tris = va
                                    .triangles
                                    .iter()
                                    .copied()
                                    .chain(vb.triangles.iter().map(|t| t.map(|e| b_id[e as usize])));
                                let mut used = [[0u8; N]; N];
                                // link[v][p] = q for the triangle (v, p, q); 255 for none
                                let mut link = [[u8::MAX; N]; N];
                                let mut degree = [0u8; N];
                                for t in tris {
                                    for k in 0..3 {
                                        let (v, p, q) = (t[k] as usize, t[(k + 1) % 3], t[(k + 2) % 3]);
                                        used[v][p as usize] += 1;
                                        assert_eq!(
                                            link[v][p as usize],
                                            u8::MAX,
                                            "{}: vertex {v}: link vertex {p} twice",
                                            what()
                                        );
                                        link[v][p as usize] = q;
                                        degree[v] += 1;
                                    }
                                }
                                for p in 0..N {
                                    for q in 0..N {
                                        let n = used[p][q];
                                        assert!(n <= 1, "{}: {p}->{q} used {n} times", what());
                                        if n == 1 {
                                            assert!(used[q][p] == 1 || open[p][q], "{}: {p}->{q} open", what());
                                        } else {
                                            assert!(!open[p][q], "{}: segment {p}->{q} missing", what());
                                        }
                                        if open[p][q] {
                                            assert!(used[q][p] == 0, "{}: {q}->{p} crosses a segment", what());
                                        }
                                    }
                                }
                                // every vertex's link is one path or one cycle
                                for v in 0..N {
                                    if degree[v] == 0 {
                                        continue;
                                    }
                                    let l = &link[v];
                                    let is_head = |x: usize| l.iter().any(|&q| q as usize == x);
                                    let starts: Vec<usize> =
                                        (0..N).filter(|&p| l[p] != u8::MAX && !is_head(p)).collect();
                                    assert!(
                                        starts.len() <= 1,
                                        "{}: vertex {v}: link of {} paths",
                                        what(),
                                        starts.len()
                                    );
                                    let start = starts
                                        .first()
                                        .copied()
                                        .unwrap_or_else(|| (0..N).find(|&p| l[p] != u8::MAX).expect("degree > 0"));
                                    let (mut x, mut steps) = (start, 0);
                                    while l[x] != u8::MAX && steps <= degree[v] as usize {
                                        x = l[x] as usize;
                                        steps += 1;
                                        if x == start {
                                            break;
                                        }
                                    }
                                    assert_eq!(
                                        steps,
                                        degree[v] as usize,
                                        "{}: vertex {v}: link not one path or cycle",
                                        what()
                                    );
                                }
                                pairs += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(pairs > 250_000, "{pairs} pairs");
}
