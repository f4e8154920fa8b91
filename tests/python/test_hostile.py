"""Hostile input through the whole Python API, property-tested with Hypothesis (issue 16, "no input
brings it down"): NaN, infinite, enormous and tiny numbers; zero, negative and enormous sizes and
resolutions; empty, 0-d, non-contiguous, Fortran-ordered, big-endian, object, boolean, integer,
complex and string arrays; wrong shapes; face indices past the vertices, past uint32 and past
int64.

The property everywhere: a call either returns a correct answer (finite where its input was
finite, of the documented shape and dtype, and for an array in any layout exactly the answer of
its native C-contiguous copy) or raises isotrace.Error (a ValueError) or a subclass, or TypeError
for an argument of the wrong kind, with a message naming the argument. Never a crash, a hang, a
MemoryError from an allocation sized by the input, or a silently wrong answer.

Sizes that would need more memory than isotrace.MAX_BYTES (or a film past the render's
MAX_PIXELS) are refused before anything is allocated, quickly, with the estimate in the message
(test_enormous_sizes_are_refused_fast_with_the_memory_they_would_need).

The examples are deterministic in CI (the "ci" profile of conftest.py); set
ISOTRACE_HYPOTHESIS_PROFILE=long for a longer random search."""

import math
import os
import re
import time

import numpy as np
import pytest

import isotrace

try:
    from hypothesis import assume, given, note
    from hypothesis import strategies as st
    from hypothesis.extra import numpy as hnp
except ImportError:
    if os.environ.get("CI") == "true":
        raise
    pytest.skip("hypothesis is not installed: pip install hypothesis", allow_module_level=True)

REFUSALS = (isotrace.Error, TypeError)

# numpy warns as it casts enormous float64 values to float32 infinity (in these tests and in the
# conversions of the arguments): expected here, where the values are enormous on purpose
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")

# ---------------------------------------------------------------------------------------- helpers

SPECIAL = [0.0, -0.0, 1.0, -1.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e-300, 3.5e38, 1e150, 1.1e150, 1e-150, 0.9e-150]
hostile_floats = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True))
# numbers of ordinary size, where every answer must be finite
moderate = st.floats(-1e3, 1e3, allow_nan=False)
hostile_ints = st.one_of(
    st.integers(-3, 40),
    st.sampled_from([2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**63 - 1, 2**63, 2**64, -(2**31), -(2**63), -(2**64), 10**30, -(10**30), 2**200]),
    st.integers(-(2**70), 2**70),
)


def arrays_of(result):
    """The numpy arrays a call returned, in a fixed order (result objects by their attributes)."""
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
    return [np.asarray(result)]


def outcome(call):
    """("ok", arrays) or ("refused", class, message): what a call did, to compare two calls."""
    try:
        result = call()
    except (isotrace.Error, TypeError, RuntimeError) as e:
        return ("refused", type(e), str(e))
    return ("ok", arrays_of(result))


def same(a, b):
    """Two outcomes are the same: equal refusals, or arrays of one dtype and shape, bit for bit."""
    if a[0] != b[0]:
        return False
    if a[0] == "refused":
        return a[1:] == b[1:]
    return len(a[1]) == len(b[1]) and all(
        x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes() for x, y in zip(a[1], b[1])
    )


def refused(call, *names, classes=REFUSALS):
    """Runs a call that must be refused; checks the class and that the message names one of `names`."""
    with pytest.raises(classes) as info:
        call()
    message = str(info.value)
    assert any(n in message for n in names), f"{type(info.value).__name__}({message!r}) names none of {names}"
    return message


def ok_or_refused(call, *names, classes=REFUSALS):
    """The result of a call, or None when it was refused with one of `classes` naming one of `names`."""
    try:
        return call()
    except classes as e:
        assert any(n in str(e) for n in names), f"{type(e).__name__}({str(e)!r}) names none of {names}"
        note(f"refused: {e}")
        return None


def layouts(a):
    """The values of `a` in other layouts, with the dtype their native C copy has: numpy turns
    objects and lists into float64 (and int64), and the compiled core reads float32 in any byte
    order as float32."""
    native = a.dtype.newbyteorder("=")
    yield "fortran", np.asfortranarray(a), native
    yield "strided", np.stack([a, a], axis=-1)[..., 0], native
    yield "reversed", np.flip(np.flip(a, 0).copy(), 0) if a.ndim else a, native
    yield "big-endian", a.astype(a.dtype.newbyteorder(">")), native
    yield "read-only", _read_only(a), native
    promoted = np.result_type(a.dtype, np.float64) if a.dtype.kind == "f" else a.dtype
    yield "object", a.astype(object), promoted
    if a.size:  # (an empty list has lost its shape: [] is not (0, 3))
        yield "list", a.tolist(), promoted


def _read_only(a):
    b = a.copy()
    b.setflags(write=False)
    return b


def rows(n_max=12, elements=None, dtypes=(np.float32, np.float64)):
    """(N, 3) arrays of hostile coordinates, or of `elements`."""
    return st.sampled_from(dtypes).flatmap(
        lambda dt: hnp.arrays(
            dt,
            st.tuples(st.integers(0, n_max), st.just(3)),
            elements=elements if elements is not None else hnp.from_dtype(np.dtype(dt), allow_nan=True, allow_infinity=True),
        )
    )


