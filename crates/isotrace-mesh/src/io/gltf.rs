//! glTF 2.0 binary (`.glb`, Khronos glTF 2.0 specification, section "GLB File Format
//! Specification"): a 12-byte header (magic `glTF`, version 2, total length), a JSON chunk and a
//! BIN chunk, each an 8-byte chunk header (length, type) and a body padded to 4 bytes (the JSON
//! with spaces, the BIN with zeros).
//!
//! The writer emits one mesh with one primitive (triangles, mode 4) in one node of one scene:
//! `POSITION` (float VEC3, with the required `min` and `max`), `NORMAL` when the mesh has
//! normals, and `indices` as UNSIGNED_INT, each in its own tightly packed, 4-byte aligned buffer
//! view. A mesh with vertices but no triangles is written as a point primitive (mode 0, no
//! indices); an empty mesh as a document with no mesh at all (glTF forbids empty accessors).
//!
//! The reader takes what the writer writes and the simple files of other tools: every primitive
//! of every mesh that is a triangle list (mode 4, indexed by unsigned bytes, shorts or ints, or not
//! indexed) or a point list (mode 0), with float VEC3 positions and optional normals, from buffer
//! views with or without a byte stride (interleaved attributes). Node transforms, materials and
//! every other attribute are ignored; sparse accessors, external buffers, triangle strips and
//! fans are refused with a message. Primitives that share accessors copy them again each, so a
//! file whose mesh would be more than 64 times its own size ([`MAX_MESH_BYTES_PER_BYTE`]) is
//! refused too, before anything is decoded: a few bytes of JSON per primitive must not make
//! gigabytes of mesh.

use crate::Mesh;
use glam::Vec3;
use serde_json::{Value, json};
use std::io::{self, Write};

/// `glTF`, little-endian.
const MAGIC: u32 = 0x4654_6C67;
/// The chunk type of the JSON chunk: `JSON`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// The chunk type of the BIN chunk: `BIN\0`.
const CHUNK_BIN: u32 = 0x004E_4942;
/// Accessor component types.
const FLOAT: u64 = 5126;
const UNSIGNED_BYTE: u64 = 5121;
const UNSIGNED_SHORT: u64 = 5123;
const UNSIGNED_INT: u64 = 5125;
/// Buffer view targets.
const ARRAY_BUFFER: u64 = 34962;
const ELEMENT_ARRAY_BUFFER: u64 = 34963;

/// Pads `len` up to a multiple of 4.
fn padded(len: usize) -> usize {
    len.div_ceil(4) * 4
}

/// The JSON document and the BIN chunk's length (unpadded; always a multiple of 4 here).
fn document(mesh: &Mesh) -> (Value, usize) {
    let v = mesh.positions.len();
    if v == 0 {
        return (json!({ "asset": { "version": "2.0", "generator": "isotrace" } }), 0);
    }
    let normals = mesh.has_normals();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut offset = 0usize;
    let mut view = |bytes: usize, target: u64, views: &mut Vec<Value>| {
        views.push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes, "target": target }));
        offset += bytes;
        views.len() - 1
    };
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &mesh.positions {
        min = min.min(*p);
        max = max.max(*p);
    }
    let position_view = view(12 * v, ARRAY_BUFFER, &mut views);
    accessors.push(json!({
        "bufferView": position_view, "componentType": FLOAT, "count": v, "type": "VEC3",
        "min": min.to_array(), "max": max.to_array(),
    }));
    let mut attributes = json!({ "POSITION": 0 });
    if normals {
        let normal_view = view(12 * v, ARRAY_BUFFER, &mut views);
        accessors.push(json!({ "bufferView": normal_view, "componentType": FLOAT, "count": v, "type": "VEC3" }));
        attributes["NORMAL"] = json!(accessors.len() - 1);
    }
    let primitive = if mesh.triangles.is_empty() {
        json!({ "attributes": attributes, "mode": 0 })
    } else {
        let index_view = view(12 * mesh.triangles.len(), ELEMENT_ARRAY_BUFFER, &mut views);
        accessors.push(json!({
            "bufferView": index_view, "componentType": UNSIGNED_INT, "count": 3 * mesh.triangles.len(), "type": "SCALAR",
        }));
        json!({ "attributes": attributes, "indices": accessors.len() - 1, "mode": 4 })
    };
    let doc = json!({
        "asset": { "version": "2.0", "generator": "isotrace" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [primitive] }],
        "buffers": [{ "byteLength": offset }],
        "bufferViews": views,
        "accessors": accessors,
    });
    (doc, offset)
}

