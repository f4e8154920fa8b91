//! The marching cubes case table (Lorensen and Cline 1987), generated in code, not copied.
//!
//! Corner `i` of a cell sits at `(i & 1, (i >> 1) & 1, (i >> 2) & 1)`; a case is the 8-bit mask of
//! the corners that are *inside* (φ ≤ 0). Edge `4a + k` runs along axis `a` from the corner with
//! bit `a` clear to the one with it set; `k = b₀ + 2 b₁` gives the corner's coordinates on the two
//! other axes, in increasing axis order ([`EDGES`]).
//!
//! For each of the 256 cases the table is built in four steps:
//! 1. **Face segments.** On each of the 6 faces, the crossed edges (signs differ at the ends) are
//!    joined by iso-segments: with 2 crossings, one segment; with 4 (an *ambiguous* face, the two
//!    inside corners diagonal), two segments, each cutting off one inside corner: **inside corners
//!    are kept separate** (outside is connected across the face). The rule reads only the face's
//!    own 4 signs, so the two cells sharing a face split it identically: that is what makes the
//!    mesh watertight.
//! 2. **Orientation.** Each segment P→Q is directed along d = n × i, n the face's outward normal
//!    and i a direction in the face toward the inside corners the segment cuts off. The direction
//!    then follows Stokes' rule for a surface whose normal points away from the inside, and the two
//!    cells sharing a face traverse its segments in opposite directions.
//! 3. **Loops.** Every crossed edge is the head of one segment and the tail of one, so the directed
//!    segments form closed loops (3 to 12 edges long).
//! 4. **Triangulation.** Each loop is cut into triangles whose vertex order follows the loop, so
//!    their right-hand normals point outward (toward φ > 0). Among all triangulations of the loop
//!    the one maximizing the smallest triangle quality (in the geometry of edge midpoints) is taken,
//!    with one constraint: no diagonal may join two edges of the same cube face, since the
//!    neighbour across that face might choose the same diagonal and the mesh edge would then be
//!    shared by four triangles.
//!
//! Interior ambiguities (Chernyaev's cases with a possible tunnel) are resolved implicitly: each
//! loop becomes its own disk. The table is built once, on first use ([`table`]).

use std::sync::LazyLock;

/// The corner positions: corner `i` at `(i & 1, (i >> 1) & 1, (i >> 2) & 1)`.
pub const CORNERS: [[u8; 3]; 8] = {
    let mut c = [[0u8; 3]; 8];
    let mut i = 0;
    while i < 8 {
        c[i] = [(i & 1) as u8, ((i >> 1) & 1) as u8, ((i >> 2) & 1) as u8];
        i += 1;
    }
    c
};

/// The 12 edges as (lower corner, upper corner); edge `4a + k` runs along axis `a`.
pub const EDGES: [[u8; 2]; 12] = {
    let mut e = [[0u8; 2]; 12];
    let mut a = 0;
    while a < 3 {
        let (u, v) = match a {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let mut k = 0;
        while k < 4 {
            let c0 = ((k & 1) << u) | ((k >> 1) << v);
            e[4 * a + k] = [c0 as u8, (c0 | (1 << a)) as u8];
            k += 1;
        }
        a += 1;
    }
    e
};

/// The axis an edge runs along.
pub const fn edge_axis(edge: usize) -> usize {
    edge / 4
}

/// The two faces (`2 · axis + side`) that contain an edge.
pub fn edge_faces(edge: usize) -> [usize; 2] {
    let a = edge_axis(edge);
    let c = EDGES[edge][0] as usize;
    let mut out = [0; 2];
    let mut n = 0;
    for b in 0..3 {
        if b != a {
            out[n] = 2 * b + ((c >> b) & 1);
            n += 1;
        }
    }
    out
}

/// The four corners of face `2 · axis + side`, in cyclic order.
pub fn face_corners(face: usize) -> [usize; 4] {
    let (a, side) = (face / 2, face % 2);
    let (u, v) = match a {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(s, t)| (side << a) | (s << u) | (t << v))
}

/// The edge joining two corners that differ in one bit.
fn edge_between(a: usize, b: usize) -> usize {
    EDGES.iter().position(|e| (e[0] as usize, e[1] as usize) == (a.min(b), a.max(b))).expect("adjacent corners")
}

/// Whether the case's corner is inside.
fn inside(case: u8, corner: usize) -> bool {
    (case >> corner) & 1 == 1
}

/// One case of the table.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Case {
    /// The 12-bit mask of the crossed edges.
    pub crossed: u16,
    /// The closed loops of crossed edges, each in the direction of its surface's boundary.
    pub loops: Vec<Vec<u8>>,
    /// The triangles, as edge indices, counter-clockwise seen from outside (φ > 0).
    pub triangles: Vec<[u8; 3]>,
}

