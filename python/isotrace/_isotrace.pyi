"""Type stubs of isotrace's compiled core. Every function that takes points takes an (N, 3) array of
float32 or float64 (anything numpy can convert works too) and returns arrays of the same precision."""

from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

Vec3 = Union[Sequence[float], npt.ArrayLike]
Bounds = Tuple[Tuple[float, float, float], Tuple[float, float, float]]
KernelName = Literal["blinn", "metaball", "soft", "murakami", "cubic"]
"""A kernel (force function) of `KERNELS`."""
MethodName = Literal["mc", "mt6", "mt5", "octree", "continuation"]
"""A polygonization method of `METHODS`."""
StructureName = Literal["bvh", "bvh2", "kdtree", "bih", "lazy-bih", "bsp", "grid"]
"""An acceleration structure of `STRUCTURES`."""
Quality = Literal["fast", "medium", "high"]
"""A BVH build preset."""
IntegratorName = Literal["path", "light-only", "bsdf-only", "preview", "normals"]
"""A light-transport integrator of `render`."""
MarchingName = Literal["segment", "sphere"]
"""How `raycast` marches along a ray."""
DeviceName = Literal["cpu", "gpu", "auto"]
"""Where `render` and `raycast` run: the CPU's cores, the GPU, or the GPU where one opens."""
PerRay = Union[float, npt.ArrayLike, None]
"""A number for every ray, or an array of one per ray."""

KERNELS: list[str]
"""The kernel names: "blinn", "metaball", "soft", "murakami", "cubic"."""
MAX_BYTES: int
"""The most memory, in bytes, one call may set aside for the copies of its array arguments, and
the polygonizers' limit (16 GiB): a larger shape raises isotrace.Error (isotrace.PolygonizeError
for meshing) saying what it would need, before anything is allocated."""
METHODS: list[str]
"""The polygonization methods `polygonize` accepts, by name ("mc": marching cubes, first)."""
STRUCTURES: list[str]
"""The acceleration structures `Accel` builds, by name ("bvh" first)."""
__version__: str

@final
class Blobby:
    """A blobby field: F(p) = sum of strength * kernel(distance(p, skeleton)^2, radius) over its
    primitives (balls and segments); the solid is F >= threshold.

    kernel: the default force function of primitives added without one: "blinn" (Blinn's Gaussian,
    truncated at the radius), "metaball" (Nishimura), "soft" (Wyvill), "murakami" ((1 - r^2/R^2)^2),
    "cubic" ((1 - r^2/R^2)^3). threshold: > 0. blobbiness: the b of Blinn's e^(-b r^2/R^2).
    """

    def __new__(cls, kernel: KernelName = "soft", threshold: float = 0.5, blobbiness: float = 8.0) -> Blobby: ...
    def add_ball(self, center: Vec3, radius: float = 1.0, strength: float = 1.0, kernel: Optional[KernelName] = None) -> int:
        """Adds a ball; `radius` is the support radius (the field is 0 beyond it); a negative
        strength carves. Returns the primitive's index. Raises isotrace.Error (a ValueError) for a
        radius outside [1e-150, 1e150], or a center or strength that is not finite."""
    def add_segment(
        self, start: Vec3, end: Vec3, radius: float = 1.0, strength: float = 1.0, kernel: Optional[KernelName] = None
    ) -> int:
        """Adds a line segment (a skeletal capsule). Returns the primitive's index. Raises
        isotrace.Error as add_ball does, and for a segment longer than 1e150."""
    def values(self, points: npt.ArrayLike) -> np.ndarray:
        """F at each of the (N, 3) points: an (N,) array."""
    def gradients(self, points: npt.ArrayLike) -> np.ndarray:
        """The gradient of F at each of the (N, 3) points: an (N, 3) array (pointing inward)."""
    @property
    def threshold(self) -> float:
        """The threshold: the surface is F = threshold."""
    @property
    def kernel(self) -> KernelName:
        """The default kernel's name."""
    def bounds(self) -> Optional[Bounds]:
        """The box outside which F = 0, or None with no primitive."""
    def to_field(self) -> Field:
        """This field as a constructive-geometry node, with value threshold - F."""
    def __len__(self) -> int: ...