def finite_rows(a, bound=1e6):
    return np.isfinite(a).all(axis=1) & (np.abs(a) <= bound).all(axis=1) if a.size else np.zeros(len(a), bool)


# ------------------------------------------------------------------------------------- the fields


def fields():
    """A few fields of every kind: blobby, shapes, Booleans, blends and transforms."""
    blobby = isotrace.Blobby(kernel="soft", threshold=0.5)
    blobby.add_ball((0.0, 0.0, 0.0), 1.0)
    blobby.add_segment((-0.5, 0.2, 0.0), (0.5, -0.1, 0.3), radius=0.7, strength=-0.4, kernel="murakami")
    blinn = isotrace.Blobby(kernel="blinn", threshold=0.3, blobbiness=4.0)
    blinn.add_ball((0.3, 0.0, 0.0), 0.8)
    sphere = isotrace.Field.sphere(0.8)
    return {
        "blobby": blobby,
        "blinn": blinn,
        "sphere": sphere,
        "csg": isotrace.Field.round_box((1.0, 0.4, 1.0), 0.1).difference(isotrace.Field.cylinder(0.3, 1.0), smooth=0.05),
        "blend": sphere.union(blobby, smooth=0.2).rotate((10.0, 20.0, 30.0)).scale(1.5).translate((0.1, 0.0, -0.2)),
        "torus": isotrace.Field.torus(1.0, 0.25) & isotrace.Field.plane((0.0, 1.0, 0.0), 0.1),
        "capsule": isotrace.Field.capsule((0.0, 0.0, 0.0), (1.0, 1.0, 0.0), 0.3) | isotrace.Field.box((0.5, 0.5, 0.5)),
    }


FIELDS = fields()
FIELD_NAMES = sorted(FIELDS)


@given(points=rows(), name=st.sampled_from(FIELD_NAMES), method=st.sampled_from(["values", "gradients"]))
def test_field_evaluation_reads_every_layout_as_its_native_copy(points, name, method):
    call = getattr(FIELDS[name], method)
    want = outcome(lambda: call(np.ascontiguousarray(points)))
    assert want[0] == "ok", want
    (result,) = want[1]
    n = len(points)
    assert result.shape == ((n,) if method == "values" else (n, 3))
    assert result.dtype == points.dtype
    finite = finite_rows(points)
    assert np.isfinite(result[finite]).all(), (points[finite], result[finite])
    if isinstance(FIELDS[name], isotrace.Blobby):
        # a point with a NaN coordinate has no value (the support grid once summed it to 0)
        nan = np.isnan(points).any(axis=1)
        assert np.isnan(result[nan]).all()
    for layout, array, dtype in layouts(points):
        native = outcome(lambda: call(np.ascontiguousarray(points, dtype)))
        assert same(outcome(lambda: call(array)), native), layout


@pytest.mark.xfail(strict=True, reason="a Boolean or blend of fields drops a NaN operand (min/max of "
                   "crates/isotrace-field/src/field.rs, being reworked by another change); reported")
def test_a_nan_point_has_a_nan_value_through_constructive_geometry():
    nan = np.array([[np.nan, 0.0, 0.0]])
    for name in ["csg", "blend", "torus", "capsule"]:
        assert np.isnan(FIELDS[name].values(nan)).all(), name


@given(
    shape=st.one_of(
        st.just(()),
        st.tuples(st.integers(0, 4)),
        st.tuples(st.integers(0, 4), st.integers(0, 5)),
        st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 4)),
    ),
    dtype=st.sampled_from(["f8", "f4", ">f8", "i8", "u1", "?", "O", "c16", "U3", "M8[s]"]),
    name=st.sampled_from(FIELD_NAMES),
)
def test_points_of_any_shape_and_dtype_are_read_or_refused(shape, dtype, name):
    points = np.ones(shape, dtype=dtype)
    for method in ("values", "gradients"):
        result = ok_or_refused(lambda: getattr(FIELDS[name], method)(points), "points")
        accepted = np.dtype(dtype).kind in "biufO" and (shape[-1:] == (3,) and len(shape) in (1, 2))
        assert (result is not None) == accepted, (shape, dtype, result)
        if result is not None:
            assert len(result) == (1 if len(shape) == 1 else shape[0])