/// The generated table: one [`Case`] per corner mask.
#[derive(Debug)]
pub struct CaseTable {
    /// Indexed by the mask of inside corners.
    pub cases: Vec<Case>,
}

/// Twice the corner coordinates, so that edge midpoints are integer points.
fn corner2(c: usize) -> [i32; 3] {
    CORNERS[c].map(|x| 2 * x as i32)
}

fn midpoint2(edge: usize) -> [i32; 3] {
    let (a, b) = (corner2(EDGES[edge][0] as usize), corner2(EDGES[edge][1] as usize));
    [0, 1, 2].map(|k| (a[k] + b[k]) / 2)
}

fn sub(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [i32; 3], b: [i32; 3]) -> i32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The directed iso-segments (tail edge, head edge) of a case on one face.
pub fn face_segments(case: u8, face: usize) -> Vec<(u8, u8)> {
    let corners = face_corners(face);
    let ins = corners.map(|c| inside(case, c));
    let (axis, side) = (face / 2, face % 2);
    let mut n = [0i32; 3];
    n[axis] = if side == 1 { 1 } else { -1 };
    // face edge k joins cyclic corners k and k + 1
    let edge = |k: usize| edge_between(corners[k % 4], corners[(k + 1) % 4]);
    let crossed: Vec<usize> = (0..4).filter(|&k| ins[k] != ins[(k + 1) % 4]).collect();
    // (the two crossed face edges, a direction toward the inside corners they cut off), scaled
    let mut undirected: Vec<(usize, usize, [i32; 3])> = Vec::new();
    match crossed.len() {
        0 => {}
        2 => {
            // i ∝ mean(inside corners) − mean(outside corners), scaled by the counts to stay integer
            let n_in = ins.iter().filter(|&&b| b).count() as i32;
            let n_out = 4 - n_in;
            let mut s_in = [0; 3];
            let mut s_out = [0; 3];
            for k in 0..4 {
                let p = corner2(corners[k]);
                let s = if ins[k] { &mut s_in } else { &mut s_out };
                for d in 0..3 {
                    s[d] += p[d];
                }
            }
            let i = [0, 1, 2].map(|d| s_in[d] * n_out - s_out[d] * n_in);
            undirected.push((edge(crossed[0]), edge(crossed[1]), i));
        }
        4 => {
            // ambiguous face: cut off each inside corner on its own
            for k in (0..4).filter(|&k| ins[k]) {
                let (e0, e1) = (edge(k + 3), edge(k)); // the face edges before and after corner k
                let (m0, m1) = (midpoint2(e0), midpoint2(e1));
                let mid2 = [0, 1, 2].map(|d| m0[d] + m1[d]);
                let c = corner2(corners[k]);
                let i = [0, 1, 2].map(|d| 2 * c[d] - mid2[d]);
                undirected.push((e0, e1, i));
            }
        }
        _ => unreachable!("a square has an even number of sign changes"),
    }
    undirected
        .into_iter()
        .map(|(a, b, i)| {
            let d = cross(n, i);
            let s = dot(sub(midpoint2(b), midpoint2(a)), d);
            debug_assert!(s != 0, "a segment is never parallel to n × i");
            if s > 0 { (a as u8, b as u8) } else { (b as u8, a as u8) }
        })
        .collect()
}

