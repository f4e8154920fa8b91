//! The marching cubes case table (Lorensen and Cline 1987), generated in code, not copied, with
//! every ambiguity resolved as the trilinear interpolant of the cell resolves it: faces by the
//! asymptotic decider (Nielson and Hamann 1991), interiors by the tunnels of Chernyaev's MC33
//! (1995; Lewiner et al. 2003). The decisions themselves, which read the corner values, are in
//! [`crate::decider`]; this module builds what each combination of decisions gives.
//!
//! Corner `i` of a cell sits at `(i & 1, (i >> 1) & 1, (i >> 2) & 1)`; a case is the 8-bit mask of
//! the corners that are *inside* (φ ≤ 0). Edge `4a + k` runs along axis `a` from the corner with
//! bit `a` clear to the one with it set; `k = b₀ + 2 b₁` gives the corner's coordinates on the two
//! other axes, in increasing axis order ([`EDGES`]). Face `2a + s` is the face `x_a = s`.
//!
//! A face whose corners alternate in sign around it (two inside corners on one diagonal) is
//! *ambiguous*: its iso-segments may join the two inside corners or keep them apart. A *decision
//! mask* holds one bit per face, set where the inside corners are joined across it; only the bits
//! of the case's ambiguous faces ([`ambiguous_faces`]) mean anything. For each case and each
//! decision mask, a [`Configuration`] is built in five steps:
//! 1. **Face segments** ([`face_segments`]). On each face, the crossed edges are joined by
//!    iso-segments: with 2 crossings, one segment; with 4, two segments, each cutting off one
//!    inside corner (inside kept apart) or one outside corner (inside joined). A face's segments
//!    depend only on its own signs and its decision, which the decider takes from the face's own 4
//!    values, so two cells sharing a face split it identically: that is what makes the mesh
//!    watertight.
//! 2. **Orientation.** Each segment P→Q is directed along d = n × i, n the face's outward normal
//!    and i a direction in the face toward the inside. The direction then follows Stokes' rule for
//!    a surface whose normal points away from the inside, and the two cells sharing a face
//!    traverse its segments in opposite directions.
//! 3. **Loops.** Every crossed edge is the head of one segment and the tail of one, so the directed
//!    segments form closed loops (3 to 12 edges long).
//! 4. **Patches.** The loops cut the cell's boundary into patches of one sign; a corner's patch is
//!    found by joining corners along uncrossed edges and across ambiguous faces as decided.
//! 5. **Variants.** Each loop may bound its own disk (the default), or two loops that border a
//!    common patch may bound one tube through the cell, which joins the two patches on their far
//!    sides into one region of the cell (MC33's tunnels: cases 4.1.2, 6.1.2, 7.4.2, 10.1.2,
//!    12.1.2, 13.5.2 and their complements). Each [`Variant`] records the partition of the
//!    corners into the cell's regions it produces; the interior test picks the variant whose
//!    partition the trilinear interpolant has ([`crate::decider`]). 656 configurations, 1080
//!    variants in all; at most one tube per cell (the trilinear interpolant was never found to
//!    need more in millions of random cells).
//!
//! Triangulations follow the loop direction, so right-hand normals point outward (toward φ > 0);
//! they maximize the smallest triangle quality in the geometry of edge midpoints, and no chord
//! joins two edges of one face (the neighbour across it could draw the same chord; a chord
//! between edges on no common face belongs to this cell alone). Where that rule leaves no
//! triangulation with edge vertices alone, the cell adds *interior vertices* of its own, fixed
//! weighted means of its edge vertices ([`InteriorVertex`], at most 3 a cell): a loop that cannot
//! be cut into triangles (some loops of 8, 9 and 12 edges, where faces are joined) becomes a fan
//! around the mean of its vertices, and a tube's rungs between edges of one face are split by a
//! vertex off the faces. The table is built once, on first use ([`table`]).

use crate::triangulate;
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

