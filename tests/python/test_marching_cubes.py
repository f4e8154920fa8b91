"""isotrace.marching_cubes against scikit-image's measure.marching_cubes (method "lewiner"), which it
stands in for: the same triangles (counted), vertices, values, orientation and normals, the same
options (spacing, step_size, mask, gradient_direction, allow_degenerate) and the same errors."""


import numpy as np
import pytest
from skimage import measure

import isotrace
from gil import progress_during

# ---------------------------------------------------------------- volumes


def sphere_distance(n=48, center=(23.3, 24.1, 22.7)):
    g = np.mgrid[:n, :n, :n].astype(np.float64)
    c = np.asarray(center).reshape(3, 1, 1, 1)
    return np.sqrt(((g - c) ** 2).sum(0))


def soft_object(r2, radius):
    q = r2 / (radius * radius)
    return np.where(q < 1, 1 - (4 / 9) * q**3 + (17 / 9) * q**2 - (22 / 9) * q, 0)


def metaball_volume(n, balls=32, seed=7):
    """The benchmark's volume workload: 32 soft-object balls sampled on n^3 over [-1, 1]^3, float32."""
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-0.6, 0.6, (balls, 3)).astype(np.float32)
    radius = np.float32(0.45 * (32 / balls) ** (1 / 3))
    ax = np.linspace(-1, 1, n, dtype=np.float32)
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij", sparse=True)
    f = np.zeros((n, n, n), np.float32)
    for c in centers:
        f += soft_object((X - c[0]) ** 2 + (Y - c[1]) ** 2 + (Z - c[2]) ** 2, radius).astype(np.float32)
    return f


def random_smooth(shape, seed, width):
    """White noise low-passed by a Gaussian in frequency (features of about 1 / (2 pi width) samples), in [0, 1]."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=shape)
    k = [np.fft.fftfreq(s) for s in shape]
    k2 = k[0][:, None, None] ** 2 + k[1][None, :, None] ** 2 + k[2][None, None, :] ** 2
    v = np.real(np.fft.ifftn(np.fft.fftn(noise) * np.exp(-k2 / width**2)))
    return (v - v.min()) / (v.max() - v.min())


# ---------------------------------------------------------------- comparison helpers


def nearest(ref, query, radius):
    """For each query point the index of the nearest ref point within `radius` (-1 if none) and its
    distance: a grid hash with cells of the radius, searching the 27 cells around each query."""
    ref = np.asarray(ref, np.float64)
    query = np.asarray(query, np.float64)
    lo = np.minimum(ref.min(0), query.min(0)) - 2 * radius
    rc = np.floor((ref - lo) / radius).astype(np.int64)
    qc = np.floor((query - lo) / radius).astype(np.int64)
    dims = np.maximum(rc.max(0), qc.max(0)) + 3

    def key(c):
        return (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]

    rk = key(rc)
    order = np.argsort(rk, kind="stable")
    sk = rk[order]
    most = np.unique(sk, return_counts=True)[1].max()
    best = np.full(len(query), -1)
    dist = np.full(len(query), np.inf)
    for d in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T:
        k = key(qc + d)
        a, b = np.searchsorted(sk, k, "left"), np.searchsorted(sk, k, "right")
        for c in range(most):
            i = a + c
            j = order[np.minimum(i, len(order) - 1)]
            dd = np.linalg.norm(ref[j] - query, axis=1)
            better = (i < b) & (dd < dist) & (dd <= radius)
            best[better], dist[better] = j[better], dd[better]
    return best, dist


def cell_uses(verts, faces, spacing):
    """Per vertex, a fingerprint of which cells' triangles use it and how often (a triangle's cell
    is the one holding its centroid): equal fingerprints mean the two triangulations weigh the
    vertex's cells alike, and scikit-image's normals must then agree exactly."""
    vi = verts.astype(np.float64) / spacing
    cell = np.floor(vi[faces].mean(1)).astype(np.int64)
    n = cell.max(0) + 2
    ck = (cell[:, 0] * n[1] + cell[:, 1]) * n[2] + cell[:, 2]
    pairs, count = np.unique(np.stack([np.repeat(ck, 3), faces.ravel()], 1), axis=0, return_counts=True)
    h = np.zeros(len(verts))
    np.add.at(h, pairs[:, 1], np.sin(0.7 * pairs[:, 0] + 1.3) * count + np.cos(1.1 * pairs[:, 0]) * count**2)
    return h


def closed_and_oriented(faces):
    """Every edge is used by an even number of triangles, as often in each direction (no boundary,
    consistent orientation; edges where sheets touch may be used four times)."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    n = directed.max() + 1
    fwd = np.unique(directed[:, 0] * n + directed[:, 1], return_counts=True)
    back = dict(zip(*np.unique(directed[:, 1] * n + directed[:, 0], return_counts=True)))
    return all(back.get(k, 0) == c for k, c in zip(*fwd))


