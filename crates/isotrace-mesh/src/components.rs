//! Per-component measures of a [`Mesh`] ([`Component`]): for each connected piece its counts of
//! vertices, edges and triangles, its boundary edges, Euler characteristic V − E + F, area,
//! signed volume and, for a closed piece, its genus g = (2 − χ) / 2 (the classification of
//! closed orientable surfaces).

use crate::Mesh;
use glam::DVec3;

/// One connected piece of a mesh (triangles connected through shared vertex indices, as in
/// [`Mesh::connected_components`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Component {
    /// Vertices used by the piece's triangles.
    pub vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Proper triangles (no repeated index).
    pub triangles: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// V − E + F.
    pub euler_characteristic: i64,
    /// Surface area.
    pub area: f64,
    /// Signed volume (divergence theorem): positive when the piece is closed and faces outward.
    pub volume: f64,
}

impl Component {
    /// True when no edge of the piece is a boundary edge.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0
    }

    /// The genus (2 − χ) / 2 of a closed piece: 0 for a sphere, 1 for a torus; `None` when the
    /// piece is open or χ is not that of a closed orientable surface (odd, or above 2).
    pub fn genus(&self) -> Option<u64> {
        let chi = self.euler_characteristic;
        (self.is_closed() && chi <= 2 && (2 - chi) % 2 == 0).then(|| ((2 - chi) / 2) as u64)
    }
}

impl Mesh {
    /// The connected pieces, in order of their first vertex (the labels of
    /// [`Mesh::component_labels`]), each with its own counts and measures. Triangles with an
    /// index out of range or a repeated index are left out.
    pub fn components(&self) -> Vec<Component> {
        let (labels, count) = self.component_labels();
        let mut out = vec![Component::default(); count];
        for &l in labels.iter().filter(|&&l| l != u32::MAX) {
            out[l as usize].vertices += 1;
        }
        let n = self.positions.len();
        let b = self.bounds();
        let origin = if b.is_empty() { DVec3::ZERO } else { b.center() };
        let mut edges: Vec<(u64, u32)> = Vec::with_capacity(3 * self.triangles.len());
        for t in &self.triangles {
            if t.iter().any(|&i| i as usize >= n) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            let label = labels[t[0] as usize];
            let c = &mut out[label as usize];
            c.triangles += 1;
            let [p, q, r] = t.map(|i| self.positions[i as usize].as_dvec3() - origin);
            c.area += 0.5 * (q - p).cross(r - p).length();
            c.volume += p.dot(q.cross(r)) / 6.0;
            for k in 0..3 {
                let (a, z) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                edges.push((((a as u64) << 32) | z as u64, label));
            }
        }
        edges.sort_unstable();
        for run in edges.chunk_by(|x, y| x.0 == y.0) {
            let c = &mut out[run[0].1 as usize];
            c.edges += 1;
            if run.len() == 1 {
                c.boundary_edges += 1;
            }
        }
        for c in &mut out {
            c.euler_characteristic = c.vertices as i64 - c.edges as i64 + c.triangles as i64;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A torus as an n × m quad grid with wrap-around, moved by `offset`.
    fn torus(n: u32, m: u32, offset: Vec3) -> Mesh {
        let mut mesh = Mesh::new();
        for j in 0..m {
            for i in 0..n {
                let (u, v) = (i as f32 / n as f32 * std::f32::consts::TAU, j as f32 / m as f32 * std::f32::consts::TAU);
                mesh.positions.push(offset + Vec3::new((2.0 + v.cos()) * u.cos(), (2.0 + v.cos()) * u.sin(), v.sin()));
            }
        }
        let id = |i: u32, j: u32| (j % m) * n + (i % n);
        for j in 0..m {
            for i in 0..n {
                mesh.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                mesh.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        mesh
    }

    #[test]
    fn a_cube_and_a_torus_side_by_side() {
        let mut m = Mesh::unit_cube();
        m.append(&torus(8, 6, Vec3::new(10.0, 0.0, 0.0)));
        let c = m.components();
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].vertices, c[0].edges, c[0].triangles), (8, 18, 12));
        assert_eq!(c[0].euler_characteristic, 2);
        assert_eq!(c[0].genus(), Some(0));
        assert!((c[0].volume - 1.0).abs() < 1e-9 && (c[0].area - 6.0).abs() < 1e-9);
        assert_eq!(c[1].euler_characteristic, 0);
        assert_eq!(c[1].genus(), Some(1));
        assert_eq!(c.iter().map(|c| c.euler_characteristic).sum::<i64>(), m.euler_characteristic());
        assert!((c.iter().map(|c| c.volume).sum::<f64>() - m.volume()).abs() < 1e-9);
        assert!((c.iter().map(|c| c.area).sum::<f64>() - m.area()).abs() < 1e-9);
    }

    #[test]
    fn open_pieces_have_no_genus() {
        let mut m = Mesh::unit_cube();
        m.triangles.remove(0);
        let c = m.components();
        assert_eq!(c[0].boundary_edges, 3);
        assert!(!c[0].is_closed());
        assert_eq!(c[0].genus(), None);
        assert!(Mesh::new().components().is_empty());
    }
}