/// The four corners of each face `2 · axis + side`, in cyclic order: corners 0 and 2 of the list
/// are one diagonal, 1 and 3 the other.
pub(crate) const FACE_CORNERS: [[u8; 4]; 6] = {
    let mut f = [[0u8; 4]; 6];
    let mut face = 0;
    while face < 6 {
        let (a, side) = (face / 2, face % 2);
        let (u, v) = match a {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let st = [(0, 0), (1, 0), (1, 1), (0, 1)];
        let mut k = 0;
        while k < 4 {
            f[face][k] = ((side << a) | (st[k].0 << u) | (st[k].1 << v)) as u8;
            k += 1;
        }
        face += 1;
    }
    f
};

/// The first index that stands for an interior vertex in [`Variant::triangles`] (edges are
/// 0..12). Interior vertices belong to their cell alone, so no neighbour can disagree about them.
pub(crate) const FIRST_INTERIOR: u8 = 12;

/// An interior vertex: the weights (summing to 1) of the 12 edge vertices whose weighted mean it
/// is; only crossed edges have weight.
pub type InteriorVertex = [f32; 12];

/// The axis an edge runs along.
pub(crate) const fn edge_axis(edge: usize) -> usize {
    edge / 4
}

/// The two faces (`2 · axis + side`) that contain an edge.
pub(crate) fn edge_faces(edge: usize) -> [usize; 2] {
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
pub(crate) fn face_corners(face: usize) -> [usize; 4] {
    FACE_CORNERS[face].map(usize::from)
}

/// The edge joining two corners that differ in one bit.
pub(crate) fn edge_between(a: usize, b: usize) -> usize {
    EDGES.iter().position(|e| (e[0] as usize, e[1] as usize) == (a.min(b), a.max(b))).expect("adjacent corners")
}

/// Whether the case's corner is inside.
pub(crate) fn inside(case: u8, corner: usize) -> bool {
    (case >> corner) & 1 == 1
}

/// The 12-bit mask of the edges a case crosses (signs differ at the ends).
pub(crate) fn crossed_edges(case: u8) -> u16 {
    (0..12)
        .filter(|&e| inside(case, EDGES[e][0] as usize) != inside(case, EDGES[e][1] as usize))
        .fold(0, |m, e| m | (1 << e))
}

/// The 6-bit mask of a case's ambiguous faces: those whose corners alternate in sign.
pub(crate) fn ambiguous_faces(case: u8) -> u8 {
    (0..6).filter(|&f| is_ambiguous(case, f)).fold(0, |m, f| m | (1 << f))
}

fn is_ambiguous(case: u8, face: usize) -> bool {
    let c = face_corners(face).map(|c| inside(case, c));
    c[0] == c[2] && c[1] == c[3] && c[0] != c[1]
}

/// Twice the corner coordinates, so that edge midpoints are integer points.
pub(crate) fn corner2(c: usize) -> [i32; 3] {
    CORNERS[c].map(|x| 2 * x as i32)
}

/// Twice the midpoint of an edge.
pub(crate) fn midpoint2(edge: usize) -> [i32; 3] {
    let (a, b) = (corner2(EDGES[edge][0] as usize), corner2(EDGES[edge][1] as usize));
    [0, 1, 2].map(|k| (a[k] + b[k]) / 2)
}

pub(crate) fn sub(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn dot(a: [i32; 3], b: [i32; 3]) -> i32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The directed iso-segments (tail edge, head edge) of a case on one face; `joined` says, for an
/// ambiguous face, whether the inside corners are joined across it (it is ignored otherwise).
pub(crate) fn face_segments(case: u8, face: usize, joined: bool) -> Vec<(u8, u8)> {
    let corners = face_corners(face);
    let ins = corners.map(|c| inside(case, c));
    let (axis, side) = (face / 2, face % 2);
    let mut n = [0i32; 3];
    n[axis] = if side == 1 { 1 } else { -1 };
    // face edge k joins cyclic corners k and k + 1
    let edge = |k: usize| edge_between(corners[k % 4], corners[(k + 1) % 4]);
    let crossed: Vec<usize> = (0..4).filter(|&k| ins[k] != ins[(k + 1) % 4]).collect();
    // (the two crossed face edges, a direction toward the inside of the face), scaled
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
            // ambiguous face: cut off each corner of the sign kept apart on its own
            for k in (0..4).filter(|&k| ins[k] != joined) {
                let (e0, e1) = (edge(k + 3), edge(k)); // the face edges before and after corner k
                let (m0, m1) = (midpoint2(e0), midpoint2(e1));
                let mid2 = [0, 1, 2].map(|d| m0[d] + m1[d]);
                let c = corner2(corners[k]);
                // toward the corner when it is inside, away from it when it is outside
                let toward = [0, 1, 2].map(|d| 2 * c[d] - mid2[d]);
                let i = if ins[k] { toward } else { toward.map(|x| -x) };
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
pub(crate) fn share_a_face(a: usize, b: usize) -> bool {
    let (fa, fb) = (edge_faces(a), edge_faces(b));
    fa.iter().any(|f| fb.contains(f))
}

/// A partition of the 8 corners: each corner's label is the smallest corner of its class.
pub(crate) type Partition = [u8; 8];

/// The partition of the corners by a union-find's classes, labelled canonically.
pub(crate) fn canonical(parent: &mut [u8; 8]) -> Partition {
    fn find(p: &mut [u8; 8], mut x: u8) -> u8 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut label = [u8::MAX; 8];
    let mut out = [0u8; 8];
    for c in 0..8u8 {
        let root = find(parent, c);
        if label[root as usize] == u8::MAX {
            label[root as usize] = c;
        }
        out[c as usize] = label[root as usize];
    }
    out
}

pub(crate) fn union(parent: &mut [u8; 8], a: u8, b: u8) {
    fn find(p: &[u8; 8], mut x: u8) -> u8 {
        while p[x as usize] != x {
            x = p[x as usize];
        }
        x
    }
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}

/// One way the surface inside a cell can run, given its boundary loops.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Variant {
    /// The two loops (indices into [`Configuration::loops`]) joined by a tube, or `None` when
    /// every loop bounds its own disk.
    pub(crate) tube: Option<[u8; 2]>,
    /// The partition of the corners into the connected regions of the cell this surface leaves
    /// (inside and outside regions alike).
    pub(crate) regions: Partition,
    /// The triangles, counter-clockwise seen from outside (φ > 0): indices below
    /// [`FIRST_INTERIOR`] are edges, the others the interior vertices
    /// `interior[index - FIRST_INTERIOR]`.
    pub(crate) triangles: Vec<[u8; 3]>,
    /// The cell's own vertices, each a fixed weighted mean of its edge vertices.
    pub(crate) interior: Vec<InteriorVertex>,
}

/// A case together with the decisions on its ambiguous faces.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Configuration {
    /// The decision mask: bit f set where the inside corners are joined across face f (only the
    /// case's ambiguous faces have bits).
    pub(crate) decisions: u8,
    /// The closed loops of crossed edges, each in the direction of its surface's boundary.
    pub(crate) loops: Vec<Vec<u8>>,
    /// The partition of the corners into the patches the loops cut the cell's boundary into.
    pub(crate) patches: Partition,
    /// The variants: first the disks, then one tube for each pair of loops that border a common
    /// patch and can be joined (see [`Variant`]).
    pub(crate) variants: Vec<Variant>,
}

/// One case of the table: a corner mask, with every combination of decisions on its ambiguous
/// faces.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Case {
    /// The 12-bit mask of the crossed edges.
    pub(crate) crossed: u16,
    /// The 6-bit mask of the ambiguous faces.
    pub(crate) ambiguous: u8,
    /// The configurations, indexed by the decision bits of the ambiguous faces packed in face
    /// order ([`Case::configuration`] does the packing).
    pub(crate) configurations: Vec<Configuration>,
}

impl Case {
    /// The configuration of a decision mask (bits of faces that are not ambiguous are ignored).
    #[cfg(test)]
    pub(crate) fn configuration(&self, decisions: u8) -> &Configuration {
        &self.configurations[pack(decisions, self.ambiguous)]
    }
}

/// The bits of `decisions` at the set bits of `ambiguous`, packed to the low bits in face order.
#[cfg(test)]
pub(crate) fn pack(decisions: u8, ambiguous: u8) -> usize {
    let mut out = 0;
    let mut k = 0;
    for f in 0..6 {
        if ambiguous & (1 << f) != 0 {
            out |= (((decisions >> f) & 1) as usize) << k;
            k += 1;
        }
    }
    out
}

/// The inverse of [`pack`].
fn unpack(index: usize, ambiguous: u8) -> u8 {
    let mut out = 0u8;
    let mut k = 0;
    for f in 0..6 {
        if ambiguous & (1 << f) != 0 {
            out |= (((index >> k) & 1) as u8) << f;
            k += 1;
        }
    }
    out
}

/// The generated table: one [`Case`] per corner mask.
#[derive(Debug)]
pub(crate) struct CaseTable {
    /// Indexed by the mask of inside corners.
    pub(crate) cases: Vec<Case>,
}

/// The loops of a case under a decision mask.
fn build_loops(case: u8, decisions: u8) -> Vec<Vec<u8>> {
    let crossed = crossed_edges(case);
    let mut next = [u8::MAX; 12];
    for face in 0..6 {
        for (a, b) in face_segments(case, face, decisions & (1 << face) != 0) {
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
    loops
}

/// The patches of a case under a decision mask: corners joined along uncrossed edges and across
/// ambiguous faces on the side the decision joins.
pub(crate) fn patches(case: u8, decisions: u8) -> Partition {
    let mut parent = [0, 1, 2, 3, 4, 5, 6, 7];
    for [a, b] in EDGES {
        if inside(case, a as usize) == inside(case, b as usize) {
            union(&mut parent, a, b);
        }
    }
    for (face, &c) in FACE_CORNERS.iter().enumerate() {
        if is_ambiguous(case, face) {
            let joined = decisions & (1 << face) != 0;
            // the diagonal (c0, c2) is joined when its sign is the one the decision joins
            if inside(case, c[0] as usize) == joined {
                union(&mut parent, c[0], c[2]);
            } else {
                union(&mut parent, c[1], c[3]);
            }
        }
    }
    canonical(&mut parent)
}

/// The (inside, outside) patch labels on the two sides of a loop.
fn loop_sides(case: u8, patches: &Partition, lp: &[u8]) -> (u8, u8) {
    let [a, b] = EDGES[lp[0] as usize];
    let (i, o) = if inside(case, a as usize) { (a, b) } else { (b, a) };
    (patches[i as usize], patches[o as usize])
}

/// `partition` with the classes labelled `x` and `y` merged.
fn merged(partition: &Partition, x: u8, y: u8) -> Partition {
    let mut parent = [0, 1, 2, 3, 4, 5, 6, 7];
    for c in 0..8u8 {
        union(&mut parent, c, partition[c as usize]);
    }
    union(&mut parent, x, y);
    canonical(&mut parent)
}

/// Builds the configuration of a case under a decision mask (see the module page).
pub(crate) fn build_configuration(case: u8, decisions: u8) -> Configuration {
    let decisions = decisions & ambiguous_faces(case);
    let loops = build_loops(case, decisions);
    let patches = patches(case, decisions);
    let sides: Vec<(u8, u8)> = loops.iter().map(|lp| loop_sides(case, &patches, lp)).collect();
    let mut variants = vec![variant(&loops, None, patches)];
    for i in 0..loops.len() {
        for j in i + 1..loops.len() {
            let ((ia, oa), (ib, ob)) = (sides[i], sides[j]);
            // loops bordering a common patch; the tube joins the patches on their far sides
            let far = if ia == ib {
                (oa, ob)
            } else if oa == ob {
                (ia, ib)
            } else {
                continue;
            };
            variants.push(variant(&loops, Some([i, j]), merged(&patches, far.0, far.1)));
        }
    }
    Configuration { decisions, loops, patches, variants }
}

/// The variant of a configuration's loops with a tube between `tube` (or none), every other loop
/// a disk. A loop with no allowed triangulation becomes a fan around an interior vertex at the
/// mean of its vertices; a tube's forbidden rungs are split by interior vertices at
/// (p + q + g) / 3, p and q the rung's ends and g the mean of both loops' vertices (off the
/// cell's faces, since g is inside the cell).
fn variant(loops: &[Vec<u8>], tube: Option<[usize; 2]>, regions: Partition) -> Variant {
    let mut triangles = Vec::new();
    let mut interior: Vec<InteriorVertex> = Vec::new();
    let next = |interior: &Vec<InteriorVertex>| FIRST_INTERIOR + interior.len() as u8;
    if let Some([i, j]) = tube {
        let t = triangulate::tube(&loops[i], &loops[j]);
        let first = next(&interior);
        let both: Vec<u8> = loops[i].iter().chain(&loops[j]).copied().collect();
        for [p, q] in &t.split {
            let mut w = [0f32; 12];
            for &e in &both {
                w[e as usize] += 1.0 / (3.0 * both.len() as f32);
            }
            w[*p as usize] += 1.0 / 3.0;
            w[*q as usize] += 1.0 / 3.0;
            interior.push(w);
        }
        let renumber = |v: u8| if v >= triangulate::SPLIT { first + (v - triangulate::SPLIT) } else { v };
        triangles.extend(t.triangles.iter().map(|tri| tri.map(renumber)));
    }
    for (k, lp) in loops.iter().enumerate() {
        if tube.is_some_and(|t| t.contains(&k)) {
            continue;
        }
        match triangulate::disk(lp) {
            Some(t) => triangles.extend(t),
            None => {
                let c = next(&interior);
                let mut w = [0f32; 12];
                for &e in lp {
                    w[e as usize] = 1.0 / lp.len() as f32;
                }
                interior.push(w);
                let m = lp.len();
                triangles.extend((0..m).map(|i| [lp[i], lp[(i + 1) % m], c]));
            }
        }
    }
    Variant { tube: tube.map(|t| t.map(|k| k as u8)), regions, triangles, interior }
}

/// Builds one case with all its configurations.
pub(crate) fn build_case(case: u8) -> Case {
    let ambiguous = ambiguous_faces(case);
    let count = 1usize << ambiguous.count_ones();
    let configurations = (0..count).map(|index| build_configuration(case, unpack(index, ambiguous))).collect();
    Case { crossed: crossed_edges(case), ambiguous, configurations }
}

static TABLE: LazyLock<CaseTable> = LazyLock::new(|| CaseTable { cases: (0..=255u8).map(build_case).collect() });

/// The table, built on first use.
pub(crate) fn table() -> &'static CaseTable {
    &TABLE
}

#[cfg(test)]
mod tests;
