"""isotrace.Accel: ray queries against triangle meshes, checked against a brute-force numpy
ray-triangle test and against the closedness of polygonized meshes."""

import numpy as np
import pytest

import isotrace


def sphere_mesh(resolution=24):
    f = isotrace.Field.sphere(1.0)
    return isotrace.polygonize(f, bounds=((-1.3, -1.3, -1.3), (1.3, 1.3, 1.3)), resolution=resolution)


def brute_force(verts, faces, origins, directions):
    """Nearest t per ray over every triangle (Moller-Trumbore in float64), inf where missed."""
    v = verts.astype(np.float64)[faces]
    a, e1, e2 = v[:, 0], v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    best = np.full(len(origins), np.inf)
    for i, (o, d) in enumerate(zip(origins.astype(np.float64), directions.astype(np.float64))):
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        w = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t >= 0)
        if hit.any():
            best[i] = t[hit].min()
    return best


def test_rays_from_inside_a_closed_mesh_always_hit_and_agree_with_brute_force():
    mesh = sphere_mesh()
    assert mesh.is_watertight()
    accel = isotrace.Accel(mesh.vertices, mesh.faces)
    assert len(accel) == len(mesh)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(2000, 3))
    # rays aimed exactly at every vertex too (shared by several triangles)
    d = np.concatenate([d, mesh.vertices.astype(np.float64)])
    o = np.zeros_like(d) + [0.05, -0.02, 0.01]
    hits = accel.intersect(o, d)
    assert len(hits) == len(d)
    assert (hits.prim >= 0).all(), "a ray from inside a closed mesh passed through"
    assert np.isfinite(hits.t).all() and (hits.u >= 0).all() and (hits.v >= 0).all() and (hits.u + hits.v <= 1 + 1e-6).all()
    # the hit point is on the sphere's mesh, about radius 1 away
    p = o + hits.t[:, None] * d
    assert np.abs(np.linalg.norm(p, axis=1) - 1.0).max() < 0.05
    # the hit point is the triangle's barycentric point
    tri = mesh.vertices[mesh.faces[hits.prim]].astype(np.float64)
    q = (1 - hits.u - hits.v)[:, None] * tri[:, 0] + hits.u[:, None] * tri[:, 1] + hits.v[:, None] * tri[:, 2]
    assert np.abs(p - q).max() < 1e-4
    want = brute_force(mesh.vertices, mesh.faces, o[:300], d[:300])
    np.testing.assert_allclose(hits.t[:300], want, rtol=1e-5)


def test_rays_from_outside_hit_or_miss_like_brute_force_and_occlusion_respects_tmax():
    mesh = sphere_mesh(16)
    accel = isotrace.Accel(mesh.vertices.astype(np.float64), mesh.faces.astype(np.int64), quality="high")
    rng = np.random.default_rng(2)
    o = rng.uniform(-3, 3, size=(400, 3)).astype(np.float32)
    # aimed at random points of a box a bit larger than the sphere: some hit, some miss
    d = (rng.uniform(-1.4, 1.4, size=(400, 3)) - o).astype(np.float32)
    hits = accel.intersect(o, d)
    want = brute_force(mesh.vertices, mesh.faces, o, d)
    missed = np.isinf(want)
    assert 0.1 < missed.mean() < 0.9
    assert (hits.prim[missed] == -1).all() and np.isinf(hits.t[missed]).all()
    np.testing.assert_allclose(hits.t[~missed], want[~missed], rtol=1e-5)
    assert (accel.occluded(o, d) == ~missed).all()
    # a range that ends before the hit sees nothing; per-ray ranges work too
    assert not accel.occluded(o, d, tmax=0.5 * np.where(missed, 1.0, want)).any()
    assert (accel.occluded(o, d, tmax=np.where(missed, 1.0, 1.01 * want)) == ~missed).all()
    # the range's ends are taken in the order intersect takes them: tmin, then tmax
    ends = np.where(missed, 1.0, want)
    assert not accel.occluded(o, d, 0.0, 0.5 * ends).any()
    assert (accel.occluded(o, d, 0.0, 1.01 * ends) == ~missed).all()
    np.testing.assert_array_equal(accel.occluded(o, d, 0.0, 1.01 * ends), np.isfinite(accel.intersect(o, d, 0.0, 1.01 * ends).t))
    # one origin for every ray
    one = accel.intersect(np.array([0.0, 0.0, 0.0]), d)
    assert (one.prim >= 0).all()


