"""Tests of the Python package: the API of issue 2, numpy in and out, errors as exceptions."""

import os
import pathlib

import numpy as np
import pytest

import isotrace
from gil import progress_during

ROOT = pathlib.Path(__file__).resolve().parents[2]


def soft(r2, radius):
    """Wyvill's soft object in numpy, the reference."""
    q = r2 / radius**2
    return np.where(q < 1, 1 - 4 / 9 * q**3 + 17 / 9 * q**2 - 22 / 9 * q, 0.0)


def test_issue_example_runs(tmp_path):
    f = isotrace.Blobby(kernel="soft", threshold=0.5)
    assert f.add_ball(center=(0, 0, 0), radius=1.0, strength=1.0) == 0
    assert f.add_segment((0, 0, 0), (1, 0, 0), radius=0.5, strength=1.0) == 1
    points = np.random.default_rng(0).uniform(-2, 2, (1000, 3))
    v = f.values(points)
    g = f.gradients(points)
    assert v.shape == (1000,) and v.dtype == np.float64
    assert g.shape == (1000, 3)
    mesh = isotrace.polygonize(f, bounds=((-2, -2, -2), (2, 2, 2)), resolution=64)
    assert mesh.vertices.dtype == np.float32 and mesh.vertices.shape[1] == 3
    assert mesh.faces.dtype == np.uint32 and mesh.faces.shape[1] == 3
    assert mesh.normals.dtype == np.float32 and mesh.normals.shape == mesh.vertices.shape
    assert len(mesh) == mesh.faces.shape[0] > 100
    assert mesh.is_watertight() and mesh.is_manifold()
    out = tmp_path / "out.ply"
    mesh.save(str(out))
    assert out.stat().st_size > 12 * len(mesh)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_values_match_numpy_reference(dtype):
    rng = np.random.default_rng(1)
    centers = rng.uniform(-0.6, 0.6, (32, 3))
    f = isotrace.Blobby(kernel="soft", threshold=0.5)
    for c in centers:
        f.add_ball(c, radius=0.45)
    points = rng.uniform(-1, 1, (5000, 3)).astype(dtype)
    want = sum(soft(((points.astype(np.float64) - c) ** 2).sum(1), 0.45) for c in centers)
    got = f.values(points)
    assert got.dtype == dtype
    tol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(got, want, atol=tol)


def test_gradients_match_finite_differences():
    f = isotrace.Blobby(kernel="cubic", threshold=0.3)
    f.add_ball((0.1, 0.0, 0.0), radius=1.0)
    f.add_segment((-0.5, 0.2, 0), (0.5, -0.1, 0.3), radius=0.7, strength=-0.4, kernel="murakami")
    p = np.random.default_rng(2).uniform(-1, 1, (200, 3))
    h = 1e-6
    fd = np.stack([(f.values(p + h * e) - f.values(p - h * e)) / (2 * h) for e in np.eye(3)], 1)
    np.testing.assert_allclose(f.gradients(p), fd, atol=1e-6)


def test_single_ball_mesh_has_analytic_radius():
    # Wyvill with R = 1 and tau = 1/2: the surface is the sphere r = 1/2.
    f = isotrace.Blobby(kernel="soft", threshold=0.5)
    f.add_ball((0, 0, 0), radius=1.0)
    res = 64
    mesh = isotrace.polygonize(f, bounds=((-1, -1, -1), (1, 1, 1)), resolution=res)
    r = np.linalg.norm(mesh.vertices, axis=1)
    assert np.abs(r - 0.5).max() < 0.5 * 2 / res
    assert mesh.is_watertight()
    assert mesh.euler_characteristic() == 2
    assert mesh.volume() > 0
    # normals point outward
    assert (np.einsum("ij,ij->i", mesh.normals, mesh.vertices) > 0).all()