/// The size of the file the writer would write, in bytes (a GLB must fit in 32 bits).
pub(super) fn file_size(mesh: &Mesh) -> u64 {
    let (doc, bin) = document(mesh);
    let json = padded(serde_json::to_vec(&doc).map_or(0, |j| j.len())) as u64;
    12 + 8 + json + if bin > 0 { 8 + padded(bin) as u64 } else { 0 }
}

/// Writes `mesh` as GLB (the caller checks [`file_size`] fits in 32 bits).
pub(super) fn write(mesh: &Mesh, mut w: impl Write) -> io::Result<()> {
    let (doc, bin) = document(mesh);
    let mut json = serde_json::to_vec(&doc).map_err(io::Error::other)?;
    json.resize(padded(json.len()), b' ');
    let total = 12 + 8 + json.len() + if bin > 0 { 8 + padded(bin) } else { 0 };
    let total = u32::try_from(total).map_err(|_| io::Error::other("the mesh is too large for a GLB file (4 GiB)"))?;
    w.write_all(&MAGIC.to_le_bytes())?;
    w.write_all(&2u32.to_le_bytes())?;
    w.write_all(&total.to_le_bytes())?;
    w.write_all(&(json.len() as u32).to_le_bytes())?;
    w.write_all(&CHUNK_JSON.to_le_bytes())?;
    w.write_all(&json)?;
    if bin == 0 {
        return Ok(());
    }
    w.write_all(&(padded(bin) as u32).to_le_bytes())?;
    w.write_all(&CHUNK_BIN.to_le_bytes())?;
    let mut buf = Vec::with_capacity(1 << 16);
    for p in &mesh.positions {
        put_words(&mut w, &mut buf, &p.to_array().map(f32::to_bits))?;
    }
    if mesh.has_normals() {
        for n in &mesh.normals {
            put_words(&mut w, &mut buf, &n.to_array().map(f32::to_bits))?;
        }
    }
    for t in &mesh.triangles {
        put_words(&mut w, &mut buf, t)?;
    }
    w.write_all(&buf)?;
    // every section is a whole number of 4-byte words, so the BIN chunk needs no padding
    debug_assert_eq!(padded(bin), bin);
    Ok(())
}

/// Appends little-endian words to `buf`, handing it to `w` when it is full.
fn put_words(w: &mut impl Write, buf: &mut Vec<u8>, words: &[u32]) -> io::Result<()> {
    for x in words {
        buf.extend_from_slice(&x.to_le_bytes());
    }
    if buf.len() >= 1 << 16 {
        w.write_all(buf)?;
        buf.clear();
    }
    Ok(())
}

/// Reads a little-endian u32 at `at`.
fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The two chunks of a GLB file: the JSON document and the BIN chunk's bytes (empty if absent).
fn chunks(bytes: &[u8]) -> Result<(Value, &[u8]), String> {
    if bytes.len() < 12 || u32_at(bytes, 0) != Some(MAGIC) {
        return Err("not a glTF binary file: it does not start with \"glTF\"".into());
    }
    let version = u32_at(bytes, 4).expect("12 bytes");
    if version != 2 {
        return Err(format!("glTF binary version {version} is not supported (only version 2)"));
    }
    let length = u32_at(bytes, 8).expect("12 bytes") as usize;
    if length > bytes.len() {
        return Err(format!("the header says {length} bytes but the file has {}: it is truncated", bytes.len()));
    }
    let bytes = &bytes[..length];
    let mut at = 12;
    let mut found: Vec<(u32, &[u8])> = Vec::new();
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(format!("a chunk header at byte {at} is cut off"));
        };
        let body = bytes
            .get(at + 8..at + 8 + len as usize)
            .ok_or_else(|| format!("the chunk at byte {at} claims {len} bytes, past the end of the file"))?;
        found.push((kind, body));
        at += 8 + len as usize;
    }
    let Some(&(CHUNK_JSON, json)) = found.first() else {
        return Err("the first chunk is not the JSON chunk".into());
    };
    let doc: Value = serde_json::from_slice(json).map_err(|e| format!("the JSON chunk is not valid JSON: {e}"))?;
    let bin = found.get(1).filter(|(kind, _)| *kind == CHUNK_BIN).map_or(&[][..], |(_, b)| b);
    Ok((doc, bin))
}

/// A property of a JSON object as a whole number.
fn whole(v: &Value, key: &str, what: &str) -> Result<Option<usize>, String> {
    match v.get(key) {
        None => Ok(None),
        Some(x) => {
            x.as_u64().map(|n| Some(n as usize)).ok_or_else(|| format!("{what}: {key} is not a whole number: {x}"))
        }
    }
}

