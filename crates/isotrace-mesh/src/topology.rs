//! Topological checks of a [`Mesh`]: how its edges are shared ([`EdgeReport`]), watertightness,
//! edge- and vertex-manifoldness, the Euler characteristic V − E + F and connected components.
//!
//! Edges are found by sorting the 3F half-edges by their (smaller, larger) vertex pair, so the
//! checks take O(F log F) time and 16 bytes per half-edge, with no hashing.

use crate::Mesh;

/// How the edges of a mesh are shared by its triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeReport {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one triangle (holes, or the rim of an open surface).
    pub boundary: usize,
    /// Edges used by more than two triangles.
    pub non_manifold: usize,
    /// Edges used by exactly two triangles that traverse them in the same direction (the two
    /// triangles disagree about which side is outside).
    pub inconsistent: usize,
    /// Triangles that repeat a vertex index (their self-edges are not counted above).
    pub degenerate_triangles: usize,
    /// Triangles with an index out of range (ignored by every other count).
    pub invalid_triangles: usize,
}

impl EdgeReport {
    /// True when every edge is used exactly twice, in opposite directions, and no triangle is
    /// degenerate or invalid.
    pub fn is_watertight(&self) -> bool {
        self.boundary == 0
            && self.non_manifold == 0
            && self.inconsistent == 0
            && self.degenerate_triangles == 0
            && self.invalid_triangles == 0
    }
}

/// Union-find with path halving.
struct DisjointSets(Vec<u32>);

impl DisjointSets {
    fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let parent = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = parent;
            x = parent;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

impl Mesh {
    /// The triangles whose indices are all in range and distinct.
    fn proper_triangles(&self) -> impl Iterator<Item = &[u32; 3]> + '_ {
        let n = self.positions.len();
        self.triangles
            .iter()
            .filter(move |t| t.iter().all(|&i| (i as usize) < n) && t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
    }