def test_array_inputs_and_errors():
    f = isotrace.Blobby()
    f.add_ball([0, 0, 0], radius=1.0)
    assert f.values([[0.0, 0.0, 0.0]])[0] == pytest.approx(1.0)
    assert f.values(np.zeros((4, 3), dtype=np.int64)).shape == (4,)
    strided = np.zeros((10, 6))[:, ::2]
    assert f.values(strided).shape == (10,)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        f.values(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="radius"):
        f.add_ball((0, 0, 0), radius=-1.0)
    with pytest.raises(ValueError, match="finite"):
        f.add_ball((np.nan, 0, 0), radius=1.0)
    with pytest.raises(ValueError, match="unknown kernel"):
        isotrace.Blobby(kernel="gauss")
    with pytest.raises(ValueError, match="threshold"):
        isotrace.Blobby(threshold=0.0)
    with pytest.raises(ValueError, match="resolution"):
        isotrace.polygonize(f, bounds=((-1, -1, -1), (1, 1, 1)), resolution=100000)
    with pytest.raises(ValueError, match="lo < hi"):
        isotrace.polygonize(f, bounds=((1, -1, -1), (-1, 1, 1)), resolution=8)
    with pytest.raises(TypeError):
        isotrace.polygonize("not a field")


def test_every_kernel_by_name():
    assert isotrace.KERNELS == ["blinn", "metaball", "soft", "murakami", "cubic"]
    for k in isotrace.KERNELS:
        f = isotrace.Blobby(kernel=k, threshold=0.5)
        f.add_ball((0, 0, 0), radius=1.0)
        v = f.values(np.array([[0.0, 0, 0], [1.0, 0, 0], [0.3, 0, 0]]))
        assert v[0] == pytest.approx(1.0) and v[1] == 0.0 and 0 < v[2] < 1
        assert isotrace.polygonize(f, resolution=24).is_watertight()


def test_csg_fields():
    part = isotrace.Field.box((2, 2, 2)).difference(isotrace.Field.sphere(1.2), smooth=0.1)
    v = part.values(np.array([[0.0, 0, 0], [0.95, 0.95, 0.95], [3.0, 0, 0]]))
    assert v[0] > 0 and v[1] < 0 and v[2] > 0
    lo, hi = part.value_bounds((2, 2, 2), (3, 3, 3))
    assert lo > 0
    blob = isotrace.Blobby()
    blob.add_ball((0, 1.2, 0), radius=0.8)
    shape = (isotrace.Field.torus(1.0, 0.25) | blob).rotate((90, 0, 0)).translate((0, 0, 0.5)).scale(0.5)
    mesh = isotrace.polygonize(shape, resolution=48)
    assert mesh.is_watertight()
    with pytest.raises(ValueError, match="unbounded"):
        isotrace.polygonize(isotrace.Field.plane((0, 1, 0)))
    with pytest.raises(ValueError, match="positive"):
        isotrace.Field.sphere(-1)


def test_scenes(tmp_path):
    names = [n for n, _ in isotrace.builtin_scenes()]
    assert "two-metaballs" in names and "blob-cluster" in names and "csg-part" in names
    for name in names:
        scene = isotrace.builtin_scene(name)
        mesh = isotrace.polygonize(scene, resolution=32)
        assert len(mesh) > 0 and mesh.is_watertight(), name
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        scene = isotrace.load_scene(str(path))
        assert scene.field.bounds() is not None or scene.bounds()
    bad = tmp_path / "bad.toml"
    bad.write_text('[nodes.a]\ntype = "sphere"\nradus = 1.0\n')
    with pytest.raises(isotrace.SceneError, match=r"bad\.toml:3:1: .*radus"):
        isotrace.load_scene(str(bad))
    with pytest.raises(ValueError, match="could not"):
        isotrace.load_scene(str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="built-in"):
        isotrace.builtin_scene("nope")


def test_polygonize_releases_the_gil():
    """A second thread must make steady progress while one long polygonize runs: with the GIL
    held it could not run at all. The call is sized to last at least 0.2 s on any machine (the
    resolution doubles until it does), so the check never passes by being too quick to see."""
    f = isotrace.Blobby()
    for i in range(64):
        f.add_ball((np.sin(i), np.cos(i * 1.3), np.sin(i * 0.7)), radius=0.5)
    for resolution in (160, 256, 400, 640):
        elapsed, during = progress_during(lambda: isotrace.polygonize(f, resolution=resolution))
        if elapsed >= 0.2:
            break
    assert elapsed >= 0.2, f"the call took only {elapsed:.3f} s: too quick to check"
    # the other thread ticks every millisecond or so; a held GIL would leave it none at all
    assert len(during) >= 20, (elapsed, len(during))


