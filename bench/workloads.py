"""The standard workloads of isotrace's benchmarks (bench/README.md), defined here once for the
project's harness: fixed seeds, sizes and formulas, so that isotrace and the anchors run exactly
the same work. Plain numpy; nothing here imports isotrace.
"""

import numpy as np

ISO = 0.5  # the threshold of every blob workload


def blob_set(balls=32, seed=7, radius=None):
    """Centers (balls, 3) float32 and the common support radius of the soft-object blob sets."""
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-0.6, 0.6, (balls, 3)).astype(np.float32)
    if radius is None:
        radius = 0.45 * (32 / balls) ** (1 / 3)
    return centers, np.float32(radius)


def soft_object(r2, radius):
    """Wyvill's soft object of strength 1 as a function of squared distance; 0 beyond the radius."""
    q = r2 / (radius * radius)
    return np.where(q < 1, 1 - (4 / 9) * q**3 + (17 / 9) * q**2 - (22 / 9) * q, 0)


def metaball_volume(n, balls=32, seed=7):
    """The blob field sampled on an n³ grid over [-1, 1]³ (float32, 'ij' indexing)."""
    centers, radius = blob_set(balls, seed)
    ax = np.linspace(-1, 1, n, dtype=np.float32)
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij", sparse=True)
    f = np.zeros((n, n, n), np.float32)
    for c in centers:
        f += soft_object((X - c[0]) ** 2 + (Y - c[1]) ** 2 + (Z - c[2]) ** 2, radius).astype(np.float32)
    return f


def two_metaballs(frame, frames=120):
    """The Further Graphics course's animation: two Nishimura metaballs (a = 1, R = 3) orbiting; centers (2, 3)."""
    th = 2 * np.pi * frame / frames
    c = np.array([1.5 * np.cos(th), 0.75 * np.sin(th), 0.0], np.float32)
    return np.stack([c, -c])


def primary_rays(width=1024, height=1024, eye=(0.0, 0.0, 3.0), half_fov_tan=0.45):
    """A pinhole camera at `eye` looking down -z: (width*height, 3) float32 origins and unit directions."""
    xs = (np.arange(width) + 0.5) / width * 2 - 1
    ys = (np.arange(height) + 0.5) / height * 2 - 1
    X, Y = np.meshgrid(xs, ys)
    d = np.stack([X * half_fov_tan, Y * half_fov_tan, -np.ones_like(X)], -1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.repeat(np.asarray(eye, np.float32)[None], len(d), 0)
    return o.astype(np.float32), d.astype(np.float32)


def incoherent_rays(lo, hi, count=1 << 20, seed=1):
    """Origins uniform in the central 80% of the box [lo, hi], directions uniform on the sphere (float32)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * 0.8
    rng = np.random.default_rng(seed)
    o = rng.uniform(mid - half, mid + half, (count, 3))
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o.astype(np.float32), d.astype(np.float32)


def load_obj(path):
    """Vertices (n, 3) float32 and triangles (m, 3) int32 of an OBJ file; polygons are fanned."""
    vs, fs = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                vs.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                idx = [i - 1 if i > 0 else len(vs) + i for i in idx]
                fs.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return np.asarray(vs, np.float32), np.asarray(fs, np.int32)


def cubic_kernel(r2, radius):
    """The kernel of the direct ray-casting workload, (1 - r²/R²)³ of strength 1; 0 beyond the radius."""
    q = r2 / (radius * radius)
    return np.where(q < 1, (1 - q) ** 3, 0)


def trace_scene(balls=1001, seed=3):
    """trace1001's blobs: (balls, 3) centers in [-0.6, 0.6]³ and their common radius (1.6 times the
    density-keeping radius of blob_set), cubic kernel, threshold 0.5; seen by primary_rays(512,
    512, eye=(0, 0, 3))."""
    return blob_set(balls, seed, radius=0.45 * (32 / balls) ** (1 / 3) * 1.6)