    /// Every half-edge of a proper triangle as (undirected key, traversed from smaller to larger),
    /// sorted by key.
    fn sorted_half_edges(&self) -> Vec<(u64, bool)> {
        let mut half: Vec<(u64, bool)> = Vec::with_capacity(self.triangles.len() * 3);
        for t in self.proper_triangles() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                half.push((((a.min(b) as u64) << 32) | a.max(b) as u64, a < b));
            }
        }
        half.sort_unstable_by_key(|h| h.0);
        half
    }

    /// Counts boundary, non-manifold and inconsistently oriented edges.
    pub fn edge_report(&self) -> EdgeReport {
        let n = self.positions.len();
        let mut report = EdgeReport::default();
        for t in &self.triangles {
            if t.iter().any(|&i| i as usize >= n) {
                report.invalid_triangles += 1;
            } else if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                report.degenerate_triangles += 1;
            }
        }
        let half = self.sorted_half_edges();
        for run in half.chunk_by(|a, b| a.0 == b.0) {
            report.edges += 1;
            match run.len() {
                1 => report.boundary += 1,
                2 if run[0].1 == run[1].1 => report.inconsistent += 1,
                2 => {}
                _ => report.non_manifold += 1,
            }
        }
        report
    }

    /// True when every edge is used by exactly two triangles, in opposite directions (a closed,
    /// consistently oriented surface), with no degenerate or invalid triangle.
    pub fn is_watertight(&self) -> bool {
        self.edge_report().is_watertight()
    }

    /// True when the mesh is a 2-manifold, possibly with boundary: no edge is used by more than
    /// two triangles, no triangle repeats a vertex, and the triangles around every vertex form a
    /// single fan (no two surfaces touching at a vertex). Orientation is not checked.
    pub fn is_manifold(&self) -> bool {
        let r = self.edge_report();
        r.non_manifold == 0
            && r.degenerate_triangles == 0
            && r.invalid_triangles == 0
            && self.non_manifold_vertices() == 0
    }

    /// The number of vertices where the incident triangles do not form a single fan: the link
    /// (the edges opposite the vertex) is not one path or one cycle.
    pub fn non_manifold_vertices(&self) -> usize {
        let n = self.positions.len();
        // vertex → incident triangles, as compressed rows
        let mut start = vec![0u32; n + 1];
        let proper: Vec<[u32; 3]> = self.proper_triangles().copied().collect();
        for t in &proper {
            for &i in t {
                start[i as usize + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut incident = vec![0u32; start[n] as usize];
        for (ti, t) in proper.iter().enumerate() {
            for &i in t {
                incident[fill[i as usize] as usize] = ti as u32;
                fill[i as usize] += 1;
            }
        }
        let mut bad = 0;
        let mut link: Vec<(u32, u32)> = Vec::new();
        let mut verts: Vec<u32> = Vec::new();
        for v in 0..n {
            let tris = &incident[start[v] as usize..start[v + 1] as usize];
            if tris.is_empty() {
                continue;
            }
            link.clear();
            verts.clear();
            for &ti in tris {
                let t = proper[ti as usize];
                let k = t.iter().position(|&x| x as usize == v).expect("incident");
                let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                link.push((a, b));
                verts.push(a);
                verts.push(b);
            }
            verts.sort_unstable();
            // every link vertex has degree ≤ 2
            if verts.chunk_by(|a, b| a == b).any(|run| run.len() > 2) {
                bad += 1;
                continue;
            }
            verts.dedup();
            let local = |x: u32| verts.binary_search(&x).expect("present") as u32;
            let mut sets = DisjointSets::new(verts.len());
            for &(a, b) in &link {
                sets.union(local(a), local(b));
            }
            if (0..verts.len() as u32).any(|i| sets.find(i) != 0) {
                bad += 1;
            }
        }
        bad
    }

    /// V − E + F, counting only the vertices used by some triangle, distinct undirected edges and
    /// proper triangles (2 for a sphere, 0 for a torus, 2 − 2g per closed component of genus g).
    pub fn euler_characteristic(&self) -> i64 {
        let n = self.positions.len();
        let mut used = vec![false; n];
        let mut faces = 0i64;
        for t in self.proper_triangles() {
            faces += 1;
            for &i in t {
                used[i as usize] = true;
            }
        }
        let vertices = used.iter().filter(|&&u| u).count() as i64;
        let edges = self.sorted_half_edges().chunk_by(|a, b| a.0 == b.0).count() as i64;
        vertices - edges + faces
    }

    /// The number of connected pieces, two triangles being connected when they share a vertex
    /// index (vertices used by no triangle are not counted).
    pub fn connected_components(&self) -> usize {
        self.component_labels().1
    }

    /// For every vertex, the index of its connected component (0, 1, ... in order of first
    /// appearance), or `u32::MAX` for a vertex used by no triangle; and the number of components.
    pub fn component_labels(&self) -> (Vec<u32>, usize) {
        let n = self.positions.len();
        let mut sets = DisjointSets::new(n);
        let mut used = vec![false; n];
        for t in self.triangles.iter().filter(|t| t.iter().all(|&i| (i as usize) < n)) {
            sets.union(t[0], t[1]);
            sets.union(t[1], t[2]);
            for &i in t {
                used[i as usize] = true;
            }
        }
        let mut label_of_root = vec![u32::MAX; n];
        let mut labels = vec![u32::MAX; n];
        let mut count = 0u32;
        for v in 0..n {
            if used[v] {
                let r = sets.find(v as u32) as usize;
                if label_of_root[r] == u32::MAX {
                    label_of_root[r] = count;
                    count += 1;
                }
                labels[v] = label_of_root[r];
            }
        }
        (labels, count as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn cube_is_closed_sphere() {
        let cube = Mesh::unit_cube();
        let r = cube.edge_report();
        assert_eq!(r, EdgeReport { edges: 18, ..EdgeReport::default() });
        assert!(cube.is_watertight());
        assert!(cube.is_manifold());
        assert_eq!(cube.euler_characteristic(), 8 - 18 + 12);
        assert_eq!(cube.euler_characteristic(), 2);
        assert_eq!(cube.connected_components(), 1);
    }

    #[test]
    fn removed_triangle_leaves_three_boundary_edges() {
        let mut cube = Mesh::unit_cube();
        cube.triangles.remove(4);
        let r = cube.edge_report();
        assert_eq!(r.boundary, 3);
        assert_eq!(r.inconsistent, 0);
        assert!(!cube.is_watertight());
        assert!(cube.is_manifold(), "a disk with a hole is still a manifold with boundary");
        assert_eq!(cube.euler_characteristic(), 1);
    }

    #[test]
    fn flipped_triangle_makes_three_inconsistent_edges() {
        let mut cube = Mesh::unit_cube();
        cube.triangles[7].swap(0, 1);
        let r = cube.edge_report();
        assert_eq!(r.boundary, 0);
        assert_eq!(r.non_manifold, 0);
        assert_eq!(r.inconsistent, 3);
        assert!(!cube.is_watertight());
        assert!(cube.is_manifold());
    }

    #[test]
    fn fin_is_non_manifold() {
        let mut cube = Mesh::unit_cube();
        cube.positions.push(Vec3::new(0.5, 0.5, 2.0));
        cube.triangles.push([4, 5, 8]); // a third triangle on the edge 4–5
        let r = cube.edge_report();
        assert_eq!(r.non_manifold, 1);
        assert!(!cube.is_manifold());
        assert!(!cube.is_watertight());
    }

    #[test]
    fn two_cubes_touching_at_a_vertex_are_not_manifold() {
        let mut a = Mesh::unit_cube();
        let mut b = Mesh::unit_cube();
        for p in &mut b.positions {
            *p += Vec3::ONE;
        }
        a.append(&b);
        // weld vertex 7 of the first cube with vertex 0 of the second
        let merged = a.welded();
        assert_eq!(merged.vertex_count(), 15);
        assert!(merged.is_watertight(), "every edge is still shared twice");
        assert_eq!(merged.non_manifold_vertices(), 1);
        assert!(!merged.is_manifold());
        assert_eq!(merged.connected_components(), 1);
    }

    #[test]
    fn degenerate_and_invalid_triangles_are_reported() {
        let mut cube = Mesh::unit_cube();
        cube.triangles.push([1, 1, 2]);
        cube.triangles.push([1, 2, 99]);
        let r = cube.edge_report();
        assert_eq!(r.degenerate_triangles, 1);
        assert_eq!(r.invalid_triangles, 1);
        assert_eq!(r.boundary, 0);
        assert!(!r.is_watertight());
        assert_eq!(cube.euler_characteristic(), 2);
    }

    #[test]
    fn torus_like_quad_grid_has_euler_zero() {
        // an n × m grid with wrap-around in both directions is a torus
        let (n, m) = (5u32, 4u32);
        let mut mesh = Mesh::new();
        for j in 0..m {
            for i in 0..n {
                let (u, v) = (i as f32 / n as f32 * std::f32::consts::TAU, j as f32 / m as f32 * std::f32::consts::TAU);
                mesh.positions.push(Vec3::new((2.0 + v.cos()) * u.cos(), (2.0 + v.cos()) * u.sin(), v.sin()));
            }
        }
        let id = |i: u32, j: u32| (j % m) * n + (i % n);
        for j in 0..m {
            for i in 0..n {
                mesh.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                mesh.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        assert!(mesh.is_watertight());
        assert!(mesh.is_manifold());
        assert_eq!(mesh.euler_characteristic(), 0);
    }
}
