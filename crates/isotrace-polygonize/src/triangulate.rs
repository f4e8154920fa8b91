//! Triangulations of the iso-loops of one marching cubes cell: a loop as a disk, or two loops as
//! the tube (annulus) between them, the tunnels of Chernyaev's MC33 (1995). Both use only the
//! loops' own edge vertices, so a cell never adds vertices of its own.
//!
//! Quality is measured in the geometry of edge midpoints (the positions the vertices take for
//! values symmetric about the level): among the allowed triangulations the one maximizing the
//! smallest triangle quality, then the sum, is taken. One rule makes a triangulation *allowed*:
//! no chord may join two edges of one cube face. The cell across that face sees both vertices
//! too and might draw the same chord; the mesh edge would then be shared by four triangles. A
//! chord between edges on no common face belongs to this cell alone.

use crate::table::{midpoint2, share_a_face};

/// The quality 4√3 · area / (sum of squared sides) of a triangle of edge midpoints: 1 for an
/// equilateral triangle, 0 for a degenerate one.
pub(crate) fn quality(a: usize, b: usize, c: usize) -> f64 {
    let [pa, pb, pc] = [a, b, c].map(|e| midpoint2(e).map(f64::from));
    let d = |p: [f64; 3], q: [f64; 3]| [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let (u, v, w) = (d(pa, pb), d(pa, pc), d(pb, pc));
    let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let area = 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
    let l2 = |x: [f64; 3]| x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    4.0 * 3f64.sqrt() * area / (l2(u) + l2(v) + l2(w))
}

/// A score: (smallest quality, sum of qualities); larger is better.
type Score = (f64, f64);

const EMPTY: Score = (f64::INFINITY, 0.0);

fn join(a: Score, b: Score, q: f64) -> Score {
    (a.0.min(b.0).min(q), a.1 + b.1 + q)
}

fn better(a: Score, b: Option<Score>) -> bool {
    match b {
        None => true,
        Some(b) => a.0 > b.0 + 1e-12 || (a.0 > b.0 - 1e-12 && a.1 > b.1 + 1e-12),
    }
}

/// The best allowed triangulation of a loop as a disk, its triangles following the loop's
/// direction (so their right-hand normals agree with the loop's orientation); `None` when every
/// triangulation needs a forbidden chord. Dynamic programming over sub-polygons.
pub(crate) fn disk(lp: &[u8]) -> Option<Vec<[u8; 3]>> {
    let m = lp.len();
    let e = |i: usize| lp[i] as usize;
    // chord (i, j) allowed: a loop side, or a diagonal joining edges on no common face
    let allowed = |i: usize, j: usize| j == i + 1 || (i == 0 && j == m - 1) || !share_a_face(e(i), e(j));
    // best[i][j]: (score, split k) for the polygon i..=j, closed by the chord (i, j)
    let mut best = vec![vec![None::<(Score, usize)>; m]; m];
    for len in 2..m {
        for i in 0..m - len {
            let j = i + len;
            if !allowed(i, j) {
                continue;
            }
            for k in i + 1..j {
                let left = if k == i + 1 { Some(EMPTY) } else { best[i][k].map(|b| b.0) };
                let right = if j == k + 1 { Some(EMPTY) } else { best[k][j].map(|b| b.0) };
                let (Some(l), Some(r)) = (left, right) else { continue };
                let cand = join(l, r, quality(e(i), e(k), e(j)));
                if better(cand, best[i][j].map(|b| b.0)) {
                    best[i][j] = Some((cand, k));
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
        let k = best[i][j].expect("reachable").1;
        out.push([lp[i], lp[k], lp[j]]);
        stack.push((i, k));
        stack.push((k, j));
    }
    Some(out)
}

/// The tube between two loops: its triangles, where an index `SPLIT + k` stands for the interior
/// vertex on the k-th split rung, and the split rungs (pairs of edges).
pub(crate) struct Tube {
    pub triangles: Vec<[u8; 3]>,
    pub split: Vec<[u8; 2]>,
}

/// The first index of the placeholders [`Tube::triangles`] uses for split rungs.
pub(crate) const SPLIT: u8 = 32;

/// A band score: (forbidden rungs, smallest quality, sum of qualities); fewer forbidden rungs
/// first, then larger qualities.
type BandScore = (u32, f64, f64);

fn better_band(a: BandScore, b: Option<BandScore>) -> bool {
    match b {
        None => true,
        Some(b) => a.0 < b.0 || (a.0 == b.0 && better((a.1, a.2), Some((b.1, b.2)))),
    }
}

/// The best tube (annulus) between two loops, its boundary both loops in their own directions.
///
/// Two loops bounding one annulus run opposite ways around it, so the band walks `a` forward and
/// `b` backward: from the rung (aᵢ, bⱼ) an *a-step* adds the triangle (aᵢ, aᵢ₊₁, bⱼ), a *b-step*
/// the triangle (bⱼ, aᵢ, bⱼ₋₁). Every rung then appears once in each direction, and the loop
/// sides keep their directions. The band is a cyclic sequence of m a-steps and n b-steps through
/// m + n distinct rungs; it has a rung entered by a b-step and left by an a-step, so trying every
/// rung as that *anchor* covers every band: from the anchor, an a-step first, a b-step last, and
/// no rung twice (the path stays off the anchor's copies). The band with the fewest forbidden
/// rungs (two edges of one face), then the best quality, is taken; each forbidden rung it keeps
/// is split by an interior vertex (the two triangles beside it each become two or three), so the
/// mesh never holds a chord between two edges of one face.
pub(crate) fn tube(a: &[u8], b: &[u8]) -> Tube {
    let (m, n) = (a.len(), b.len());
    // (score, anchor, steps: true for an a-step)
    let mut best: Option<(BandScore, (usize, usize), Vec<bool>)> = None;
    for i0 in 0..m {
        for s in 0..n {
            // rung (i, j): a[(i0 + i) mod m] with b[(s - j) mod n]
            let ai = |i: usize| a[(i0 + i) % m] as usize;
            let bi = |j: usize| b[(s + n - j % n) % n] as usize;
            let cost = |i: usize, j: usize| share_a_face(ai(i), bi(j)) as u32;
            // rungs the path may use: not (0, j > 0), (m, 0) or (i < m, n), copies of the anchor's
            let open = |i: usize, j: usize| !((i == 0 && j > 0) || (i == m && j == 0) || (j == n && i < m));
            // dp[i][j]: best score reaching rung (i, j), and whether the last step was an a-step
            let mut dp = vec![vec![None::<(BandScore, bool)>; n + 1]; m + 1];
            dp[0][0] = Some(((cost(0, 0), f64::INFINITY, 0.0), false));
            for i in 0..=m {
                for j in 0..=n {
                    if (i, j) == (0, 0) || !open(i, j) {
                        continue;
                    }
                    // the closing rung (m, n) is the anchor, already counted
                    let here = if (i, j) == (m, n) { 0 } else { cost(i, j) };
                    let mut cell: Option<(BandScore, bool)> = None;
                    let mut consider = |from: Option<(BandScore, bool)>, q: f64, a_step: bool| {
                        if let Some((sc, _)) = from {
                            let cand = (sc.0 + here, sc.1.min(q), sc.2 + q);
                            if better_band(cand, cell.map(|c| c.0)) {
                                cell = Some((cand, a_step));
                            }
                        }
                    };
                    // the anchor is left by an a-step and re-entered by a b-step
                    if i > 0 && (i, j) != (m, n) {
                        consider(dp[i - 1][j], quality(ai(i - 1), ai(i), bi(j)), true);
                    }
                    if j > 0 {
                        consider(dp[i][j - 1], quality(bi(j - 1), ai(i), bi(j)), false);
                    }
                    dp[i][j] = cell;
                }
            }
            let Some((score, _)) = dp[m][n] else { continue };
            if !better_band(score, best.as_ref().map(|b| b.0)) {
                continue;
            }
            let mut steps = Vec::with_capacity(m + n);
            let (mut i, mut j) = (m, n);
            while (i, j) != (0, 0) {
                let a_step = dp[i][j].expect("on the path").1;
                steps.push(a_step);
                if a_step {
                    i -= 1;
                } else {
                    j -= 1;
                }
            }
            steps.reverse();
            best = Some((score, (i0, s), steps));
        }
    }
    let (_, (i0, s), steps) = best.expect("loops of 3 or more edges have a band");
    let ai = |i: usize| a[(i0 + i) % m];
    let bi = |j: usize| b[(s + n - j % n) % n];
    // the rungs along the band, and a placeholder vertex for each forbidden one
    let mut split: Vec<[u8; 2]> = Vec::new();
    let mut mid = |p: u8, q: u8| -> Option<u8> {
        if !share_a_face(p as usize, q as usize) {
            return None;
        }
        let k = split.iter().position(|r| *r == [p, q]).unwrap_or_else(|| {
            split.push([p, q]);
            split.len() - 1
        });
        Some(SPLIT + k as u8)
    };
    let (mut i, mut j) = (0, 0);
    let mut triangles = Vec::with_capacity(3 * (m + n));
    for a_step in steps {
        if a_step {
            // (aᵢ, aᵢ₊₁, bⱼ): sides aᵢ→aᵢ₊₁ (loop), aᵢ₊₁→bⱼ (leaving rung), bⱼ→aᵢ (entering rung)
            let t = [ai(i), ai(i + 1), bi(j)];
            let mids = [None, mid(ai(i + 1), bi(j)), mid(ai(i), bi(j))];
            triangles.extend(split_triangle(t, mids));
            i += 1;
        } else {
            // (bⱼ, aᵢ, bⱼ₊₁): sides bⱼ→aᵢ (entering rung), aᵢ→bⱼ₊₁ (leaving rung), bⱼ₊₁→bⱼ (loop)
            let t = [bi(j), ai(i), bi(j + 1)];
            let mids = [mid(ai(i), bi(j)), mid(ai(i), bi(j + 1)), None];
            triangles.extend(split_triangle(t, mids));
            j += 1;
        }
    }
    Tube { triangles, split }
}

/// A triangle cut at the points `mids[k]` on its sides (side k from vertex k to vertex k + 1),
/// at most two of them, into triangles of the same orientation.
fn split_triangle(t: [u8; 3], mids: [Option<u8>; 3]) -> Vec<[u8; 3]> {
    let v = |k: usize| t[k % 3];
    match mids.iter().filter(|m| m.is_some()).count() {
        0 => vec![t],
        1 => {
            let k = mids.iter().position(|m| m.is_some()).expect("one");
            let m = mids[k].expect("one");
            vec![[v(k), m, v(k + 2)], [m, v(k + 1), v(k + 2)]]
        }
        2 => {
            // the two cut sides are k and k + 1 (cyclically)
            let k = (0..3).find(|&k| mids[k].is_some() && mids[(k + 1) % 3].is_some()).expect("adjacent sides");
            let (mk, mk1) = (mids[k].expect("cut"), mids[(k + 1) % 3].expect("cut"));
            vec![[mk, v(k + 1), mk1], [v(k), mk, mk1], [v(k), mk1, v(k + 2)]]
        }
        _ => unreachable!("a loop side is never cut"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::table;
    use std::collections::HashMap;

    fn directed(tris: &[[u8; 3]]) -> HashMap<(u8, u8), i32> {
        let mut d = HashMap::new();
        for t in tris {
            for k in 0..3 {
                *d.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        d
    }

    #[test]
    fn a_triangle_loop_is_its_own_disk() {
        assert_eq!(disk(&[0, 4, 8]).expect("a triangle"), vec![[0, 4, 8]]);
    }

    /// The body-diagonal tunnel (MC33 case 4.1.2): the loops around corners 0 and 7 share no face,
    /// so they join into a prism of 6 triangles with no interior vertex, each rung used once each
    /// way, each loop side once in its own direction.
    #[test]
    fn the_body_diagonal_tube_is_a_prism() {
        let cfg = &table().cases[0b1000_0001].configurations[0];
        let (a, b) = (&cfg.loops[0], &cfg.loops[1]);
        let t = tube(a, b);
        assert!(t.split.is_empty());
        assert_eq!(t.triangles.len(), 6);
        let d = directed(&t.triangles);
        let side = |l: &[u8], p: u8, q: u8| (0..l.len()).any(|k| (l[k], l[(k + 1) % l.len()]) == (p, q));
        for (&(p, q), &n) in &d {
            assert_eq!(n, 1, "{p}->{q}");
            assert!(side(a, p, q) || side(b, p, q) || d.contains_key(&(q, p)), "{p}->{q} is neither a side nor paired");
        }
        for l in [a, b] {
            for k in 0..l.len() {
                assert!(d.contains_key(&(l[k], l[(k + 1) % l.len()])));
            }
        }
    }

    /// MC33 case 10.1.2 (corners 2, 3 and 4, 5: two opposite edges): every band between the two
    /// 4-loops needs rungs across a common face, which are split by interior vertices.
    #[test]
    fn forbidden_rungs_are_split() {
        let cfg = &table().cases[0b0011_1100].configurations[0];
        assert_eq!(cfg.loops.len(), 2);
        let t = tube(&cfg.loops[0], &cfg.loops[1]);
        assert!(!t.split.is_empty());
        for r in &t.split {
            assert!(share_a_face(r[0] as usize, r[1] as usize));
        }
        for tri in &t.triangles {
            for k in 0..3 {
                let (p, q) = (tri[k], tri[(k + 1) % 3]);
                if p < SPLIT && q < SPLIT && cfg.loops.iter().all(|l| !(l.contains(&p) && l.contains(&q))) {
                    assert!(!share_a_face(p as usize, q as usize), "rung {p}-{q} kept");
                }
            }
        }
        let d = directed(&t.triangles);
        assert!(d.values().all(|&n| n == 1));
    }

    #[test]
    fn split_triangles_keep_their_orientation() {
        // each piece's sides are sub-sides of the original's in its direction, or inner edges paired
        for mids in [[None, None, None], [Some(40), None, None], [None, Some(41), Some(42)], [Some(40), Some(41), None]]
        {
            let parts = split_triangle([0, 1, 2], mids);
            assert_eq!(parts.len(), 1 + mids.iter().flatten().count());
            let d = directed(&parts);
            assert!(d.values().all(|&n| n == 1));
            let mut boundary: Vec<(u8, u8)> = d.keys().filter(|&&(p, q)| !d.contains_key(&(q, p))).copied().collect();
            let mut chain: Vec<u8> = Vec::new();
            for k in 0..3u8 {
                chain.push(k);
                if let Some(m) = mids[k as usize] {
                    chain.push(m);
                }
            }
            let mut expected: Vec<(u8, u8)> =
                (0..chain.len()).map(|k| (chain[k], chain[(k + 1) % chain.len()])).collect();
            boundary.sort();
            expected.sort();
            assert_eq!(boundary, expected, "{mids:?}");
        }
    }
}
