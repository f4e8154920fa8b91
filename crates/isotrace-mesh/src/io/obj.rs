//! Wavefront OBJ: the writer emits `v`, `vn` and `f a//a b//b c//c` (or `f a b c` without normals);
//! the reader takes `v`, `vn` and `f` lines with `a`, `a/t`, `a//n`, `a/t/n` and negative
//! (relative) indices, fan-triangulates polygons and ignores every other statement.

use crate::Mesh;
use glam::Vec3;
use std::io::{self, Write};

/// Writes `mesh` as OBJ.
pub(super) fn write(mesh: &Mesh, mut w: impl Write) -> io::Result<()> {
    writeln!(w, "# written by isotrace: {} vertices, {} triangles", mesh.positions.len(), mesh.triangles.len())?;
    for p in &mesh.positions {
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    let normals = mesh.has_normals();
    if normals {
        for n in &mesh.normals {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i as u64 + 1);
        if normals {
            writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
        } else {
            writeln!(w, "f {a} {b} {c}")?;
        }
    }
    Ok(())
}

/// Parses an OBJ file. As many `vn` as `v`, with every corner using the same index for both, are
/// taken as per-vertex normals; otherwise per-corner normals become per-vertex normals (the last
/// one given for a vertex wins), dropped unless every vertex gets one.
pub(super) fn read(bytes: &[u8]) -> Result<Mesh, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text ({e})"))?;
    let mut mesh = Mesh::new();
    let mut vn: Vec<Vec3> = Vec::new();
    let mut corner_normals: Vec<(u32, u32)> = Vec::new();
    let mut polygon: Vec<(u32, Option<u32>)> = Vec::new();
    for (no, line) in text.lines().enumerate() {
        let line_no = no + 1;
        let mut words = line.split_whitespace();
        let floats = |words: std::str::SplitWhitespace<'_>| -> Result<Vec3, String> {
            let v: Vec<f32> = words
                .take(3)
                .map(|w| w.parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("line {line_no}: {line:?} does not hold three numbers"))?;
            if v.len() == 3 {
                Ok(Vec3::new(v[0], v[1], v[2]))
            } else {
                Err(format!("line {line_no}: {line:?} does not hold three numbers"))
            }
        };
        match words.next() {
            Some("v") => mesh.positions.push(floats(words)?),
            Some("vn") => vn.push(floats(words)?),
            Some("f") => {
                polygon.clear();
                for w in words {
                    let mut parts = w.split('/');
                    let resolve = |s: Option<&str>, n: usize, what: &str| -> Result<Option<u32>, String> {
                        let Some(s) = s.filter(|s| !s.is_empty()) else { return Ok(None) };
                        let i: i64 = s.parse().map_err(|_| format!("line {line_no}: bad {what} index {s:?}"))?;
                        let i = if i < 0 { n as i64 + i } else { i - 1 };
                        if i < 0 || i >= n as i64 {
                            return Err(format!(
                                "line {line_no}: {what} index {s} is out of range (there are {n} so far)"
                            ));
                        }
                        Ok(Some(i as u32))
                    };
                    let v = resolve(parts.next(), mesh.positions.len(), "vertex")?
                        .ok_or_else(|| format!("line {line_no}: a face corner without a vertex index"))?;
                    let _texture = parts.next();
                    let n = resolve(parts.next(), vn.len(), "normal")?;
                    polygon.push((v, n));
                }
                if polygon.len() < 3 {
                    return Err(format!("line {line_no}: a face needs at least three corners"));
                }
                for j in 1..polygon.len() - 1 {
                    mesh.triangles.push([polygon[0].0, polygon[j].0, polygon[j + 1].0]);
                }
                corner_normals.extend(polygon.iter().filter_map(|&(v, n)| n.map(|n| (v, n))));
            }
            _ => {}
        }
    }
    if !vn.is_empty() && vn.len() == mesh.positions.len() && corner_normals.iter().all(|&(v, n)| v == n) {
        // one normal per vertex, in vertex order (as this module writes them)
        mesh.normals = vn;
    } else if !vn.is_empty() {
        let mut normals = vec![None; mesh.positions.len()];
        for (v, n) in corner_normals {
            normals[v as usize] = Some(vn[n as usize]);
        }
        if normals.iter().all(Option::is_some) {
            mesh.normals = normals.into_iter().map(|n| n.expect("all present")).collect();
        }
    }
    Ok(mesh)
}