@final
class Field:
    """A node of the constructive-geometry tree. Its value phi is negative inside, positive outside;
    gradients point outward. Shapes are signed distances; a Blobby enters as threshold - F."""

    @staticmethod
    def sphere(radius: float) -> Field:
        """The ball of this radius around the origin."""
    @staticmethod
    def box(size: Vec3) -> Field:
        """The box with these edge lengths, centered at the origin."""
    @staticmethod
    def round_box(size: Vec3, rounding: float) -> Field:
        """The box with these edge lengths and its edges rounded by `rounding`."""
    @staticmethod
    def torus(major_radius: float, minor_radius: float) -> Field:
        """The torus around the y axis."""
    @staticmethod
    def cylinder(radius: float, height: float) -> Field:
        """The capped cylinder along the y axis, centered at the origin."""
    @staticmethod
    def capsule(start: Vec3, end: Vec3, radius: float) -> Field:
        """The points within `radius` of a segment."""
    @staticmethod
    def plane(normal: Vec3, offset: float = 0.0) -> Field:
        """The half-space normal . p <= offset (unbounded: mesh it with explicit bounds)."""
    @staticmethod
    def blobby(blobby: Blobby) -> Field:
        """A blobby field as a node."""
    def union(self, other: Union[Field, Blobby], smooth: float = 0.0) -> Field:
        """self | other, blended over a band of width about `smooth`."""
    def intersection(self, other: Union[Field, Blobby], smooth: float = 0.0) -> Field:
        """self & other, blended over `smooth`."""
    def difference(self, other: Union[Field, Blobby], smooth: float = 0.0) -> Field:
        """self - other, blended over `smooth`."""
    def __or__(self, other: Union[Field, Blobby, Scene], /) -> Field: ...
    def __and__(self, other: Union[Field, Blobby, Scene], /) -> Field: ...
    def __sub__(self, other: Union[Field, Blobby, Scene], /) -> Field: ...
    def translate(self, offset: Vec3) -> Field:
        """This node moved by `offset`."""
    def rotate(self, degrees: Vec3) -> Field:
        """This node rotated about the origin: degrees about x, then y, then z."""
    def scale(self, factor: float) -> Field:
        """This node scaled uniformly about the origin."""
    def values(self, points: npt.ArrayLike) -> np.ndarray:
        """phi at each of the (N, 3) points."""
    def gradients(self, points: npt.ArrayLike) -> np.ndarray:
        """The gradient of phi at each of the (N, 3) points."""
    def value_bounds(self, lo: Vec3, hi: Vec3) -> Tuple[float, float]:
        """A sound interval holding phi everywhere in the box [lo, hi]."""
    def bounds(self) -> Optional[Bounds]:
        """A tight box around the solid, or None when it is unbounded or empty."""

@final
class Scene:
    """A scene loaded from a TOML file or built in: a field and its meshing defaults."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def field(self) -> Field:
        """The scene's surface."""
    @property
    def resolution(self) -> int:
        """The default meshing resolution."""
    def bounds(self) -> Bounds:
        """The box to mesh: the scene's own, or a tight box around the surface."""

