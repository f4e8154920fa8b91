"""Eight Python threads calling the same functions on the same objects at once (issue 16): every
call releases the GIL, so the threads really run in the compiled core together, on shared fields,
meshes and acceleration structures, some of them built lazily on first use (a Blobby's support
grid, a Field's prepared children, the lazy BIH, the boxes of box queries, the octree kept between
polygonize calls). Each thread's answer must be the single-threaded answer, bit for bit: every call
here is deterministic whatever the number of threads (the render by its counter-based random
numbers)."""

import threading

import numpy as np
import pytest

import isotrace

THREADS = 8
ROUNDS = 3


def arrays_of(result):
    if isinstance(result, np.ndarray):
        return [result]
    if isinstance(result, (tuple, list)):
        return [a for r in result for a in arrays_of(r)]
    if isinstance(result, isotrace.Hits):
        return [result.t, result.prim, result.u, result.v]
    if isinstance(result, isotrace.Nearest):
        return [result.distance, result.prim, result.point, result.u, result.v]
    if isinstance(result, isotrace.RaycastResult):
        return [result.t, result.normals, result.evaluations, result.steps]
    if isinstance(result, isotrace.Mesh):
        return [result.vertices, result.faces, result.normals]
    if isinstance(result, isotrace.RenderResult):
        return [result.image, np.array([result.samples, result.rays])]
    return [np.asarray(result)]


def fingerprint(result):
    return [(a.dtype.str, a.shape, a.tobytes()) for a in arrays_of(result)]


