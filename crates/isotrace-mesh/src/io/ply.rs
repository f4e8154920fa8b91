//! Stanford PLY (Turk 1994): the writer emits binary little-endian with float positions and
//! normals and `list uchar uint vertex_indices` faces; the reader takes ASCII and binary (either
//! byte order) files with any scalar types, extra properties and elements (skipped), `vertex_indices`
//! or `vertex_index` lists, and polygons (fan-triangulated).

use crate::Mesh;
use glam::Vec3;
use std::io::{self, Write};

/// Writes `mesh` as binary little-endian PLY.
pub(super) fn write(mesh: &Mesh, mut w: impl Write) -> io::Result<()> {
    let normals = mesh.has_normals();
    let mut header = String::from("ply\nformat binary_little_endian 1.0\ncomment written by isotrace\n");
    header +=
        &format!("element vertex {}\nproperty float x\nproperty float y\nproperty float z\n", mesh.positions.len());
    if normals {
        header += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    header += &format!("element face {}\nproperty list uchar uint vertex_indices\nend_header\n", mesh.triangles.len());
    w.write_all(header.as_bytes())?;
    let mut buf = Vec::with_capacity(1 << 16);
    for (i, p) in mesh.positions.iter().enumerate() {
        for c in p.to_array() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        if normals {
            for c in mesh.normals[i].to_array() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    for t in &mesh.triangles {
        buf.push(3);
        for i in t {
            buf.extend_from_slice(&i.to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    /// The fewest bytes one instance of the element takes: in binary, the size of each scalar and
    /// of each list's length (an empty list); in ASCII, a character and a separator per property.
    fn min_bytes(&self, encoding: Encoding) -> usize {
        if encoding == Encoding::Ascii {
            return 2 * self.properties.len();
        }
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => ty.size(),
                Property::List { count, .. } => count.size(),
            })
            .sum()
    }

    /// How many instances to reserve room for when `left` bytes of data remain: the header's
    /// count, but never more than those bytes can hold, so that a count in the header cannot
    /// make the reader allocate beyond the file's size.
    fn reservation(&self, encoding: Encoding, left: usize) -> usize {
        // the last ASCII token needs no separator after it
        let left = if encoding == Encoding::Ascii { left + 1 } else { left };
        self.count.min(left / self.min_bytes(encoding).max(1))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// The body reader: a token stream (ASCII) or a byte cursor (binary).
struct Body<'a> {
    encoding: Encoding,
    bytes: &'a [u8],
    pos: usize,
    /// The element being read, for error messages.
    context: String,
}

impl Body<'_> {
    fn end(&self) -> String {
        format!("the file ends early, in the data of {} (end of the data reached)", self.context)
    }

    fn token(&mut self) -> Result<String, String> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.end());
        }
        std::str::from_utf8(&b[start..self.pos])
            .map(str::to_owned)
            .map_err(|_| format!("non-text bytes in the ASCII data of {}", self.context))
    }

    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        if self.encoding == Encoding::Ascii {
            let t = self.token()?;
            return t.parse::<f64>().map_err(|_| format!("{t:?} is not a number (in {})", self.context));
        }
        let n = ty.size();
        if self.pos + n > self.bytes.len() {
            return Err(self.end());
        }
        let mut raw = [0u8; 8];
        raw[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        self.pos += n;
        if self.encoding == Encoding::Big {
            raw[..n].reverse();
        }
        let a4 = [raw[0], raw[1], raw[2], raw[3]];
        Ok(match ty {
            Scalar::I8 => raw[0] as i8 as f64,
            Scalar::U8 => raw[0] as f64,
            Scalar::I16 => i16::from_le_bytes([raw[0], raw[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([raw[0], raw[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes(a4) as f64,
            Scalar::U32 => u32::from_le_bytes(a4) as f64,
            Scalar::F32 => f32::from_le_bytes(a4) as f64,
            Scalar::F64 => f64::from_le_bytes(raw),
        })
    }

    fn count(&mut self, ty: Scalar) -> Result<usize, String> {
        let c = self.scalar(ty)?;
        if c >= 0.0 && c.fract() == 0.0 && c <= u32::MAX as f64 {
            Ok(c as usize)
        } else {
            Err(format!("bad list length {c} in {}", self.context))
        }
    }
}

fn parse_header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, usize), String> {
    if !bytes.starts_with(b"ply") {
        return Err("it does not start with \"ply\"".into());
    }
    let mut pos = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0;
    loop {
        let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err("the header has no end_header line".into());
        };
        line_no += 1;
        let raw = &bytes[pos..pos + len];
        pos += len + 1;
        let line = std::str::from_utf8(raw).map_err(|_| format!("header line {line_no} is not text"))?.trim();
        let words: Vec<&str> = line.split_whitespace().collect();
        let bad = |what: &str| format!("header line {line_no} ({line:?}): {what}");
        match words.as_slice() {
            ["ply"] if line_no == 1 => {}
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _version] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    _ => return Err(bad("unknown format")),
                })
            }
            ["element", name, count] => {
                let count = count.parse::<usize>().map_err(|_| bad("the count is not a whole number"))?;
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("a property before any element"))?;
                let count = Scalar::parse(count).ok_or_else(|| bad(&format!("unknown type {count:?}")))?;
                let item = Scalar::parse(item).ok_or_else(|| bad(&format!("unknown type {item:?}")))?;
                if matches!(count, Scalar::F32 | Scalar::F64) {
                    return Err(bad("a list length must have an integer type"));
                }
                e.properties.push(Property::List { name: name.to_string(), count, item });
            }
            ["property", ty, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("a property before any element"))?;
                let ty = Scalar::parse(ty).ok_or_else(|| bad(&format!("unknown type {ty:?}")))?;
                e.properties.push(Property::Scalar { name: name.to_string(), ty });
            }
            ["end_header"] => break,
            _ => return Err(bad("not a PLY header line")),
        }
        if line_no == 1 && words.as_slice() != ["ply"] {
            return Err("it does not start with \"ply\"".into());
        }
    }
    let encoding = encoding.ok_or("the header has no format line")?;
    Ok((encoding, elements, pos))
}