@final
class Mesh:
    """An indexed triangle mesh. Its arrays are read-only numpy views of the mesh's own memory
    (no copy at all), made on first access and the same objects after; they keep that memory
    alive after the mesh is gone. Copy one (`mesh.vertices.copy()`) to change it."""

    def __new__(cls, vertices: npt.ArrayLike, faces: npt.ArrayLike, normals: Optional[npt.ArrayLike] = None) -> Mesh:
        """A mesh of your own arrays (for instance another library's, to check it with is_watertight()).
        Raises isotrace.Error (a ValueError) for bad shapes, a face index out of range, or vertices
        or normals that are not finite in float32; TypeError for faces that are not integers."""

    @property
    def vertices(self) -> np.ndarray:
        """(V, 3) float32 positions, read-only."""
    @property
    def faces(self) -> np.ndarray:
        """(F, 3) uint32 vertex indices, counter-clockwise seen from outside, read-only."""
    @property
    def normals(self) -> np.ndarray:
        """(V, 3) float32 unit outward normals, from the field's gradient, read-only."""
    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> Mesh:
        """Reads a .ply, .obj, .stl or .glb file (STL: one vertex per triangle corner). Raises
        isotrace.MeshReadError (a ValueError) naming the file when it cannot be read, has an
        unknown extension, is malformed or refers to vertices that do not exist."""
    def save(self, path: Union[str, PathLike[str]]) -> None:
        """Writes .ply (binary), .obj, .stl (binary) or .glb, atomically. Raises OSError."""
    def is_watertight(self) -> bool:
        """Every edge shared by exactly two triangles in opposite directions."""
    def is_manifold(self) -> bool:
        """No edge shared by more than two triangles, no repeated-index triangle, and no vertex where two sheets touch."""
    def area(self) -> float:
        """The total surface area."""
    def volume(self) -> float:
        """The enclosed volume (positive for an outward-oriented closed mesh)."""
    def euler_characteristic(self) -> int:
        """V - E + F (2 for a sphere, 0 for a torus)."""
    def components(self) -> int:
        """The number of connected pieces (triangles sharing a vertex are connected)."""
    def genus(self) -> int:
        """The genus of the closed surface, summed over its pieces: (2 * components - euler_characteristic) / 2.
        Raises isotrace.Error (a ValueError) for a mesh that is not watertight."""
    def to_trimesh(self) -> Any:
        """A trimesh.Trimesh(vertices, faces, vertex_normals=normals, process=False).
        Raises ImportError (saying `pip install trimesh`) when trimesh is not installed."""
    def __len__(self) -> int: ...

def polygonize(
    field: Union[Field, Blobby, Scene],
    bounds: Optional[Tuple[Vec3, Vec3]] = None,
    resolution: Optional[int] = None,
    method: MethodName = "mc",
    depth: Optional[int] = None,
    normals: bool = True,
) -> Mesh:
    """Meshes the surface phi = 0 (F = threshold for a Blobby) over `bounds` = (lo, hi), with
    `resolution` cubic cells along the longest axis, or `depth` D meaning resolution 2**D (not
    both). `method` is one of METHODS. Defaults: the scene's bounds and resolution, else a box
    around the surface and 128. Raises isotrace.Error for bad input or an unknown method (listing
    the known ones; resolution 1 to 2048, depth 0 to 11), isotrace.PolygonizeError for a grid
    too large (with the memory it would need), isotrace.SceneError for a scene without bounds;
    TypeError for a resolution or depth that is not an integer."""

