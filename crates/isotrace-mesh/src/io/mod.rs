//! Mesh files: writers for binary PLY, OBJ, binary STL and glTF binary (.glb), readers for PLY
//! (ASCII and binary, as written by common tools), OBJ, STL (binary and ASCII) and simple GLB
//! files, and format choice by extension.
//!
//! [`Mesh::save`] writes atomically ([`isotrace_geom::atomic_file`]): into a temporary file in the
//! destination's directory, which is flushed, synced and then renamed over the destination, so a
//! failed or killed write never leaves a half-written file behind (the temporary file is removed
//! on error). Every write first runs
//! [`Mesh::validate`]. Empty meshes are written as valid, empty files.
//!
//! ```no_run
//! use isotrace_mesh::Mesh;
//! let cube = Mesh::unit_cube();
//! cube.save("cube.ply")?;           // binary little-endian PLY
//! let back = Mesh::load("cube.ply")?;
//! assert_eq!(back.triangles, cube.triangles);
//! # Ok::<(), isotrace_mesh::MeshError>(())
//! ```

mod gltf;
mod obj;
mod ply;
mod stl;

use crate::{Mesh, MeshError};
use isotrace_geom::atomic_file;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Stanford PLY: written binary little-endian; read ASCII, binary little- and big-endian.
    Ply,
    /// Wavefront OBJ (text).
    Obj,
    /// STL: written binary; read binary and ASCII.
    Stl,
    /// glTF 2.0 binary (.glb): one mesh, one indexed triangle primitive.
    Glb,
}

impl Format {
    /// Every format.
    pub const ALL: [Format; 4] = [Format::Ply, Format::Obj, Format::Stl, Format::Glb];

    /// The usual file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Ply => "ply",
            Format::Obj => "obj",
            Format::Stl => "stl",
            Format::Glb => "glb",
        }
    }

    /// The format's display name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Ply => "PLY",
            Format::Obj => "OBJ",
            Format::Stl => "STL",
            Format::Glb => "glTF binary",
        }
    }

    /// The format named by a path's extension (case-insensitive), or an error naming the
    /// extension and the supported ones.
    pub fn from_path(path: &Path) -> Result<Format, MeshError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        Format::ALL
            .into_iter()
            .find(|f| ext.eq_ignore_ascii_case(f.extension()))
            .ok_or_else(|| MeshError::UnsupportedFormat { path: path.to_path_buf(), extension: ext })
    }
}

