//! Shared checks for the polygonizer tests.
#![allow(dead_code)]

use isotrace_field::Field;
use isotrace_geom::{Point3, Vector3};
use isotrace_mesh::Mesh;
use isotrace_polygonize::{PolygonizeError, VolumeOptions, marching_cubes_volume};

/// The mesh of a C-order volume at `level` with this crate's volume conventions (the object is
/// `value ≥ level`, triangles and gradient normals facing decreasing values), a level outside the
/// data's range allowed (it meshes to nothing).
pub fn volume_mesh(
    values: &[f32],
    dims: [usize; 3],
    level: f32,
    spacing: [f32; 3],
    origin: [f32; 3],
) -> Result<Mesh, PolygonizeError> {
    let options = VolumeOptions::default()
        .with_level(level as f64)
        .with_spacing(spacing)
        .with_origin(origin)
        .with_allow_level_outside_range(true);
    marching_cubes_volume(values, dims, &options).map(|out| out.mesh)
}

/// Asserts the mesh is closed, consistently oriented, manifold and encloses positive volume
/// ([`isotrace_mesh::check_closed_outward`]), naming `what` when it is not.
pub fn assert_closed_outward(mesh: &Mesh, what: &str) {
    if let Err(e) = isotrace_mesh::check_closed_outward(mesh) {
        panic!("{what}: {e}");
    }
}

/// The fraction of the mesh's area whose triangle normal agrees with the field's gradient at
/// the triangle's centroid, where the gradient is not zero (by area, so that slivers of coarse
/// grids, which can lean either way, count for little), and the smallest cosine between vertex
/// normals and the gradient at the vertex.
pub fn orientation_agreement(mesh: &Mesh, field: &Field) -> (f64, f64) {
    orientation_of(mesh, field, |_| true)
}

/// [`orientation_agreement`] over the connected components of the mesh that a grid of cell size
/// `cell` resolves: those whose mean thickness 3 · |volume| / area is at least two cells (a ball
/// of radius R has 3V/A = R, a tube of radius r has 1.5 r; 1 when no component qualifies).
///
/// Why: a triangle follows the surface only where the surface is flat at the scale of a cell.
/// In a tube, sheet or blob thinner than a cell or two (a segment whose strength barely exceeds
/// the threshold), the vertices sit on lattice edges up to a cell from the thin surface, a
/// triangle can span the tube's axis, and its centroid can lie where the gradient points the other
/// way, whatever the mesher does; such a component is checked by the closedness, orientation
/// consistency and volume of the mesh instead. The axis-aligned extent of a component does not
/// tell that (a thin diagonal tube spans the whole grid); its thickness does. A flipped triangle
/// on a resolved component still disagrees with the gradient and shows.
pub fn resolved_orientation_agreement(mesh: &Mesh, field: &Field, cell: f64) -> (f64, f64) {
    let (labels, _) = mesh.component_labels();
    let resolved: Vec<bool> = mesh.components().iter().map(|c| 3.0 * c.volume.abs() >= 2.0 * cell * c.area).collect();
    orientation_of(mesh, field, |t| resolved[labels[mesh.triangles[t][0] as usize] as usize])
}

/// The area-weighted agreement over the triangles `keep` accepts, and the vertex normals' check.
fn orientation_of(mesh: &Mesh, field: &Field, keep: impl Fn(usize) -> bool) -> (f64, f64) {
    let mut agree = 0.0;
    let mut total = 0.0;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        let n = (b - a).cross(c - a);
        let area = n.length();
        if area < 1e-12 || !keep(t) {
            continue;
        }
        let g = field.gradient((a + b + c) / 3.0);
        // a centroid where the field is flat (outside every support, on a coarse grid) says nothing
        if g == Vector3::ZERO {
            continue;
        }
        total += area;
        if n.dot(g) > 0.0 {
            agree += area;
        }
    }
    let mut min_cos: f64 = 1.0;
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        let g = field.gradient(p.as_dvec3()).normalize();
        min_cos = min_cos.min(n.as_dvec3().dot(g));
    }
    (if total > 0.0 { agree / total } else { 1.0 }, min_cos)
}

/// The largest |distance from `center` − `radius`| over the vertices.
pub fn radial_error(mesh: &Mesh, center: Point3, radius: f64) -> f64 {
    mesh.positions.iter().map(|p| ((p.as_dvec3() - center).length() - radius).abs()).fold(0.0, f64::max)
}

/// The mesh's triangles by their corner positions (bit patterns), each rotated to start at its
/// smallest corner (keeping its orientation), sorted: equal for two meshes exactly when they have
/// the same oriented triangles, however their vertices are numbered.
pub fn canonical_triangles(mesh: &Mesh) -> Vec<[[u32; 3]; 3]> {
    let mut out: Vec<[[u32; 3]; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            let c = t.map(|v| mesh.positions[v as usize].to_array().map(f32::to_bits));
            let first = (0..3).min_by_key(|&i| c[i]).expect("three corners");
            [c[first], c[(first + 1) % 3], c[(first + 2) % 3]]
        })
        .collect();
    out.sort_unstable();
    out
}