def all_at_once(call):
    """`call()` in THREADS threads released together by a barrier, ROUNDS times: the results."""
    barrier = threading.Barrier(THREADS)
    results, errors = [], []
    lock = threading.Lock()

    def run():
        try:
            for _ in range(ROUNDS):
                barrier.wait()
                r = fingerprint(call())
                with lock:
                    results.append(r)
        except BaseException as e:  # reported below, with the thread's exception
            with lock:
                errors.append(e)
            barrier.abort()

    threads = [threading.Thread(target=run) for _ in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not any(t.is_alive() for t in threads), "a thread is still running after 300 s"
    assert not errors, errors
    assert len(results) == THREADS * ROUNDS
    return results


def blobby(n=60, seed=0):
    rng = np.random.default_rng(seed)
    b = isotrace.Blobby(kernel="soft", threshold=0.5)
    for c in rng.uniform(-1, 1, (n, 3)):
        b.add_ball(c, 0.45)
    b.add_segment((-1, 0, 0), (1, 0.2, 0), radius=0.3, strength=0.8, kernel="cubic")
    return b


def field(b):
    return b.to_field().union(isotrace.Field.torus(1.0, 0.2), smooth=0.1).difference(isotrace.Field.sphere(0.3))


POINTS = np.random.default_rng(1).uniform(-2, 2, (20_000, 3))
ORIGINS = np.random.default_rng(2).uniform(-3, 3, (4000, 3))
DIRECTIONS = -ORIGINS + np.random.default_rng(3).normal(0, 0.2, ORIGINS.shape)


def check_same_as_alone(make, call):
    """The answer of `call(obj)` on one fresh object `make()` from one thread, and from THREADS
    threads at once on another fresh object (so that lazy first-use state is built under the race)."""
    alone = fingerprint(call(make()))
    shared = make()
    for got in all_at_once(lambda: call(shared)):
        assert got == alone


CASES = {
    "Blobby.values": (blobby, lambda b: b.values(POINTS)),
    "Blobby.gradients float32": (blobby, lambda b: b.gradients(POINTS.astype(np.float32))),
    "Field.values": (lambda: field(blobby()), lambda f: f.values(POINTS)),
    "Field.gradients": (lambda: field(blobby()), lambda f: f.gradients(POINTS)),
    "Field.value_bounds": (lambda: field(blobby()), lambda f: np.array(f.value_bounds((-1, -1, -1), (0.5, 0.5, 0.5)))),
    "polygonize mc": (lambda: field(blobby()), lambda f: isotrace.polygonize(f, resolution=40)),
    "polygonize octree": (lambda: field(blobby()), lambda f: isotrace.polygonize(f, resolution=48, method="octree")),
    "polygonize mt6": (lambda: field(blobby()), lambda f: isotrace.polygonize(f, resolution=24, method="mt6")),
    "raycast": (lambda: field(blobby()), lambda f: isotrace.raycast_with_stats(f, ORIGINS, DIRECTIONS)),
    "raycast sphere tracing": (blobby, lambda b: isotrace.raycast(b, ORIGINS[:500], DIRECTIONS[:500], marching="sphere")),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_fields_from_eight_threads(name):
    make, call = CASES[name]
    check_same_as_alone(make, call)


MESH = isotrace.polygonize(field(blobby()), resolution=32)


@pytest.mark.parametrize("structure", isotrace.STRUCTURES)
def test_accelerators_from_eight_threads(structure):
    make = lambda: isotrace.Accel(MESH.vertices, MESH.faces, structure=structure)  # noqa: E731
    check_same_as_alone(make, lambda a: a.intersect(ORIGINS, DIRECTIONS))
    check_same_as_alone(make, lambda a: a.occluded(ORIGINS, DIRECTIONS, 0.0, 2.0))
    check_same_as_alone(make, lambda a: a.nearest(POINTS[:3000]))
    check_same_as_alone(make, lambda a: a.overlapping_pairs())
    frustum = isotrace.Frustum.perspective((0, 0, 4), (0, 0, -1), fov=40.0, near=0.5, far=10.0)
    check_same_as_alone(make, lambda a: a.cull(frustum))


def test_meshes_from_eight_threads():
    make = lambda: isotrace.Mesh(MESH.vertices, MESH.faces)  # noqa: E731
    check_same_as_alone(
        make,
        lambda m: np.array([m.is_watertight(), m.is_manifold(), m.area(), m.volume(), m.euler_characteristic(), m.components(), m.genus()]),
    )
    # the read-only views are made once, the same objects from every thread
    shared = make()
    views = []
    lock = threading.Lock()

    def grab():
        v = (shared.vertices, shared.faces, shared.normals)
        with lock:
            views.append(v)
        return v[0]

    all_at_once(grab)
    assert all(all(a is b for a, b in zip(v, views[0])) for v in views)


def test_marching_cubes_from_eight_threads():
    x = np.linspace(-1, 1, 40)
    volume = np.sqrt(x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2)
    for method in ("lewiner", "lorensen"):
        alone = fingerprint(isotrace.marching_cubes(volume, 0.6, method=method))
        for got in all_at_once(lambda: isotrace.marching_cubes(volume, 0.6, method=method)):
            assert got == alone, method


def test_render_of_a_tiny_scene_from_eight_threads():
    call = lambda: isotrace.render("cornell", 12, 10, spp=2, seed=7)  # noqa: E731
    alone = fingerprint(call())
    for got in all_at_once(call):
        assert got == alone
    scene = isotrace.builtin_scene("two-metaballs")
    meshed = fingerprint(isotrace.polygonize(scene, resolution=32))
    for got in all_at_once(lambda: isotrace.polygonize(scene, resolution=32)):
        assert got == meshed


def test_errors_from_eight_threads_are_the_same_errors():
    b = blobby(5)
    calls = [
        lambda: b.values(np.zeros((3, 4))),
        lambda: isotrace.polygonize(b, resolution=100_000),
        lambda: isotrace.Mesh(MESH.vertices, MESH.faces.astype(np.int64) + len(MESH.vertices)),
        lambda: isotrace.render("cornell", 0, 4),
    ]
    for call in calls:
        with pytest.raises(isotrace.Error) as alone:
            call()
        messages = []
        lock = threading.Lock()

        def run():
            try:
                call()
            except isotrace.Error as e:
                with lock:
                    messages.append(str(e))
                return np.zeros(0)
            raise AssertionError("not refused")

        all_at_once(run)
        assert messages == [str(alone.value)] * (THREADS * ROUNDS)
