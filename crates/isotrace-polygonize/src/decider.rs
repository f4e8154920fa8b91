//! The decisions that make marching cubes follow the trilinear interpolant of each cell: the
//! asymptotic decider on faces (Nielson and Hamann 1991) and an interior test for tunnels (the
//! ambiguity of Chernyaev's MC33, 1995, tested as in Lewiner et al. 2003 by slicing the cell),
//! and the one entry point every polygonizer uses to triangulate a cell, [`cell_triangles`].
//!
//! **Faces.** On a face whose corners alternate in sign, the bilinear interpolant has a saddle of
//! value (φ₀φ₂ − φ₁φ₃)/(φ₀ + φ₂ − φ₁ − φ₃), corners 0 and 2 inside (φ ≤ 0), 1 and 3 outside. The
//! denominator is negative, so the saddle is inside, and the inside corners are joined across the
//! face, exactly when φ₀φ₂ ≥ φ₁φ₃. Products of two f32 values are exact in f64, so the test is
//! exact, reads the face's 4 values only and is symmetric in them: the two cells sharing a face
//! always decide alike, which keeps the mesh watertight.
//!
//! **Interior.** Once the faces are decided, the loops on the cell's boundary are fixed, and so
//! are the patches of one sign they cut the boundary into. The surface inside may still be one
//! disk per loop or a tube joining two loops (MC33's cases 4.1.2, 6.1.2, 7.4.2, 10.1.2, 12.1.2,
//! 13.5.2 and their complements), which merges two patches into one region of the cell. Which
//! patches the trilinear interpolant F connects inside the cell is found by sweeping planes
//! z = t ([`interior_regions`]): in each the interpolant is bilinear, with corner values
//! a(t), b(t), c(t), d(t) linear in t, and its sign regions are read off by the face rule above
//! (the "plane of the saddle" of Lewiner et al.). Their structure can change only where a corner
//! value crosses zero or where q(t) = a(t)c(t) − b(t)d(t), the saddle's numerator, does (one root
//! of a linear, two of a quadratic equation), so one plane between consecutive events tells it
//! all. Connections along the cell's side faces and vertical edges are the patches' already;
//! what the interior adds is the diagonal an ambiguous plane joins, which joins the patches of
//! its two ends. That gives the connected regions of F ≤ 0 and F > 0 in the cell as a partition
//! of its corners, and the variant of the table with that partition is taken; where none has it
//! (never seen, but ties and rounding at degenerate values could), the disks. The interior
//! decision is the cell's alone, so it cannot break watertightness.
//!
//! **Cost.** Only cells whose case has an ambiguous face or a possible tube read their values; the
//! others take their triangles straight from a 256-entry table. On smooth fields that is nearly
//! every cell (none at all in the 32-blob scene of `blobs_timing`, 229k surface cells at 256³);
//! on white noise, where half the cells must decide, meshing takes about twice as long.
//!
//! ```
//! use isotrace_polygonize::cell_triangles;
//! // corners 0 and 7 (opposite ends of the body diagonal) inside, the rest barely outside:
//! // the trilinear interpolant joins them by a tunnel (MC33 case 4.1.2), one surface of 6 triangles
//! let values = [-1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, -1.0];
//! let cell = cell_triangles(&values, 0.0)?;
//! assert_eq!(cell.case, 0b1000_0001);
//! assert!(cell.tube.is_some());
//! assert_eq!(cell.triangles.len(), 6);
//! // values far from the level: two separate corners, one triangle each
//! let values = [-1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -1.0];
//! let cell = cell_triangles(&values, 0.0)?;
//! assert!(cell.tube.is_none() && cell.triangles.len() == 2);
//! # Ok::<(), isotrace_polygonize::PolygonizeError>(())
//! ```

use crate::PolygonizeError;
use crate::table::{CORNERS, Configuration, FACE_CORNERS, InteriorVertex, Partition, Variant, canonical, table, union};
use std::sync::LazyLock;

/// Whether the inside corners of an ambiguous face are joined across it (the asymptotic decider):
/// `inside` are the φ values of the face's two inside corners, `outside` those of the others.
#[inline]
pub(crate) fn joined_across(inside: [f32; 2], outside: [f32; 2]) -> bool {
    // exact: a product of two f32 values fits an f64
    (inside[0] as f64) * (inside[1] as f64) >= (outside[0] as f64) * (outside[1] as f64)
}