impl Mesh {
    /// Writes the mesh to `path` in the format its extension names (.ply, .obj, .stl, .glb; any case),
    /// atomically. See the [module page](crate::io).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), MeshError> {
        let path = path.as_ref();
        let format = Format::from_path(path)?;
        self.save_as(path, format)
    }

    /// Writes the mesh to `path` in `format`, whatever the extension, atomically.
    pub fn save_as(&self, path: impl AsRef<Path>, format: Format) -> Result<(), MeshError> {
        let path = path.as_ref();
        self.validate()?;
        if format == Format::Stl && u32::try_from(self.triangles.len()).is_err() {
            return Err(MeshError::TooLargeForFormat {
                format: "binary STL",
                count: self.triangles.len(),
                what: "triangles",
            });
        }
        if format == Format::Glb && u32::try_from(gltf::file_size(self)).is_err() {
            return Err(MeshError::TooLargeForFormat {
                format: "glTF binary (4 GiB)",
                count: self.triangles.len(),
                what: "triangles",
            });
        }
        write_atomically(path, |w| match format {
            Format::Ply => self.write_ply(w),
            Format::Obj => self.write_obj(w),
            Format::Stl => self.write_stl(w),
            Format::Glb => self.write_glb(w),
        })
    }

    /// Reads a mesh from `path`, in the format its extension names. STL files give one vertex per
    /// triangle corner (use [`Mesh::welded`] to share them).
    pub fn load(path: impl AsRef<Path>) -> Result<Mesh, MeshError> {
        let path = path.as_ref();
        let format = Format::from_path(path)?;
        let bytes =
            fs::read(path).map_err(|source| MeshError::Io { action: "read", path: path.to_path_buf(), source })?;
        Mesh::from_bytes(&bytes, format, path)
    }

    /// Parses a mesh from the bytes of a file in `format`; `path` only names the source in errors.
    pub fn from_bytes(bytes: &[u8], format: Format, path: &Path) -> Result<Mesh, MeshError> {
        let parse = |message: String| MeshError::Parse { format: format.name(), path: path.to_path_buf(), message };
        let mesh = match format {
            Format::Ply => ply::read(bytes),
            Format::Obj => obj::read(bytes),
            Format::Stl => stl::read(bytes),
            Format::Glb => gltf::read(bytes),
        }
        .map_err(parse)?;
        mesh.validate()?;
        Ok(mesh)
    }

    /// Parses a PLY file's bytes (ASCII, binary little- or big-endian).
    pub fn read_ply(bytes: &[u8]) -> Result<Mesh, MeshError> {
        Mesh::from_bytes(bytes, Format::Ply, Path::new("<stream>"))
    }

    /// Writes binary little-endian PLY: `x y z` floats, `nx ny nz` floats when the mesh has
    /// normals, faces as `list uchar uint vertex_indices`.
    pub fn write_ply<W: Write>(&self, w: W) -> io::Result<()> {
        ply::write(self, w)
    }

    /// Writes Wavefront OBJ: `v` lines, `vn` lines and `f a//a b//b c//c` when the mesh has
    /// normals, else `f a b c` (1-based).
    pub fn write_obj<W: Write>(&self, w: W) -> io::Result<()> {
        obj::write(self, w)
    }

    /// Writes binary STL: an 80-byte header, the triangle count, then per triangle its unit
    /// normal (from its corners), its three corners and a zero attribute word.
    pub fn write_stl<W: Write>(&self, w: W) -> io::Result<()> {
        stl::write(self, w)
    }

    /// Writes glTF 2.0 binary: a JSON chunk describing one mesh with one triangle primitive
    /// (`POSITION` with its bounds, `NORMAL` when the mesh has normals, UNSIGNED_INT indices)
    /// and a BIN chunk holding them, every section 4-byte aligned. An empty mesh is a document
    /// with no mesh; vertices without triangles are a point primitive.
    pub fn write_glb<W: Write>(&self, w: W) -> io::Result<()> {
        gltf::write(self, w)
    }
}