def test_errors_are_value_errors_with_specific_classes(tmp_path):
    assert issubclass(isotrace.Error, ValueError)
    for cls in (isotrace.SceneError, isotrace.MeshReadError, isotrace.PolygonizeError, isotrace.GpuError):
        assert issubclass(cls, isotrace.Error)
    # a scene file's error knows where it is
    bad = tmp_path / "bad.toml"
    bad.write_text('[nodes.a]\ntype = "sphere"\nradus = 1.0\n')
    with pytest.raises(isotrace.SceneError) as e:
        isotrace.load_scene(str(bad))
    assert (e.value.file, e.value.line, e.value.column) == (str(bad), 3, 1)
    assert "radus" in e.value.message and str(e.value).startswith(f"{bad}:3:1: ")
    with pytest.raises(isotrace.SceneError) as e:
        isotrace.parse_scene("[nodes.a]\ntype = 3\n", file="inline.toml")
    assert e.value.file == "inline.toml" and e.value.line == 2
    # one without a position has None there
    with pytest.raises(isotrace.SceneError) as e:
        isotrace.load_scene(str(tmp_path / "missing.toml"))
    assert e.value.file == str(tmp_path / "missing.toml") and e.value.line is None and e.value.column is None
    # they survive pickling (for multiprocessing) with their attributes
    import pickle

    again = pickle.loads(pickle.dumps(e.value))
    assert type(again) is isotrace.SceneError and (again.file, again.line, str(again)) == (e.value.file, None, str(e.value))
    # a mesh file that cannot be read
    with pytest.raises(isotrace.MeshReadError) as m:
        isotrace.Mesh.load(str(tmp_path / "missing.ply"))
    assert m.value.path == str(tmp_path / "missing.ply") and "missing.ply" in str(m.value)
    junk = tmp_path / "junk.obj"
    junk.write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(isotrace.MeshReadError, match="junk.obj"):
        isotrace.Mesh.load(str(junk))
    with pytest.raises(isotrace.MeshReadError, match="extension"):
        isotrace.Mesh.load(str(tmp_path / "mesh.xyz"))
    # a polygonization too large to run
    with pytest.raises(isotrace.PolygonizeError, match="within"):
        isotrace.marching_cubes(np.zeros((4, 4, 4)), 1.0)
    # and plain bad arguments are isotrace.Error, still ValueError
    with pytest.raises(isotrace.Error, match="unknown kernel"):
        isotrace.Blobby(kernel="nope")


def test_mesh_load_reads_what_save_wrote(tmp_path):
    mesh = isotrace.polygonize(isotrace.Field.sphere(1.0), resolution=16)
    for ext in ("ply", "obj", "stl", "glb"):
        path = tmp_path / f"sphere.{ext}"
        mesh.save(str(path))
        back = isotrace.Mesh.load(path)
        assert len(back) == len(mesh), ext
        assert abs(back.area() - mesh.area()) < 1e-4 * mesh.area(), ext
        if ext != "stl":  # STL keeps a vertex per triangle corner
            np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-6)
            assert back.is_watertight(), ext


def test_docstrings_and_stubs_cover_the_module():
    import doctest
    import re

    failures, tried = doctest.testmod(isotrace)
    assert tried > 0 and failures == 0
    # the compiled core's stubs, and the package's Python modules (their own stubs)
    package = pathlib.Path(isotrace.__file__).parent
    stub = "\n".join(p.read_text() for p in [package / "_isotrace.pyi", *sorted(package.glob("_*.py"))])
    declared = set(re.findall(r"^(?:class|def) (\w+)", stub, re.M))
    for name in isotrace.__all__:
        obj = getattr(isotrace, name)
        if callable(obj):
            assert name in declared, f"{name} has no stub"
            assert obj.__doc__, f"{name} has no docstring"
    for cls in (isotrace.Blobby, isotrace.Field, isotrace.Mesh, isotrace.Scene):
        for attr in dir(cls):
            if not attr.startswith("_"):
                assert re.search(rf"def {attr}\b", stub), f"{cls.__name__}.{attr} has no stub"
                assert getattr(cls, attr).__doc__, f"{cls.__name__}.{attr} has no docstring"