def signed_volume(verts, faces):
    v = verts.astype(np.float64)[faces]
    return np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6


def compare(volume, level=None, smooth=True, closed=True, **kw):
    """Runs both and checks every promise; returns (ours, skimage's, stats)."""
    ours = isotrace.marching_cubes(volume, level, **kw)
    ref = measure.marching_cubes(volume, level, **kw)
    (v, f, n, val), (sv, sf, sn, sval) = ours, ref
    assert v.dtype == sv.dtype and n.dtype == sn.dtype == np.float32
    assert f.dtype == sf.dtype == np.int32 and val.dtype == sval.dtype == np.float32
    assert v.shape[1] == f.shape[1] == n.shape[1] == 3 and len(val) == len(n) == len(v)
    # triangle count within 0.1%
    assert abs(len(f) - len(sf)) <= 1e-3 * len(sf), (len(f), len(sf))
    # every vertex within 1e-4 cells of one of scikit-image's
    spacing = np.asarray(kw.get("spacing", (1.0, 1.0, 1.0)), np.float64) * kw.get("step_size", 1)
    idx, dist = nearest(sv / spacing, v / spacing, 1e-4)
    assert (idx >= 0).all(), f"{np.sum(idx < 0)} of {len(v)} vertices have no scikit-image vertex within 1e-4 cells"
    # and nearly all of scikit-image's have one of ours (only its extra cell-centre vertices may not)
    back, _ = nearest(v / spacing, sv / spacing, 1e-4)
    assert np.sum(back < 0) <= 1e-3 * len(sv) + 2
    # values: the same measure of the data around each vertex
    np.testing.assert_allclose(val, sval[idx], rtol=1e-5, atol=1e-6 * max(1.0, np.abs(sval).max()))
    # orientation: the same sign of enclosed volume, and faces with the same three vertices in the same cyclic order
    assert np.sign(signed_volume(v, f)) == np.sign(signed_volume(sv, sf))
    mapped = np.sort(idx[f], axis=1)
    theirs = {tuple(t): k for k, t in enumerate(np.sort(sf, axis=1))}
    same_faces = [(a, theirs[tuple(t)]) for a, t in enumerate(mapped) if tuple(t) in theirs]
    assert len(same_faces) > 0.2 * len(f)
    for a, b in same_faces:
        t = list(idx[f[a]])
        k = t.index(sf[b][0])
        assert t[k:] + t[:k] == list(sf[b]), "a shared face is oriented the other way"
    # normals: exactly scikit-image's wherever the two triangulations weigh the cells alike, and
    # the same direction nearly everywhere else
    dot = np.einsum("ij,ij->i", n, sn[idx])
    alike = np.abs(cell_uses(v, f, spacing) - cell_uses(sv, sf, spacing)[idx]) < 1e-9
    assert alike.mean() > 0.1
    assert dot[alike].min() > 0.99999
    # elsewhere the cells' gradients are mixed in other proportions: the same direction nearly
    # everywhere, never reversed
    agree = np.mean(dot > 0.99)
    assert agree > (0.98 if smooth else 0.9), agree
    assert np.median(dot) > 0.999
    assert np.mean(dot < 0) < (1e-9 if smooth else 1e-3), "reversed normals"
    if closed:
        assert isotrace.Mesh(v, f).is_watertight()
        assert isotrace.Mesh(v, f).is_manifold()
    stats = dict(triangles=(len(f), len(sf)), normals_above_099=agree, alike=alike.mean())
    print(kw, stats)
    return ours, ref, stats


# ---------------------------------------------------------------- the volumes of the brief


