"""isotrace.raycast: rays cast directly against a field's surface, checked against the analytic
sphere and against dense sampling of a blobby field along each ray."""

import numpy as np
import pytest

import isotrace


def test_a_sphere_field_gives_the_analytic_hits_and_normals():
    f = isotrace.Field.sphere(1.0)
    h = np.array([0.0, 0.3, 0.9, 0.999, 1.001, 1.5])
    origins = np.stack([h, np.zeros_like(h), np.full_like(h, 5.0)], axis=1).astype(np.float32)
    directions = np.array([0.0, 0.0, -1.0], np.float32)
    t, n = isotrace.raycast(f, origins, directions)
    assert t.dtype == np.float64 and n.shape == (6, 3)
    hit = h < 1
    assert np.array_equal(np.isfinite(t), hit)
    want = 5 - np.sqrt(1 - h[hit] ** 2)
    assert np.allclose(t[hit], want, atol=1e-5)
    points = origins[hit] + t[hit, None] * directions
    assert np.allclose(n[hit], points / np.linalg.norm(points, axis=1, keepdims=True), atol=1e-5)
    assert (n[~hit] == 0).all()


def test_blobby_hits_agree_with_dense_sampling():
    rng = np.random.default_rng(2)
    b = isotrace.Blobby(kernel="soft", threshold=0.5)
    for c in rng.uniform(-0.8, 0.8, (12, 3)):
        b.add_ball(tuple(c), 0.6, 1.0)
    o = rng.uniform(-3, 3, (300, 3)).astype(np.float32)
    d = (rng.uniform(-0.9, 0.9, (300, 3)) - o).astype(np.float32)
    cast = isotrace.raycast_with_stats(b, o, d)
    t, steps, evaluations = cast.t, cast.steps, cast.evaluations
    # the plain call returns the same hits, as a (t, normals) pair
    plain_t, plain_normals = isotrace.raycast(b, o, d)
    np.testing.assert_array_equal(plain_t, t)
    np.testing.assert_array_equal(plain_normals, cast.normals)
    assert len(cast) == 300 and steps.dtype == evaluations.dtype == np.int64
    # rays that miss the field's box cost nothing
    assert steps.shape == (300,) and (steps >= 0).all() and (steps[np.isfinite(t)] > 0).all()
    assert (evaluations <= steps + 1).all() and (evaluations[np.isfinite(t)] > 0).all()
    # plain sphere tracing finds the same hits, in more steps
    sphere = isotrace.raycast_with_stats(b, o, d, marching="sphere")
    t_sphere = sphere.t
    hit = np.isfinite(t)
    assert (np.isfinite(t_sphere) == hit).all()
    assert np.allclose(t_sphere[hit], t[hit], atol=1e-6)
    assert sphere.steps.sum() > steps.sum()
    with pytest.raises(ValueError, match="marching"):
        isotrace.raycast(b, o, d, marching="newton")
    ts = np.linspace(0, 2.0, 8001)
    for i in range(300):
        pts = o[i] + ts[:, None] * d[i]
        inside = b.values(pts.astype(np.float64)) >= 0.5
        # the first change from where the ray starts (a ray from inside finds its way out)
        changed = inside != inside[0]
        first = np.argmax(changed) if changed.any() else None
        if first is None:
            assert not np.isfinite(t[i]) or t[i] > 2.0, i
        else:
            assert abs(t[i] - ts[first]) <= 2.5e-4 * 2, (i, t[i], ts[first])


def test_ray_ranges_and_bad_fields():
    f = isotrace.Field.sphere(1.0)
    o = np.array([[0, 0, 5]], np.float32)
    d = np.array([[0, 0, -1]], np.float32)
    assert np.isinf(isotrace.raycast(f, o, d, tmax=3.0)[0][0])
    assert np.isclose(isotrace.raycast(f, o, d, tmin=4.5)[0][0], 6.0)
    with pytest.raises(ValueError):
        isotrace.raycast(isotrace.Field.sphere(1.0) - isotrace.Field.sphere(2.0), o, d)
