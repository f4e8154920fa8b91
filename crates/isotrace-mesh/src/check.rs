//! One check of what every polygonizer promises of a closed mesh, for tests (the `test-support`
//! feature): [`check_closed`] and [`check_closed_outward`] return the first problem, named, so
//! that a test's failure says what is wrong rather than which boolean was false.

use crate::Mesh;

/// Checks that `mesh` is a closed surface: every position and normal finite, one normal per vertex
/// or none, every index in range, no triangle repeating a vertex index, every edge used by exactly
/// two triangles in opposite directions (closed and consistently oriented), and the triangles
/// around every vertex one fan (manifold). An empty mesh passes. The error names the first
/// problem found, in that order.
pub fn check_closed(mesh: &Mesh) -> Result<(), String> {
    mesh.validate().map_err(|e| e.to_string())?;
    if let Some(t) = mesh.triangles.iter().position(|t| t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        return Err(format!("triangle {t} repeats a vertex: {:?}", mesh.triangles[t]));
    }
    let r = mesh.edge_report();
    if r.boundary > 0 {
        return Err(format!("not closed: {} of {} edges are used by one triangle", r.boundary, r.edges));
    }
    if r.non_manifold > 0 {
        return Err(format!("not manifold: {} edges are used by more than two triangles", r.non_manifold));
    }
    if r.inconsistent > 0 {
        return Err(format!("not consistently oriented: {} edges are traversed twice the same way", r.inconsistent));
    }
    let bad = mesh.non_manifold_vertices();
    if bad > 0 {
        return Err(format!("not manifold: the triangles around {bad} vertices are not one fan"));
    }
    Ok(())
}

/// [`check_closed`], and a positive volume: the triangles face outward (counter-clockwise seen from
/// outside). An empty mesh fails.
pub fn check_closed_outward(mesh: &Mesh) -> Result<(), String> {
    if mesh.triangles.is_empty() {
        return Err("the mesh is empty".into());
    }
    check_closed(mesh)?;
    let volume = mesh.volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(format!("the volume is {volume}: the triangles face inward"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn a_cube_passes_and_each_defect_is_named() {
        let cube = Mesh::unit_cube();
        check_closed_outward(&cube).unwrap();
        check_closed(&Mesh::default()).unwrap();
        assert!(check_closed_outward(&Mesh::default()).unwrap_err().contains("empty"));

        let mut open = cube.clone();
        open.triangles.pop();
        assert!(check_closed(&open).unwrap_err().contains("not closed"), "{:?}", check_closed(&open));

        let mut flipped = cube.clone();
        let t = &mut flipped.triangles[0];
        t.swap(1, 2);
        assert!(check_closed(&flipped).unwrap_err().contains("consistently oriented"));

        let mut inward = cube.clone();
        inward.reverse_orientation();
        check_closed(&inward).unwrap();
        assert!(check_closed_outward(&inward).unwrap_err().contains("inward"));

        let mut out_of_range = cube.clone();
        out_of_range.triangles[3][1] = 99;
        assert!(check_closed(&out_of_range).unwrap_err().contains("99"));

        let mut repeated = cube.clone();
        repeated.triangles[2][2] = repeated.triangles[2][0];
        assert!(check_closed(&repeated).unwrap_err().contains("repeats a vertex"));

        let mut not_finite = cube.clone();
        not_finite.positions[4] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert!(check_closed(&not_finite).is_err());

        // two cubes sharing one corner vertex: closed edges, but not manifold there
        let mut pinched = cube.clone();
        let mut other = cube.clone();
        for p in &mut other.positions {
            *p += Vec3::ONE;
        }
        let base = pinched.positions.len() as u32;
        let corner = cube.positions.iter().position(|&p| p == Vec3::ONE).unwrap() as u32;
        let shared = other.positions.iter().position(|&p| p == Vec3::ONE).unwrap() as u32;
        pinched.positions.extend_from_slice(&other.positions);
        pinched
            .triangles
            .extend(other.triangles.iter().map(|t| t.map(|v| if v == shared { corner } else { v + base })));
        assert!(check_closed(&pinched).unwrap_err().contains("fan"), "{:?}", check_closed(&pinched));
    }
}
