//! The continuation polygonizer: see [`Continuation`].

use crate::driver::{Polygonizer, begin, mesh_once};
use crate::field_vertex::to_f32;
use crate::lattice_map::{LatticeMap, point_key};
use crate::progress::Progress;
use crate::sparse::SparseMesher;
use crate::table::{CORNERS, face_corners};
use crate::{GridSpec, MeshOptions, PolygonizeError};
use glam::DVec3;
use isotrace_field::{Field, Shape, Skeleton};
use isotrace_geom::{Aabb, Point3};
use isotrace_mesh::Mesh;

/// What one continuation polygonization did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ContinuationStats {
    /// Seed points rays were marched from (primitives' and shapes' points, and extra seeds).
    pub seed_points: u64,
    /// Rays marched (six per seed point, and twenty more where those six find nothing).
    pub rays: u64,
    /// Sign changes found on the rays (each gives a seed cell).
    pub seed_cells: u64,
    /// Seed cells not already reached from an earlier one: the regions grown (a region holds one
    /// or more surface components; usually one).
    pub components_seeded: u64,
    /// Cells visited by the growth (all of them hold triangles).
    pub cells_visited: u64,
    /// Field evaluations at lattice points (dense marching cubes makes `grid.sample_count()`).
    pub evaluations: u64,
    /// Vertices, each with one gradient evaluation when normals are on.
    pub vertices: u64,
}

/// The six lattice axis directions, then the twenty diagonals of the 3 × 3 × 3 neighbourhood.
const DIRECTIONS: [[i32; 3]; 26] = {
    let mut d = [[0i32; 3]; 26];
    let mut n = 0;
    let mut a = 0;
    while a < 3 {
        d[n][a] = 1;
        d[n + 1][a] = -1;
        n += 2;
        a += 1;
    }
    let mut i = 0;
    while i < 27 {
        let v = [i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1];
        let nonzero = (v[0] != 0) as i32 + (v[1] != 0) as i32 + (v[2] != 0) as i32;
        if nonzero >= 2 {
            d[n] = v;
            n += 1;
        }
        i += 1;
    }
    d
};

/// The world points continuation starts from: for every primitive of every blobby leaf its center
/// (a segment: both ends and the midpoint), for every shape its center (a capsule: its segment's
/// ends and midpoint; a torus: its center and four points on its tube's core circle; a plane: its
/// point nearest the origin), all through the tree's transforms, in tree order.
pub fn seed_points(field: &Field) -> Vec<Point3> {
    fn collect(field: &Field, to_world: &dyn Fn(Point3) -> Point3, out: &mut Vec<Point3>) {
        match field {
            Field::Blobby(b) => {
                for p in b.primitives() {
                    match p.skeleton {
                        Skeleton::Point(c) => out.push(to_world(c)),
                        Skeleton::Segment(a, b) => out.extend([a, b, 0.5 * (a + b)].map(to_world)),
                    }
                }
            }
            Field::Shape(s) => match *s {
                Shape::Capsule { start, end, .. } => out.extend([start, end, 0.5 * (start + end)].map(to_world)),
                Shape::Torus { major, .. } => {
                    out.push(to_world(Point3::ZERO));
                    for (x, z) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                        out.push(to_world(Point3::new(major * x, 0.0, major * z)));
                    }
                }
                Shape::Plane { normal, offset } => out.push(to_world(normal * offset)),
                _ => out.push(to_world(Point3::ZERO)),
            },
            Field::Csg { a, b, .. } => {
                collect(a, to_world, out);
                collect(b, to_world, out);
            }
            Field::Transformed { transform, child } => {
                collect(child, &|p| to_world(transform.to_world(p)), out);
            }
        }
    }
    let mut out = Vec::new();
    collect(field, &|p| p, &mut out);
    out
}