def test_sphere_distance_volume():
    d = sphere_distance()
    (v, f, n, _), _, _ = compare(d, 15.0)
    # scikit-image's descent faces toward increasing values: out of the low-distance ball
    assert signed_volume(v, f) > 0
    r = np.linalg.norm(v - np.array([23.3, 24.1, 22.7]), axis=1)
    assert np.abs(r - 15).max() < 0.1
    assert (np.einsum("ij,ij->i", n, v - np.array([23.3, 24.1, 22.7])) < 0).all(), "normals toward decreasing values"


@pytest.mark.parametrize("n", [64, 128])
def test_metaball_volume(n):
    vol = metaball_volume(n)
    (v, f, _, _), (sv, sf, _, _), _ = compare(vol, 0.5)
    assert len(f) == len(sf)
    # the same surface, so the same topology: pieces, Euler characteristic and genus
    ours, theirs = isotrace.Mesh(v, f), isotrace.Mesh(sv, sf)
    assert ours.components() == theirs.components() >= 1
    assert ours.euler_characteristic() == theirs.euler_characteristic()
    assert ours.genus() == theirs.genus()


@pytest.mark.parametrize("seed,width", [(1, 0.04), (2, 0.06), (3, 0.08)])
def test_random_smooth_volumes(seed, width):
    vol = random_smooth((40, 44, 36), seed, width)
    # the surface reaches the array's faces there, so the mesh is open
    _, _, stats = compare(vol, 0.5, smooth=width < 0.05, closed=False)
    ours, theirs = stats["triangles"]
    # ambiguous cells (Lewiner's decider versus our rule) may differ by a few triangles
    assert abs(ours - theirs) <= max(8, 1e-3 * theirs)


def test_anisotropic_spacing():
    vol = metaball_volume(64)
    (v, _, _, _), _, _ = compare(vol, 0.5, spacing=(0.5, 1.25, 2.0))
    assert v.dtype == np.float64, "a tuple of floats promotes the vertices, as in scikit-image"
    (v, _, _, _), _, _ = compare(vol, 0.5, spacing=np.array([0.5, 1.25, 2.0], np.float32))
    assert v.dtype == np.float32
    compare(random_smooth((30, 50, 40), 4, 0.03), 0.45, spacing=(2.0, 0.5, 1.0), closed=False)


def test_step_size():
    vol = metaball_volume(128)
    compare(vol, 0.5, step_size=2)
    compare(vol[:, :127, :126], 0.5, step_size=3)


def test_mask():
    vol = metaball_volume(64)
    mask = np.zeros(vol.shape, bool)
    mask[:, :40, 10:] = True
    (v, f, _, _), _, _ = compare(vol, 0.5, mask=mask, closed=False)
    full = isotrace.marching_cubes(vol, 0.5)
    assert 0 < len(f) < len(full[1])
    used = np.unique(f)
    assert len(used) == len(v), "no vertex that only switched-off cells would use"
    compare(vol, 0.5, mask=mask, step_size=2, closed=False)


@pytest.mark.parametrize("direction", ["descent", "ascent"])
def test_gradient_directions(direction):
    vol = metaball_volume(64)
    (v, f, _, _), _, _ = compare(vol, 0.5, gradient_direction=direction)
    # a density high inside: descent's faces point in (negative volume), ascent's out
    assert (signed_volume(v, f) > 0) == (direction == "ascent")


def test_level_none_is_the_midpoint():
    vol = random_smooth((24, 24, 24), 5, 0.05) * 3 - 1
    (v, f, _, _), _, _ = compare(vol, None, closed=False)
    (v2, f2, _, _) = isotrace.marching_cubes(vol, (vol.min() + vol.max()) / 2)
    np.testing.assert_array_equal(v, v2)


# ---------------------------------------------------------------- input types and layouts


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int16, np.uint8])
def test_dtypes(dtype):
    vol = (metaball_volume(48) * 100).astype(dtype)
    integer = np.issubdtype(dtype, np.integer)
    # rounding to integers makes the data blocky, and the cells' gradients vary more
    compare(vol, 50.5 if integer else 50.0, smooth=not integer)


def test_non_contiguous_input_gives_the_same_mesh():
    vol = random_smooth((30, 32, 34), 6, 0.04).astype(np.float32)
    want = isotrace.marching_cubes(np.ascontiguousarray(vol.transpose(2, 0, 1)), 0.5)
    for view in [vol.transpose(2, 0, 1), np.asfortranarray(vol.transpose(2, 0, 1))]:
        assert not view.flags.c_contiguous
        got = isotrace.marching_cubes(view, 0.5)
        for a, b in zip(got, want):
            np.testing.assert_array_equal(a, b)
    flipped = vol[::-1, :, ::2]
    compare(flipped, 0.5, closed=False)