@given(
    kernel=st.sampled_from(isotrace.KERNELS),
    threshold=hostile_floats,
    blobbiness=hostile_floats,
    center=st.tuples(hostile_floats, hostile_floats, hostile_floats),
    radius=hostile_floats,
    strength=hostile_floats,
)
def test_blobby_primitives_are_accepted_exactly_when_valid(kernel, threshold, blobbiness, center, radius, strength):
    b = ok_or_refused(lambda: isotrace.Blobby(kernel=kernel, threshold=threshold, blobbiness=blobbiness), "threshold", "blobbiness")
    valid = math.isfinite(threshold) and threshold > 0
    valid_blobbiness = kernel != "blinn" or (math.isfinite(blobbiness) and blobbiness > 0)
    assert (b is not None) == (valid and valid_blobbiness)
    if b is None:
        return
    index = ok_or_refused(lambda: b.add_ball(center, radius, strength), "center", "radius", "strength", "blobbiness")
    # (a subnormal blobbiness is refused by the primitive: b·q would have too few digits)
    good_blobbiness = kernel != "blinn" or blobbiness >= 2.2250738585072014e-308
    good = all(map(math.isfinite, center)) and 1e-150 <= radius <= 1e150 and math.isfinite(strength) and good_blobbiness
    assert (index is not None) == good, (center, radius, strength)
    assert len(b) == (1 if good else 0)
    if good:
        # the field at the skeleton is the strength (every kernel is 1 at distance 0)
        assert b.values(np.array([center]))[0] == strength
        assert np.isfinite(b.gradients(np.array([center]))).all()
        # and it is 0 outside the support
        far = np.array([[c + 2 * radius if abs(c) < 1e150 else c for c in center]])
        if not (far == np.array([center])).all():
            assert b.values(far)[0] == 0.0


@given(start=st.tuples(moderate, moderate, moderate), end=st.tuples(hostile_floats, moderate, moderate), radius=hostile_floats, strength=moderate)
def test_blobby_segments_are_accepted_exactly_when_valid(start, end, radius, strength):
    b = isotrace.Blobby()
    index = ok_or_refused(lambda: b.add_segment(start, end, radius, strength), "start", "end", "radius", "segment")
    length = math.dist(start, end) if all(map(math.isfinite, end)) else math.inf
    good = math.isfinite(end[0]) and 1e-150 <= radius <= 1e150 and length <= 1e150
    assert (index is not None) == good
    if good:
        at_start, at_end = b.values(np.array([start, end])).tolist()
        assert at_start == strength
        # the end is found by the projection on the segment, exact to a few ulps of its length:
        # the field there is the strength where the radius is far above that
        scale = length + max(map(abs, start + end))
        if radius > 1e-6 * scale:
            assert at_end == pytest.approx(strength, rel=1e-6, abs=1e-300)


@pytest.mark.parametrize("bad", [(1.0, 2.0), (1, 2, 3, 4), "abc", None, np.array(1.0), np.ones((2, 3)), [1, None, 2]])
def test_vector_arguments_of_the_wrong_shape_are_refused_by_name(bad):
    b = isotrace.Blobby()
    refused(lambda: b.add_ball(bad), "center")
    refused(lambda: b.add_segment((0, 0, 0), bad), "end")
    refused(lambda: isotrace.Field.box(bad), "size")
    refused(lambda: isotrace.Field.sphere(1.0).translate(bad), "offset")
    refused(lambda: isotrace.Field.sphere(1.0).rotate(bad), "degrees")
    refused(lambda: isotrace.Field.sphere(1.0).value_bounds(bad, (1, 1, 1)), "lo")
    assert len(b) == 0


SHAPES = {
    "sphere": (lambda x, y: isotrace.Field.sphere(x), ["radius"]),
    "box": (lambda x, y: isotrace.Field.box((x, 1.0, y)), ["size"]),
    "round_box": (lambda x, y: isotrace.Field.round_box((1.0, 1.0, x), y), ["size", "rounding"]),
    "torus": (lambda x, y: isotrace.Field.torus(x, y), ["major_radius", "minor_radius"]),
    "cylinder": (lambda x, y: isotrace.Field.cylinder(x, y), ["radius", "height"]),
    "capsule": (lambda x, y: isotrace.Field.capsule((0, 0, 0), (x, 0, 0), y), ["start", "end", "radius"]),
    "plane": (lambda x, y: isotrace.Field.plane((x, 1.0, 0.0), y), ["normal", "offset"]),
    "scale": (lambda x, y: isotrace.Field.sphere(1.0).scale(x), ["scale"]),
    "translate": (lambda x, y: isotrace.Field.sphere(1.0).translate((x, y, 0.0)), ["offset"]),
    "rotate": (lambda x, y: isotrace.Field.sphere(1.0).rotate((x, y, 0.0)), ["degrees"]),
    "union": (lambda x, y: isotrace.Field.sphere(1.0).union(isotrace.Field.sphere(0.5), smooth=x), ["smooth"]),
    "difference": (lambda x, y: isotrace.Field.sphere(1.0).difference(isotrace.Field.box((1, 1, 1)), smooth=y), ["smooth"]),
}


@given(shape=st.sampled_from(sorted(SHAPES)), x=hostile_floats, y=hostile_floats)
def test_shape_numbers_are_accepted_only_finite(shape, x, y):
    make, names = SHAPES[shape]
    f = ok_or_refused(lambda: make(x, y), *names)
    used = {"scale": [x], "union": [x], "difference": [y], "sphere": [x]}.get(shape, [x, y])
    if not all(map(math.isfinite, used)):
        assert f is None, (shape, x, y)
    if f is None:
        return
    # an accepted field evaluates without failing; at ordinary points its values are not NaN
    # (except the bounds under a scale whose reciprocal overflows: test_a_subnormal_scale_keeps_value_bounds_numbers)
    assume(not (shape == "scale" and x < 1 / np.finfo(np.float64).max))
    values = f.values(np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.1]]))
    assert values.shape == (2,) and not np.isnan(values).any(), (shape, x, y, values)
    lo, hi = f.value_bounds((-1, -1, -1), (1, 1, 1))
    assert not (math.isnan(lo) or math.isnan(hi)) and lo <= hi