/// Continuation (Bloomenthal, "Polygonization of implicit surfaces", CAGD 5(4), 1988): find a
/// surface cell from each primitive, then grow from cell to cell across the faces the surface
/// crosses, so that only cells on the surface are ever sampled; mesh them with the sparse
/// marching cubes mesher that the adaptive octree uses too (the dense driver's per-cell
/// triangulation and interpolation).
///
/// **Seeds.** Every primitive of every blobby leaf (a ball's center; a segment's ends and
/// midpoint) and every shape (its center, or points on its core: a capsule's segment, a torus's
/// tube), mapped to world coordinates through the tree's transforms ([`seed_points`]), plus any
/// points given with [`Continuation::with_seeds`]. From the lattice point nearest a seed point a
/// ray is marched along each of the six lattice axes, one lattice point at a time, and every sign
/// change on it gives a seed cell (not only the first: a hollow shell has an inner and an outer
/// surface), until [`Field::value_bounds`] over the rest of the ray proves it of one sign; if
/// none of the six finds a sign change, the twenty diagonals of the 3 × 3 × 3 neighbourhood are
/// marched too. Marching on lattice points means a sign change is found exactly where marching
/// cubes sees it, on a crossed lattice edge: Bloomenthal's root finding (bisection between the two
/// samples) would locate the surface point on that edge, but the seed needs only the cell holding
/// the edge, so no root is solved for; the vertex on the edge is later placed by the same linear
/// interpolation as the dense driver's.
///
/// **Growth.** Breadth first from each seed cell not yet visited: a cell's neighbour across a face
/// is visited when the face's four corners do not all have one sign (only there can the surface
/// pass from one cell to the next; every visited cell holds triangles). The corner samples of a
/// whole frontier are evaluated together, in parallel when it is large.
///
/// **What it finds.** The mesh is the union of whole surface components of the dense marching
/// cubes mesh on the same grid: exactly those whose cells a seed reaches (every cell of a
/// component is connected to the others through crossed faces). A ray from a seed's lattice point
/// to the grid's boundary crosses every surface that separates that point from the boundary, so
/// (when the grid's boundary is outside, as it should be) **every surface that encloses a seed's
/// lattice point is found**: the outer surface of the component holding it, and every shell around
/// that; so is every other surface the rays cross. When every component holds a seed's lattice
/// point (as with blobs whose strength exceeds the threshold, their centers inside, and larger
/// than a cell), nothing is lost and the mesh is the dense one, vertex for vertex (only the
/// numbering differs). A surface that encloses no seed's lattice point and that no ray crosses (a component
/// smaller than a cell at a center, or a sliver left between positive and negative primitives, off
/// their axes) is missed; give a point in it with [`Continuation::with_seeds`].
/// The output is deterministic: the same for any number of threads.
///
/// ```
/// use isotrace_field::{Blobby, Field, Kernel};
/// use isotrace_geom::{Aabb, Point3};
/// use isotrace_polygonize::{Continuation, GridSpec, MeshOptions, Polygonizer};
/// let mut blobs = Blobby::new(0.5);
/// blobs.add_ball(Point3::new(-1.0, 0.0, 0.0), 0.8, 1.0, Kernel::SoftObject);
/// blobs.add_ball(Point3::new(1.0, 0.0, 0.0), 0.8, 1.0, Kernel::SoftObject);
/// let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 2.0), 40);
/// let mut continuation = Continuation::new();
/// let mesh = continuation.polygonize(&Field::from(blobs), &grid, &MeshOptions::default())?;
/// assert_eq!(mesh.connected_components(), 2);
/// assert_eq!(continuation.stats().components_seeded, 2);
/// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
/// ```
///
/// A continuation polygonizer that keeps its buffers from one mesh to the next.
#[derive(Debug, Default)]
pub struct Continuation {
    extra_seeds: Vec<Point3>,
    mesher: SparseMesher,
    visited: LatticeMap,
    cells: Vec<[u32; 3]>,
    frontier: Vec<[u32; 3]>,
    next: Vec<[u32; 3]>,
    seed_cells: Vec<[u32; 3]>,
    stats: ContinuationStats,
}

impl Continuation {
    /// A polygonizer with empty buffers, seeding from the field's primitives and shapes.
    pub fn new() -> Self {
        Self::default()
    }

    /// This polygonizer, also seeding from `points` (world coordinates), for components no
    /// primitive reaches.
    pub fn with_seeds(mut self, points: impl IntoIterator<Item = Point3>) -> Self {
        self.extra_seeds.extend(points);
        self
    }

    /// Visits the frontier: samples its cells' corners, keeps the cells, and makes the next
    /// frontier of their unvisited neighbours across crossed faces.
    fn grow(&mut self, field: &Field, grid: &GridSpec, cells: [u32; 3]) -> Result<(), PolygonizeError> {
        let points = &mut self.mesher.points;
        for c in &self.frontier {
            for d in CORNERS {
                points.request([c[0] + d[0] as u32, c[1] + d[1] as u32, c[2] + d[2] as u32]);
            }
        }
        points.flush(field, grid)?;
        self.next.clear();
        for &c in &self.frontier {
            self.cells.push(c);
            let inside: [bool; 8] = std::array::from_fn(|k| {
                let d = CORNERS[k];
                let p = [c[0] + d[0] as u32, c[1] + d[1] as u32, c[2] + d[2] as u32];
                points.value(points.index_of(p).expect("requested above")) <= 0.0
            });
            for face in 0..6 {
                let corners = face_corners(face).map(|k| inside[k]);
                if corners.iter().all(|&b| b == corners[0]) {
                    continue;
                }
                let (axis, side) = (face / 2, face % 2);
                let mut n = c;
                if side == 0 {
                    if c[axis] == 0 {
                        continue;
                    }
                    n[axis] -= 1;
                } else {
                    if c[axis] + 1 >= cells[axis] {
                        continue;
                    }
                    n[axis] += 1;
                }
                if self.visited.get_or_insert(point_key(n), 0).1 {
                    self.next.push(n);
                }
            }
        }
        std::mem::swap(&mut self.frontier, &mut self.next);
        Ok(())
    }