def assert_edge_vertices_match(ours, ref):
    """Every vertex of ours on a lattice edge (at least two whole coordinates) is one of
    scikit-image's; the others are MC33 tunnel vertices inside their cells, which Lewiner's method
    places elsewhere (at cell centres), so they are only checked to lie off every lattice edge."""
    on_edge = (np.abs(ours[0] - np.round(ours[0])) < 1e-6).sum(axis=1) >= 2
    idx, _ = nearest(ref[0], ours[0][on_edge], 1e-4)
    assert (idx >= 0).all()
    assert on_edge.sum() >= len(ours[0]) - 0.05 * len(ours[0])


def test_white_noise_differs_only_where_cells_are_ambiguous():
    """Noise makes ambiguous cells common. Lewiner's tables and ours (the asymptotic decider and
    the tunnel test) still split some of them differently and place tunnel vertices differently,
    so the triangle counts part by about 1% there, while every edge vertex of ours is still one of
    scikit-image's."""
    rng = np.random.default_rng(0)
    vol = np.zeros((14, 14, 14))
    vol[1:-1, 1:-1, 1:-1] = rng.random((12, 12, 12))
    for level in (0.3, 0.5, 0.7):
        ours = isotrace.marching_cubes(vol, level)
        ref = measure.marching_cubes(vol, level)
        gap = abs(len(ours[1]) - len(ref[1])) / len(ref[1])
        print(f"white noise at {level}: {len(ours[1])} triangles, scikit-image {len(ref[1])} ({100 * gap:.1f}%)")
        assert gap < 0.03  # 0.5–1.6% measured with the decider; 3–8% with the old fixed rule
        assert_edge_vertices_match(ours, ref)
        assert isotrace.Mesh(*ours[:2]).is_watertight()


def test_integer_volume_with_ties_and_degenerate_triangles():
    rng = np.random.default_rng(0)
    vol = np.zeros((14, 14, 14))
    vol[1:-1, 1:-1, 1:-1] = rng.integers(0, 3, (12, 12, 12))
    for allow in [True, False]:
        ours = isotrace.marching_cubes(vol, 1.0, allow_degenerate=allow)
        ref = measure.marching_cubes(vol, 1.0, allow_degenerate=allow)
        # samples exactly at the level and ambiguous cells everywhere: the gap is large, see above
        gap = abs(len(ours[1]) - len(ref[1])) / len(ref[1])
        print(f"integer noise, allow_degenerate={allow}: {len(ours[1])} triangles, scikit-image {len(ref[1])}")
        assert gap < 0.03, (allow, len(ours[1]), len(ref[1]))  # 1.5–1.6% measured
        assert_edge_vertices_match(ours, ref)
    v, f, _, _ = isotrace.marching_cubes(vol, 1.0, allow_degenerate=False)
    p = v[f]
    assert not (np.all(p[:, 0] == p[:, 1], 1) | np.all(p[:, 1] == p[:, 2], 1) | np.all(p[:, 0] == p[:, 2], 1)).any()
    # merging the coincident vertices keeps the surface closed and oriented; where two sheets
    # touch at a sample on the level they now share edges (used four times)
    assert closed_and_oriented(f)
    v, f, _, _ = isotrace.marching_cubes(vol, 1.0, allow_degenerate=True)
    p = v[f]
    assert (np.all(p[:, 0] == p[:, 1], 1) | np.all(p[:, 1] == p[:, 2], 1)).any(), "kept when allowed"


def test_a_sample_at_the_level_is_outside_like_scikit_image():
    a = np.ones((3, 3, 3))
    a[1, 1, 1] = 0.5
    ours, ref = isotrace.marching_cubes(a, 0.5), measure.marching_cubes(a, 0.5)
    assert len(ours[1]) == len(ref[1]) == 8
    b = np.zeros((3, 3, 3))
    b[1, 1, 1] = 0.5
    for f in (isotrace.marching_cubes, measure.marching_cubes):
        with pytest.raises(RuntimeError, match="No surface found"):
            f(b, 0.5)


# ---------------------------------------------------------------- errors