@pytest.mark.xfail(strict=True, reason="a scale of 5e-324 is taken (crates/isotrace-py/src/fields.rs checks > 0), "
                   "and the bounds of the scaled box are ∞ · 0 (field.rs): NaN; reported")
def test_a_subnormal_scale_keeps_value_bounds_numbers():
    lo, hi = isotrace.Field.sphere(1.0).scale(5e-324).value_bounds((-1, -1, -1), (1, 1, 1))
    assert not (math.isnan(lo) or math.isnan(hi)), (lo, hi)


# ------------------------------------------------------------------------------------ polygonize


def mesh_is_sound(mesh):
    v, f, n = mesh.vertices, mesh.faces, mesh.normals
    assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 3
    assert f.dtype == np.uint32 and f.ndim == 2 and f.shape[1] == 3
    assert np.isfinite(v).all() and np.isfinite(n).all()
    assert f.size == 0 or int(f.max()) < len(v)
    assert n.shape in ((0, 3), v.shape)


@given(
    name=st.sampled_from(FIELD_NAMES),
    resolution=st.one_of(st.none(), hostile_ints.filter(lambda r: not 24 < r <= 2048)),
    depth=st.one_of(st.none(), hostile_ints.filter(lambda d: not 4 < d <= 11)),
    method=st.sampled_from(isotrace.METHODS),
    lo=st.tuples(hostile_floats, moderate, moderate),
)
def test_polygonize_arguments(name, resolution, depth, method, lo):
    bounds = None if lo[0] == 0.0 else (lo, (2.0, 2.0, 2.0))
    if resolution is None and depth is None:
        resolution = 8
    start = time.perf_counter()
    mesh = ok_or_refused(
        lambda: isotrace.polygonize(FIELDS[name], bounds=bounds, resolution=resolution, method=method, depth=depth),
        "resolution", "depth", "bounds", "box", "unbounded",
    )
    assert time.perf_counter() - start < 30
    if resolution is not None and depth is not None:
        assert mesh is None
    if resolution is not None and not 1 <= resolution <= 2048:
        assert mesh is None
    if depth is not None and not 0 <= depth <= 11:
        assert mesh is None
    if bounds is not None and not (math.isfinite(lo[0]) and lo[0] < 2.0):
        assert mesh is None
    if mesh is not None:
        mesh_is_sound(mesh)


@pytest.mark.parametrize("bad", [1.5, "8", [8], object()])
def test_polygonize_sizes_of_the_wrong_kind_are_type_errors(bad):
    refused(lambda: isotrace.polygonize(FIELDS["sphere"], resolution=bad), "resolution", classes=TypeError)
    refused(lambda: isotrace.polygonize(FIELDS["sphere"], depth=bad), "depth", classes=TypeError)


# -------------------------------------------------------------------------------- marching cubes


def volumes():
    return st.sampled_from(["f4", "f8"]).flatmap(
        lambda dt: hnp.arrays(
            dt,
            st.tuples(st.integers(2, 5), st.integers(2, 5), st.integers(2, 5)),
            elements=st.one_of(
                st.floats(-2, 2, width=32), st.sampled_from([math.nan, math.inf, -math.inf, 0.5, float(np.float32(3e38)), float(np.float32(-3e38))])
            ),
        )
    )


@given(volume=volumes(), level=st.one_of(st.none(), hostile_floats, st.just(0.5)), method=st.sampled_from(["lewiner", "lorensen"]))
def test_marching_cubes_reads_every_layout_as_its_native_copy(volume, level, method):
    call = lambda v: isotrace.marching_cubes(v, level, method=method)  # noqa: E731
    want = outcome(lambda: call(np.ascontiguousarray(volume)))
    if want[0] == "refused":
        cls, message = want[1], want[2]
        assert issubclass(cls, (isotrace.Error, RuntimeError)), want
        if issubclass(cls, RuntimeError) and not issubclass(cls, isotrace.Error):
            assert message == "No surface found at the given iso value."
        else:
            assert "level" in message or "NaN" in message, message
        if np.isnan(volume).any() and (level is None or math.isfinite(level)):
            assert issubclass(cls, isotrace.PolygonizeError) and "NaN" in message
        if level is not None and not math.isfinite(level):
            assert issubclass(cls, isotrace.Error) and "level" in message
    else:
        verts, faces, normals, values = want[1]
        assert verts.dtype == np.float32 and faces.dtype == np.int32
        assert np.isfinite(verts).all() and np.isfinite(normals).all()
        assert len(faces) > 0 and faces.min() >= 0 and faces.max() < len(verts)
        assert (verts >= 0).all() and (verts <= np.array(volume.shape) - 1).all()
        assert values.shape == (len(verts),)
    for layout, array, dtype in layouts(volume):
        assert same(outcome(lambda: call(array)), outcome(lambda: call(np.ascontiguousarray(volume, dtype)))), layout


