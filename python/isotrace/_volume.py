"""`isotrace.marching_cubes`: a drop-in for scikit-image's `skimage.measure.marching_cubes`, with
every argument value it accepts.

method="lewiner" (the default) runs the compiled volume engine: ambiguous faces split by the
asymptotic decider (Nielson and Hamann 1991) and cell interiors by the tunnels of Chernyaev's
Marching Cubes 33 (1995), the guarantees of Lewiner, Lopes, Vieira and Tavares (2003).

method="lorensen" is the classic algorithm of Lorensen and Cline (1987), written here with numpy:
one triangulation a case, whatever the values inside the cell say. Its case table is built below
from the cube's geometry, not copied: every face's crossed edges are joined by segments (on a face
whose object corners lie on a diagonal, each object corner is cut off on its own, one fixed rule,
so the two cells sharing a face always agree and the mesh has no holes), the segments close into
loops, and each loop is fanned into triangles from its lowest edge. Vertices, normals, values,
spacing, step_size, mask, gradient_direction and allow_degenerate mean what they mean for
"lewiner"; only the triangles differ, in cells whose loops have more than three edges or whose
faces are ambiguous.
"""

import math
from typing import Any, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _isotrace
from ._errors import Error, PolygonizeError

__all__ = ["marching_cubes"]

Meshed = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

# ------------------------------------------------------------------ the classic case table
#
# Corner c of a cell sits at offset ((c >> 0) & 1, (c >> 1) & 1, (c >> 2) & 1) along the array's
# axes 0, 1, 2. Edge e runs along axis EDGE_AXIS[e] from corner EDGE_LO[e] (that axis's bit clear)
# to EDGE_HI[e]. A case is the 8-bit mask of the corners inside the object (value > level).

_CORNER = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)], np.int64)
_EDGES: List[Tuple[int, int, int]] = [
    (axis, c, c | (1 << axis)) for axis in range(3) for c in range(8) if not (c >> axis) & 1
]
EDGE_AXIS = np.array([e[0] for e in _EDGES], np.int64)
EDGE_LO = np.array([e[1] for e in _EDGES], np.int64)
EDGE_HI = np.array([e[2] for e in _EDGES], np.int64)


# the two faces (2 * axis + side) each edge lies on
_FACES_OF = [
    {2 * p + ((lo >> p) & 1) for p in range(3) if p != axis} for axis, lo, _ in _EDGES
]


def _edge_between(a: int, b: int) -> int:
    lo, hi = min(a, b), max(a, b)
    return next(k for k, (_, x, y) in enumerate(_EDGES) if (x, y) == (lo, hi))


def _faces() -> List[List[int]]:
    """Each face's four corners in cyclic order."""
    faces = []
    for axis in range(3):
        p, q = [a for a in range(3) if a != axis]
        for side in (0, 1):
            base = side << axis
            faces.append([base | (bp << p) | (bq << q) for bp, bq in ((0, 0), (1, 0), (1, 1), (0, 1))])
    return faces


def _case_triangles(case: int) -> List[Tuple[int, int, int]]:
    """The classic triangulation of one case, as triples of edges, facing the object (right-hand
    normals toward increasing values)."""
    inside = [bool((case >> c) & 1) for c in range(8)]
    mid = (_CORNER[EDGE_LO] + _CORNER[EDGE_HI]) / 2.0
    following = {}
    for face, ring_corners in zip(range(6), _faces()):
        axis, side = face // 2, face % 2
        normal = np.zeros(3)
        normal[axis] = 1.0 if side else -1.0  # outward
        ring = [_edge_between(ring_corners[i], ring_corners[(i + 1) % 4]) for i in range(4)]
        crossed = [i for i in range(4) if inside[ring_corners[i]] != inside[ring_corners[(i + 1) % 4]]]
        if len(crossed) == 2:
            ins = [c for c in ring_corners if inside[c]]
            outs = [c for c in ring_corners if not inside[c]]
            toward = _CORNER[ins].mean(0) - _CORNER[outs].mean(0)
            segments = [((ring[crossed[0]], ring[crossed[1]]), toward)]
        elif len(crossed) == 4:
            # object corners on a diagonal: cut each one off on its own (the fixed rule)
            segments = []
            for i in range(4):
                c = ring_corners[i]
                if inside[c]:
                    a, b = ring[(i - 1) % 4], ring[i]
                    segments.append(((a, b), _CORNER[c] - (mid[a] + mid[b]) / 2))
        else:
            segments = []
        for (a, b), toward in segments:
            # direct each segment along toward x normal: the loops then run so that the right-hand
            # normals of their triangles point into the object (Stokes' rule, reversed)
            if float(np.dot(mid[b] - mid[a], np.cross(toward, normal))) < 0:
                a, b = b, a
            following[a] = b
    triangles: List[Tuple[int, int, int]] = []
    left = set(following)
    while left:
        loop = [min(left)]
        while following[loop[-1]] != loop[0]:
            loop.append(following[loop[-1]])
        left -= set(loop)
        # a fan from the vertex whose chords least often join two edges of one face (the cell
        # across that face may draw the same chord, and the edge would then have four triangles);
        # among equals the lowest edge
        n = len(loop)

        def face_chords(k: int) -> int:
            return sum(bool(_FACES_OF[loop[k]] & _FACES_OF[loop[(k + j) % n]]) for j in range(2, n - 1))

        k = min(range(n), key=lambda k: (face_chords(k), loop[k]))
        loop = loop[k:] + loop[:k]
        triangles += [(loop[0], loop[i], loop[i + 1]) for i in range(1, n - 1)]
    return triangles


