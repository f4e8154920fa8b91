//! Tests of the GLB writer and reader: the file's structure checked field by field against the
//! glTF 2.0 binary layout, round trips, files laid out the way other tools lay them out, and
//! every refusal.

use super::*;
use crate::Format;
use std::path::Path;

fn glb(mesh: &Mesh) -> Vec<u8> {
    let mut out = Vec::new();
    write(mesh, &mut out).unwrap();
    assert_eq!(out.len() as u64, file_size(mesh));
    out
}

fn cube_with_normals() -> Mesh {
    let mut m = Mesh::unit_cube();
    m.compute_normals();
    m
}

/// Splits a GLB into header fields and chunks, checking the layout rules on the way.
fn structure(bytes: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(bytes, 4), Some(2), "version");
    assert_eq!(u32_at(bytes, 8), Some(bytes.len() as u32), "the total length is the file's");
    let json_len = u32_at(bytes, 12).unwrap() as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_len % 4, 0, "the JSON chunk is padded to 4 bytes");
    let json = &bytes[20..20 + json_len];
    let text = std::str::from_utf8(json).unwrap();
    assert!(text.trim_end_matches(' ').ends_with('}'), "padded with spaces only");
    let doc: Value = serde_json::from_str(text).unwrap();
    let at = 20 + json_len;
    if at == bytes.len() {
        return (doc, Vec::new());
    }
    let bin_len = u32_at(bytes, at).unwrap() as usize;
    assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
    assert_eq!(bin_len % 4, 0);
    assert_eq!(at + 8 + bin_len, bytes.len(), "nothing after the BIN chunk");
    assert_eq!(at % 4, 0, "the BIN chunk starts 4-byte aligned");
    (doc, bytes[at + 8..].to_vec())
}

#[test]
fn the_file_follows_the_glb_layout() {
    for mesh in [Mesh::unit_cube(), cube_with_normals()] {
        let bytes = glb(&mesh);
        let (doc, bin) = structure(&bytes);
        assert_eq!(doc["asset"]["version"], "2.0");
        assert_eq!(doc["scenes"][0]["nodes"][0], 0);
        assert_eq!(doc["nodes"][0]["mesh"], 0);
        let meshes = doc["meshes"].as_array().unwrap();
        assert_eq!(meshes.len(), 1);
        let primitives = meshes[0]["primitives"].as_array().unwrap();
        assert_eq!(primitives.len(), 1);
        let prim = &primitives[0];
        assert_eq!(prim["mode"], 4);
        assert_eq!(doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize, bin.len());
        assert!(doc["buffers"][0].get("uri").is_none());
        // every view 4-byte aligned and inside the buffer, views disjoint
        let views = doc["bufferViews"].as_array().unwrap();
        let mut end = 0;
        for v in views {
            let (o, l) = (v["byteOffset"].as_u64().unwrap() as usize, v["byteLength"].as_u64().unwrap() as usize);
            assert_eq!(o % 4, 0);
            assert!(o >= end && o + l <= bin.len());
            assert!(v.get("byteStride").is_none(), "tightly packed");
            end = o + l;
        }
        let accessor = |i: &Value| &doc["accessors"][i.as_u64().unwrap() as usize];
        let pos = accessor(&prim["attributes"]["POSITION"]);
        assert_eq!(
            (pos["count"].as_u64(), pos["componentType"].as_u64(), pos["type"].as_str()),
            (Some(8), Some(FLOAT), Some("VEC3"))
        );
        assert_eq!(pos["min"], json!([0.0, 0.0, 0.0]));
        assert_eq!(pos["max"], json!([1.0, 1.0, 1.0]));
        assert_eq!(views[pos["bufferView"].as_u64().unwrap() as usize]["target"], ARRAY_BUFFER);
        let idx = accessor(&prim["indices"]);
        assert_eq!(
            (idx["count"].as_u64(), idx["componentType"].as_u64(), idx["type"].as_str()),
            (Some(36), Some(UNSIGNED_INT), Some("SCALAR"))
        );
        let index_view = &views[idx["bufferView"].as_u64().unwrap() as usize];
        assert_eq!(index_view["target"], ELEMENT_ARRAY_BUFFER);
        assert_eq!(index_view["byteLength"], 36 * 4);
        // the index bytes are the triangles, little-endian
        let o = index_view["byteOffset"].as_u64().unwrap() as usize;
        let first = [0, 1, 2].map(|k| u32_at(&bin, o + 4 * k).unwrap());
        assert_eq!(first, mesh.triangles[0]);
        match prim["attributes"].get("NORMAL") {
            Some(n) => {
                assert!(mesh.has_normals());
                let n = accessor(n);
                assert_eq!((n["count"].as_u64(), n["type"].as_str()), (Some(8), Some("VEC3")));
                assert_eq!(bin.len(), 8 * 12 * 2 + 36 * 4);
            }
            None => {
                assert!(!mesh.has_normals());
                assert_eq!(bin.len(), 8 * 12 + 36 * 4);
            }
        }
        assert_eq!(read(&bytes).unwrap(), mesh);
    }
}

