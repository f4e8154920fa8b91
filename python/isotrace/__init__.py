"""isotrace: implicit surfaces in Python, numpy in and out.

Blobby fields (sums of skeletal primitives with Blinn, Nishimura, Wyvill, Murakami or cubic force
functions), signed-distance shapes with constructive geometry and smooth blends, scene files, and
polygonization to watertight triangle meshes, and a path tracer (`render`, the Cornell box first). The work runs in Rust on all cores, without the GIL.

>>> import numpy as np, isotrace
>>> f = isotrace.Blobby(kernel="soft", threshold=0.5)
>>> f.add_ball(center=(0, 0, 0), radius=1.0, strength=1.0)
0
>>> float(f.values(np.array([[0.5, 0.0, 0.0]]))[0])   # Wyvill's kernel is 1/2 at half its radius
0.5
"""

from ._isotrace import (
    KERNELS,
    METHODS,
    STRUCTURES,
    Accel,
    Blobby,
    Field,
    Frustum,
    Hits,
    Mesh,
    Nearest,
    Scene,
    __version__,
    builtin_scene,
    builtin_scenes,
    load_scene,
    marching_cubes,
    parse_scene,
    polygonize,
    raycast,
    render,
    render_scenes,
)

__all__ = [
    "KERNELS",
    "METHODS",
    "STRUCTURES",
    "Accel",
    "Blobby",
    "Field",
    "Frustum",
    "Hits",
    "Mesh",
    "Nearest",
    "Scene",
    "__version__",
    "builtin_scene",
    "builtin_scenes",
    "load_scene",
    "marching_cubes",
    "parse_scene",
    "polygonize",
    "raycast",
    "render",
    "render_scenes",
]