_TABLE: Optional[Tuple[np.ndarray, np.ndarray]] = None


def _table() -> Tuple[np.ndarray, np.ndarray]:
    """(256,) triangle counts and (256, most, 3) edge triples, built on first use."""
    global _TABLE
    if _TABLE is None:
        cases = [_case_triangles(c) for c in range(256)]
        most = max(len(t) for t in cases)
        tri = np.full((256, most, 3), -1, np.int64)
        for c, t in enumerate(cases):
            if t:
                tri[c, : len(t)] = t
        _TABLE = (np.array([len(t) for t in cases], np.int64), tri)
    return _TABLE


# ------------------------------------------------------------------ arguments, as the compiled path reads them


def _number(x: Union[float, "np.floating[Any]"]) -> str:
    return np.format_float_positional(x, trim="-")


# The real dtypes (numpy's dtype.kind) a volume may come in: booleans, integers, floats, and Python
# objects converted one by one. Complex volumes would lose their imaginary part, strings be parsed.
_REAL_KINDS = "biufO"

# Bytes a sample of the volume the classic method holds at once, besides the caller's array: the
# float32 copy (4), and the boolean and uint8 arrays of the cases (inside, NaN, the case, the
# active cells and a temporary: 1 each), with room for numpy's temporaries.
_LORENSEN_BYTES_PER_SAMPLE = 12


def _real_number(name: str, x: Any) -> float:
    """`float(x)` for a number; a TypeError naming the argument for anything else (a string too)."""
    if isinstance(x, (str, bytes)):
        raise TypeError(f"{name} must be a real number, not {type(x).__name__}")
    try:
        return float(x)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, not {type(x).__name__}") from None


def _rust_float(x: float) -> str:
    """A float as the compiled path prints it: NaN, inf, -inf, or the number."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return _number(x)


def _rust_debug(x: float) -> str:
    """A float as the compiled path's messages print a list of them: NaN, inf, -inf, 1.0."""
    return _rust_float(x) if not math.isfinite(x) else repr(float(x))