def marching_cubes(
    volume: npt.ArrayLike,
    level: Optional[float] = None,
    *,
    spacing: Union[Sequence[float], npt.ArrayLike] = (1.0, 1.0, 1.0),
    gradient_direction: Literal["descent", "ascent"] = "descent",
    step_size: int = 1,
    allow_degenerate: bool = True,
    method: Literal["lewiner"] = "lewiner",
    mask: Optional[npt.ArrayLike] = None,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The compiled marching cubes of a volume (method "lewiner" only): what
    `isotrace.marching_cubes` calls for that method. Use `isotrace.marching_cubes`, which
    also takes method="lorensen"."""

def load_scene(path: Union[str, PathLike[str]]) -> Scene:
    """Loads a TOML scene. Errors raise isotrace.SceneError (a ValueError) with attributes file,
    line and column (None where the error has no position), its text "file:line:column: message"."""

def parse_scene(source: str, file: str = "<string>") -> Scene:
    """Parses TOML scene text; `file` names it in errors (isotrace.SceneError)."""

def builtin_scene(name: str) -> Scene:
    """A built-in scene by name."""

def builtin_scenes() -> list[Tuple[str, str]]:
    """The built-in scenes as (name, description) pairs."""

def render(
    scene: Union[str, PathLike[str], Scene],
    width: int = 256,
    height: int = 256,
    spp: int = 64,
    max_depth: Optional[int] = 8,
    seed: int = 0,
    integrator: IntegratorName = "path",
    device: DeviceName = "cpu",
) -> np.ndarray:
    """Renders a built-in render scene (see `render_scenes()`, e.g. "cornell"), a scene file's path
    or a loaded `Scene`, either with a `[render]` section (a camera and objects): float32 (H, W, 3)
    linear RGB, row 0 at the top. `spp` jittered samples a pixel; `max_depth` path segments at most,
    the camera's counted as Mitsuba counts them (None: no limit but Russian roulette); the same
    `seed` gives the same image, bit for bit, on any number of threads. `integrator`: "path"
    (next-event estimation and MIS), "light-only", "bsdf-only", "preview" (direct light) or
    "normals". `device`: "cpu" (all cores), "gpu" (the GPU, through wgpu: the same sample streams
    in single precision, so the CPU's picture up to noise and rounding, and the same image on every
    run on one device; the process opens one GPU on first use and shares it) or "auto" (the GPU
    where one opens, else the CPU); see `devices()`. `render_with_stats` also returns the counts of
    samples and rays. Raises isotrace.SceneError for an unknown scene or a scene file that cannot
    be read; isotrace.Error for a size out of range (width and height from 1, width * height at
    most 2**28 pixels, spp and max_depth from 1, all below 2**32; seed from 0) or an unknown
    device, TypeError for one that is not an integer; isotrace.GpuError where the GPU cannot run it
    (with "gpu": no adapter, a device lost or out of memory, a scene beyond its limits)."""

def render_with_stats(
    scene: Union[str, PathLike[str], Scene],
    width: int = 256,
    height: int = 256,
    spp: int = 64,
    max_depth: Optional[int] = 8,
    seed: int = 0,
    integrator: IntegratorName = "path",
    device: DeviceName = "cpu",
) -> RenderResult:
    """`render` with what it took: a RenderResult (image, samples, rays, seconds)."""

@final
class RenderResult:
    """What `render_with_stats` returns."""

    @property
    def image(self) -> np.ndarray:
        """float32 (H, W, 3) linear RGB, row 0 at the top (what `render` returns)."""
    @property
    def samples(self) -> int:
        """The pixel samples traced (width * height * spp)."""
    @property
    def rays(self) -> int:
        """The rays traced: camera, bounce and shadow rays."""
    @property
    def seconds(self) -> float:
        """The wall-clock time of the render (not counting the opening of the GPU by the first call
        to use it)."""

def raycast(
    field: Union[Field, Blobby, Scene],
    origins: npt.ArrayLike,
    directions: npt.ArrayLike,
    tmin: PerRay = None,
    tmax: PerRay = None,
    marching: MarchingName = "segment",
    device: DeviceName = "cpu",
) -> Tuple[np.ndarray, np.ndarray]:
    """Casts rays directly against the surface of a field (no mesh): segment tracing (local
    directional Lipschitz bounds, empty space jumped), a probe and a bracketed refinement, so a hit
    is reported only where the field changes sign. Returns `(t, normals)`: float64 (N,) distances,
    inf where missed, and (N, 3) unit outward normals, 0 where missed. t lies in [tmin, tmax]
    (defaults 0 and inf; numbers or one per ray). `marching="sphere"`: plain sphere tracing with
    one global Lipschitz constant (the baseline). `device="gpu"` casts on the GPU: the same march
    in single precision, so distances agree with the CPU's to about 1e-5 of the distance, and a ray
    that only grazes the surface may hit on one and miss on the other; "auto" uses the GPU where
    one opens, else the CPU (see `render`). `raycast_with_stats` also gives each ray's cost."""

def raycast_with_stats(
    field: Union[Field, Blobby, Scene],
    origins: npt.ArrayLike,
    directions: npt.ArrayLike,
    tmin: PerRay = None,
    tmax: PerRay = None,
    marching: MarchingName = "segment",
    device: DeviceName = "cpu",
) -> RaycastResult:
    """`raycast` with each ray's cost: a RaycastResult (t, normals, evaluations, steps)."""

@final
class RaycastResult:
    """What `raycast_with_stats` returns, one entry per ray."""

    @property
    def t(self) -> np.ndarray:
        """float64 (N,) ray parameters of the hits; inf where missed."""
    @property
    def normals(self) -> np.ndarray:
        """float64 (N, 3) unit outward normals at the hits; 0 where missed."""
    @property
    def evaluations(self) -> np.ndarray:
        """int64 (N,) evaluations of the field (march steps, the probe, the refinement)."""
    @property
    def steps(self) -> np.ndarray:
        """int64 (N,) march steps."""
    def __len__(self) -> int:
        """The number of rays."""

def run_cli(argv: List[str]) -> int:
    """Runs the `isotrace` command line `argv` (program name first) and returns its exit status;
    what the `isotrace` console command calls (see isotrace._cli.main)."""

def render_scenes() -> list[Tuple[str, str]]:
    """The built-in render scenes as (name, description) pairs."""

def devices() -> List[Dict[str, Union[str, int]]]:
    """The GPU adapters wgpu finds (Vulkan, Metal, DX12), in its order: one dict each, with `name`,
    `backend`, `device_type` ("DiscreteGpu", "IntegratedGpu", "Cpu" for a software driver such as
    lavapipe, ...), `driver` (str), and the limits `max_storage_buffer_binding_size`,
    `max_buffer_size` (bytes), `max_compute_workgroups_per_dimension` and
    `max_compute_invocations_per_workgroup` (int). Empty where there is none: `device="gpu"` then
    raises isotrace.GpuError, and `device="auto"` runs on the CPU."""


@final
class Hits:
    """The results of `Accel.intersect`, one entry per ray."""

    @property
    def t(self) -> np.ndarray:
        """(N,) float32 ray parameter of the nearest hit; inf where nothing is hit."""
    @property
    def prim(self) -> np.ndarray:
        """(N,) int64 index of the triangle hit; -1 where nothing is hit."""
    @property
    def u(self) -> np.ndarray:
        """(N,) float32 barycentric coordinate toward the triangle's second vertex (0 where missed)."""
    @property
    def v(self) -> np.ndarray:
        """(N,) float32 barycentric coordinate toward the triangle's third vertex (0 where missed)."""
    def __len__(self) -> int:
        """The number of rays."""

@final
class Nearest:
    """The results of `Accel.nearest`, one entry per query point."""

    @property
    def distance(self) -> np.ndarray:
        """(N,) float64 distance to the nearest surface point (inf for an empty mesh)."""
    @property
    def prim(self) -> np.ndarray:
        """(N,) int64 triangle the nearest point lies on (-1 for an empty mesh)."""
    @property
    def point(self) -> np.ndarray:
        """(N, 3) float64 nearest points."""
    @property
    def u(self) -> np.ndarray:
        """(N,) float64 barycentric weight of the triangle's second vertex."""
    @property
    def v(self) -> np.ndarray:
        """(N,) float64 barycentric weight of the triangle's third vertex."""
    def __len__(self) -> int:
        """The number of query points."""

@final
class Frustum:
    """A view frustum: six planes, inside where normal . p + offset >= 0 for all."""

    def __new__(cls, planes: npt.ArrayLike) -> Frustum:
        """From a (6, 4) array (anything numpy converts) of rows (nx, ny, nz, offset), normals pointing
        inward. isotrace.Error for another shape or a zero or non-finite normal."""
    @staticmethod
    def perspective(
        eye: Tuple[float, float, float],
        forward: Tuple[float, float, float],
        up: Tuple[float, float, float] = (0.0, 1.0, 0.0),
        fov: float = 60.0,
        aspect: float = 1.0,
        near: float = 0.0,
        far: float = float("inf"),
    ) -> Frustum:
        """The frustum of a perspective camera: `fov` degrees vertically, `aspect` = width / height,
        clip distances near < far (far may be inf). isotrace.Error when degenerate."""
    @property
    def planes(self) -> np.ndarray:
        """(6, 4) float64 planes as rows (nx, ny, nz, offset)."""
    def contains(self, points: npt.ArrayLike) -> np.ndarray:
        """(N,) bool: whether each point is inside."""

@final
class Accel:
    """A triangle mesh indexed by an acceleration structure, with the watertight ray-triangle test
    of Woop, Benthin and Wald (no ray slips through a shared edge or vertex). Queries run in Rust
    on all cores without the GIL: rays (closest hit, occlusion), nearest surface points, broad-phase
    pairs and frustum culling."""

    def __new__(
        cls, vertices: npt.ArrayLike, faces: npt.ArrayLike, structure: StructureName = "bvh", quality: Quality = "medium"
    ) -> Accel:
        """Indexes `faces` ((F, 3) integer indices) of `vertices` ((V, 3) float32 or float64).
        `structure` is one of `STRUCTURES`: "bvh" (8-wide BVH over a binned-SAH build with spatial
        splits of large triangles at "medium" and "high"; shadow rays test the largest triangles first), "bvh2"
        (the binary BVH as built), "kdtree" (SAH kd-tree), "bih" (bounding interval hierarchy), "lazy-bih" (the BIH built
        as rays reach its nodes), "bsp" (binary space partition on the triangles' planes), "grid"
        (uniform grid); `quality` ("fast": no spatial splits, "medium" or "high") is the BVH's build preset. Raises
        isotrace.Error for an unknown structure, bad shapes, indices out of range or vertices that are not
        finite in float32; TypeError for faces that are not integers."""
    @property
    def structure(self) -> StructureName:
        """The structure's name."""
    @property
    def nbytes(self) -> int:
        """Heap bytes held: the structure and the triangles (and their boxes once a box query has made them)."""
    def nearest(self, points: npt.ArrayLike) -> Nearest:
        """The nearest surface point to each of `points` ((N, 3)); isotrace.Error for non-finite points
        or coordinates beyond +-1e150 (squared distances would overflow)."""
    def overlapping_pairs(self, other: Optional["Accel"] = None) -> np.ndarray:
        """(K, 2) int64 pairs of triangles whose boxes overlap (broad-phase collision), within
        this mesh (a < b) or between this mesh's triangle a and `other`'s b; sorted."""
    def cull(self, frustum: Frustum) -> np.ndarray:
        """(K,) int64 sorted indices of the triangles at least partly inside `frustum` (by their
        boxes, conservatively)."""
    def intersect(self, origins: npt.ArrayLike, directions: npt.ArrayLike, tmin: PerRay = None, tmax: PerRay = None) -> Hits:
        """The nearest hit of each ray origins[i] + t * directions[i] with t in [tmin, tmax]
        (defaults 0 and inf; numbers or one per ray). Either array may be a single (3,) row for
        every ray. Zero-length and NaN rays hit nothing."""
    def occluded(self, origins: npt.ArrayLike, directions: npt.ArrayLike, tmin: PerRay = None, tmax: PerRay = None) -> np.ndarray:
        """(N,) bool: whether each ray hits anything with t in [tmin, tmax] (shadow rays; defaults
        0 and inf, numbers or one per ray, as in `intersect`)."""
    def __len__(self) -> int:
        """The number of triangles."""