#[test]
fn the_json_chunk_is_padded_with_spaces() {
    // meshes of a few sizes make JSON of every length mod 4
    let mut lengths = std::collections::HashSet::new();
    for n in 1..40u32 {
        let mut m = Mesh::new();
        m.positions = (0..n).map(|i| Vec3::new(i as f32 * 0.1, 0.5, -(i as f32))).collect();
        m.triangles = (0..n.saturating_sub(2)).map(|i| [i, i + 1, i + 2]).collect();
        let bytes = glb(&m);
        let json_len = u32_at(&bytes, 12).unwrap() as usize;
        let raw = serde_json::to_vec(&document(&m).0).unwrap().len();
        lengths.insert(raw % 4);
        assert_eq!(json_len, padded(raw));
        assert!(bytes[20 + raw..20 + json_len].iter().all(|&b| b == b' '));
        structure(&bytes);
        assert_eq!(read(&bytes).unwrap(), m);
    }
    assert_eq!(lengths.len(), 4, "every padding length was exercised");
}

#[test]
fn empty_meshes_and_vertices_without_triangles() {
    let bytes = glb(&Mesh::new());
    let (doc, bin) = structure(&bytes);
    assert!(bin.is_empty() && doc.get("meshes").is_none());
    assert_eq!(read(&bytes).unwrap(), Mesh::new());
    let points = Mesh::from_triangles(vec![Vec3::ZERO, Vec3::X], Vec::new());
    let bytes = glb(&points);
    let (doc, _) = structure(&bytes);
    assert_eq!(doc["meshes"][0]["primitives"][0]["mode"], 0);
    assert!(doc["meshes"][0]["primitives"][0].get("indices").is_none());
    assert_eq!(read(&bytes).unwrap(), points);
}

/// Builds a GLB from a document and BIN bytes, padding as the format asks.
fn assemble(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    json.resize(padded(json.len()), b' ');
    let mut bin = bin.to_vec();
    bin.resize(padded(bin.len()), 0);
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::new();
    out.extend(MAGIC.to_le_bytes());
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(CHUNK_JSON.to_le_bytes());
    out.extend(json);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(CHUNK_BIN.to_le_bytes());
        out.extend(bin);
    }
    out
}