/// The decision mask of a cell: bit f set where face f is ambiguous and its inside corners are
/// joined across it.
#[cfg(test)]
pub(crate) fn face_decisions(phi: &[f32; 8]) -> u8 {
    let mut mask = 0;
    for (f, c) in FACE_CORNERS.iter().enumerate() {
        let v = c.map(|c| phi[c as usize]);
        let ins = v.map(|x| x <= 0.0);
        if ins[0] == ins[2] && ins[1] == ins[3] && ins[0] != ins[1] {
            let (i, o) = if ins[0] { ([v[0], v[2]], [v[1], v[3]]) } else { ([v[1], v[3]], [v[0], v[2]]) };
            if joined_across(i, o) {
                mask |= 1 << f;
            }
        }
    }
    mask
}

/// A few numbers in a fixed array (the sweep allocates nothing).
struct Few<const N: usize> {
    items: [f64; N],
    len: usize,
}

impl<const N: usize> Few<N> {
    fn new() -> Self {
        Self { items: [0.0; N], len: 0 }
    }

    fn push(&mut self, x: f64) {
        self.items[self.len] = x;
        self.len += 1;
    }
}

/// Pushes the roots in (0, 1) of α t² + β t + γ.
fn quadratic_roots<const N: usize>(alpha: f64, beta: f64, gamma: f64, out: &mut Few<N>) {
    let scale = alpha.abs().max(beta.abs()).max(gamma.abs());
    if scale == 0.0 || !scale.is_finite() {
        return;
    }
    let (a, b, c) = (alpha / scale, beta / scale, gamma / scale);
    let mut push = |t: f64| {
        if t > 0.0 && t < 1.0 {
            out.push(t);
        }
    };
    if a.abs() < 1e-12 {
        if b != 0.0 {
            push(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // the stable pair: no cancellation in either root
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            push(q / a);
            if q != 0.0 {
                push(c / q);
            }
        }
    }
}

/// The partition of the corners into the connected regions of F ≤ 0 and F > 0 inside the cell,
/// F the trilinear interpolant of `phi`, by sweeping planes z = t (see the module page), starting
/// from the boundary's `patches`.
///
/// In a plane z = t, two columns that are neighbours on the square are joined along a side face,
/// and a column's points of one sign are joined along its vertical edge to the edge's end of that
/// sign: all of that is boundary connectivity, which `patches` already holds. What only the
/// interior adds is the diagonal a plane joins where its corners alternate in sign; its two ends
/// belong to the patches of those columns' ends of that sign. So the sweep samples one plane
/// between consecutive events and joins, in each ambiguous plane, the joined diagonal's corners.
pub(crate) fn interior_regions(phi: &[f32; 8], patches: &Partition) -> Partition {
    let v = phi.map(f64::from);
    // a canonical partition is its own union-find forest: every label labels itself
    let mut parent = *patches;
    let ins0 = [0, 1, 2, 3].map(|c| v[c] <= 0.0);
    let ins1 = [4, 5, 6, 7].map(|c| v[c] <= 0.0);
    let alternating = |i: [bool; 4]| i[0] == i[3] && i[1] == i[2] && i[0] != i[1];
    if ins0 == ins1 && !alternating(ins0) {
        // no column changes sign, so no plane is ambiguous
        return canonical(&mut parent);
    }
    // column c of the sweep runs from corner c (z = 0) to corner c + 4 (z = 1)
    let d = [0, 1, 2, 3].map(|c| v[c + 4] - v[c]);
    // at most 4 sign changes of the columns and 2 roots of q
    let mut events = Few::<6>::new();
    for c in 0..4 {
        if ins0[c] != ins1[c] {
            let t = v[c] / (v[c] - v[c + 4]);
            if t > 0.0 && t < 1.0 {
                events.push(t);
            }
        }
    }
    // q(t) = a₀(t) a₃(t) − a₁(t) a₂(t), the diagonals (0, 3) and (1, 2) of the plane
    quadratic_roots(
        d[0] * d[3] - d[1] * d[2],
        v[0] * d[3] + v[3] * d[0] - v[1] * d[2] - v[2] * d[1],
        v[0] * v[3] - v[1] * v[2],
        &mut events,
    );
    let events = &mut events.items[..events.len];
    events.sort_unstable_by(f64::total_cmp);
    let mut prev = 0.0;
    for &e in events.iter().chain(std::iter::once(&1.0)) {
        if e <= prev {
            continue;
        }
        let t = 0.5 * (prev + e);
        prev = e;
        let a = [0, 1, 2, 3].map(|c| (1.0 - t) * v[c] + t * v[c + 4]);
        let ins = a.map(|x| x <= 0.0);
        if !alternating(ins) {
            continue;
        }
        let (i, o) = if ins[0] { ((0, 3), (1, 2)) } else { ((1, 2), (0, 3)) };
        let joined = a[i.0] * a[i.1] >= a[o.0] * a[o.1];
        let (p, q) = if joined { i } else { o };
        // the end of each column with the diagonal's sign
        let sign = ins[p];
        let end = |c: usize| if ins0[c] == sign { c } else { c + 4 } as u8;
        union(&mut parent, end(p), end(q));
    }
    canonical(&mut parent)
}

/// The variant of a configuration the trilinear interpolant of `phi` has: its index in
/// [`Configuration::variants`] (0, the disks, unless a tube's partition matches).
pub(crate) fn interior_variant(phi: &[f32; 8], config: &Configuration) -> usize {
    if config.variants.len() == 1 {
        return 0;
    }
    let regions = interior_regions(phi, &config.patches);
    config.variants.iter().position(|v| v.regions == regions).unwrap_or(0)
}

/// The triangulation of one cell, as the table gives it for the cell's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellTriangulation {
    /// The corner mask: bit i set where corner i (at `(i & 1, (i >> 1) & 1, (i >> 2) & 1)`) is
    /// inside.
    pub case: u8,
    /// The decisions on the case's ambiguous faces, a bit a face: set where the asymptotic decider
    /// joins the face's inside corners.
    pub decisions: u8,
    /// The crossed edges, a 12-bit mask (edge numbering of [`EDGES`](crate::EDGES)).
    pub crossed: u16,
    /// The two loops joined by a tunnel, if any (indices into the configuration's loops).
    pub tube: Option<[u8; 2]>,
    /// The triangles, counter-clockwise seen from outside (toward larger values): indices
    /// 0..12 are the vertices on the crossed edges, 12 and up the interior vertices.
    pub triangles: &'static [[u8; 3]],
    /// The interior vertices, each the weighted mean of the edge vertices
    /// ([`CellTriangulation::interior_position`]).
    pub interior: &'static [InteriorVertex],
}