/// The JSON array `key` of the document's element `index`.
fn element<'a>(doc: &'a Value, key: &str, index: usize) -> Result<&'a Value, String> {
    doc.get(key).and_then(|a| a.get(index)).ok_or_else(|| format!("{key}[{index}] is referenced but does not exist"))
}

/// The elements of one accessor: `count` elements of `width` bytes, `stride` bytes apart, from
/// byte `offset` of `data` (checked to lie inside it).
struct Elements<'a> {
    data: &'a [u8],
    offset: usize,
    stride: usize,
    width: usize,
    count: usize,
}

impl<'a> Elements<'a> {
    /// The bytes of every element, in order.
    fn iter(&self) -> impl Iterator<Item = &'a [u8]> + '_ {
        (0..self.count).map(|e| {
            let at = self.offset + e * self.stride;
            &self.data[at..at + self.width]
        })
    }
}

/// The elements of accessor `index`, which must have `kind` (VEC3, SCALAR) and a component type
/// among `components`; and that type.
fn accessor<'a>(
    doc: &Value,
    bin: &'a [u8],
    index: usize,
    kind: &str,
    components: &[u64],
) -> Result<(Elements<'a>, u64), String> {
    let what = format!("accessor {index}");
    let a = element(doc, "accessors", index)?;
    if a.get("sparse").is_some() {
        return Err(format!("{what}: sparse accessors are not supported"));
    }
    if a.get("type").and_then(Value::as_str) != Some(kind) {
        return Err(format!("{what}: expected type {kind}, got {}", a.get("type").unwrap_or(&Value::Null)));
    }
    let component = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let size = match component {
        c if !components.contains(&c) => {
            return Err(format!(
                "{what}: component type {component} is not supported here (expected one of {components:?})"
            ));
        }
        UNSIGNED_BYTE => 1,
        UNSIGNED_SHORT => 2,
        _ => 4,
    };
    let width = size * if kind == "VEC3" { 3 } else { 1 };
    let count = whole(a, "count", &what)?.ok_or_else(|| format!("{what}: no count"))?;
    let Some(view_index) = whole(a, "bufferView", &what)? else {
        return Err(format!("{what}: no bufferView (accessors without data are not supported)"));
    };
    let view = element(doc, "bufferViews", view_index)?;
    let vwhat = format!("bufferView {view_index}");
    let buffer = whole(view, "buffer", &vwhat)?.unwrap_or(0);
    let b = element(doc, "buffers", buffer)?;
    if buffer != 0 || b.get("uri").is_some() {
        return Err(format!("{vwhat}: buffer {buffer} is external; only the GLB's own BIN chunk is supported"));
    }
    let view_offset = whole(view, "byteOffset", &vwhat)?.unwrap_or(0);
    let view_length = whole(view, "byteLength", &vwhat)?.ok_or_else(|| format!("{vwhat}: no byteLength"))?;
    let stride = whole(view, "byteStride", &vwhat)?.unwrap_or(width);
    if stride < width {
        return Err(format!("{vwhat}: byteStride {stride} is less than the element size {width}"));
    }
    let data = view_offset.checked_add(view_length).and_then(|end| bin.get(view_offset..end)).ok_or_else(|| {
        format!("{vwhat}: bytes {view_offset}..+{view_length} lie outside the BIN chunk of {} bytes", bin.len())
    })?;
    let offset = whole(a, "byteOffset", &what)?.unwrap_or(0);
    // in checked arithmetic: a count or an offset from the file may be anything up to 2^64 - 1
    let end = (count.saturating_sub(1))
        .checked_mul(stride)
        .and_then(|n| n.checked_add(offset))
        .and_then(|n| n.checked_add(width));
    if count > 0 && end.is_none_or(|end| end > data.len()) {
        return Err(format!(
            "{what}: {count} elements from byte {offset} do not fit in {vwhat} ({} bytes)",
            data.len()
        ));
    }
    Ok((Elements { data, offset, stride, width, count }, component))
}

/// Little-endian f32 VEC3s.
fn vec3s(elements: &Elements<'_>) -> Vec<Vec3> {
    elements
        .iter()
        .map(|e| {
            Vec3::from_array(std::array::from_fn(|c| f32::from_le_bytes(e[4 * c..4 * c + 4].try_into().expect("4"))))
        })
        .collect()
}