def _arguments(volume, level, spacing, gradient_direction, step_size, mask):  # type: ignore[no-untyped-def]
    array = np.asarray(volume)
    if array.ndim != 3:
        raise Error(f"Input volume should be a 3D numpy array, got {array.ndim} dimensions")
    if any(s < 2 for s in array.shape):
        raise Error(f"Input array must be at least 2x2x2, got shape {list(array.shape)}")
    if array.dtype.kind not in _REAL_KINDS:
        raise TypeError(f"volume must be an array of real numbers, got an array of dtype {array.dtype}")
    samples = math.prod(array.shape)
    need = samples * _LORENSEN_BYTES_PER_SAMPLE
    if need > _isotrace.MAX_BYTES:
        raise Error(
            f"volume: meshing {samples} samples by the classic method would need about {_bytes(need)}, "
            f"more than the {_bytes(_isotrace.MAX_BYTES)} a call may allocate"
        )
    if gradient_direction not in ("descent", "ascent"):
        raise Error(
            f"Incorrect input {gradient_direction!r} in `gradient_direction`: expected \"descent\" or \"ascent\""
        )
    try:
        s = np.asarray(spacing, np.float64)
    except (TypeError, ValueError):
        raise Error("`spacing` must consist of three floats") from None
    if s.shape != (3,):
        raise Error("`spacing` must consist of three floats")
    if not np.isfinite(s).all():
        raise Error(f"`spacing` must be three finite numbers, got [{', '.join(_rust_debug(x) for x in s)}]")
    with np.errstate(over="ignore"):
        # the farthest vertex, in the vertices' dtype (a finite spacing of 1e308 made infinite ones)
        far = np.multiply(np.array(array.shape, np.float32) - 1, np.asarray(spacing))
    if not np.isfinite(far).all():
        raise Error(
            f"`spacing` times the volume's extent, {[n - 1 for n in array.shape]} samples, is not finite: "
            "the vertices would be infinite"
        )
    if isinstance(step_size, (str, bytes)):
        raise Error("step_size must be an integer of at least one")
    try:
        step = float(step_size)
    except (TypeError, ValueError):
        raise Error("step_size must be an integer of at least one") from None
    if math.isnan(step) or step < 1:
        raise Error(f"step_size must be at least one, got {_number(step)}")
    if level is not None:
        level = _real_number("level", level)
        if not math.isfinite(level):
            raise Error(f"level must be a finite number, got {_rust_float(level)}")
    try:
        values = np.ascontiguousarray(array, np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"volume must be an array of real numbers: {e}") from None
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != array.shape:
            raise Error(
                f"volume and mask must have the same shape, got {list(array.shape)} and {list(m.shape)}"
            )
        mask = np.ascontiguousarray(m, bool)
    return values, level, s, int(min(step, 2**62)), mask


def _bytes(n: int) -> str:
    """A byte count as the compiled core prints it (isotrace_polygonize::human_bytes)."""
    units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"]
    v, u = float(n), 0
    while v >= 1024 and u + 1 < len(units):
        v /= 1024
        u += 1
    return f"{n} B" if u == 0 else f"{v:.1f} {units[u]}"


# ------------------------------------------------------------------ Lorensen and Cline