/// A file laid out as other exporters do: interleaved position and normal with a byte stride,
/// u16 indices after them with an accessor offset, a node transform and a material (ignored).
fn foreign_quad() -> (Value, Vec<u8>) {
    let mut bin = Vec::new();
    let corners = [[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    for c in corners {
        for x in c.iter().chain(&[0.0f32, 0.0, 1.0]) {
            bin.extend(x.to_le_bytes());
        }
    }
    bin.extend([0xAAu8; 4]); // junk the index accessor skips by its byteOffset
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    let doc = json!({
        "asset": { "version": "2.0", "generator": "some exporter", "copyright": "none" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": "quad", "translation": [5.0, 0.0, 0.0] }],
        "materials": [{ "name": "grey" }],
        "meshes": [{ "name": "quad", "primitives": [{
            "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 3 },
            "indices": 2, "material": 0,
        }]}],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 24, "target": ARRAY_BUFFER },
            { "buffer": 0, "byteOffset": 96, "byteLength": 16, "target": ELEMENT_ARRAY_BUFFER },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": FLOAT, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [2, 1, 0] },
            { "bufferView": 0, "byteOffset": 12, "componentType": FLOAT, "count": 4, "type": "VEC3" },
            { "bufferView": 1, "byteOffset": 4, "componentType": UNSIGNED_SHORT, "count": 6, "type": "SCALAR" },
            { "bufferView": 0, "componentType": FLOAT, "count": 4, "type": "VEC2" },
        ],
    });
    (doc, bin)
}

#[test]
fn files_from_other_tools() {
    let (doc, bin) = foreign_quad();
    let m = read(&assemble(&doc, &bin)).unwrap();
    assert_eq!(m.positions[2], Vec3::new(2.0, 1.0, 0.0), "node transforms are ignored");
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.normals, vec![Vec3::Z; 4]);
    assert!((m.area() - 2.0).abs() < 1e-12);
    // the same through Mesh::from_bytes (which validates), and with u8 indices, no normals, no mode
    let m = Mesh::from_bytes(&assemble(&doc, &bin), Format::Glb, Path::new("q.glb")).unwrap();
    assert_eq!(m.triangle_count(), 2);
    let mut small = doc.clone();
    let mut b = bin[..96].to_vec();
    b.extend([0u8, 1, 2, 0, 2, 3]);
    small["bufferViews"][1] = json!({ "buffer": 0, "byteOffset": 96, "byteLength": 6 });
    small["accessors"][2] = json!({ "bufferView": 1, "componentType": UNSIGNED_BYTE, "count": 6, "type": "SCALAR" });
    small["meshes"][0]["primitives"][0]["attributes"] = json!({ "POSITION": 0 });
    let m = read(&assemble(&small, &b)).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert!(m.normals.is_empty());
    // not indexed: consecutive triples of vertices; and two primitives are appended
    let mut soup = small.clone();
    soup["meshes"][0]["primitives"][0].as_object_mut().unwrap().remove("indices");
    soup["accessors"][0]["count"] = json!(3);
    soup["meshes"][0]["primitives"] = json!([soup["meshes"][0]["primitives"][0], soup["meshes"][0]["primitives"][0]]);
    let m = read(&assemble(&soup, &b)).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5]]);
}

#[test]
fn bad_files_say_what_is_wrong() {
    let good = glb(&Mesh::unit_cube());
    let (doc, bin) = structure(&good);
    let with = |f: &dyn Fn(&mut Value)| {
        let mut d = doc.clone();
        f(&mut d);
        assemble(&d, &bin)
    };
    let mut v1 = good.clone();
    v1[4] = 1;
    let mut long = good.clone();
    long[8..12].copy_from_slice(&(good.len() as u32 + 10).to_le_bytes());
    let mut long_chunk = good.clone();
    let bin_header = 20 + u32_at(&good, 12).unwrap() as usize;
    long_chunk[bin_header..bin_header + 4].copy_from_slice(&(bin.len() as u32 + 4).to_le_bytes());
    let mut bad_json = good.clone();
    bad_json[20] = b'[';
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (b"PK\x03\x04 not a glb".to_vec(), "does not start with \"glTF\""),
        (v1, "version 1"),
        (long, "truncated"),
        (long_chunk, "past the end"),
        (bad_json, "not valid JSON"),
        (with(&|d| d["asset"]["version"] = json!("1.0")), "asset.version"),
        (with(&|d| d["meshes"][0]["primitives"][0]["mode"] = json!(5)), "mode 5"),
        (with(&|d| d["accessors"][1]["componentType"] = json!(5122)), "component type 5122"),
        (with(&|d| d["accessors"][0]["type"] = json!("VEC2")), "expected type VEC3"),
        (with(&|d| d["accessors"][0]["count"] = json!(9)), "do not fit"),
        (with(&|d| d["bufferViews"][0]["byteLength"] = json!(1_000_000)), "outside the BIN chunk"),
        (with(&|d| d["buffers"][0]["uri"] = json!("cube.bin")), "external"),
        (with(&|d| d["accessors"][0]["sparse"] = json!({ "count": 1 })), "sparse"),
        (with(&|d| d["accessors"][1]["count"] = json!(35)), "whole number of triangles"),
        (with(&|d| d["meshes"][0]["primitives"][0]["indices"] = json!(7)), "accessors[7]"),
        (with(&|d| d["meshes"][0]["primitives"][0]["attributes"] = json!({ "NORMAL": 0 })), "no POSITION"),
    ];
    for (bytes, needle) in cases {
        let e = Mesh::from_bytes(&bytes, Format::Glb, Path::new("bad.glb")).unwrap_err().to_string();
        assert!(e.contains(needle) && e.contains("bad.glb"), "{e:?} should mention {needle:?}");
    }
    // an index past the vertices
    let mut b = bin.clone();
    let o = doc["bufferViews"][1]["byteOffset"].as_u64().unwrap() as usize;
    b[o..o + 4].copy_from_slice(&100u32.to_le_bytes());
    let e = read(&assemble(&doc, &b)).unwrap_err();
    assert!(e.contains("index 100 is out of range"), "{e}");
}