/// Writes through `body` into a temporary file beside `path`, synced and renamed onto `path`
/// ([`isotrace_geom::atomic_file`], the workspace's one atomic writer). On any error the temporary
/// file is removed and `path` is left as it was.
pub(crate) fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), MeshError> {
    atomic_file::write_atomically(path, body).map_err(|e| MeshError::Io {
        action: e.stage.action(),
        path: e.path,
        source: e.source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn cube_with_normals() -> Mesh {
        let mut m = Mesh::unit_cube();
        m.compute_normals();
        m
    }

    #[test]
    fn format_from_extension() {
        assert_eq!(Format::from_path(Path::new("a/b.PLY")).unwrap(), Format::Ply);
        assert_eq!(Format::from_path(Path::new("x.Obj")).unwrap(), Format::Obj);
        assert_eq!(Format::from_path(Path::new("x.stl")).unwrap(), Format::Stl);
        let e = Format::from_path(Path::new("mesh.gltf")).unwrap_err().to_string();
        assert!(e.contains("\"gltf\"") && e.contains(".ply") && e.contains(".stl"), "{e}");
        let e = Format::from_path(Path::new("mesh")).unwrap_err().to_string();
        assert!(e.contains("\"\""), "{e}");
    }

    #[test]
    fn ply_round_trip_with_and_without_normals() {
        let dir = tempfile::tempdir().unwrap();
        for normals in [false, true] {
            let m = if normals { cube_with_normals() } else { Mesh::unit_cube() };
            let path = dir.path().join("cube.ply");
            m.save(&path).unwrap();
            let header = format!(
                "ply\nformat binary_little_endian 1.0\ncomment written by isotrace\nelement vertex 8\n\
                 property float x\nproperty float y\nproperty float z\n{}element face 12\n\
                 property list uchar uint vertex_indices\nend_header\n",
                if normals { "property float nx\nproperty float ny\nproperty float nz\n" } else { "" }
            );
            let size = fs::metadata(&path).unwrap().len() as usize;
            assert_eq!(size, header.len() + 8 * 4 * if normals { 6 } else { 3 } + 12 * 13);
            let back = Mesh::load(&path).unwrap();
            assert_eq!(back, m);
        }
    }

    #[test]
    fn ascii_ply_with_extra_properties_and_quads() {
        let text = "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 4\r\n\
            property double x\r\nproperty double y\r\nproperty double z\r\nproperty uchar red\r\n\
            element face 1\r\nproperty list uint8 int32 vertex_index\r\nproperty float quality\r\n\
            element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n\
            0 0 0 255\r\n1 0 0 0\r\n1 1 0 0\r\n0 1 0 7\r\n4 0 1 2 3 0.5\r\n0 1\r\n";
        let m = Mesh::read_ply(text.as_bytes()).unwrap();
        assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(m.normals.is_empty());
    }

    #[test]
    fn big_endian_ply() {
        let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\n\
            property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in v {
                bytes.extend(c.to_be_bytes());
            }
        }
        bytes.push(3);
        for i in [0i32, 1, 2] {
            bytes.extend(i.to_be_bytes());
        }
        let m = Mesh::read_ply(&bytes).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert!((m.area() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_ply_errors_say_what_is_wrong() {
        let cases: [(&[u8], &str); 5] = [
            (b"plx\n", "does not start with"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n", "flaot"),
            (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n", "end of the data"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 0 5\n", "vertex 5"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"),
        ];
        for (bytes, needle) in cases {
            let e = Mesh::read_ply(bytes).unwrap_err().to_string();
            assert!(e.contains(needle), "{e:?} should mention {needle:?}");
        }
    }

    #[test]
    fn obj_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        for normals in [false, true] {
            let m = if normals { cube_with_normals() } else { Mesh::unit_cube() };
            let path = dir.path().join("cube.obj");
            m.save(&path).unwrap();
            let text = fs::read_to_string(&path).unwrap();
            assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 8);
            assert_eq!(text.lines().filter(|l| l.starts_with("vn ")).count(), if normals { 8 } else { 0 });
            assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), 12);
            if normals {
                assert!(text.contains("f 1//1 3//3 4//4\n"), "{text}");
            } else {
                assert!(text.contains("f 1 3 4\n"), "{text}");
            }
            assert_eq!(Mesh::load(&path).unwrap(), m);
        }
    }

    #[test]
    fn obj_reader_accepts_common_forms() {
        let text = "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nvt 0 0\n\
            g group\nusemtl m\ns off\nf 1/1 2/1 3/1 4/1\nf -4 -2 -1\n";
        let m = Mesh::from_bytes(text.as_bytes(), Format::Obj, Path::new("t.obj")).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
        let e = Mesh::from_bytes(b"v 0 0 0\nf 1 2 3\n", Format::Obj, Path::new("t.obj")).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn stl_size_and_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let m = Mesh::unit_cube();
        let path = dir.path().join("cube.STL");
        m.save(&path).unwrap();
        assert_eq!(fs::metadata(&path).unwrap().len(), 84 + 50 * 12);
        let back = Mesh::load(&path).unwrap();
        assert_eq!(back.vertex_count(), 36);
        let welded = back.welded();
        assert_eq!(welded.vertex_count(), 8);
        crate::check_closed(&welded).unwrap();
        assert!((welded.volume() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn ascii_stl() {
        let text = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid t\n";
        let m = Mesh::from_bytes(text.as_bytes(), Format::Stl, Path::new("t.stl")).unwrap();
        assert_eq!(m.triangle_count(), 1);
        assert!((m.area() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn empty_meshes_write_valid_files() {
        let dir = tempfile::tempdir().unwrap();
        for f in Format::ALL {
            let path = dir.path().join(format!("empty.{}", f.extension()));
            Mesh::new().save(&path).unwrap();
            let back = Mesh::load(&path).unwrap();
            assert!(back.is_empty() && back.positions.is_empty(), "{f:?}");
        }
        assert_eq!(fs::metadata(dir.path().join("empty.stl")).unwrap().len(), 84);
    }

    #[test]
    fn failed_write_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cube.ply");
        fs::write(&path, b"old").unwrap();
        let r = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("disk full"))
        });
        let e = r.unwrap_err().to_string();
        assert!(e.contains("cube.ply") && e.contains("disk full"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "the temporary file is gone");
        // an invalid mesh is refused before anything is written
        let mut bad = Mesh::unit_cube();
        bad.triangles[0][0] = 100;
        assert!(matches!(bad.save(&path), Err(MeshError::IndexOutOfRange { .. })));
        assert_eq!(fs::read(&path).unwrap(), b"old");
    }

    #[test]
    fn io_errors_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/cube.obj");
        let e = Mesh::unit_cube().save(&path).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }));
        assert!(e.to_string().contains("no/such/dir/cube.obj"), "{e}");
        let e = Mesh::load(dir.path().join("missing.ply")).unwrap_err().to_string();
        assert!(e.contains("cannot read") && e.contains("missing.ply"), "{e}");
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        fn arbitrary_mesh() -> impl Strategy<Value = Mesh> {
            (1usize..40, any::<bool>()).prop_flat_map(|(n, normals)| {
                let v = prop::collection::vec(prop::array::uniform3(-1e6f32..1e6), n);
                let t = prop::collection::vec(prop::array::uniform3(0..n as u32), 0..60);
                let nr = prop::collection::vec(prop::array::uniform3(-1f32..1.0), if normals { n } else { 0 });
                (v, t, nr).prop_map(|(v, t, nr)| Mesh {
                    positions: v.into_iter().map(Vec3::from_array).collect(),
                    triangles: t,
                    normals: nr.into_iter().map(Vec3::from_array).collect(),
                })
            })
        }

        proptest! {
            #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

            #[test]
            fn ply_and_obj_round_trip_exactly(m in arbitrary_mesh()) {
                let mut ply = Vec::new();
                m.write_ply(&mut ply).unwrap();
                prop_assert_eq!(Mesh::read_ply(&ply).unwrap(), m.clone());
                let mut obj = Vec::new();
                m.write_obj(&mut obj).unwrap();
                prop_assert_eq!(Mesh::from_bytes(&obj, Format::Obj, Path::new("m.obj")).unwrap(), m.clone());
                let mut stl = Vec::new();
                m.write_stl(&mut stl).unwrap();
                prop_assert_eq!(stl.len(), 84 + 50 * m.triangle_count());
                let soup = Mesh::from_bytes(&stl, Format::Stl, Path::new("m.stl")).unwrap();
                prop_assert!((soup.area() - m.area()).abs() <= 1e-9 * m.area().max(1.0));
            }

            #[test]
            fn reversing_negates_the_volume_and_keeps_the_edge_counts(m in arbitrary_mesh()) {
                let mut r = m.clone();
                r.reverse_orientation();
                prop_assert!((r.volume() + m.volume()).abs() <= 1e-9 * m.volume().abs().max(1.0));
                let (a, b) = (m.edge_report(), r.edge_report());
                prop_assert_eq!(a, b);
                prop_assert_eq!(m.euler_characteristic(), r.euler_characteristic());
            }
        }
    }
}