def test_bad_input_is_refused_and_degenerate_rays_miss():
    mesh = sphere_mesh(8)
    with pytest.raises(ValueError, match="unknown structure"):
        isotrace.Accel(mesh.vertices, mesh.faces, structure="octree")
    with pytest.raises(ValueError, match="quality"):
        isotrace.Accel(mesh.vertices, mesh.faces, quality="best")
    with pytest.raises(ValueError, match="refers to vertex"):
        isotrace.Accel(mesh.vertices, np.array([[0, 1, 10**6]]))
    bad = mesh.vertices.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="vertex 5"):
        isotrace.Accel(bad, mesh.faces)
    accel = isotrace.Accel(mesh.vertices, mesh.faces)
    with pytest.raises(ValueError, match="origins but"):
        accel.intersect(np.zeros((3, 3)), np.ones((4, 3)))
    h = accel.intersect(np.zeros((3, 3)), np.array([[0, 0, 0], [np.nan, 0, 1], [0, 0, 1]]))
    assert list(h.prim[:2]) == [-1, -1] and h.prim[2] >= 0
    empty = isotrace.Accel(np.zeros((0, 3)), np.zeros((0, 3), int))
    assert len(empty) == 0 and (empty.intersect(np.zeros((2, 3)), np.ones((2, 3))).prim == -1).all()


def soup(n, seed, offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-4, 4, (n, 1, 3)) + np.asarray(offset)
    verts = (centers + rng.uniform(-0.6, 0.6, (n, 3, 3))).reshape(-1, 3)
    # float32: the precision Accel stores, so the brute force sees the same triangles
    return verts.astype(np.float32), np.arange(3 * n).reshape(n, 3)


def point_triangle_distance(p, a, b, c):
    """Distance from p to each triangle (a, b, c rows), by dense barycentric sampling refined on edges."""
    s = np.linspace(0, 1, 41)
    u, v = np.meshgrid(s, s)
    keep = u + v <= 1
    u, v = u[keep], v[keep]
    pts = a[:, None] * (1 - u - v)[None, :, None] + b[:, None] * u[None, :, None] + c[:, None] * v[None, :, None]
    return np.linalg.norm(pts - p, axis=2).min(axis=1)


@pytest.mark.parametrize("structure", isotrace.STRUCTURES)
def test_nearest_points_pairs_and_culling_agree_with_brute_force(structure):
    verts, faces = soup(300, 1)
    accel = isotrace.Accel(verts, faces, structure=structure)
    assert accel.structure == structure and accel.nbytes > 0
    rng = np.random.default_rng(2)
    points = rng.uniform(-6, 6, (40, 3))
    near = accel.nearest(points)
    assert len(near) == 40 and near.point.shape == (40, 3)
    tri = verts[faces].astype(np.float64)
    for i, p in enumerate(points):
        sampled = point_triangle_distance(p, tri[:, 0], tri[:, 1], tri[:, 2])
        # the exact distance is never above the sampled one and within the sampling's resolution of it
        assert near.distance[i] <= sampled.min() + 1e-12
        assert near.distance[i] >= sampled.min() - 0.05
        assert np.isclose(np.linalg.norm(near.point[i] - p), near.distance[i])
        w = np.array([1 - near.u[i] - near.v[i], near.u[i], near.v[i]])
        assert np.allclose(w @ tri[near.prim[i]], near.point[i])
    # pairs: boxes overlapping, by numpy
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    overlap = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    want = np.argwhere(np.triu(overlap, 1))
    got = accel.overlapping_pairs()
    assert got.dtype == np.int64 and got.shape[1] == 2
    assert np.array_equal(got, want)
    other_verts, other_faces = soup(100, 3, offset=(3.0, 0.0, 0.0))
    other = isotrace.Accel(other_verts, other_faces, structure=structure)
    otri = other_verts[other_faces].astype(np.float64)
    olo, ohi = otri.min(axis=1), otri.max(axis=1)
    want = np.argwhere(np.all((lo[:, None] <= ohi[None]) & (olo[None] <= hi[:, None]), axis=2))
    assert len(want) > 0 and np.array_equal(accel.overlapping_pairs(other), want)
    # culling: every triangle with a vertex in view is kept, and the frustum holds its points
    frustum = isotrace.Frustum.perspective(eye=(0, 0, 10), forward=(0, 0, -1), fov=30, aspect=1.5, near=1, far=12)
    visible = accel.cull(frustum)
    seen = frustum.contains(verts).reshape(-1, 3).any(axis=1)
    assert seen.any() and not seen.all()
    assert set(np.flatnonzero(seen)) <= set(visible.tolist())
    assert len(visible) < len(faces)
    assert frustum.planes.shape == (6, 4)
    # a frustum from planes: the box [-1, 1]^3
    box = isotrace.Frustum(np.array([[1, 0, 0, 1], [-1, 0, 0, 1], [0, 1, 0, 1], [0, -1, 0, 1], [0, 0, 1, 1], [0, 0, -1, 1]], float))
    inside = np.all(np.abs(tri) <= 1, axis=(1, 2))
    assert set(np.flatnonzero(inside)) <= set(accel.cull(box).tolist())