@given(
    shape=st.one_of(st.just(()), st.tuples(st.integers(0, 3)), st.tuples(*[st.integers(0, 3)] * 3), st.tuples(*[st.integers(1, 3)] * 4)),
    dtype=st.sampled_from(["f4", "i2", "u8", "?", "O", "c8", "U2", "m8[s]"]),
    method=st.sampled_from(["lewiner", "lorensen"]),
)
def test_marching_cubes_volumes_of_any_shape_and_dtype(shape, dtype, method):
    volume = np.zeros(shape, dtype)
    if volume.size:
        volume.flat[0] = 1
    result = ok_or_refused(
        lambda: isotrace.marching_cubes(volume, method=method), "volume", "Input array", "No surface",
        classes=REFUSALS + (RuntimeError,),
    )
    usable = len(shape) == 3 and min(shape) >= 2 and np.dtype(dtype).kind in "biufO"
    if not usable:
        assert result is None
    else:
        verts, faces, normals, values = result
        assert np.isfinite(verts).all() and faces.max() < len(verts)


@given(
    spacing=st.tuples(hostile_floats, st.just(1.0), st.just(1.0)),
    step=st.one_of(hostile_ints, hostile_floats, st.sampled_from(["2", b"2", None])),
    method=st.sampled_from(["lewiner", "lorensen"]),
)
def test_marching_cubes_spacing_and_step(spacing, step, method):
    volume = np.linalg.norm(np.mgrid[-1:1:9j, -1:1:9j, -1:1:9j], axis=0)
    kwargs = {} if step is None else {"step_size": step}
    result = ok_or_refused(
        lambda: isotrace.marching_cubes(volume, 0.5, spacing=spacing, method=method, **kwargs),
        "spacing", "step_size", "No surface", classes=REFUSALS + (RuntimeError,),
    )
    # (a finite spacing times the extent, 8 samples, may overflow float64: refused too)
    if not math.isfinite(spacing[0] * 8) or isinstance(step, (str, bytes)):
        assert result is None
    if result is not None:
        assert np.isfinite(result[0]).all()


@pytest.mark.parametrize("method", ["lewiner", "lorensen"])
def test_marching_cubes_level_of_the_wrong_kind(method):
    volume = np.linalg.norm(np.mgrid[-1:1:5j, -1:1:5j, -1:1:5j], axis=0)
    refused(lambda: isotrace.marching_cubes(volume, "0.5", method=method), "level", classes=TypeError)
    refused(lambda: isotrace.marching_cubes(volume, [0.5], method=method), "level", classes=TypeError)
    # an infinite range and no level: refused the same way by both methods
    volume[0, 0, 0] = -np.inf
    message = refused(lambda: isotrace.marching_cubes(volume, method=method), "level", classes=isotrace.PolygonizeError)
    assert message == "level must be a finite number (the volume's range is not finite: give a level), got -inf"


# ----------------------------------------------------------------------------- meshes and faces

TETRA_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def face_arrays():
    """Face arrays of hostile indices in every integer dtype they fit, and as lists of Python ints."""
    index = st.one_of(st.integers(0, 3), st.integers(-3, 6), st.sampled_from([2**31, 2**32, 2**32 + 1, 2**63 - 1, 2**63, 2**64 - 1, -(2**63), 2**64, 2**70]))
    faces = st.lists(st.tuples(index, index, index), min_size=0, max_size=6)
    dtypes = st.sampled_from(["list", "i8", "u8", "i4", "u4", "i2", "u2", ">i8", ">u4", "O"])

    def build(pair):
        values, dtype = pair
        if dtype == "list":
            # ([] is a (0,) array, refused for its shape: test_no_faces_come_in_any_dtype)
            return (values, values) if values else None
        info = np.iinfo(dtype) if dtype != "O" else None
        if info is not None and any(not info.min <= v <= info.max for row in values for v in row):
            return None
        return values, np.array(values, dtype=dtype).reshape(-1, 3)

    return st.tuples(faces, dtypes).map(build).filter(lambda x: x is not None)


@given(faces=face_arrays(), structure=st.sampled_from(isotrace.STRUCTURES))
def test_face_indices_are_taken_exactly_when_they_are_vertex_indices(faces, structure):
    values, array = faces
    valid = all(0 <= v < len(TETRA_V) for row in values for v in row)
    for make in (lambda: isotrace.Mesh(TETRA_V, array), lambda: isotrace.Accel(TETRA_V, array, structure=structure)):
        result = ok_or_refused(make, "face", classes=isotrace.Error)
        assert (result is not None) == valid, (values, array)
        if isinstance(result, isotrace.Mesh):
            assert result.faces.tolist() == [list(r) for r in values]
        elif result is not None:
            assert len(result) == len(values)


@pytest.mark.parametrize(
    "faces",
    [TETRA_F.astype(float), TETRA_F + 0.5, TETRA_F.astype(bool), TETRA_F.astype(complex), TETRA_F.astype(str),
     np.array([[0, 1, np.nan]]), [[0, 1, 2.5]], np.array([[0, 1, 2.0]], dtype=object)],
)
def test_faces_that_are_not_integers_are_type_errors(faces):
    # (numpy's int64 cast would truncate 0.5 to 0 and make NaN the most negative int64)
    refused(lambda: isotrace.Mesh(TETRA_V, faces), "faces", classes=TypeError)
    refused(lambda: isotrace.Accel(TETRA_V, faces), "faces", classes=TypeError)