    /// Marches rays from the lattice point nearest `seed` and records the cells of the crossed
    /// edges they meet: every crossing on the ray, not only the first (a hollow shell has two
    /// surfaces), until the field's bounds over the rest of the ray prove it of one sign.
    fn seed_from(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        cells: [u32; 3],
        seed: Point3,
    ) -> Result<(), PolygonizeError> {
        if !seed.is_finite() {
            return Ok(());
        }
        let (min, h) = (grid.bounds.min, grid.cell_size());
        let margin = 1e-3 * h.min_element();
        let g = (seed - min) / h;
        let start = [0, 1, 2].map(|a| g[a].round().clamp(0.0, cells[a] as f64) as i64);
        let points = &mut self.mesher.points;
        let mut inside =
            |p: [i64; 3]| -> Result<bool, PolygonizeError> { Ok(points.get(field, grid, p.map(|c| c as u32))? <= 0.0) };
        let in_grid = |p: [i64; 3]| (0..3).all(|a| p[a] >= 0 && p[a] <= cells[a] as i64);
        // whether the ray from p along d to the grid's boundary is provably all inside (or all
        // outside), in the f32 in which samples are classified
        let rest_is = |p: [i64; 3], d: [i32; 3], inside: bool| {
            let steps = (0..3)
                .filter(|&a| d[a] != 0)
                .map(|a| if d[a] > 0 { cells[a] as i64 - p[a] } else { p[a] })
                .min()
                .unwrap_or(0);
            let at = |t: i64| min + h * DVec3::from_array([0, 1, 2].map(|a| (p[a] + t * d[a] as i64) as f64));
            let (a, b) = (at(0), at(steps));
            let bounds = field.value_bounds(&Aabb::new(a.min(b), a.max(b)).expanded(margin));
            if inside { to_f32(bounds.hi) <= 0.0 } else { to_f32(bounds.lo) > 0.0 }
        };
        let start_inside = inside(start)?;
        let mut found = false;
        for (r, &d) in DIRECTIONS.iter().enumerate() {
            if r == 6 && found {
                break;
            }
            self.stats.rays += 1;
            let (mut p, mut side) = (start, start_inside);
            let mut check = true;
            loop {
                if check && rest_is(p, d, side) {
                    break;
                }
                check = false;
                let q = [p[0] + d[0] as i64, p[1] + d[1] as i64, p[2] + d[2] as i64];
                if !in_grid(q) {
                    break;
                }
                let q_inside = inside(q)?;
                if q_inside != side {
                    // the crossed lattice edge on the axis path from p to q (one exists: the path's
                    // ends differ)
                    let mut a_point = p;
                    let mut a_inside = side;
                    for axis in 0..3 {
                        if d[axis] == 0 {
                            continue;
                        }
                        let mut b_point = a_point;
                        b_point[axis] += d[axis] as i64;
                        let b_inside = inside(b_point)?;
                        if b_inside != a_inside {
                            let mut lower = if d[axis] > 0 { a_point } else { b_point };
                            // the cell whose lowest corner is the edge's lower end, moved back
                            // inside the grid on the other axes: it holds the edge
                            for other in 0..3 {
                                if other != axis {
                                    lower[other] = lower[other].min(cells[other] as i64 - 1);
                                }
                            }
                            self.seed_cells.push(lower.map(|c| c as u32));
                            self.stats.seed_cells += 1;
                            found = true;
                            break;
                        }
                        a_point = b_point;
                        a_inside = b_inside;
                    }
                    side = q_inside;
                    check = true;
                }
                p = q;
            }
        }
        Ok(())
    }
}

impl Polygonizer for Continuation {
    type Stats = ContinuationStats;