/// Parses a PLY file.
pub(super) fn read(bytes: &[u8]) -> Result<Mesh, String> {
    let (encoding, elements, start) = parse_header(bytes)?;
    let mut body = Body { encoding, bytes, pos: start, context: String::new() };
    let mut mesh = Mesh::new();
    for e in &elements {
        let find = |n: &str| e.properties.iter().position(|p| p.name() == n);
        let reserve = e.reservation(encoding, bytes.len() - body.pos);
        match e.name.as_str() {
            "vertex" => {
                let xyz = [find("x"), find("y"), find("z")];
                let nxyz = [find("nx"), find("ny"), find("nz")];
                if e.count > 0 && xyz.iter().any(Option::is_none) {
                    return Err("the vertex element lacks an x, y or z property".into());
                }
                let has_normals = nxyz.iter().all(Option::is_some);
                mesh.positions.reserve(reserve);
                if has_normals {
                    mesh.normals.reserve(reserve);
                }
                let mut row = vec![0.0f64; e.properties.len()];
                for i in 0..e.count {
                    body.context = format!("vertex {i}");
                    for (k, p) in e.properties.iter().enumerate() {
                        row[k] = match p {
                            Property::Scalar { ty, .. } => body.scalar(*ty)?,
                            Property::List { count, item, .. } => {
                                let n = body.count(*count)?;
                                for _ in 0..n {
                                    body.scalar(*item)?;
                                }
                                0.0
                            }
                        };
                    }
                    let get = |ix: [Option<usize>; 3]| Vec3::from_array(ix.map(|k| row[k.expect("checked")] as f32));
                    mesh.positions.push(get(xyz));
                    if has_normals {
                        mesh.normals.push(get(nxyz));
                    }
                }
            }
            "face" => {
                let Some(list) = find("vertex_indices").or_else(|| find("vertex_index")) else {
                    return Err("the face element lacks a vertex_indices list".into());
                };
                if !matches!(e.properties[list], Property::List { .. }) {
                    return Err("the face element's vertex_indices is not a list".into());
                }
                mesh.triangles.reserve(reserve);
                let mut polygon: Vec<u32> = Vec::new();
                for i in 0..e.count {
                    body.context = format!("face {i}");
                    for (k, p) in e.properties.iter().enumerate() {
                        match p {
                            Property::Scalar { ty, .. } => {
                                body.scalar(*ty)?;
                            }
                            Property::List { count, item, .. } => {
                                let n = body.count(*count)?;
                                polygon.clear();
                                for _ in 0..n {
                                    let v = body.scalar(*item)?;
                                    if k == list {
                                        if !(v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64) {
                                            return Err(format!("face {i} has a bad vertex index {v}"));
                                        }
                                        polygon.push(v as u32);
                                    }
                                }
                                if k == list {
                                    for j in 1..polygon.len().saturating_sub(1) {
                                        mesh.triangles.push([polygon[0], polygon[j], polygon[j + 1]]);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            // an element without properties takes no bytes, however many the header counts
            _ if e.properties.is_empty() => {}
            _ => {
                for i in 0..e.count {
                    body.context = format!("{} {i}", e.name);
                    for p in &e.properties {
                        match p {
                            Property::Scalar { ty, .. } => {
                                body.scalar(*ty)?;
                            }
                            Property::List { count, item, .. } => {
                                let n = body.count(*count)?;
                                for _ in 0..n {
                                    body.scalar(*item)?;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the `ply_ascii` and `ply_binary` fuzz targets: an element with no properties and
    /// a count of billions was read one empty instance at a time, for minutes.
    #[test]
    fn an_element_without_properties_takes_no_time_whatever_its_count() {
        for format in ["ascii", "binary_little_endian"] {
            let text = format!(
                "ply\nformat {format} 1.0\nelement v 44294967295\nelement other 18446744073709551615\nend_header\n"
            );
            let start = std::time::Instant::now();
            let mesh = read(text.as_bytes()).unwrap();
            assert!(mesh.positions.is_empty() && mesh.triangles.is_empty());
            assert!(start.elapsed().as_secs() < 5, "{format}: {:?}", start.elapsed());
        }
    }

    /// Found by the fuzz targets' allocation bound: the reservations took the count of every
    /// element up to the number of bytes after the header, 12 bytes of mesh per byte of file for
    /// each of positions, normals and triangles. They are now capped by what the bytes left can
    /// hold of that element.
    #[test]
    fn reservations_are_capped_by_the_bytes_left() {
        let mut header = b"ply\nformat binary_little_endian 1.0\nelement face 3900\n\
            property list uchar uchar vertex_indices\nelement vertex 1000000\nproperty uchar x\n\
            property uchar y\nproperty uchar z\nproperty uchar nx\nproperty uchar ny\nproperty uchar nz\nend_header\n"
            .to_vec();
        let start = header.len();
        header.resize(start + 3900, 0);
        let (encoding, elements, body) = parse_header(&header).unwrap();
        assert_eq!(body, start);
        // 3900 empty faces of one byte each, then no byte left for the million vertices
        assert_eq!(elements[0].reservation(encoding, 3900), 3900);
        assert_eq!(elements[1].reservation(encoding, 0), 0);
        // six uchar coordinates: a vertex takes 6 bytes
        assert_eq!(elements[1].min_bytes(encoding), 6);
        assert_eq!(elements[1].reservation(encoding, 3900), 650);
        let e = read(&header).unwrap_err();
        assert!(e.contains("vertex 0") && e.contains("ends early"), "{e}");
        // in ASCII, a property takes a character and a separator, the last one only a character
        let ascii = b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
            property float z\nend_header\n0 0 0\n0 0 0";
        let (encoding, elements, _) = parse_header(ascii).unwrap();
        assert_eq!(elements[0].reservation(encoding, 11), 2);
        assert_eq!(elements[0].reservation(encoding, 1000), 5, "never more than the header's count");
    }
}
