//! STL (3D Systems' stereolithography format): the writer emits binary STL; the reader takes binary
//! STL (recognized by its size matching the triangle count) and ASCII STL, giving three fresh
//! vertices per triangle (a triangle soup: see [`Mesh::welded`]).

use crate::Mesh;
use glam::Vec3;
use std::io::{self, Write};

/// Writes `mesh` as binary STL (the caller checks that the triangle count fits in 32 bits).
pub(super) fn write(mesh: &Mesh, mut w: impl Write) -> io::Result<()> {
    let mut header = [b' '; 80];
    let text = b"binary STL written by isotrace";
    header[..text.len()].copy_from_slice(text);
    w.write_all(&header)?;
    w.write_all(&(mesh.triangles.len() as u32).to_le_bytes())?;
    let mut buf = Vec::with_capacity(50 * 1024);
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
        for v in [mesh.face_normal(t), a, b, c] {
            for x in v.to_array() {
                buf.extend_from_slice(&x.to_le_bytes());
            }
        }
        buf.extend_from_slice(&[0, 0]);
        if buf.len() >= 50 * 1024 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// Parses an STL file, binary or ASCII.
pub(super) fn read(bytes: &[u8]) -> Result<Mesh, String> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n {
            let mut mesh = Mesh::new();
            let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
            for t in 0..n {
                let base = 84 + 50 * t + 12;
                for k in 0..3 {
                    let o = base + 12 * k;
                    mesh.positions.push(Vec3::new(f(o), f(o + 4), f(o + 8)));
                }
                let i = 3 * t as u32;
                mesh.triangles.push([i, i + 1, i + 2]);
            }
            return Ok(mesh);
        }
    }
    let text = std::str::from_utf8(bytes)
        .ok()
        .filter(|t| t.trim_start().starts_with("solid"))
        .ok_or("neither binary STL (the size does not match the triangle count) nor ASCII STL")?;
    let mut mesh = Mesh::new();
    for (no, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let v: Vec<f32> =
                w.map(str::parse).collect::<Result<_, _>>().map_err(|_| format!("line {}: bad vertex", no + 1))?;
            if v.len() != 3 {
                return Err(format!("line {}: a vertex needs three numbers", no + 1));
            }
            mesh.positions.push(Vec3::new(v[0], v[1], v[2]));
        }
    }
    if !mesh.positions.len().is_multiple_of(3) {
        return Err(format!("{} vertices is not a whole number of triangles", mesh.positions.len()));
    }
    mesh.triangles = (0..mesh.positions.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    Ok(mesh)
}