/// Asserts two meshes have the same oriented triangles at the same positions and, vertex by
/// vertex, the same normals (to rounding).
pub fn assert_same_mesh(a: &Mesh, b: &Mesh, what: &str) {
    assert_eq!(a.triangle_count(), b.triangle_count(), "{what}: triangle counts");
    assert_eq!(a.vertex_count(), b.vertex_count(), "{what}: vertex counts");
    assert!(canonical_triangles(a) == canonical_triangles(b), "{what}: the triangles differ");
    let normal_of = |m: &Mesh| {
        let mut v: Vec<([u32; 3], [f32; 3])> =
            m.positions.iter().zip(&m.normals).map(|(p, n)| (p.to_array().map(f32::to_bits), n.to_array())).collect();
        // vertices on different edges can share a position (where φ is 0 at a lattice point)
        v.sort_unstable_by_key(|e| (e.0, e.1.map(f32::to_bits)));
        v
    };
    assert_eq!(a.normals.len(), b.normals.len(), "{what}: normal counts");
    for (x, y) in normal_of(a).iter().zip(normal_of(b)) {
        assert_eq!(x.0, y.0, "{what}: vertex positions differ");
        let d = (0..3).map(|k| (x.1[k] - y.1[k]).abs()).fold(0.0, f32::max);
        assert!(d < 1e-5, "{what}: normals differ by {d} at {:?}: {:?} vs {:?}", x.0.map(f32::from_bits), x.1, y.1);
    }
}

/// The connected components of the lattice points of `grid` on one side of the surface, as
/// marching cubes classifies them (inside: f32 φ ≤ 0), under 6-connectivity (neighbours across a
/// lattice edge) or 26-connectivity (the whole 3 × 3 × 3 neighbourhood).
pub fn lattice_components(
    field: &Field,
    grid: &isotrace_polygonize::GridSpec,
    inside: bool,
    connectivity: u32,
) -> usize {
    assert!(connectivity == 6 || connectivity == 26);
    let n = grid.samples();
    let index = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let mut class = vec![false; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                class[index(i, j, k)] = ((field.value(grid.point(i, j, k)) as f32) <= 0.0) == inside;
            }
        }
    }
    let offsets: Vec<[i64; 3]> = (0..27)
        .map(|c| [c % 3 - 1, (c / 3) % 3 - 1, c / 9 - 1])
        .filter(|d| {
            let nonzero = d.iter().filter(|&&x| x != 0).count();
            nonzero > 0 && (connectivity == 26 || nonzero == 1)
        })
        .collect();
    let mut seen = vec![false; class.len()];
    let mut components = 0;
    let mut stack = Vec::new();
    for start in 0..class.len() {
        if !class[start] || seen[start] {
            continue;
        }
        components += 1;
        seen[start] = true;
        stack.push(start);
        while let Some(p) = stack.pop() {
            let (i, j, k) = ((p % n[0]) as i64, ((p / n[0]) % n[1]) as i64, (p / (n[0] * n[1])) as i64);
            for d in &offsets {
                let (a, b, c) = (i + d[0], j + d[1], k + d[2]);
                if a < 0 || b < 0 || c < 0 || a >= n[0] as i64 || b >= n[1] as i64 || c >= n[2] as i64 {
                    continue;
                }
                let q = index(a as usize, b as usize, c as usize);
                if class[q] && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
    }
    components
}

/// What a closed, consistently oriented polygonizer of the lattice must produce: its surface
/// components separate the inside and outside lattice components, one surface between each
/// adjacent pair, and (S³ being simply connected) regions and surfaces form a tree, so there are
/// (inside components + outside components − 1) surfaces. Which components those are depends on
/// how a method connects diagonal neighbours, between 6-connectivity and 26-connectivity; where
/// both give the same counts on both sides the topology is robust and the count is exact for
/// every method; elsewhere it lies between the two.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExpectedComponents {
    /// The fewest surface components a consistent method can produce.
    pub at_least: usize,
    /// The most.
    pub at_most: usize,
}

impl ExpectedComponents {
    /// The expectation for `field` on `grid`, whose boundary points must all be outside.
    pub fn of(field: &Field, grid: &isotrace_polygonize::GridSpec) -> Self {
        let (in6, in26) = (lattice_components(field, grid, true, 6), lattice_components(field, grid, true, 26));
        let (out6, out26) = (lattice_components(field, grid, false, 6), lattice_components(field, grid, false, 26));
        if in6 + in26 == 0 {
            return Self { at_least: 0, at_most: 0 };
        }
        Self { at_least: in26 + out26 - 1, at_most: in6 + out6 - 1 }
    }

    /// Whether every consistent method must give the same count.
    pub fn is_exact(&self) -> bool {
        self.at_least == self.at_most
    }

    /// Whether `count` is possible.
    pub fn admits(&self, count: usize) -> bool {
        (self.at_least..=self.at_most).contains(&count)
    }
}