impl CellTriangulation {
    /// The case's ambiguous faces, a bit a face: those with two diagonally opposite corners inside
    /// and the other two outside, where the face decisions apply.
    pub fn ambiguous_faces(&self) -> u8 {
        table().cases[self.case as usize].ambiguous
    }

    /// The position of interior vertex `k` (triangle index `12 + k`) from the cell's edge vertex
    /// positions (only crossed edges are read). The dense driver computes it exactly so.
    pub fn interior_position(&self, k: usize, edge_positions: &[[f32; 3]; 12]) -> [f32; 3] {
        interior_point(&self.interior[k], |e| edge_positions[e])
    }
}

/// The weighted mean `w` of the points `p(e)` over the edges with weight, in f32, edge order.
#[inline]
pub(crate) fn interior_point(w: &InteriorVertex, p: impl Fn(usize) -> [f32; 3]) -> [f32; 3] {
    let mut out = [0f32; 3];
    for (e, &we) in w.iter().enumerate() {
        if we != 0.0 {
            let q = p(e);
            for d in 0..3 {
                out[d] += we * q[d];
            }
        }
    }
    out
}

/// Triangulates one cell from its 8 corner values: corner i (at `(i & 1, (i >> 1) & 1,
/// (i >> 2) & 1)`, see [`CORNERS`]) is inside when `values[i] ≤ level`, and the surface faces
/// the larger values. Faces and interior are decided as the module page says, so any two
/// polygonizers that call this with the same values (the dense driver does, with φ and level 0)
/// produce the same triangles, and neighbouring cells fit.
///
/// Refuses NaN values or level.
pub fn cell_triangles(values: &[f32; 8], level: f32) -> Result<CellTriangulation, PolygonizeError> {
    if level.is_nan() {
        return Err(PolygonizeError::BadParameter { name: "level", value: level.to_string(), expected: "a number" });
    }
    if let Some(i) = values.iter().position(|v| v.is_nan()) {
        return Err(PolygonizeError::NonFinite {
            what: "the cell",
            index: CORNERS[i].map(usize::from),
            position: CORNERS[i].map(f64::from),
        });
    }
    let phi = values.map(|v| if level == 0.0 { v } else { (v - level).clamp(-f32::MAX, f32::MAX) });
    Ok(triangulate_cell(&phi))
}