@pytest.mark.parametrize("faces", [np.zeros((0, 3)), np.zeros((0, 3), bool), np.zeros((0, 3), np.uint64), []])
def test_no_faces_come_in_any_dtype(faces):
    if isinstance(faces, list):
        refused(lambda: isotrace.Mesh(TETRA_V, faces), "faces")
        return
    assert len(isotrace.Mesh(TETRA_V, faces)) == 0
    assert len(isotrace.Accel(TETRA_V, faces)) == 0


@given(vertices=rows(n_max=6), structure=st.sampled_from(isotrace.STRUCTURES))
def test_mesh_vertices_are_finite_in_float32_or_refused(vertices, structure):
    faces = np.array([[0, 1, 2]]) if len(vertices) >= 3 else np.zeros((0, 3), int)
    finite = bool(np.isfinite(vertices.astype(np.float32)).all())
    ray = (np.array([[0.1, 0.1, -5.0]]), np.array([[0.0, 0.0, 1.0]]))
    makers = {
        "Mesh": lambda v: isotrace.Mesh(v, faces),
        "Accel": lambda v: isotrace.Accel(v, faces, structure=structure).intersect(*ray),
    }
    for kind, make in makers.items():
        want = outcome(lambda: make(np.ascontiguousarray(vertices)))
        assert (want[0] == "ok") == finite, (kind, want)
        if want[0] == "refused":
            assert want[1] is isotrace.Error and "vertices" in want[2] and "vertex" in want[2], want
        for layout, array, dtype in layouts(vertices):
            assert same(outcome(lambda: make(array)), outcome(lambda: make(np.ascontiguousarray(vertices, dtype)))), layout
    if finite:
        m = isotrace.Mesh(vertices, faces)
        assert m.vertices.tolist() == vertices.astype(np.float32).tolist()


def test_mesh_normals_must_match_and_be_finite():
    refused(lambda: isotrace.Mesh(TETRA_V, TETRA_F, normals=np.zeros((3, 3))), "normals")
    refused(lambda: isotrace.Mesh(TETRA_V, TETRA_F, normals=np.full((4, 3), np.nan)), "normals")
    refused(lambda: isotrace.Mesh(TETRA_V, TETRA_F, normals=np.full((4, 3), 1e39)), "normals")
    assert isotrace.Mesh(TETRA_V, TETRA_F, normals=TETRA_V).normals.tolist() == TETRA_V.tolist()


# ------------------------------------------------------------------------------------------- rays

ACCEL_MESH = isotrace.polygonize(FIELDS["sphere"], resolution=12)
ACCELS = {s: isotrace.Accel(ACCEL_MESH.vertices, ACCEL_MESH.faces, structure=s) for s in isotrace.STRUCTURES}


def ray_range():
    number = st.one_of(st.none(), hostile_floats)
    return st.tuples(number, number)


@given(
    origins=rows(n_max=8),
    directions=rows(n_max=8),
    ranges=ray_range(),
    structure=st.sampled_from(isotrace.STRUCTURES),
    one_origin=st.booleans(),
)
def test_ray_queries_on_meshes(origins, directions, ranges, structure, one_origin):
    accel = ACCELS[structure]
    if one_origin and len(origins):
        origins = origins[:1]
    a, b = len(origins), len(directions)
    n = a if a == b else b if a == 1 else a if b == 1 else None
    tmin, tmax = ranges
    kwargs = {k: v for k, v in (("tmin", tmin), ("tmax", tmax)) if v is not None}
    hits = ok_or_refused(lambda: accel.intersect(origins, directions, **kwargs), "origins", "directions")
    if n is None:
        assert hits is None
        return
    assert hits is not None
    assert len(hits) == n and hits.t.dtype == np.float32 and hits.prim.dtype == np.int64
    hit = hits.prim >= 0
    assert (hits.prim < len(accel)).all()
    assert np.isinf(hits.t[~hit]).all() and (hits.u[~hit] == 0).all()
    lo = np.float32(0.0 if tmin is None else tmin)
    hi = np.float32(math.inf if tmax is None else tmax)
    assert np.isfinite(hits.t[hit]).all() and (hits.t[hit] >= lo).all() and (hits.t[hit] <= hi).all()
    assert ((hits.u[hit] >= 0) & (hits.v[hit] >= 0) & (hits.u[hit] + hits.v[hit] <= 1 + 1e-6)).all()
    occluded = accel.occluded(origins, directions, **kwargs)
    assert occluded.dtype == bool and occluded.shape == (n,)
    # a shadow ray is blocked exactly where the closest-hit query finds a hit in the same range
    assert (occluded == hit).all(), (origins, directions, hits.t, occluded)
    for layout, array, dtype in layouts(directions):
        a = outcome(lambda: accel.intersect(origins, array, **kwargs))
        b = outcome(lambda: accel.intersect(origins, np.ascontiguousarray(directions, dtype), **kwargs))
        assert same(a, b), layout