def _lorensen(volume, level, spacing, gradient_direction, step_size, allow_degenerate, mask) -> Meshed:  # type: ignore[no-untyped-def]
    values, level, scale, step, mask = _arguments(volume, level, spacing, gradient_direction, step_size, mask)
    nan = np.isnan(values)
    if nan.any():
        i, j, k = np.unravel_index(int(np.argmax(nan)), values.shape)
        raise PolygonizeError(f"the volume is NaN at sample [{i}, {j}, {k}]; fix the volume there")
    lo, hi = float(values.min()), float(values.max())
    if level is None:
        level = (lo + hi) / 2.0
        if not math.isfinite(level):
            # as the compiled path says it
            raise PolygonizeError(
                "level must be a finite number (the volume's range is not finite: give a level), "
                f"got {_rust_float(level)}"
            )
    if level < lo or level > hi:
        raise PolygonizeError(
            "surface level must be within the volume's data range: "
            f"level {_number(level)} is outside [{_number(np.float32(lo))}, {_number(np.float32(hi))}]"
        )
    samples = values[::step, ::step, ::step]
    cells = [n - 1 for n in samples.shape]
    no_surface = RuntimeError("No surface found at the given iso value.")
    if min(cells) < 1:
        raise no_surface
    samples = np.ascontiguousarray(samples)
    level64 = np.float64(level)
    inside = samples > level64
    at = [(slice(x, x + cells[0]), slice(y, y + cells[1]), slice(z, z + cells[2])) for x, y, z in _CORNER]
    case = np.zeros(cells, np.uint8)
    for c in range(8):
        case |= inside[at[c]].astype(np.uint8) << c
    active = (case != 0) & (case != 255)
    if mask is not None:
        # a cell is meshed where the mask is true at its highest sample
        active &= mask[::step, ::step, ::step][1:, 1:, 1:]
    ci, cj, ck = np.nonzero(active)
    cases = case[ci, cj, ck].astype(np.int64)
    counts, table = _table()
    ntri = counts[cases]
    cell_of = np.repeat(np.arange(len(cases)), ntri)
    if len(cell_of) == 0:
        raise no_surface
    first = np.cumsum(ntri) - ntri
    local = table[cases[cell_of], np.arange(len(cell_of)) - first[cell_of]]  # (T, 3) edges of the cell

    # one vertex per lattice edge: 3 * (flat index of its lower sample) + axis
    n0, n1, n2 = samples.shape
    cell_flat = (ci * n1 + cj) * n2 + ck
    corner_offset = (_CORNER[:, 0] * n1 + _CORNER[:, 1]) * n2 + _CORNER[:, 2]
    edge_code = 3 * (cell_flat[cell_of, None] + corner_offset[EDGE_LO[local]]) + EDGE_AXIS[local]
    codes, faces = np.unique(edge_code.ravel(), return_inverse=True)
    faces = faces.reshape(-1, 3)
    flat_a, axis = codes // 3, codes % 3
    strides = np.array([n1 * n2, n2, 1])
    flat_b = flat_a + strides[axis]
    sv = samples.ravel()
    va, vb = sv[flat_a].astype(np.float64), sv[flat_b].astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip((level64 - va) / (vb - va), 0.0, 1.0)
    # an edge from an infinite sample (inf / inf): at its finite end, or halfway between two
    # infinite ones, as the compiled path places it
    t = np.where(np.isnan(t), np.where(np.isfinite(vb), 1.0, 0.5), t)
    t = np.where(vb == level64, 1.0, t)
    t = np.where(va == level64, 0.0, t)
    index = np.stack(np.unravel_index(flat_a, samples.shape), 1).astype(np.float64)
    index[np.arange(len(codes)), axis] += t
    verts = (index * step).astype(np.float32)

    # values: the largest range of the samples of a meshed cell around each vertex
    corner_values = np.stack([samples[at[c]][ci, cj, ck] for c in range(8)], 1)  # (cells, 8) float32
    with np.errstate(over="ignore"):  # (a range past float32's is infinite, as in the compiled path)
        spread = corner_values.max(1) - corner_values.min(1)
    vertex_values = np.zeros(len(codes), np.float32)
    np.maximum.at(vertex_values, faces.ravel(), np.repeat(spread[cell_of], 3))

    # normals as scikit-image computes them: every triangle adds, at each vertex, its cell's
    # gradient interpolated along the vertex's edge (the gradient of corner (x, 1, z) read at
    # (x, 1, 1 - z), as scikit-image reads it); the sum, negated and normalized
    cv = corner_values

    def value(x: int, y: int, z: int) -> np.ndarray:
        return cv[:, x | y << 1 | z << 2]

    gradient = np.empty((len(cases), 8, 3), np.float32)
    # (infinite samples make infinite and NaN gradients, and sums past float32 overflow: those
    # vertices take the fallback below, so numpy need not warn)
    with np.errstate(invalid="ignore", over="ignore"):
        for c, (x, y, z) in enumerate(_CORNER):
            if y == 1:
                z = 1 - z
            gradient[:, c] = np.stack(
                [value(1, y, z) - value(0, y, z), value(x, 1, z) - value(x, 0, z), value(x, y, 1) - value(x, y, 0)], 1
            )
        tt = t.astype(np.float32)[faces.ravel()][:, None]
        cells_of = np.repeat(cell_of, 3)
        lo_c, hi_c = EDGE_LO[local.ravel()], EDGE_HI[local.ravel()]
        add = (np.float32(1) - tt) * gradient[cells_of, lo_c] + tt * gradient[cells_of, hi_c]
        sums = np.stack([np.bincount(faces.ravel(), add[:, d], len(codes)) for d in range(3)], 1).astype(np.float32)
    normals = _normalized(-sums)
    bad = ~np.isfinite(normals).all(1)
    if bad.any():
        # no gradient: along the edge, toward its lower value
        fallback = np.zeros((int(bad.sum()), 3), np.float32)
        fallback[np.arange(len(fallback)), axis[bad]] = np.where(va[bad] > vb[bad], 1.0, -1.0)
        normals[bad] = fallback

    if not allow_degenerate:
        verts, faces, normals, vertex_values = _merge_at_level(
            verts, faces, normals, vertex_values, flat_a, flat_b, va, vb, level64
        )
        if len(faces) == 0:
            raise no_surface
    if gradient_direction == "ascent":
        faces = faces[:, ::-1]
    if len(verts) > np.iinfo(np.int32).max:
        raise PolygonizeError("the mesh has more vertices than int32 faces can index")
    faces = np.ascontiguousarray(faces, np.int32)
    out_verts: np.ndarray = verts
    if not np.array_equal(scale, (1.0, 1.0, 1.0)):
        out_verts = np.multiply(verts, np.asarray(spacing))
    return out_verts, faces, normals, vertex_values


