"""Field evaluation, isotrace against numpy in the same run: the soft-object `blob_set(N)` workloads
of bench/README.md (centers uniform in [-0.6, 0.6]^3 from numpy's default_rng(7), R = 0.45 (32/N)^(1/3),
threshold 0.5), evaluated at 2^20 points uniform in [-1, 1]^3.

Run with the package installed (bash scripts/test.sh installs it into .venv):
    .venv/bin/python bench/field_eval.py
Prints points per second and the ratio; best of several runs, since these machines are noisy.
"""

import time

import numpy as np

import isotrace


def blob_set(balls, seed=7):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-0.6, 0.6, (balls, 3)).astype(np.float32)
    return centers, 0.45 * (32 / balls) ** (1 / 3)


def numpy_field(points, centers, radius):
    """The anchor: the sum of Wyvill soft objects, one vectorized numpy pass per ball."""
    f = np.zeros(len(points))
    for c in centers:
        q = ((points - c) ** 2).sum(1) / radius**2
        f += np.where(q < 1, 1 - 4 / 9 * q**3 + 17 / 9 * q**2 - 22 / 9 * q, 0.0)
    return f


def best_of(fn, runs):
    best = np.inf
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    points = np.random.default_rng(1).uniform(-1, 1, (1 << 20, 3))
    print(f"{'workload':<12} {'isotrace Mpts/s':>16} {'numpy Mpts/s':>13} {'ratio':>7}")
    for balls in (32, 1024):
        centers, radius = blob_set(balls)
        field = isotrace.Blobby(kernel="soft", threshold=0.5)
        for c in centers:
            field.add_ball(c, radius=radius)
        ours = field.values(points)
        runs = 3 if balls > 100 else 5
        reference = numpy_field(points, centers, radius)
        assert np.allclose(ours, reference, atol=1e-9), "isotrace and numpy disagree"
        t_ours = best_of(lambda: field.values(points), 7)
        t_numpy = best_of(lambda: numpy_field(points, centers, radius), runs)
        n = len(points) / 1e6
        print(f"blobs{balls:<7} {n / t_ours:>16.1f} {n / t_numpy:>13.2f} {t_numpy / t_ours:>6.0f}x")


if __name__ == "__main__":
    main()