@given(
    value=st.one_of(hostile_floats, st.lists(hostile_floats, min_size=0, max_size=4), st.sampled_from(["a", None, [[0.0]], np.array([1j]), np.zeros((1, 1))])),
    which=st.sampled_from(["tmin", "tmax"]),
)
def test_ray_ranges_are_numbers_or_one_per_ray(value, which):
    origins, directions = np.zeros((2, 3)), np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    hits = ok_or_refused(lambda: ACCELS["bvh"].intersect(origins, directions, **{which: value}), which)
    per_ray = isinstance(value, list) and len(value) == 2
    if value is not None and not (isinstance(value, float) or per_ray):
        assert hits is None, value
    if hits is not None:
        assert len(hits) == 2


@given(origins=rows(n_max=6), directions=rows(n_max=6, elements=st.floats(-1, 1, width=32)), ranges=ray_range(),
       name=st.sampled_from(FIELD_NAMES), marching=st.sampled_from(["segment", "sphere"]))
def test_raycast_against_fields(origins, directions, ranges, name, marching):
    if len(origins) != len(directions):
        origins = np.resize(origins, directions.shape) if origins.size else np.zeros_like(directions)
    tmin, tmax = ranges
    kwargs = {k: v for k, v in (("tmin", tmin), ("tmax", tmax)) if v is not None}
    start = time.perf_counter()
    r = isotrace.raycast_with_stats(FIELDS[name], origins, directions, marching=marching, **kwargs)
    assert time.perf_counter() - start < 30
    n = len(directions)
    assert r.t.shape == (n,) and r.normals.shape == (n, 3)
    hit = np.isfinite(r.t)
    assert (np.isinf(r.t[~hit]) & (r.t[~hit] > 0)).all() and (r.normals[~hit] == 0).all()
    lo = np.float32(0.0 if tmin is None else tmin)
    hi = np.float32(math.inf if tmax is None else tmax)
    assert (r.t[hit] >= lo).all() and (r.t[hit] <= hi).all()
    assert np.allclose(np.linalg.norm(r.normals[hit], axis=1), 1.0, atol=1e-6)
    t, normals = isotrace.raycast(FIELDS[name], origins, directions, marching=marching, **kwargs)
    assert t.tobytes() == r.t.tobytes() and normals.tobytes() == r.normals.tobytes()
    for layout, array, dtype in layouts(origins):
        a = outcome(lambda: isotrace.raycast(FIELDS[name], array, directions, marching=marching, **kwargs))
        b = outcome(lambda: isotrace.raycast(FIELDS[name], np.ascontiguousarray(origins, dtype), directions, marching=marching, **kwargs))
        assert same(a, b), layout


@given(points=rows(n_max=6))
def test_nearest_points_and_frustum_containment(points):
    accel = ACCELS["bvh"]
    # (squared distances overflow past 1e154: coordinates beyond 1e150 are refused)
    usable = bool(np.isfinite(points).all() and (np.abs(points) <= 1e150).all())
    near = ok_or_refused(lambda: accel.nearest(points), "points")
    assert (near is not None) == usable
    if near is not None:
        assert (near.prim >= 0).all() and np.isfinite(near.distance).all() and np.isfinite(near.point).all()
    frustum = isotrace.Frustum.perspective((0, 0, 5), (0, 0, -1), near=0.1, far=10.0)
    inside = frustum.contains(points)
    assert inside.shape == (len(points),) and inside.dtype == bool
    assert not inside[np.isnan(points).any(axis=1)].any()


@given(planes=hnp.arrays(st.sampled_from(["f4", "f8", ">f8"]), st.tuples(st.integers(0, 7), st.integers(3, 5)),
                         elements=st.one_of(st.sampled_from([0.0, 1.0, -1.0, math.nan, math.inf]), st.floats(-10, 10, width=32))),
       as_ints=st.booleans())
def test_frustum_planes(planes, as_ints):
    if as_ints:
        planes = np.nan_to_num(planes, posinf=3).astype(np.int32)
    frustum = ok_or_refused(lambda: isotrace.Frustum(planes), "plane")
    if planes.shape != (6, 4):
        assert frustum is None
    if frustum is not None:
        assert np.isfinite(frustum.planes).all()
        assert np.allclose(np.linalg.norm(frustum.planes[:, :3], axis=1), 1.0)


# --------------------------------------------------------------------------------------- rendering


@given(
    width=hostile_ints,
    height=hostile_ints,
    spp=hostile_ints.filter(lambda s: not 2 < s < 2**32),
    max_depth=st.one_of(st.none(), hostile_ints),
    seed=hostile_ints,
    integrator=st.sampled_from(["path", "normals", "preview", "nope"]),
)
def test_render_settings(width, height, spp, max_depth, seed, integrator):
    # (valid films of more than 4096 pixels would only take time: they are not drawn)
    assume(not (1 <= width < 2**32 and 1 <= height < 2**32 and 4096 < width * height <= 2**28))
    start = time.perf_counter()
    image = ok_or_refused(
        lambda: isotrace.render("cornell", width, height, spp=spp, max_depth=max_depth, seed=seed, integrator=integrator),
        "width", "height", "spp", "max_depth", "seed", "integrator", "pixels",
    )
    assert time.perf_counter() - start < 30
    u32 = range(0, 2**32)
    valid = (
        1 <= width < 2**32 and 1 <= height < 2**32 and width * height <= 2**28 and 1 <= spp < 2**32
        and (max_depth is None or 1 <= max_depth < 2**32) and seed in u32 and integrator != "nope"
    )
    assert (image is not None) == valid
    if image is not None:
        assert image.shape == (height, width, 3) and image.dtype == np.float32
        assert np.isfinite(image).all() and (image >= 0).all()