/// [`cell_triangles`] on φ values (inside φ ≤ 0), with no checks.
pub(crate) fn triangulate_cell(phi: &[f32; 8]) -> CellTriangulation {
    let case = phi.iter().enumerate().fold(0u8, |m, (i, &v)| m | (((v <= 0.0) as u8) << i));
    triangulate_case(case, phi)
}

/// [`triangulate_cell`] of a cell whose case (corner mask of `phi`) is known.
#[inline]
pub(crate) fn triangulate_case(case: u8, phi: &[f32; 8]) -> CellTriangulation {
    let faces = &AMBIGUOUS[case as usize];
    // the configuration's index packs the decisions of the ambiguous faces in face order
    let mut index = 0;
    for (k, [a, b, c, d]) in faces.faces[..faces.count as usize].iter().enumerate() {
        if joined_across([phi[*a as usize], phi[*b as usize]], [phi[*c as usize], phi[*d as usize]]) {
            index |= 1 << k;
        }
    }
    let c = &table().cases[case as usize];
    let config = &c.configurations[index];
    let v: &Variant = &config.variants[interior_variant(phi, config)];
    CellTriangulation {
        case,
        decisions: config.decisions,
        crossed: c.crossed,
        tube: v.tube,
        triangles: &v.triangles,
        interior: &v.interior,
    }
}

/// A case's ambiguous faces in face order, each as its inside diagonal's two corners, then its
/// outside diagonal's.
struct AmbiguousFaces {
    count: u8,
    faces: [[u8; 4]; 6],
}

static AMBIGUOUS: LazyLock<Vec<AmbiguousFaces>> = LazyLock::new(|| {
    (0..=255u8)
        .map(|case| {
            let mut out = AmbiguousFaces { count: 0, faces: [[0; 4]; 6] };
            for (f, c) in FACE_CORNERS.iter().enumerate() {
                if table().cases[case as usize].ambiguous & (1 << f) != 0 {
                    let inside0 = (case >> c[0]) & 1 == 1;
                    out.faces[out.count as usize] =
                        if inside0 { [c[0], c[2], c[1], c[3]] } else { [c[1], c[3], c[0], c[2]] };
                    out.count += 1;
                }
            }
            out
        })
        .collect()
});

/// The table in the form the dense driver's inner loops want: for each case, its triangles when
/// it needs no decision, or a flag that it does.
pub(crate) struct HotCase {
    /// The crossed edges.
    pub crossed: u16,
    /// The triangle count when `!decide`.
    pub count: u8,
    /// Whether the case has an ambiguous face or a possible tube, so its values must be read.
    pub decide: bool,
    /// The triangles when `!decide`.
    pub triangles: [[u8; 3]; 12],
}

