"""isotrace: implicit surfaces in Python, numpy in and out.

Blobby fields (sums of skeletal primitives with Blinn, Nishimura, Wyvill, Murakami or cubic force
functions), signed-distance shapes with constructive geometry and smooth blends, scene files, and
polygonization to watertight triangle meshes, a drop-in for scikit-image's marching cubes, ray
queries on meshes, and a path tracer (`render`, the Cornell box first). The work runs in Rust on
all cores, without the GIL. Errors for bad input are `isotrace.Error` (a ValueError) or one of its
subclasses: SceneError (with file, line, column), MeshReadError, PolygonizeError, GpuError.
`render` and `raycast` run on the GPU with ``device="gpu"`` (or ``"auto"``); `devices()` lists
the adapters.

>>> import numpy as np, isotrace
>>> f = isotrace.Blobby(kernel="soft", threshold=0.5)
>>> f.add_ball(center=(0, 0, 0), radius=1.0, strength=1.0)
0
>>> float(f.values(np.array([[0.5, 0.0, 0.0]]))[0])   # Wyvill's kernel is 1/2 at half its radius
0.5
"""

from ._errors import Error, GpuError, MeshReadError, PolygonizeError, SceneError
from ._isotrace import (
    KERNELS,
    MAX_BYTES,
    METHODS,
    STRUCTURES,
    Accel,
    Blobby,
    Field,
    Frustum,
    Hits,
    Mesh,
    Nearest,
    RaycastResult,
    RenderResult,
    Scene,
    __version__,
    builtin_scene,
    builtin_scenes,
    devices,
    load_scene,
    parse_scene,
    polygonize,
    raycast,
    raycast_with_stats,
    render,
    render_scenes,
    render_with_stats,
)
from ._volume import marching_cubes

__all__ = [
    "KERNELS",
    "MAX_BYTES",
    "METHODS",
    "STRUCTURES",
    "Accel",
    "Blobby",
    "Error",
    "Field",
    "Frustum",
    "GpuError",
    "Hits",
    "Mesh",
    "MeshReadError",
    "Nearest",
    "PolygonizeError",
    "RaycastResult",
    "RenderResult",
    "Scene",
    "SceneError",
    "__version__",
    "builtin_scene",
    "builtin_scenes",
    "devices",
    "load_scene",
    "marching_cubes",
    "parse_scene",
    "polygonize",
    "raycast",
    "raycast_with_stats",
    "render",
    "render_scenes",
    "render_with_stats",
]
