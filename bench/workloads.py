"""The standard workloads of isotrace's benchmarks (BENCHMARKS.md), defined here once for the
project's harness: same seeds, sizes and formulas as the team's reference definitions, so that
isotrace and the anchors run exactly the same work. Plain numpy; nothing here imports isotrace.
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
    """The lecture's animation: two Nishimura metaballs (a = 1, R = 3) orbiting; centers (2, 3)."""
    th = 2 * np.pi * frame / frames
    c = np.array([1.5 * np.cos(th), 0.75 * np.sin(th), 0.0], np.float32)
    return np.stack([c, -c])
