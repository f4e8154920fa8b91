#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets into fuzz/corpus/<target>/seed-*.

Small, valid files of each format, written here byte by byte from the formats' specifications
(independently of isotrace's writers), in the layouts isotrace writes and in the other layouts its
readers take; and for the scene target the repository's scene files and its malformed ones
(crates/isotrace-scene/tests/bad-scenes/), whose errors cover the validation. Files whose name
starts with `seed-ok-` must be accepted by their reader and `seed-err-` ones refused:
`cargo test --manifest-path fuzz/Cargo.toml` checks that. Run from anywhere:
`python3 fuzz/make_seeds.py`; it removes the seeds it wrote before and leaves other files alone.
"""

import json
import pathlib
import struct

FUZZ = pathlib.Path(__file__).resolve().parent
ROOT = FUZZ.parent
CORPUS = FUZZ / "corpus"

# a tetrahedron, outward, counter-clockwise seen from outside
TETRA_POSITIONS = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_TRIANGLES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def write(target, name, data):
    folder = CORPUS / target
    folder.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (folder / f"seed-{name}").write_bytes(data)


# ---- PLY

def ply_ascii():
    write("ply_ascii", "ok-tetra.ply", "ply\nformat ascii 1.0\ncomment a tetrahedron\n"
          "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
          + "".join(f"{x} {y} {z}\n" for x, y, z in TETRA_POSITIONS)
          + "".join(f"3 {a} {b} {c}\n" for a, b, c in TETRA_TRIANGLES))
    # normals, an extra property, a quad, vertex_index, an extra element, obj_info
    write("ply_ascii", "ok-quad-normals.ply", "ply\nformat ascii 1.0\nobj_info made by hand\n"
          "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
          "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
          "element face 1\nproperty uchar flags\nproperty list uint8 int32 vertex_index\n"
          "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
          "0 0 0 0 0 1 255\n1 0 0 0 0 1 0\n1 1 0 0 0 1 0\n0 1 0 0 0 1 9\n"
          "7 4 0 1 2 3\n0 1\n")
    write("ply_ascii", "ok-points.ply", "ply\nformat ascii 1.0\nelement vertex 2\n"
          "property short x\nproperty short y\nproperty short z\nproperty list uchar float extra\n"
          "end_header\n-1 2 3 2 0.5 0.25\n4 -5 6 0\n")
    write("ply_ascii", "err-index.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
          "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
          "end_header\n0 0 0\n3 0 0 5\n")


def ply_binary():
    # as isotrace writes it: little-endian floats, list uchar uint
    header = ("ply\nformat binary_little_endian 1.0\ncomment written by hand\n"
              "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              "element face 4\nproperty list uchar uint vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *p) for p in TETRA_POSITIONS)
    body += b"".join(struct.pack("<B3I", 3, *t) for t in TETRA_TRIANGLES)
    write("ply_binary", "ok-tetra-le.ply", header + body)
    # big-endian doubles with normals, int indices, a quad
    header = ("ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\n"
              "property double y\nproperty double z\nproperty double nx\nproperty double ny\n"
              "property double nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n").encode()
    quad = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    body = b"".join(struct.pack(">6d", *p, 0.0, 0.0, 1.0) for p in quad)
    body += struct.pack(">B4i", 4, 0, 1, 2, 3)
    write("ply_binary", "ok-quad-be.ply", header + body)
    # small types, ushort count and indices, an extra element with a list
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty uchar x\n"
              "property char y\nproperty ushort z\nelement face 1\nproperty ushort vertex_indices_count\n"
              "property list ushort ushort vertex_indices\nelement material 1\nproperty list uchar uchar name\n"
              "end_header\n").encode()
    body = struct.pack("<BbH", 0, 0, 0) + struct.pack("<BbH", 1, 0, 0) + struct.pack("<BbH", 0, -1, 2)
    body += struct.pack("<H", 1) + struct.pack("<4H", 3, 0, 1, 2)
    body += struct.pack("<B", 3) + b"red"
    write("ply_binary", "ok-small-types.ply", header + body)


# ---- OBJ

def obj():
    write("obj", "ok-tetra.obj", "# a tetrahedron\n"
          + "".join(f"v {x} {y} {z}\n" for x, y, z in TETRA_POSITIONS)
          + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in TETRA_TRIANGLES))
    # as isotrace writes it with normals: f a//a
    write("obj", "ok-normals.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
          "f 1//1 2//2 3//3\n")
    # texture coordinates, a/t/n, negative indices, a quad, groups and materials ignored
    write("obj", "ok-quad-relative.obj", "mtllib a.mtl\no quad\ng side\nusemtl red\n"
          "v 0 0 0\nv 1 0 0 1\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
          "s off\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -4/-4 -2/-2 -1/-1\n")
    write("obj", "err-range.obj", "v 0 0 0\nf 1 2 3\n")


# ---- STL

def stl():
    def facet(a, b, c):
        return ("  facet normal 0 0 0\n    outer loop\n"
                + "".join(f"      vertex {x} {y} {z}\n" for x, y, z in (a, b, c))
                + "    endloop\n  endfacet\n")
    tris = [[TETRA_POSITIONS[i] for i in t] for t in TETRA_TRIANGLES]
    write("stl_ascii", "ok-tetra.stl", "solid tetra\n" + "".join(facet(*t) for t in tris) + "endsolid tetra\n")
    write("stl_ascii", "ok-one.stl", "solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
          "vertex 0 1 0\nendloop\nendfacet\nendsolid\n")
    write("stl_ascii", "err-two-vertices.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
          "vertex 1 0 0\nendloop\nendfacet\nendsolid x\n")
    header = b"binary STL written by hand".ljust(80, b" ")
    body = b"".join(struct.pack("<12fH", 0, 0, 0, *a, *b, *c, 0) for a, b, c in tris)
    write("stl_binary", "ok-tetra.stl", header + struct.pack("<I", len(tris)) + body)
    write("stl_binary", "ok-empty.stl", header + struct.pack("<I", 0))
    # a header that starts with "solid", as some tools write binary files
    solid = b"solid but binary".ljust(80, b" ")
    write("stl_binary", "ok-solid-header.stl", solid + struct.pack("<I", 1) + body[:50])


# ---- glTF binary

def glb(doc, bin_chunk):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    out = struct.pack("<2I", len(js), 0x4E4F534A) + js
    if bin_chunk is not None:
        bin_chunk += b"\0" * (-len(bin_chunk) % 4)
        out += struct.pack("<2I", len(bin_chunk), 0x004E4942) + bin_chunk
    return struct.pack("<3I", 0x46546C67, 2, 12 + len(out)) + out


def gltf():
    positions = b"".join(struct.pack("<3f", *p) for p in TETRA_POSITIONS)
    normals = b"".join(struct.pack("<3f", x, y, z) for x, y, z in [(-1, -1, -1), (1, 0, 0), (0, 1, 0), (0, 0, 1)])
    indices = b"".join(struct.pack("<3I", *t) for t in TETRA_TRIANGLES)
    lo, hi = [0, 0, 0], [1, 1, 1]
    # as isotrace writes it: positions, normals, u32 indices, each in its own view
    doc = {
        "asset": {"version": "2.0", "generator": "by hand"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1},
                                                             "indices": 2, "mode": 4}]}],
        "buffers": [{"byteLength": 48 + 48 + 48}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48, "target": 34962},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 48, "target": 34962},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 48, "target": 34963}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": lo, "max": hi},
                      {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5125, "count": 12, "type": "SCALAR"}],
    }
    write("glb", "ok-tetra.glb", glb(doc, positions + normals + indices))
    # interleaved positions and normals (byteStride 24), u8 indices, a second primitive by u16
    interleaved = b"".join(positions[12 * i:12 * i + 12] + normals[12 * i:12 * i + 12] for i in range(4))
    u8 = bytes(i for t in TETRA_TRIANGLES[:2] for i in t)
    u16 = b"".join(struct.pack("<3H", *t) for t in TETRA_TRIANGLES[2:])
    data = interleaved + u8 + b"\0\0" + u16
    doc = {
        "asset": {"version": "2.0"},
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2},
                                   {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 3, "mode": 4}]}],
        "buffers": [{"byteLength": len(data)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 24},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 6},
                        {"buffer": 0, "byteOffset": 104, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5121, "count": 6, "type": "SCALAR"},
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
    }
    write("glb", "ok-interleaved.glb", glb(doc, data))
    # points (mode 0) and a triangle list without indices
    tri = positions[:36]
    doc = {
        "asset": {"version": "2.1"},
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 0}]},
                   {"primitives": [{"attributes": {"POSITION": 1}}]}],
        "buffers": [{"byteLength": 84}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48,
                                                                           "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}],
    }
    write("glb", "ok-points-unindexed.glb", glb(doc, positions + tri))
    write("glb", "ok-empty.glb", glb({"asset": {"version": "2.0", "generator": "by hand"}}, None))
    write("glb", "err-strip.glb", glb({"asset": {"version": "2.0"}, "meshes": [{"primitives": [
        {"attributes": {"POSITION": 0}, "mode": 5}]}]}, None))


# ---- .npy

def npy_file(descr, shape, values, version=1):
    header = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}"
    prefix = 10 if version == 1 else 12
    header += " " * (-(prefix + len(header) + 1) % 64) + "\n"
    out = b"\x93NUMPY" + bytes([version, 0])
    out += struct.pack("<H" if version == 1 else "<I", len(header)) + header.encode()
    return out + b"".join(struct.pack("<f", v) for v in values)


def npy():
    write("npy", "ok-2x2.npy", npy_file("<f4", "(2, 2, 3)", [k * 0.5 for k in range(12)]))
    write("npy", "ok-v2-1x3.npy", npy_file("<f4", "(1, 3, 3)", [1.0, -0.0, 2.5] * 3, version=2))
    write("npy", "ok-empty.npy", npy_file("<f4", "(0, 4, 3)", []))
    write("npy", "err-f8.npy", npy_file("<f8", "(1, 1, 3)", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))


# ---- checkpoints, behind the target's film size and description

def checkpoint_input(width, height, description, samples, sums, stored=None):
    text = description.encode()
    stored = text if stored is None else stored
    head = struct.pack("<2HB", width, height, len(text)) + text
    film = b"ISOTRACE-FILM-1\n" + struct.pack("<4I", width, height, samples, len(stored)) + stored
    return head + film + b"".join(struct.pack("<3d", *s) for s in sums)


def checkpoint():
    write("checkpoint", "ok-3x2.bin", checkpoint_input(
        3, 2, "cornell 3x2", 7, [(0.0, 0.0, 0.0)] * 4 + [(1.5, -2.0, 1e300), (0.25, 0.5, 0.75)]))
    write("checkpoint", "ok-1x1.bin", checkpoint_input(1, 1, "furnace seed 3", 1, [(1.0, 1.0, 1.0)]))
    write("checkpoint", "ok-empty-description.bin", checkpoint_input(2, 1, "", 0, [(0.0, 0.0, 0.0)] * 2))
    write("checkpoint", "err-other-render.bin", checkpoint_input(1, 1, "a", 1, [(1.0, 2.0, 3.0)], stored=b"b"))


# ---- scenes

RENDER_SCENE = """# a field and a sphere on a floor under a light
[nodes.peanut]
type = "blobby"
kernel = "metaball"
threshold = 0.5
balls = [{ center = [-0.75, 0, 0], radius = 2 }, { center = [0.75, 0, 0], radius = 2 }]

[render]
camera = { eye = [0, 1, 6], target = [0, 0, 0], fov = 35 }

[[render.objects]]
shape = "field"
material = { type = "conductor", reflectance = [0.9, 0.6, 0.3], roughness = 0.3 }

[[render.objects]]
shape = "sphere"
center = [2, 0, 0]
radius = 0.5
material = { type = "dielectric", ior = 1.5 }

[[render.objects]]
shape = "rectangle"
scale = [4, 4, 1]
rotate = [-90, 0, 0]
translate = [0, -1, 0]

[[render.objects]]
shape = "cube"
to_world = [[0.5, 0, 0, 0], [0, 0.05, 0, 3], [0, 0, 0.5, 0]]
emission = [10, 10, 10]
"""

SHAPES_SCENE = """[scene]
name = "shapes"
root = "all"

[mesh]
resolution = 16

[nodes.b]
type = "round_box"
size = [1, 2, 1]
rounding = 0.1

[nodes.t]
type = "torus"
major_radius = 1
minor_radius = 0.25
rotate = [90, 0, 0]

[nodes.c]
type = "capsule"
start = [0, -1, 0]
end = [0, 1, 0]
radius = 0.3

[nodes.p]
type = "plane"
normal = [0, 1, 0]
offset = 0.5

[nodes.cut]
type = "intersection"
of = ["b", "p"]
smooth = 0.05

[nodes.all]
type = "union"
of = ["cut", "t", "c"]
smooth = 0.2
scale = 1.5
"""


def scenes():
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        write("scene", f"ok-{path.name}", path.read_bytes())
    for path in sorted((ROOT / "crates/isotrace-scene/tests/bad-scenes").glob("*.toml")):
        write("scene", f"err-{path.name}", path.read_bytes())
    write("scene", "ok-render.toml", RENDER_SCENE)
    write("scene", "ok-shapes.toml", SHAPES_SCENE)


# ---- animation: choices read by fuzz/src/draw.rs and fuzz/src/animation.rs

def animation():
    # An empty input reads as zeros: two scale keys at t = 0 and 1/256, both 1/32; one ball.
    write("animation", "ok-zeros.bin", b"")
    # scale: 3 keys (choice 1), times 0, then steps, values, smooth; rotate keys; [animation];
    # then a blobby node whose ball orbits
    sphere = bytes([
        1,                  # 3 keys
        0, 1,               # t0 = 0 (first key, flag set)
        0, 127,             # t1 = 0.5
        10,                 # t2 = 1
        0, 31, 0, 95, 0, 31,  # scales 1, 3, 1 (positive(): choice 0, (b + 1) / 32)
        2,                  # interpolate = "smooth"
        1,                  # rotate: yes
        0, 0, 1, 10,        # 2 keys at 0 and 1
        0, 128, 0, 128, 0, 128,  # [0, 0, 0]
        0, 128, 0, 128 + 16 * 90 // 16, 0, 128,  # [0, 5.625, 0]
        1,                  # interpolate = "linear"
        1, 3, 0, 59,        # [animation]: frames choice 3 (60), fps 60 / 32 (positive(): choice 0)
    ])
    orbit = bytes([
        0, 0, 0, 0,         # no [mesh], kernel, threshold, translate
        0,                  # one ball
        0,                  # no strength
        5,                  # center: an orbit
        0,                  # no turns (1)
        0, 128, 0, 128, 0, 128,  # orbit center [0, 0, 0]
        0, 152, 0, 128, 0, 128,  # semi-axis a [1.5, 0, 0]
        0, 128, 0, 140, 0, 128,  # semi-axis b [0, 0.75, 0]
        0, 0, 95,           # radius 3
        0,                  # no segments
    ])
    write("animation", "ok-smooth-rotate-orbit.bin", sphere + orbit)
    # linear keys that loop, a keyed ball and a segment, with [mesh] bounds
    loop = bytes([
        0,                  # 2 keys
        0, 1, 10,           # t = 0, 1
        0, 63, 0, 63,       # scales 2, 2
        1,                  # interpolate = "linear"
        0, 0,               # no rotate, no [animation]
    ])
    keyed = bytes([
        1, 1, 2, 0, 0,      # [mesh], kernel (choice 2: "soft"), no threshold, no translate
        1,                  # two balls
        0, 3,               # ball 1: no strength; center keys:
        0, 0, 1, 10,        # 2 keys at 0 and 1
        0, 128, 0, 128, 0, 128, 0, 160, 0, 128, 0, 128,  # [0, 0, 0] -> [2, 0, 0]
        0,                  # no interpolate
        4, 0, 0, 1, 10, 0, 31, 0, 63, 2,  # radius keys 1 -> 2, smooth
        1, 0, 0, 144,       # ball 2: strength 1
        0, 0, 144, 0, 128, 0, 128,  # center [1, 0, 0]
        0, 0, 47,           # radius 1.5
        1,                  # one segment
        0, 0, 128, 0, 112, 0, 128,  # start [0, -1, 0]
        0, 0, 128, 0, 144, 0, 128,  # end [0, 1, 0]
        0, 0, 15,           # radius 0.5
    ])
    write("animation", "ok-loop-keyed-balls.bin", loop + keyed)


def main():
    for folder in CORPUS.glob("*"):
        for seed in folder.glob("seed-*"):
            seed.unlink()
    ply_ascii()
    ply_binary()
    obj()
    stl()
    gltf()
    npy()
    checkpoint()
    scenes()
    animation()
    total = sum(p.stat().st_size for p in CORPUS.rglob("seed-*"))
    count = len(list(CORPUS.rglob("seed-*")))
    print(f"{count} seeds, {total} bytes, in {CORPUS}")


if __name__ == "__main__":
    main()