/// Whether continuation's seeds `points` reach every surface of the lattice, by its documented
/// guarantee: every inside component (6-connected, as marching cubes joins inside samples) holds
/// the lattice point nearest some seed (a ray from it crosses the component's outer surface), and
/// the outside is one component (no pocket whose surface no ray need cross).
#[allow(dead_code)]
pub fn seeds_reach_every_surface(field: &Field, grid: &isotrace_polygonize::GridSpec, points: &[Point3]) -> bool {
    if lattice_components(field, grid, false, 6) != 1 {
        return false;
    }
    let n = grid.samples();
    let index = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let inside: Vec<bool> = (0..n[0] * n[1] * n[2])
        .map(|p| (field.value(grid.point(p % n[0], (p / n[0]) % n[1], p / (n[0] * n[1]))) as f32) <= 0.0)
        .collect();
    // the inside components, labelled
    let mut label = vec![usize::MAX; inside.len()];
    let mut count = 0;
    for start in 0..inside.len() {
        if !inside[start] || label[start] != usize::MAX {
            continue;
        }
        label[start] = count;
        let mut stack = vec![start];
        while let Some(p) = stack.pop() {
            let (i, j, k) = (p % n[0], (p / n[0]) % n[1], p / (n[0] * n[1]));
            for (a, d) in [(0, -1i64), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)] {
                let mut c = [i as i64, j as i64, k as i64];
                c[a] += d;
                if c.iter().zip(n).any(|(&x, m)| x < 0 || x >= m as i64) {
                    continue;
                }
                let q = index(c[0] as usize, c[1] as usize, c[2] as usize);
                if inside[q] && label[q] == usize::MAX {
                    label[q] = count;
                    stack.push(q);
                }
            }
        }
        count += 1;
    }
    // continuation's start point for each seed: the nearest lattice point, clamped into the grid
    let (min, h) = (grid.bounds.min, grid.cell_size());
    let mut seeded = vec![false; count];
    for &seed in points {
        let g = (seed - min) / h;
        let c: Vec<usize> = (0..3).map(|a| g[a].round().clamp(0.0, (n[a] - 1) as f64) as usize).collect();
        let l = label[index(c[0], c[1], c[2])];
        if l != usize::MAX {
            seeded[l] = true;
        }
    }
    seeded.iter().all(|&s| s)
}

/// Whether every lattice point on the boundary of `grid` is outside.
pub fn boundary_is_outside(field: &Field, grid: &isotrace_polygonize::GridSpec) -> bool {
    let n = grid.samples();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let on_boundary = i == 0 || j == 0 || k == 0 || i + 1 == n[0] || j + 1 == n[1] || k + 1 == n[2];
                if on_boundary && (field.value(grid.point(i, j, k)) as f32) <= 0.0 {
                    return false;
                }
            }
        }
    }
    true
}

/// One random primitive: a ball at `a`, or the segment from `a` to `a + offset`.
#[derive(Clone, Debug)]
pub struct PrimitiveSpec {
    pub a: [f64; 3],
    pub offset: Option<[f64; 3]>,
    pub radius: f64,
    pub strength: f64,
    /// 0 Blinn (with `blobbiness`), 1 metaball, 2 soft object, 3 Murakami, 4 cubic.
    pub kernel: usize,
    pub blobbiness: f64,
}

impl PrimitiveSpec {
    pub fn kernel(&self) -> isotrace_field::Kernel {
        use isotrace_field::Kernel;
        match self.kernel {
            0 => Kernel::Blinn { blobbiness: self.blobbiness },
            1 => Kernel::Metaball,
            2 => Kernel::SoftObject,
            3 => Kernel::Murakami,
            _ => Kernel::Cubic,
        }
    }

    pub fn primitive(&self) -> isotrace_field::Primitive {
        let a = Point3::from_array(self.a);
        match self.offset {
            None => isotrace_field::Primitive::ball(a, self.radius, self.strength, self.kernel()),
            Some(d) => isotrace_field::Primitive::segment(
                a,
                a + Point3::from_array(d),
                self.radius,
                self.strength,
                self.kernel(),
            ),
        }
    }
}

/// Random primitives: balls and segments, every kernel, strengths in `strength` (negative with
/// probability `negative` in [−1, −0.2]), centers in [−1, 1]³, radii in `radius`.
pub fn primitive_specs(
    count: std::ops::Range<usize>,
    radius: std::ops::Range<f64>,
    strength: std::ops::Range<f64>,
    negative: f64,
) -> impl proptest::strategy::Strategy<Value = Vec<PrimitiveSpec>> {
    use proptest::prelude::*;
    let one = (
        prop::array::uniform3(-1.0..1.0f64),
        prop::option::weighted(0.35, prop::array::uniform3(-0.8..0.8f64)),
        radius,
        strength,
        prop::bool::weighted(negative),
        -1.0..-0.2f64,
        0usize..5,
        2.0..12.0f64,
    )
        .prop_map(|(a, offset, radius, strength, is_negative, negative_strength, kernel, blobbiness)| {
            PrimitiveSpec {
                a,
                offset,
                radius,
                strength: if is_negative { negative_strength } else { strength },
                kernel,
                blobbiness,
            }
        });
    prop::collection::vec(one, count)
}