def test_errors_like_scikit_image():
    vol = random_smooth((8, 8, 8), 7, 0.1)
    cases = [
        (dict(volume=vol[0], level=0.5), "3D"),
        (dict(volume=vol[None], level=0.5), "3D"),
        (dict(volume=vol[:1], level=0.5), "2x2x2"),
        (dict(volume=vol, level=2.0), "within"),
        (dict(volume=vol, level=-1.0), "within"),
        (dict(volume=vol, level=0.5, gradient_direction="up"), "gradient_direction"),
        (dict(volume=vol, level=0.5, spacing=(1, 1)), "spacing"),
        (dict(volume=vol, level=0.5, mask=np.ones((7, 8, 8), bool)), "same shape"),
        (dict(volume=vol, level=0.5, step_size=0), "step_size"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError, match=message):
            measure.marching_cubes(**kw)
        with pytest.raises(ValueError, match=message):
            isotrace.marching_cubes(**kw)
    with pytest.raises(ValueError, match=r"level 2 is outside \[0, 1\]"):
        isotrace.marching_cubes(vol, 2.0)
    with pytest.raises(RuntimeError, match="No surface"):
        isotrace.marching_cubes(vol, 1.0)
    for method in ("lewiner", "lorensen"):
        for kw, message in cases:
            with pytest.raises(ValueError, match=message):
                isotrace.marching_cubes(**kw, method=method)
    with pytest.raises(ValueError, match="lewiner' or 'lorensen'"):
        isotrace.marching_cubes(vol, 0.5, method="classic")


def test_nan_is_refused_naming_the_first():
    vol = random_smooth((8, 9, 10), 8, 0.1)
    vol[3, 4, 5] = np.nan
    vol[6, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"NaN at sample \[3, 4, 5\]"):
        isotrace.marching_cubes(vol, 0.5)
    with pytest.raises(ValueError, match=r"NaN at sample \[3, 4, 5\]"):
        isotrace.marching_cubes(vol)
    # the index is the array's, whatever its layout in memory
    with pytest.raises(ValueError, match=r"NaN at sample \[0, 6, 0\]"):
        isotrace.marching_cubes(vol.transpose(2, 0, 1), 0.5)


def test_releases_the_gil():
    """A second thread must make steady progress while one long call runs (with the GIL held it
    could not run at all); the volume grows until the call lasts at least 0.2 s, so the check
    never passes by being too quick to see."""
    for n in (192, 256, 320, 400):
        ax = np.linspace(0, 12 * np.pi, n, dtype=np.float32)
        x, y, z = np.meshgrid(ax, ax, ax, indexing="ij", sparse=True)
        # a gyroid: surface in every cell row, so the meshing dominates
        vol = np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)
        elapsed, during = progress_during(lambda: isotrace.marching_cubes(vol, 0.0))
        if elapsed >= 0.2:
            break
    assert elapsed >= 0.2, f"the call took only {elapsed:.3f} s: too quick to check"
    assert len(during) >= 20, (elapsed, len(during))


# ---------------------------------------------------------------- method="lorensen"


def lorensen_compare(volume, level, **kw):
    """Ours against scikit-image's, both classic: the same vertices (one per crossed edge), the
    same values and normals at them, triangles facing the same way."""
    ours = isotrace.marching_cubes(volume, level, method="lorensen", **kw)
    ref = measure.marching_cubes(volume, level, method="lorensen", **kw)
    (v, f, n, val), (sv, sf, sn, sval) = ours, ref
    assert v.dtype == sv.dtype and f.dtype == sf.dtype == np.int32
    assert n.dtype == np.float32 and val.dtype == np.float32 and len(n) == len(val) == len(v)
    spacing = np.asarray(kw.get("spacing", (1.0, 1.0, 1.0)), np.float64)
    idx, _ = nearest(sv / spacing, v / spacing, 1e-4)
    assert (idx >= 0).all(), f"{np.sum(idx < 0)} of {len(v)} vertices are not scikit-image's"
    back, _ = nearest(v / spacing, sv / spacing, 1e-4)
    assert (back >= 0).all()
    np.testing.assert_allclose(val, sval[idx], rtol=1e-5, atol=1e-6 * max(1.0, np.abs(sval).max()))
    assert np.sign(signed_volume(v, f)) == np.sign(signed_volume(sv, sf))
    assert np.median(np.einsum("ij,ij->i", n, sn[idx])) > 0.999
    return ours, ref