/// The most bytes of mesh (positions, normals, triangles) the reader builds per byte of file. A
/// file whose primitives use each accessor once builds at most 4 (an `UNSIGNED_BYTE` index becomes
/// a 4-byte one); more comes only from primitives sharing accessors, each sharing copying them
/// again, which lets a small file ask for a mesh of any size. 64 leaves room for files that share
/// an accessor among dozens of primitives.
pub(super) const MAX_MESH_BYTES_PER_BYTE: usize = 64;

/// Parses a GLB file: every triangle-list and point-list primitive, appended in order.
pub(super) fn read(bytes: &[u8]) -> Result<Mesh, String> {
    let (doc, bin) = chunks(bytes)?;
    let version = doc.get("asset").and_then(|a| a.get("version")).and_then(Value::as_str);
    if !version.is_some_and(|v| v.starts_with("2.")) {
        return Err(format!(
            "asset.version is {}, expected \"2.x\"",
            version.map_or("missing".into(), |v| format!("{v:?}"))
        ));
    }
    let mut mesh = Mesh::new();
    let budget = MAX_MESH_BYTES_PER_BYTE.saturating_mul(bytes.len());
    let mut built = 0usize;
    let meshes = doc.get("meshes").and_then(Value::as_array).map_or(&[][..], |m| m.as_slice());
    for (m, gm) in meshes.iter().enumerate() {
        let primitives = gm.get("primitives").and_then(Value::as_array).map_or(&[][..], |p| p.as_slice());
        for (p, prim) in primitives.iter().enumerate() {
            let what = format!("mesh {m} primitive {p}");
            let mode = whole(prim, "mode", &what)?.unwrap_or(4);
            if mode != 4 && mode != 0 {
                return Err(format!(
                    "{what}: mode {mode} is not supported (only triangle lists, mode 4, and points, mode 0)"
                ));
            }
            let attributes = prim.get("attributes").ok_or_else(|| format!("{what}: no attributes"))?;
            let position =
                whole(attributes, "POSITION", &what)?.ok_or_else(|| format!("{what}: no POSITION attribute"))?;
            let positions = accessor(&doc, bin, position, "VEC3", &[FLOAT])?.0;
            let normals = match whole(attributes, "NORMAL", &what)? {
                Some(n) => Some(accessor(&doc, bin, n, "VEC3", &[FLOAT])?.0),
                None => None,
            };
            if let Some(normals) = &normals
                && normals.count != 0
                && normals.count != positions.count
            {
                return Err(format!("{what}: {} normals for {} positions", normals.count, positions.count));
            }
            let indices = match mode {
                4 => match whole(prim, "indices", &what)? {
                    Some(i) => Some(accessor(&doc, bin, i, "SCALAR", &[UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT])?),
                    None => None,
                },
                _ => None,
            };
            // counted before anything is decoded, so that the budget bounds the allocations
            let corners = match (mode, &indices) {
                (4, Some((elements, _))) => elements.count,
                (4, None) => positions.count,
                _ => 0,
            };
            let vertex_bytes = if normals.is_some() { 24 } else { 12 };
            built = positions
                .count
                .checked_mul(vertex_bytes)
                .and_then(|v| corners.checked_mul(4).and_then(|c| c.checked_add(v)))
                .and_then(|part| part.checked_add(built))
                .filter(|&total| total <= budget)
                .ok_or_else(|| {
                    format!(
                        "{what}: the primitives so far would make a mesh of more than {budget} bytes from a file of {} \
                         ({MAX_MESH_BYTES_PER_BYTE} times its size): accessors shared by too many primitives",
                        bytes.len()
                    )
                })?;
            let mut part = Mesh {
                positions: vec3s(&positions),
                triangles: Vec::new(),
                normals: normals.as_ref().map_or_else(Vec::new, vec3s),
            };
            if mode == 4 {
                let indices: Vec<u32> = match indices {
                    Some((elements, component)) => elements
                        .iter()
                        .map(|e| match component {
                            UNSIGNED_BYTE => e[0] as u32,
                            UNSIGNED_SHORT => u16::from_le_bytes([e[0], e[1]]) as u32,
                            _ => u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
                        })
                        .collect(),
                    None => (0..part.positions.len() as u32).collect(),
                };
                if !indices.len().is_multiple_of(3) {
                    return Err(format!("{what}: {} indices is not a whole number of triangles", indices.len()));
                }
                if let Some(bad) = indices.iter().find(|&&i| i as usize >= part.positions.len()) {
                    return Err(format!("{what}: index {bad} is out of range ({} vertices)", part.positions.len()));
                }
                part.triangles = indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
            }
            mesh.append(&part);
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests;
