//! The fallback for vertex normals that the source could not give (a vanishing gradient).

use glam::DVec3;
use isotrace_mesh::Mesh;

/// Gives the vertices whose source normal failed the area-weighted average of their triangles'
/// normals, keeping the provisional edge direction where that is zero too.
pub(crate) fn fix_normals(mesh: &mut Mesh, which: &[u32]) {
    let mut slot = vec![u32::MAX; mesh.positions.len()];
    for (s, &v) in which.iter().enumerate() {
        slot[v as usize] = s as u32;
    }
    let mut sum = vec![DVec3::ZERO; which.len()];
    for t in &mesh.triangles {
        if t.iter().all(|&v| slot[v as usize] == u32::MAX) {
            continue;
        }
        let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
        let n = (b - a).cross(c - a);
        for &v in t {
            if slot[v as usize] != u32::MAX {
                sum[slot[v as usize] as usize] += n;
            }
        }
    }
    for (s, &v) in which.iter().enumerate() {
        if let Some(n) = sum[s].try_normalize() {
            mesh.normals[v as usize] = n.as_vec3();
        }
    }
}