def _normalized(v: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (NaN rows where the length is zero or not finite); a finite row
    whose squared length overflows float32 is scaled in float64."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v32 = v.astype(np.float32)
        length = np.sqrt((v32**2).sum(1, keepdims=True))
        out = (v / np.where(length > 0, length, np.nan)).astype(np.float32)
        over = np.isinf(length[:, 0]) & np.isfinite(v32).all(1)
        if over.any():
            wide = v32[over].astype(np.float64)
            out[over] = (wide / np.sqrt((wide**2).sum(1, keepdims=True))).astype(np.float32)
        out[np.isinf(length[:, 0]) & ~over] = np.nan
        return out


def _merge_at_level(verts, faces, normals, values, flat_a, flat_b, va, vb, level):  # type: ignore[no-untyped-def]
    """allow_degenerate=False: the vertices on one sample exactly at the level become one (the
    first; the largest value, the normalized sum of normals), the triangles that then repeat a
    vertex go, and so do the vertices no triangle uses."""
    n = len(verts)
    sample = np.where(va == level, flat_a, np.where(vb == level, flat_b, -1))
    target = np.arange(n)
    on = np.nonzero(sample >= 0)[0]
    if len(on):
        keys, first = np.unique(sample[on], return_index=True)
        target[on] = on[first][np.searchsorted(keys, sample[on])]
        merged = on[target[on] != on]
        np.maximum.at(values, target[merged], values[merged])
        sums = normals.astype(np.float32).copy()
        np.add.at(sums, target[merged], normals[merged])
        heads = np.unique(target[merged])
        fixed = _normalized(sums[heads])
        ok = np.isfinite(fixed).all(1)
        normals = normals.copy()
        normals[heads[ok]] = fixed[ok]
    faces = target[faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[keep]
    used = np.zeros(n, bool)
    used[faces.ravel()] = True
    index = np.cumsum(used) - 1
    return verts[used], index[faces], normals[used], values[used]


# ------------------------------------------------------------------ the entry point


def marching_cubes(
    volume: npt.ArrayLike,
    level: Optional[float] = None,
    *,
    spacing: Union[Sequence[float], npt.ArrayLike] = (1.0, 1.0, 1.0),
    gradient_direction: Literal["descent", "ascent"] = "descent",
    step_size: int = 1,
    allow_degenerate: bool = True,
    method: Literal["lewiner", "lorensen"] = "lewiner",
    mask: Optional[npt.ArrayLike] = None,
) -> Meshed:
    """Marching cubes of a 3-D volume, a drop-in for skimage.measure.marching_cubes: the same
    arguments, return arrays and conventions.

    volume: any 3-D array (computed in float32). level: the iso value; None means
    (min + max) / 2. The object is where volume > level. spacing: the voxel size along each array
    axis. gradient_direction: "descent" (default) gives triangles whose right-hand normals point
    toward increasing values, "ascent" the reverse. step_size: mesh every step_size-th sample
    (volume[::s, ::s, ::s] with spacing * s). allow_degenerate: False merges the vertices a sample
    exactly at the level makes coincide and removes the zero-area triangles they leave. method:
    "lewiner" (default; ambiguities resolved as the trilinear interpolant resolves them, on all
    cores) or "lorensen" (the classic table, one triangulation a case). mask: a boolean array of the
    volume's shape; the cell whose highest corner is (i, j, k) is meshed only where mask[i, j, k].

    Returns (verts, faces, normals, values): verts (V, 3) float32 in index order (i, j, k) times
    spacing (promoted as numpy promotes float32 times the spacing given); faces (F, 3) int32;
    normals (V, 3) float32 toward decreasing values, from the data as scikit-image computes them;
    values (V,) float32, the largest range of the data over the cells around each vertex.

    Raises isotrace.Error (a ValueError) for a volume that is not 3-D or smaller than 2x2x2, bad
    spacing, step_size, gradient_direction, method or mask; isotrace.PolygonizeError (a
    ValueError) for a level outside the data's range or NaN in the volume (naming the first NaN's
    index); RuntimeError("No surface found at the given iso value.") when nothing crosses the
    level, as scikit-image does.
    """
    if method == "lorensen":
        return _lorensen(volume, level, spacing, gradient_direction, step_size, allow_degenerate, mask)
    return _isotrace.marching_cubes(
        volume,
        level,
        spacing=spacing,
        gradient_direction=gradient_direction,
        step_size=step_size,
        allow_degenerate=allow_degenerate,
        method=method,  # type: ignore[arg-type]
        mask=mask,
    )