/// The 256 hot cases.
pub(crate) static HOT: LazyLock<Vec<HotCase>> = LazyLock::new(|| {
    table()
        .cases
        .iter()
        .map(|c| {
            let decide = c.ambiguous != 0 || c.configurations[0].variants.len() > 1;
            let t = &c.configurations[0].variants[0].triangles;
            let mut triangles = [[0u8; 3]; 12];
            let count = if decide {
                0
            } else {
                triangles[..t.len()].copy_from_slice(t);
                t.len() as u8
            };
            HotCase { crossed: c.crossed, count, decide, triangles }
        })
        .collect()
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::FIRST_INTERIOR;
    use isotrace_geom::test_random::SplitMix;

    fn trilinear(v: &[f32; 8], p: [f64; 3]) -> f64 {
        (0..8)
            .map(|c| {
                let w: f64 = (0..3).map(|d| if (c >> d) & 1 == 1 { p[d] } else { 1.0 - p[d] }).product();
                w * v[c] as f64
            })
            .sum()
    }

    /// The partition of the corners into the connected regions of F ≤ 0 and F > 0, F the
    /// trilinear interpolant, by flood fill over an (n + 1)³ sampling (6-neighbours), and the
    /// number of regions.
    fn flood(v: &[f32; 8], n: usize) -> (Partition, usize) {
        let m = n + 1;
        let idx = |i: usize, j: usize, k: usize| (k * m + j) * m + i;
        let mut ins = vec![false; m * m * m];
        for k in 0..m {
            for j in 0..m {
                for i in 0..m {
                    ins[idx(i, j, k)] = trilinear(v, [i, j, k].map(|x| x as f64 / n as f64)) <= 0.0;
                }
            }
        }
        let mut label = vec![u32::MAX; m * m * m];
        let mut regions = 0;
        for s in 0..label.len() {
            if label[s] != u32::MAX {
                continue;
            }
            label[s] = regions;
            let mut stack = vec![s];
            while let Some(p) = stack.pop() {
                let (i, j, k) = (p % m, (p / m) % m, p / (m * m));
                let mut visit = |q: usize| {
                    if label[q] == u32::MAX && ins[q] == ins[p] {
                        label[q] = regions;
                        stack.push(q);
                    }
                };
                if i > 0 {
                    visit(p - 1);
                }
                if i + 1 < m {
                    visit(p + 1);
                }
                if j > 0 {
                    visit(p - m);
                }
                if j + 1 < m {
                    visit(p + m);
                }
                if k > 0 {
                    visit(p - m * m);
                }
                if k + 1 < m {
                    visit(p + m * m);
                }
            }
            regions += 1;
        }
        let corner: [u32; 8] = std::array::from_fn(|c| label[idx(n * (c & 1), n * ((c >> 1) & 1), n * ((c >> 2) & 1))]);
        let partition = std::array::from_fn(|c| (0..8).find(|&d| corner[d] == corner[c]).expect("itself") as u8);
        (partition, regions as usize)
    }

    /// The connected components of a cell's triangles (sharing vertices).
    fn components(tris: &[[u8; 3]]) -> usize {
        let mut parent: Vec<usize> = (0..32).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                x = p[x];
            }
            x
        }
        let mut used = [false; 32];
        for t in tris {
            for k in 0..3 {
                used[t[k] as usize] = true;
                let (a, b) = (find(&mut parent, t[k] as usize), find(&mut parent, t[(k + 1) % 3] as usize));
                parent[a.max(b)] = a.min(b);
            }
        }
        (0..32).filter(|&v| used[v] && find(&mut parent, v) == v).count()
    }

    /// Whether the cell's regions stay the same under small perturbations of its values (2% of
    /// the largest magnitude), so that a finite sampling can resolve them: thin tunnels and
    /// near-touching sheets are left out of the comparisons with flood fill.
    fn stable(rng: &mut SplitMix, v: &[f32; 8]) -> bool {
        let scale = v.iter().fold(0f32, |m, x| m.max(x.abs()));
        let regions = |v: &[f32; 8]| {
            let cell = triangulate_cell(v);
            let config = table().cases[cell.case as usize].configuration(cell.decisions);
            (cell.case, interior_regions(v, &config.patches))
        };
        let here = regions(v);
        (0..8).all(|_| {
            let w: [f32; 8] = std::array::from_fn(|c| v[c] + 0.02 * scale * (rng.unit() as f32 * 2.0 - 1.0));
            regions(&w) == here
        })
    }

    /// Random values with the signs of `case`, magnitudes spread toward 0.
    fn values_of_case(rng: &mut SplitMix, case: u8) -> [f32; 8] {
        std::array::from_fn(|c| {
            let m = (rng.unit() * rng.unit()).max(1e-6) as f32;
            if (case >> c) & 1 == 1 { -m } else { m }
        })
    }

    #[test]
    fn the_face_rule_is_the_saddle_test() {
        let mut rng = SplitMix(7);
        for _ in 0..10_000 {
            let v = [0, 1, 2, 3].map(|_| (rng.unit() * 2.0 - 1.0) as f32);
            let ins = v.map(|x| x <= 0.0);
            if !(ins[0] == ins[2] && ins[1] == ins[3] && ins[0] != ins[1]) {
                continue;
            }
            let (i, o) = if ins[0] { ([v[0], v[2]], [v[1], v[3]]) } else { ([v[1], v[3]], [v[0], v[2]]) };
            let [v0, v1, v2, v3] = v.map(f64::from);
            let saddle = (v0 * v2 - v1 * v3) / (v0 + v2 - v1 - v3);
            if saddle.abs() > 1e-9 {
                assert_eq!(joined_across(i, o), saddle <= 0.0, "{v:?}: saddle {saddle}");
            }
            // symmetric: the order of each pair does not matter
            assert_eq!(joined_across(i, o), joined_across([i[1], i[0]], [o[1], o[0]]));
        }
        // a tie (saddle exactly at the level) joins the inside, as φ = 0 counts as inside
        assert!(joined_across([-1.0, -1.0], [1.0, 1.0]));
        assert!(!joined_across([-1.0, -0.5], [1.0, 1.0]));
        assert!(joined_across([-2.0, -1.0], [1.0, 1.0]));
    }

    /// Two cells sharing a face, each with its own other corners, decide that face alike.
    #[test]
    fn cells_sharing_a_face_decide_it_alike() {
        let mut rng = SplitMix(11);
        for axis in 0..3 {
            for _ in 0..2000 {
                let lower: [f32; 8] = std::array::from_fn(|_| (rng.unit() * 2.0 - 1.0) as f32);
                // the upper neighbour's side-0 corners are the lower cell's side-1 corners
                let upper: [f32; 8] = std::array::from_fn(|c| {
                    if (c >> axis) & 1 == 0 { lower[c | (1 << axis)] } else { (rng.unit() * 2.0 - 1.0) as f32 }
                });
                let (a, b) = (face_decisions(&lower), face_decisions(&upper));
                assert_eq!((a >> (2 * axis + 1)) & 1, (b >> (2 * axis)) & 1, "axis {axis}: {lower:?} / {upper:?}");
            }
        }
    }

    /// The sweep finds the regions of the trilinear interpolant: on random cells with a possible
    /// tunnel, its partition of the corners is the one a fine flood fill of the interpolant finds,
    /// and the cell's surface has one component fewer than the cell has regions.
    #[test]
    fn the_interior_test_matches_a_fine_sampling_of_the_trilinear_interpolant() {
        let mut rng = SplitMix(12345);
        let (mut compared, mut tubes, mut candidates) = (0, 0, 0);
        while candidates < 150 {
            let v: [f32; 8] = std::array::from_fn(|_| (rng.unit() * 2.0 - 1.0) as f32);
            let cell = triangulate_cell(&v);
            let config = table().cases[cell.case as usize].configuration(cell.decisions);
            if config.variants.len() == 1 {
                continue;
            }
            candidates += 1;
            if !stable(&mut rng, &v) {
                continue; // a feature too thin for the sampling to resolve
            }
            let fine = flood(&v, 24);
            compared += 1;
            let regions = interior_regions(&v, &config.patches);
            assert_eq!(regions, fine.0, "{v:?}");
            assert_eq!(components(cell.triangles) + 1, fine.1, "{v:?}");
            tubes += cell.tube.is_some() as usize;
        }
        assert!(compared >= 100, "{compared} of 150 compared");
        assert!(tubes >= 1, "no tunnel among {compared}");
    }

    /// MC33's interior ambiguities, each with values on both sides of its interior test: the
    /// sweep picks the disks or the tunnel exactly as the trilinear interpolant has it.
    #[test]
    fn known_tunnel_configurations_follow_the_interpolant() {
        // (name, inside corners, decision mask)
        let known: [(&str, u8, u8); 7] = [
            ("4.1.2: two corners on a body diagonal", 0b1000_0001, 0),
            ("6.1.2: an edge and a body-opposite corner", 0b1000_0011, 0),
            ("7.4.2: three corners, every face joined", 0b0001_0110, 0b01_0101),
            ("10.1.2: two opposite edges", 0b0011_1100, 0),
            ("10.1.2, complement sign", 0b0011_1100, 0b00_0011),
            ("12.1.2: an L of three corners and a fourth", 0b0110_1010, 0),
            ("13.5.2: the checkerboard, three faces each way", 0b0110_1001, 0b01_0110),
        ];
        let mut rng = SplitMix(99);
        for (name, case, decisions) in known {
            let config = table().cases[case as usize].configuration(decisions);
            assert!(config.variants.len() > 1, "{name}");
            let mut seen = vec![0usize; config.variants.len()];
            let mut checked = vec![0usize; config.variants.len()];
            for _ in 0..200_000 {
                let v = values_of_case(&mut rng, case);
                if face_decisions(&v) & table().cases[case as usize].ambiguous != decisions {
                    continue;
                }
                let k = interior_variant(&v, config);
                seen[k] += 1;
                if checked[k] < 3 && stable(&mut rng, &v) {
                    assert_eq!(config.variants[k].regions, flood(&v, 24).0, "{name}: {v:?}");
                    checked[k] += 1;
                }
                if checked[0] >= 3 && checked[1..].iter().sum::<usize>() >= 2 {
                    break;
                }
            }
            assert!(checked[0] >= 3, "{name}: disks checked {checked:?}, seen {seen:?}");
            assert!(checked[1..].iter().sum::<usize>() >= 2, "{name}: tunnels checked {checked:?}, seen {seen:?}");
        }
    }

    /// The body-diagonal pair at the exact saddle: values chosen so the interpolant's centre
    /// value crosses the level. The disks (two components) turn into the tube (one component).
    #[test]
    fn the_body_diagonal_joins_when_the_centre_is_inside() {
        for (outside, tube) in [(1.0f32, false), (0.5, false), (0.1, true), (0.05, true)] {
            let v = [-1.0, outside, outside, outside, outside, outside, outside, -1.0];
            let cell = cell_triangles(&v, 0.0).unwrap();
            assert_eq!(cell.tube.is_some(), tube, "outside {outside}");
            assert_eq!(components(cell.triangles), if tube { 1 } else { 2 });
            assert_eq!(flood(&v, 24).1, if tube { 2 } else { 3 }, "outside {outside}");
        }
    }

    #[test]
    fn cell_triangles_takes_a_level_and_refuses_nan() {
        let v = [0.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0];
        let at = cell_triangles(&v, 1.0).unwrap();
        assert_eq!(at.case, 1);
        assert_eq!(at.triangles.len(), 1);
        assert_eq!(at.crossed, 0b1_0001_0001);
        let shifted = cell_triangles(&v.map(|x| x - 1.0), 0.0).unwrap();
        assert_eq!(at, shifted);
        let mut bad = v;
        bad[5] = f32::NAN;
        let e = cell_triangles(&bad, 0.0).unwrap_err();
        assert!(matches!(e, PolygonizeError::NonFinite { index: [1, 0, 1], .. }), "{e:?}");
        assert!(e.to_string().contains("NaN"), "{e}");
        assert!(matches!(cell_triangles(&v, f32::NAN), Err(PolygonizeError::BadParameter { name: "level", .. })));
        // infinities are values like any other
        let inf = cell_triangles(&[f32::NEG_INFINITY, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, f32::INFINITY], 0.0).unwrap();
        assert_eq!(inf.case, 1);
    }

    /// Interior vertices sit at the weighted mean of the edge vertices, strictly inside the cell.
    #[test]
    fn interior_vertices_lie_inside_the_cell() {
        let mut rng = SplitMix(5);
        let mut found = 0;
        for _ in 0..20_000 {
            let v: [f32; 8] = std::array::from_fn(|_| (rng.unit() * 2.0 - 1.0) as f32);
            let cell = triangulate_cell(&v);
            if cell.interior.is_empty() {
                continue;
            }
            found += 1;
            // edge vertices by linear interpolation
            let edges: [[f32; 3]; 12] = std::array::from_fn(|e| {
                let [a, b] = crate::table::EDGES[e].map(usize::from);
                let t = if (cell.crossed >> e) & 1 == 1 { v[a] / (v[a] - v[b]) } else { 0.5 };
                std::array::from_fn(|d| CORNERS[a][d] as f32 + t * (CORNERS[b][d] as f32 - CORNERS[a][d] as f32))
            });
            for k in 0..cell.interior.len() {
                let p = cell.interior_position(k, &edges);
                assert!(p.iter().all(|&x| x > 0.0 && x < 1.0), "{p:?} for {v:?}");
            }
            assert!(cell.triangles.iter().flatten().any(|&i| i >= FIRST_INTERIOR));
        }
        assert!(found > 100, "{found}");
    }
}