@pytest.mark.parametrize("bad", [1.5, "4", None, [4]])
def test_render_sizes_of_the_wrong_kind_are_type_errors(bad):
    refused(lambda: isotrace.render("cornell", width=bad, height=4, spp=1), "width", classes=TypeError)
    refused(lambda: isotrace.render("cornell", width=4, height=4, spp=bad), "spp", classes=TypeError)


# ------------------------------------------------------------------------------- enormous sizes

BYTES = re.compile(r"\d+(\.\d)? (B|KiB|MiB|GiB|TiB|PiB)")


def huge_rows(n=10**11, dtype=np.float64):
    """n rows of (N, 3) that take 24 bytes of memory: numpy repeats one row with zero strides."""
    return np.broadcast_to(np.zeros(3, dtype), (n, 3))


ENORMOUS = {
    "polygonize resolution": lambda: isotrace.polygonize(FIELDS["sphere"], resolution=100_000),
    "polygonize resolution 2**64": lambda: isotrace.polygonize(FIELDS["sphere"], resolution=2**64),
    "polygonize depth": lambda: isotrace.polygonize(FIELDS["sphere"], depth=40),
    "polygonize mc 2048": lambda: isotrace.polygonize(FIELDS["sphere"], resolution=2048, method="mc"),
    "polygonize mt6 2048": lambda: isotrace.polygonize(FIELDS["sphere"], resolution=2048, method="mt6"),
    "volume lewiner": lambda: isotrace.marching_cubes(np.broadcast_to(np.float32(1), (10**5,) * 3)),
    "volume lorensen": lambda: isotrace.marching_cubes(np.broadcast_to(np.float32(1), (10**5,) * 3), method="lorensen"),
    "volume float64": lambda: isotrace.marching_cubes(np.broadcast_to(np.float64(1), (4000, 4000, 4000))),
    "Blobby.values": lambda: FIELDS["blobby"].values(huge_rows()),
    "Field.gradients float32": lambda: FIELDS["csg"].gradients(huge_rows(dtype=np.float32)),
    "Field.values int": lambda: FIELDS["sphere"].values(huge_rows(dtype=np.int64)),
    "Field.values big-endian": lambda: FIELDS["sphere"].values(huge_rows(dtype=">f4")),
    "Mesh faces": lambda: isotrace.Mesh(TETRA_V, np.broadcast_to(np.zeros(3, np.int64), (10**11, 3))),
    "Mesh vertices": lambda: isotrace.Mesh(huge_rows(), TETRA_F),
    "Accel vertices": lambda: isotrace.Accel(huge_rows(), TETRA_F),
    "Accel faces": lambda: isotrace.Accel(TETRA_V, np.broadcast_to(np.zeros(3, np.uint32), (10**11, 3))),
    "intersect": lambda: ACCELS["bvh"].intersect(np.zeros((1, 3)), huge_rows(dtype=np.float32)),
    "occluded": lambda: ACCELS["bvh"].occluded(huge_rows(), np.ones((1, 3))),
    "nearest": lambda: ACCELS["bvh"].nearest(huge_rows()),
    "raycast": lambda: isotrace.raycast(FIELDS["sphere"], huge_rows(), np.ones((1, 3))),
    "contains": lambda: isotrace.Frustum.perspective((0, 0, 5), (0, 0, -1)).contains(huge_rows()),
    "render 65536²": lambda: isotrace.render("cornell", 65536, 65536, spp=1),
    "render width 2**40": lambda: isotrace.render("cornell", 2**40, 64, spp=1),
}


@pytest.mark.parametrize("name", sorted(ENORMOUS))
def test_enormous_sizes_are_refused_fast_with_the_memory_they_would_need(name):
    start = time.perf_counter()
    with pytest.raises(isotrace.Error) as info:
        ENORMOUS[name]()
    elapsed = time.perf_counter() - start
    message = str(info.value)
    assert BYTES.search(message), message
    assert elapsed < 2.0, f"{name} took {elapsed:.2f} s to be refused: {message}"


def test_a_per_ray_range_longer_than_its_memory_is_refused_by_its_length():
    # 10**12 entries of zero stride: refused for its length before numpy would copy it
    start = time.perf_counter()
    refused(lambda: ACCELS["bvh"].intersect(np.zeros((1, 3)), np.ones((1, 3)), tmin=np.broadcast_to(0.0, (10**12,))), "tmin")
    assert time.perf_counter() - start < 2.0


def test_the_limit_is_the_polygonizers():
    assert isotrace.MAX_BYTES == 16 << 30
    message = refused(lambda: FIELDS["sphere"].values(huge_rows(isotrace.MAX_BYTES // 24 + 1)), "points")
    assert "16.0 GiB a call may allocate" in message
    # just under the limit would be accepted (not run here: it would take the memory)