#[test]
fn save_and_load_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.GLB");
    let m = cube_with_normals();
    m.save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), glb(&m));
    assert_eq!(Mesh::load(&path).unwrap(), m);
    assert_eq!(Format::from_path(&path).unwrap(), Format::Glb);
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn round_trips_exactly(
            positions in prop::collection::vec(prop::array::uniform3(-1e6f32..1e6), 1..40),
            normals in any::<bool>(),
            picks in prop::collection::vec(prop::array::uniform3(0..1000u32), 0..60),
        ) {
            let n = positions.len() as u32;
            let mut m = Mesh::from_triangles(
                positions.into_iter().map(Vec3::from_array).collect(),
                picks.into_iter().map(|t| t.map(|i| i % n)).collect(),
            );
            if normals {
                m.normals = m.positions.iter().map(|p| p.normalize_or_zero()).collect();
            }
            let bytes = glb(&m);
            let (doc, _) = structure(&bytes);
            let pos = &doc["accessors"][0];
            let b = m.bounds();
            prop_assert_eq!(pos["min"][0].as_f64().unwrap(), b.min.x);
            prop_assert_eq!(pos["max"][2].as_f64().unwrap(), b.max.z);
            prop_assert_eq!(read(&bytes).unwrap(), m);
        }
    }
}

/// Found by the `glb` fuzz target's allocation bound on a crafted file: 200 primitives sharing
/// one accessor of 1800 indices made 1.4 MB of mesh from 10 KB of file, and the mesh grows with
/// the product of the primitives and the accessor's size. Such a file is refused before decoding.
#[test]
fn primitives_sharing_accessors_cannot_make_a_mesh_past_the_budget() {
    let mut bin = Vec::new();
    for x in [0.0f32, 1.0, 0.0] {
        bin.extend(x.to_le_bytes());
        bin.extend(0.0f32.to_le_bytes());
        bin.extend(x.to_le_bytes());
    }
    bin.extend([0u8, 1, 2].repeat(600));
    let primitive = json!({ "attributes": { "POSITION": 0 }, "indices": 1 });
    let doc = |primitives: usize| {
        json!({
            "asset": { "version": "2.0" },
            "meshes": [{ "primitives": vec![primitive.clone(); primitives] }],
            "buffers": [{ "byteLength": bin.len() }],
            "bufferViews": [
                { "buffer": 0, "byteLength": 36 },
                { "buffer": 0, "byteOffset": 36, "byteLength": 1800 },
            ],
            "accessors": [
                { "bufferView": 0, "componentType": FLOAT, "count": 3, "type": "VEC3" },
                { "bufferView": 1, "componentType": UNSIGNED_BYTE, "count": 1800, "type": "SCALAR" },
            ],
        })
    };
    // a few primitives sharing the accessors are read as before: each is appended
    let m = read(&assemble(&doc(3), &bin)).unwrap();
    assert_eq!((m.vertex_count(), m.triangle_count()), (9, 1800));
    let file = assemble(&doc(200), &bin);
    let e = Mesh::from_bytes(&file, Format::Glb, Path::new("shared.glb")).unwrap_err().to_string();
    assert!(e.contains("accessors shared by too many primitives") && e.contains("shared.glb"), "{e}");
    assert!(
        e.contains(&format!("{} bytes from a file of {}", MAX_MESH_BYTES_PER_BYTE * file.len(), file.len())),
        "{e}"
    );
}

/// An accessor's count and offset are checked in checked arithmetic: a count of 2^62 no longer
/// overflows the size computation (found by reading the code while writing the `glb` target).
#[test]
fn a_huge_accessor_count_is_an_error_not_an_overflow() {
    let good = glb(&Mesh::unit_cube());
    let (mut doc, bin) = structure(&good);
    doc["accessors"][0]["count"] = json!(1u64 << 62);
    let e = read(&assemble(&doc, &bin)).unwrap_err();
    assert!(e.contains("4611686018427387904 elements") && e.contains("do not fit"), "{e}");
    doc["accessors"][0]["count"] = json!(8);
    doc["accessors"][0]["byteOffset"] = json!(u64::MAX);
    let e = read(&assemble(&doc, &bin)).unwrap_err();
    assert!(e.contains("do not fit"), "{e}");
}