def test_lorensen_has_scikit_image_vertices_values_normals_and_orientation():
    for vol, level, kw in [
        (metaball_volume(48), 0.5, {}),
        (sphere_distance(), 15.0, {}),
        (metaball_volume(48), 0.5, dict(spacing=(0.5, 1.25, 2.0))),
        (metaball_volume(48), 0.5, dict(gradient_direction="ascent")),
    ]:
        (v, f, _, _), (sv, sf, _, _) = lorensen_compare(vol, level, **kw)
        # smooth data: the classic cells agree with scikit-image's nearly everywhere
        assert abs(len(f) - len(sf)) <= 1e-2 * len(sf), (len(f), len(sf))
        assert isotrace.Mesh(v, f).is_watertight()


def test_lorensen_on_noise_is_closed_and_differs_from_lewiner_only_in_triangles():
    rng = np.random.default_rng(3)
    vol = np.zeros((16, 16, 16))
    vol[1:-1, 1:-1, 1:-1] = rng.random((14, 14, 14))
    v, f, n, val = isotrace.marching_cubes(vol, 0.5, method="lorensen")
    # one fixed rule for every ambiguous face: neighbours agree, so no holes (unlike the 1987 table)
    assert isotrace.Mesh(v, f).is_watertight() and closed_and_oriented(f)
    assert signed_volume(v, f) < 0  # descent: the faces point into the dense object
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    # its vertices are exactly the lattice-edge vertices of the default method
    lv, lf, _, _ = isotrace.marching_cubes(vol, 0.5)
    on_edge = (np.abs(lv - np.round(lv)) < 1e-6).sum(axis=1) >= 2
    assert len(v) == on_edge.sum()
    assert (nearest(lv[on_edge], v, 1e-6)[0] >= 0).all()
    # and the triangles differ: the cells are ambiguous all over
    assert len(f) != len(lf)


def test_lorensen_options():
    vol = metaball_volume(64)
    full = isotrace.marching_cubes(vol, 0.5, method="lorensen")
    # step_size: the same as meshing the sub-sampled volume with the spacing scaled
    stepped = isotrace.marching_cubes(vol, 0.5, method="lorensen", step_size=2)
    sub = isotrace.marching_cubes(vol[::2, ::2, ::2], 0.5, method="lorensen", spacing=(2.0, 2.0, 2.0))
    np.testing.assert_allclose(stepped[0], sub[0], atol=1e-5)
    np.testing.assert_array_equal(stepped[1], sub[1])
    lorensen_compare(vol, 0.5, step_size=3)
    # mask: fewer triangles, no vertex left unused
    mask = np.zeros(vol.shape, bool)
    mask[:, :40, 10:] = True
    v, f, _, _ = isotrace.marching_cubes(vol, 0.5, method="lorensen", mask=mask)
    assert 0 < len(f) < len(full[1]) and len(np.unique(f)) == len(v)
    # level None is the middle of the range
    mid = (vol.min() + vol.max()) / 2
    for a, b in zip(isotrace.marching_cubes(vol, method="lorensen"), isotrace.marching_cubes(vol, mid, method="lorensen")):
        np.testing.assert_array_equal(a, b)
    # allow_degenerate=False on samples at the level: no zero-area triangle is left, still closed
    rng = np.random.default_rng(0)
    ints = np.zeros((14, 14, 14))
    ints[1:-1, 1:-1, 1:-1] = rng.integers(0, 3, (12, 12, 12))
    v, f, _, _ = isotrace.marching_cubes(ints, 1.0, method="lorensen", allow_degenerate=False)
    p = v[f]
    assert not (np.all(p[:, 0] == p[:, 1], 1) | np.all(p[:, 1] == p[:, 2], 1) | np.all(p[:, 0] == p[:, 2], 1)).any()
    assert closed_and_oriented(f)
    v2, f2, _, _ = isotrace.marching_cubes(ints, 1.0, method="lorensen", allow_degenerate=True)
    assert len(f2) > len(f)
    # errors as for the default method
    nan = metaball_volume(16).astype(np.float64)
    nan[3, 4, 5] = np.nan
    with pytest.raises(isotrace.PolygonizeError, match=r"NaN at sample \[3, 4, 5\]"):
        isotrace.marching_cubes(nan, 0.5, method="lorensen")
    with pytest.raises(RuntimeError, match="No surface"):
        isotrace.marching_cubes(np.zeros((4, 4, 4)), 0.0, method="lorensen")