/// Whether two edges lie on a common cube face.
pub fn share_a_face(a: usize, b: usize) -> bool {
    let (fa, fb) = (edge_faces(a), edge_faces(b));
    fa.iter().any(|f| fb.contains(f))
}

/// The quality 4√3 · area / (sum of squared sides) of a triangle of edge midpoints: 1 for an
/// equilateral triangle, 0 for a degenerate one.
fn quality(a: usize, b: usize, c: usize) -> f64 {
    let [pa, pb, pc] = [a, b, c].map(|e| midpoint2(e).map(f64::from));
    let d = |p: [f64; 3], q: [f64; 3]| [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let (u, v, w) = (d(pa, pb), d(pa, pc), d(pb, pc));
    let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let area = 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
    let l2 = |x: [f64; 3]| x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    4.0 * 3f64.sqrt() * area / (l2(u) + l2(v) + l2(w))
}

/// The triangulation of a loop that maximizes the smallest triangle quality (then the sum), among
/// those with no diagonal between edges of a common face. Dynamic programming over sub-polygons.
fn triangulate(lp: &[u8]) -> Option<Vec<[u8; 3]>> {
    let m = lp.len();
    let e = |i: usize| lp[i] as usize;
    // chord (i, j) allowed: a loop side, or a diagonal joining edges on no common face
    let allowed = |i: usize, j: usize| j == i + 1 || (i == 0 && j == m - 1) || !share_a_face(e(i), e(j));
    // best[i][j]: (min quality, sum quality, split k) for the polygon i..=j, with chord (i, j)
    let mut best = vec![vec![None::<(f64, f64, usize)>; m]; m];
    for len in 2..m {
        for i in 0..m - len {
            let j = i + len;
            if !allowed(i, j) {
                continue;
            }
            for k in i + 1..j {
                let left = if k == i + 1 { Some((f64::INFINITY, 0.0, 0)) } else { best[i][k] };
                let right = if j == k + 1 { Some((f64::INFINITY, 0.0, 0)) } else { best[k][j] };
                let (Some(l), Some(r)) = (left, right) else { continue };
                let q = quality(e(i), e(k), e(j));
                let cand = (l.0.min(r.0).min(q), l.1 + r.1 + q, k);
                let better = match best[i][j] {
                    None => true,
                    Some(b) => cand.0 > b.0 + 1e-12 || (cand.0 > b.0 - 1e-12 && cand.1 > b.1 + 1e-12),
                };
                if better {
                    best[i][j] = Some(cand);
                }
            }
        }
    }
    best[0][m - 1]?;
    let mut out = Vec::with_capacity(m - 2);
    let mut stack = vec![(0, m - 1)];
    while let Some((i, j)) = stack.pop() {
        if j < i + 2 {
            continue;
        }
        let k = best[i][j].expect("reachable").2;
        out.push([lp[i], lp[k], lp[j]]);
        stack.push((i, k));
        stack.push((k, j));
    }
    Some(out)
}

/// Builds one case.
pub fn build_case(case: u8) -> Case {
    let crossed = (0..12).filter(|&e| inside(case, EDGES[e][0] as usize) != inside(case, EDGES[e][1] as usize));
    let crossed: u16 = crossed.fold(0, |m, e| m | (1 << e));
    let mut next = [u8::MAX; 12];
    for face in 0..6 {
        for (a, b) in face_segments(case, face) {
            assert_eq!(next[a as usize], u8::MAX, "case {case}: edge {a} starts two segments");
            next[a as usize] = b;
        }
    }
    let mut visited = 0u16;
    let mut loops = Vec::new();
    for start in 0..12u8 {
        if crossed & (1 << start) == 0 || visited & (1 << start) != 0 {
            continue;
        }
        let mut lp = vec![start];
        visited |= 1 << start;
        let mut e = next[start as usize];
        while e != start {
            assert!(e != u8::MAX && visited & (1 << e) == 0, "case {case}: the segments do not close");
            visited |= 1 << e;
            lp.push(e);
            e = next[e as usize];
        }
        loops.push(lp);
    }
    let triangles = loops
        .iter()
        .flat_map(|lp| triangulate(lp).unwrap_or_else(|| panic!("case {case}: loop {lp:?} has no allowed triangulation")))
        .collect();
    Case { crossed, loops, triangles }
}

static TABLE: LazyLock<CaseTable> = LazyLock::new(|| CaseTable { cases: (0..=255u8).map(build_case).collect() });

/// The table, built on first use.
pub fn table() -> &'static CaseTable {
    &TABLE
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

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
    }

    #[test]
    fn empty_and_full_cases_have_no_triangles() {
        assert!(table().cases[0].triangles.is_empty());
        assert!(table().cases[255].triangles.is_empty());
    }

    #[test]
    fn triangles_use_only_crossed_edges_and_every_crossed_edge_once_per_loop() {
        for (c, case) in table().cases.iter().enumerate() {
            let mut seen = 0u16;
            for lp in &case.loops {
                assert!(lp.len() >= 3, "case {c}");
                for &e in lp {
                    assert_eq!(seen & (1 << e), 0, "case {c}: edge {e} in two loops");
                    seen |= 1 << e;
                }
            }
            assert_eq!(seen, case.crossed, "case {c}");
            let expected: usize = case.loops.iter().map(|l| l.len() - 2).sum();
            assert_eq!(case.triangles.len(), expected, "case {c}");
            for t in &case.triangles {
                for &e in t {
                    assert!(case.crossed & (1 << e) != 0, "case {c}: triangle uses uncrossed edge {e}");
                }
                assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "case {c}");
                assert!(quality(t[0] as usize, t[1] as usize, t[2] as usize) > 0.1, "case {c}: sliver {t:?}");
            }
        }
    }

    /// The triangles of a case form disks whose boundaries are exactly its loops, traversed in
    /// loop order, and whose inner edges are shared by two triangles in opposite directions.
    #[test]
    fn triangles_tile_the_loops_consistently() {
        for (c, case) in table().cases.iter().enumerate() {
            let mut directed: HashMap<(u8, u8), i32> = HashMap::new();
            for t in &case.triangles {
                for k in 0..3 {
                    *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
                }
            }
            let mut boundary: Vec<(u8, u8)> = directed
                .iter()
                .filter(|&(&(a, b), &n)| n > 0 && !directed.contains_key(&(b, a)))
                .map(|(&k, _)| k)
                .collect();
            for (&(a, b), &n) in &directed {
                assert_eq!(n, 1, "case {c}: directed edge {a}->{b} used {n} times");
            }
            boundary.sort();
            let mut segments: Vec<(u8, u8)> =
                case.loops.iter().flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()]))).collect();
            segments.sort();
            assert_eq!(boundary, segments, "case {c}");
        }
    }

    #[test]
    fn loops_are_made_of_face_segments() {
        for (c, case) in table().cases.iter().enumerate() {
            let mut all: Vec<(u8, u8)> = (0..6).flat_map(|f| face_segments(c as u8, f)).collect();
            all.sort();
            let mut segments: Vec<(u8, u8)> =
                case.loops.iter().flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()]))).collect();
            segments.sort();
            assert_eq!(all, segments, "case {c}");
        }
    }

    /// The watertightness invariant: two cells sharing a face (one's side-1 face, the other's
    /// side-0 face on the same axis) with the same signs on it put the same segments on it, in
    /// opposite directions.
    #[test]
    fn shared_faces_are_split_identically_and_traversed_oppositely() {
        for axis in 0..3 {
            let (lo, hi) = (face_corners(2 * axis), face_corners(2 * axis + 1));
            let shift = 1usize << axis;
            for a in 0..=255u8 {
                for b in 0..=255u8 {
                    // cell a's upper face is cell b's lower face: corner hi[k] of a is lo[k] of b
                    if (0..4).any(|k| inside(a, hi[k]) != inside(b, lo[k])) {
                        continue;
                    }
                    // map an edge of a's upper face to the same geometric edge of b's lower face
                    let to_b = |e: u8| {
                        let [p, q] = EDGES[e as usize];
                        edge_between(p as usize - shift, q as usize - shift) as u8
                    };
                    let mut sa: Vec<(u8, u8)> =
                        face_segments(a, 2 * axis + 1).into_iter().map(|(p, q)| (to_b(q), to_b(p))).collect();
                    let mut sb = face_segments(b, 2 * axis);
                    sa.sort();
                    sb.sort();
                    assert_eq!(sa, sb, "axis {axis}, cases {a} and {b}");
                }
            }
        }
    }

    #[test]
    fn no_diagonal_joins_two_edges_of_one_face() {
        for (c, case) in table().cases.iter().enumerate() {
            for lp in &case.loops {
                let m = lp.len();
                let sides: Vec<(u8, u8)> = (0..m).map(|k| (lp[k].min(lp[(k + 1) % m]), lp[k].max(lp[(k + 1) % m]))).collect();
                for t in case.triangles.iter().filter(|t| t.iter().all(|e| lp.contains(e))) {
                    for k in 0..3 {
                        let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                        if !sides.contains(&(a, b)) {
                            assert!(!share_a_face(a as usize, b as usize), "case {c}: diagonal {a}-{b}");
                        }
                    }
                }
            }
        }
    }

    /// Complementary cases cross the same edges. Where no face is ambiguous, the rule cannot tell
    /// inside from outside, and the complement's loops are the case's loops reversed.
    #[test]
    fn complements_cross_the_same_edges_and_reverse_unambiguous_loops() {
        let canon = |l: &[u8]| {
            let k = (0..l.len()).min_by_key(|&k| l[k]).expect("non-empty");
            let mut v = l[k..].to_vec();
            v.extend_from_slice(&l[..k]);
            v
        };
        let mut unambiguous = 0;
        for c in 0..=255u8 {
            let (a, b) = (&table().cases[c as usize], &table().cases[!c as usize]);
            assert_eq!(a.crossed, b.crossed, "case {c}");
            let ambiguous = (0..6).any(|f| face_segments(c, f).len() == 2);
            if ambiguous {
                continue;
            }
            unambiguous += 1;
            let mut la: Vec<Vec<u8>> = a.loops.iter().map(|l| canon(&l.iter().rev().copied().collect::<Vec<_>>())).collect();
            let mut lb: Vec<Vec<u8>> = b.loops.iter().map(|l| canon(l)).collect();
            la.sort();
            lb.sort();
            assert_eq!(la, lb, "case {c}");
        }
        assert!(unambiguous > 100, "{unambiguous}");
    }

    /// A single inside corner is cut off by one triangle whose normal points away from it.
    #[test]
    fn single_corner_triangles_face_away_from_the_corner() {
        for corner in 0..8 {
            for (mask, sign) in [(1u8 << corner, 1), (!(1u8 << corner), -1)] {
                let case = &table().cases[mask as usize];
                assert_eq!(case.triangles.len(), 1);
                let t = case.triangles[0].map(|e| midpoint2(e as usize));
                let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
                let away = sub(t[0], corner2(corner));
                assert!(sign * dot(n, away) > 0, "corner {corner}, mask {mask}");
            }
        }
    }

    /// In every case the surface's area vector (the sum of triangle area vectors) points from the
    /// inside corners toward the outside ones wherever the two centroids differ.
    #[test]
    fn area_vectors_point_outward() {
        for (c, case) in table().cases.iter().enumerate() {
            let mut area = [0i32; 3];
            for t in &case.triangles {
                let p = t.map(|e| midpoint2(e as usize));
                let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
                for d in 0..3 {
                    area[d] += n[d];
                }
            }
            let (mut s_in, mut s_out, mut n_in) = ([0i32; 3], [0i32; 3], 0);
            for k in 0..8 {
                let p = corner2(k);
                let s = if inside(c as u8, k) { n_in += 1; &mut s_in } else { &mut s_out };
                for d in 0..3 {
                    s[d] += p[d];
                }
            }
            let n_out = 8 - n_in;
            let dir = [0, 1, 2].map(|d| s_out[d] * n_in - s_in[d] * n_out);
            if dir != [0; 3] && n_in > 0 && n_out > 0 {
                assert!(dot(area, dir) > 0, "case {c}: area {area:?} vs {dir:?}");
            }
        }
    }
}