def test_spatial_queries_refuse_bad_input_and_handle_empty_meshes():
    verts, faces = soup(20, 4)
    accel = isotrace.Accel(verts, faces)
    with pytest.raises(ValueError, match="not finite"):
        accel.nearest(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="degenerate frustum"):
        isotrace.Frustum.perspective(eye=(0, 0, 0), forward=(0, 1, 0), up=(0, 1, 0))
    with pytest.raises(ValueError, match="shape"):
        isotrace.Frustum(np.zeros((5, 4)))
    with pytest.raises(ValueError, match="plane 0"):
        isotrace.Frustum(np.zeros((6, 4)))
    empty = isotrace.Accel(np.zeros((0, 3)), np.zeros((0, 3), int))
    n = empty.nearest(np.zeros((2, 3)))
    assert np.all(np.isinf(n.distance)) and np.all(n.prim == -1)
    assert empty.overlapping_pairs().shape == (0, 2)
    assert len(empty.cull(isotrace.Frustum.perspective(eye=(0, 0, 5), forward=(0, 0, -1), far=10))) == 0


def test_inputs_read_in_place_and_converted_agree():
    verts, faces = soup(200, 7)
    rng = np.random.default_rng(8)
    o = rng.uniform(-6, 6, (500, 3)).astype(np.float32)
    d = rng.normal(size=(500, 3)).astype(np.float32)
    results = []
    for v, f in [
        (verts, faces.astype(np.int32)),  # both read in place
        (verts, faces.astype(np.uint32)),
        (verts.astype(np.float64), faces.astype(np.int64)),  # both converted
        (np.asfortranarray(verts), faces.astype(np.int16)),  # not C order, small ints
    ]:
        h = isotrace.Accel(v, f).intersect(o, d)
        results.append((h.t, h.prim))
    for t, p in results[1:]:
        assert np.array_equal(t, results[0][0]) and np.array_equal(p, results[0][1])
    bad = faces.astype(np.int32)
    bad[3, 1] = -2
    with pytest.raises(ValueError, match="face 3"):
        isotrace.Accel(verts, bad)
    bad[3, 1] = len(verts)
    with pytest.raises(ValueError, match="face 3"):
        isotrace.Accel(verts, bad)


def test_fortran_ordered_arrays_are_read_by_rows():
    # numpy arrays in Fortran order are contiguous too, but their flat layout is by columns
    f = isotrace.Field.sphere(1.0)
    p = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    assert np.allclose(f.values(np.asfortranarray(p)), f.values(p))
    verts, faces = soup(50, 9)
    accel = isotrace.Accel(verts, faces)
    rng = np.random.default_rng(10)
    o = rng.uniform(-6, 6, (64, 3)).astype(np.float32)
    d = rng.normal(size=(64, 3)).astype(np.float32)
    want = accel.intersect(o, d)
    got = accel.intersect(np.asfortranarray(o), np.asfortranarray(d))
    assert np.array_equal(got.t, want.t) and np.array_equal(got.prim, want.prim)