    /// Meshes the surface components of `field` that the seeds reach (see [`Continuation`]), reporting progress (units: 1 for the seeds, 1 for the growth, 1 for the meshing).
    /// [`MeshOptions::skip_by_bounds`] does not apply (continuation never samples empty space).
    fn polygonize_into(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        options: &MeshOptions,
        progress: Progress<'_>,
        mesh: &mut Mesh,
    ) -> Result<ContinuationStats, PolygonizeError> {
        let reporter = begin(field, grid, options, progress, 3)?;
        self.stats = ContinuationStats::default();
        self.mesher.clear(grid);
        self.visited.clear();
        self.cells.clear();
        self.seed_cells.clear();
        let cells = grid.cells.map(|c| c as u32);

        let mut points = seed_points(field);
        points.extend_from_slice(&self.extra_seeds);
        self.stats.seed_points = points.len() as u64;
        for &p in &points {
            self.seed_from(field, grid, cells, p)?;
        }
        reporter.add(1);

        // every visited cell's index, corners and vertices, about
        let bytes_per_cell = 12 + 32 + 3 * 16 + 2 * 24;
        let seeds = std::mem::take(&mut self.seed_cells);
        for &seed in &seeds {
            if !self.visited.get_or_insert(point_key(seed), 0).1 {
                continue;
            }
            self.stats.components_seeded += 1;
            self.frontier.clear();
            self.frontier.push(seed);
            while !self.frontier.is_empty() {
                self.grow(field, grid, cells)?;
                let bytes = self.cells.len() as u64 * bytes_per_cell + self.mesher.bytes() as u64;
                if bytes > options.max_bytes {
                    return Err(PolygonizeError::TooLarge { cells: grid.cells, bytes, limit: options.max_bytes });
                }
            }
        }
        self.seed_cells = seeds;
        reporter.add(1);

        let counts = self.mesher.mesh(
            field,
            grid,
            &self.cells,
            1,
            options.normals,
            options.refine.as_ref(),
            options.max_bytes,
            mesh,
        )?;
        debug_assert_eq!(counts.surface_cells, self.cells.len() as u64);
        reporter.finish();
        self.stats.cells_visited = self.cells.len() as u64;
        self.stats.evaluations = self.mesher.points.len() as u64;
        self.stats.vertices = mesh.positions.len() as u64;
        Ok(self.stats)
    }

    fn stats(&self) -> ContinuationStats {
        self.stats
    }
}

/// Meshes the surface components of `field` that start from its primitives, over the lattice of
/// `grid`, by continuation (see [`Continuation`]).
///
/// Refuses an invalid grid, more than 2²⁰ − 1 cells on an axis, a field that is NaN at a sampled
/// lattice point, and meshes whose memory would exceed `options.max_bytes`.
pub fn continuation(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    mesh_once::<Continuation>(field, grid, options, progress)
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_field::{Blobby, Kernel, Transform};
    use isotrace_geom::{Rotation, Vector3};

    #[test]
    fn directions_are_the_26_neighbours_axes_first() {
        let mut seen = std::collections::HashSet::new();
        for (i, d) in DIRECTIONS.iter().enumerate() {
            let nonzero = d.iter().filter(|&&c| c != 0).count();
            assert!(nonzero >= 1 && d.iter().all(|c| c.abs() <= 1));
            assert_eq!(nonzero == 1, i < 6, "{d:?}");
            assert!(seen.insert(*d));
        }
    }

    #[test]
    fn seed_points_follow_the_transforms() {
        let mut blobs = Blobby::new(0.5);
        blobs.add_ball(Point3::new(1.0, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
        blobs.add_segment(Point3::ZERO, Point3::new(0.0, 2.0, 0.0), 1.0, 1.0, Kernel::Cubic);
        let transform = Transform {
            translation: Vector3::new(0.0, 0.0, 5.0),
            rotation: Rotation::from_rotation_z(std::f64::consts::FRAC_PI_2),
            scale: 2.0,
        };
        let field = Field::from(blobs)
            .transformed(transform)
            .union(Field::shape(Shape::Sphere { radius: 1.0 }).translated(Vector3::X), 0.0);
        let points = seed_points(&field);
        let expected = [
            Point3::new(0.0, 2.0, 5.0),
            Point3::new(0.0, 0.0, 5.0),
            Point3::new(-4.0, 0.0, 5.0),
            Point3::new(-2.0, 0.0, 5.0),
            Point3::new(1.0, 0.0, 0.0),
        ];
        assert_eq!(points.len(), expected.len());
        for (p, e) in points.iter().zip(expected) {
            assert!((*p - e).length() < 1e-12, "{p} vs {e}");
        }
    }
}
