"""isotrace.polygonize by method name (every one of isotrace.METHODS) and resolution or depth, and
the Mesh checks: watertight, manifold, area, volume, Euler characteristic, genus, components,
trimesh, cached read-only arrays."""

import math
import sys

import numpy as np
import pytest

import isotrace


def ball(radius=0.5):
    """Wyvill's soft object with R = 2r and threshold 1/2: the sphere of radius r."""
    f = isotrace.Blobby(kernel="soft", threshold=0.5)
    f.add_ball((0, 0, 0), radius=2 * radius)
    return f


def test_methods_are_listed_by_name():
    assert isinstance(isotrace.METHODS, list) and isotrace.METHODS[0] == "mc"
    assert len(set(isotrace.METHODS)) == len(isotrace.METHODS)
    with pytest.raises(ValueError) as e:
        isotrace.polygonize(ball(), method="marching-squares")
    for name in isotrace.METHODS:
        assert name in str(e.value)


@pytest.mark.parametrize("method", isotrace.METHODS)
def test_every_method_meshes_a_sphere_closed_with_the_analytic_area_and_volume(method):
    errors = []
    for depth in (4, 6):
        mesh = isotrace.polygonize(ball(0.5), bounds=((-1, -1, -1), (1, 1, 1)), method=method, depth=depth)
        assert mesh.is_watertight() and mesh.is_manifold(), (method, depth)
        assert mesh.components() == 1 and mesh.genus() == 0 and mesh.euler_characteristic() == 2
        assert mesh.volume() > 0, "outward"
        errors.append((abs(mesh.area() / math.pi - 1), abs(mesh.volume() / (math.pi / 6) - 1)))
    (area16, vol16), (area64, vol64) = errors
    assert area64 < 0.02 and vol64 < 0.02, errors
    assert area64 < area16 and vol64 < vol16, "the error shrinks with the cell size"


@pytest.mark.parametrize("method", isotrace.METHODS)
def test_every_method_finds_the_torus_genus_and_separate_components(method):
    torus = isotrace.Field.torus(0.6, 0.2)
    mesh = isotrace.polygonize(torus, bounds=((-1, -0.5, -1), (1, 0.5, 1)), method=method, resolution=64)
    assert mesh.is_watertight() and mesh.genus() == 1 and mesh.euler_characteristic() == 0
    two = isotrace.Blobby(kernel="soft", threshold=0.5)
    two.add_ball((-0.6, 0, 0), radius=0.6)
    two.add_ball((0.6, 0, 0), radius=0.6)
    mesh = isotrace.polygonize(two, method=method, resolution=48)
    assert mesh.components() == 2 and mesh.genus() == 0 and mesh.euler_characteristic() == 4


def test_depth_means_a_power_of_two_resolution():
    f = ball()
    a = isotrace.polygonize(f, bounds=((-1, -1, -1), (1, 1, 1)), depth=5)
    b = isotrace.polygonize(f, bounds=((-1, -1, -1), (1, 1, 1)), resolution=32)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    with pytest.raises(ValueError, match="not both"):
        isotrace.polygonize(f, resolution=32, depth=5)
    with pytest.raises(ValueError, match="depth"):
        isotrace.polygonize(f, depth=40)


def test_arrays_are_cached_and_read_only():
    mesh = isotrace.polygonize(ball(), resolution=24)
    assert mesh.vertices is mesh.vertices
    assert mesh.faces is mesh.faces and mesh.normals is mesh.normals
    for a in (mesh.vertices, mesh.faces, mesh.normals):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0, 0] = 0
    copy = mesh.vertices.copy()
    copy[0, 0] = 7
    assert mesh.vertices[0, 0] != 7


def test_mesh_from_arrays_and_its_checks():
    # a tetrahedron, outward
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    m = isotrace.Mesh(v, f)
    assert m.is_watertight() and m.is_manifold() and m.genus() == 0 and m.components() == 1
    assert m.volume() == pytest.approx(1 / 6)
    assert m.area() == pytest.approx(1.5 + math.sqrt(3) / 2)
    assert len(m) == 4 and m.normals.shape == (0, 3)
    opened = isotrace.Mesh(v, f[:3])
    assert not opened.is_watertight()
    with pytest.raises(ValueError, match="not watertight"):
        opened.genus()
    with pytest.raises(ValueError, match="vertex 4"):
        isotrace.Mesh(v, [[0, 1, 4]])
    with pytest.raises(ValueError, match=r"\(F, 3\)"):
        isotrace.Mesh(v, [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="one row per vertex"):
        isotrace.Mesh(v, f, normals=np.zeros((3, 3)))


def test_to_trimesh():
    import trimesh  # installed by scripts/test.sh
    mesh = isotrace.polygonize(ball(), resolution=32)
    t = mesh.to_trimesh()
    assert isinstance(t, trimesh.Trimesh)
    np.testing.assert_array_equal(t.vertices, mesh.vertices)
    np.testing.assert_array_equal(t.faces, mesh.faces)
    assert t.is_watertight and t.volume == pytest.approx(mesh.volume(), rel=1e-5)
    np.testing.assert_allclose(t.vertex_normals, mesh.normals, atol=1e-6)


def test_to_trimesh_without_trimesh_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "trimesh", None)  # makes `import trimesh` fail
    mesh = isotrace.polygonize(ball(), resolution=16)
    with pytest.raises(ImportError, match="pip install trimesh"):
        mesh.to_trimesh()


def test_arrays_are_views_that_outlive_the_mesh_and_stay_read_only():
    mesh = isotrace.polygonize(ball(), resolution=24, method="octree")
    v, f, n = mesh.vertices, mesh.faces, mesh.normals
    # no copy: the arrays share the mesh's memory (their base is not an array of their own)
    assert not v.flags.owndata and not f.flags.owndata and not n.flags.owndata
    with pytest.raises(ValueError):
        v.setflags(write=True)
    expected = v.copy()
    del mesh
    import gc

    gc.collect()
    # the memory is still alive, through the arrays
    np.testing.assert_array_equal(v, expected)
    assert f.max() < len(v) and n.shape == v.shape
