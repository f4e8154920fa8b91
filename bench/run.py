"""isotrace's benchmark harness: every standard workload (bench/README.md describes them and their
goals), isotrace and the anchors in the same run, as a table of seconds and ratios (these machines
are noisy: compare ratios).

    .venv/bin/python bench/run.py                 # every workload
    .venv/bin/python bench/run.py volume512 animate
    .venv/bin/python bench/run.py --list

The anchors (VTK Flying Edges, scikit-image, PyMCubes, numpy + scikit-image) are used when they
are installed: `bash bench/setup.sh` installs them into .venv. Each time is the best of a few runs.

The gpu: workloads run the GPU renderer through a small Rust driver (the isotrace-gpu example
bench_gpu, built here with cargo on first use) on whatever adapter wgpu finds, and the CPU
renderer on the same work in the same run; without an adapter they are skipped.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workloads as W  # noqa: E402

import isotrace  # noqa: E402


def best(fn, reps=3):
    times, out = [], None
    for _ in range(reps):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def optional(module):
    try:
        return __import__(module)
    except ImportError:
        return None


ROWS = []


def row(workload, tool, seconds, triangles=None, note=""):
    ROWS.append(dict(workload=workload, tool=tool, seconds=seconds, triangles=triangles, note=note))
    tri = "" if triangles is None else f"{triangles:>10,}"
    print(f"  {workload:<16} {tool:<34} {seconds:>9.4f} s {tri:>11} {note}", flush=True)


def volume(n):
    name = f"volume{n}"
    vol = W.metaball_volume(n)
    if not hasattr(isotrace, "marching_cubes"):
        print(f"  {name}: isotrace.marching_cubes is not available in this build")
        return
    t, (v, f, _, _) = best(lambda: isotrace.marching_cubes(vol, W.ISO))
    closed = isotrace.Mesh(v, f).is_watertight() if hasattr(isotrace, "Mesh") else None
    row(name, "isotrace.marching_cubes", t, len(f), {True: "watertight", False: "NOT watertight", None: ""}[closed])
    measure = optional("skimage.measure")
    if measure is not None:
        from skimage import measure
        t, (v, f, _, _) = best(lambda: measure.marching_cubes(vol, W.ISO))
        row(name, "skimage.measure.marching_cubes", t, len(f))
    mcubes = optional("mcubes")
    if mcubes is not None:
        t, (v, f) = best(lambda: mcubes.marching_cubes(vol, W.ISO))
        row(name, "PyMCubes", t, len(f))
    vtk = optional("vtk")
    if vtk is not None:
        from vtk.util import numpy_support
        img = vtk.vtkImageData()
        img.SetDimensions(n, n, n)
        img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(vol.ravel(order="F"), deep=True))

        def run():
            fe = vtk.vtkFlyingEdges3D()
            fe.SetInputData(img)
            fe.SetValue(0, W.ISO)
            fe.ComputeNormalsOff()
            fe.Update()
            return fe.GetOutput().GetNumberOfPolys()

        t, tris = best(run)
        row(name, "vtkFlyingEdges3D", t, tris)


def blob_field(balls):
    centers, radius = W.blob_set(balls)
    f = isotrace.Blobby(kernel="soft", threshold=W.ISO)
    for c in centers:
        f.add_ball(c, radius=float(radius))
    return f


def blobs(balls, n):
    name = f"blobs{balls}@{n}"
    f = blob_field(balls)
    # the workload's region is [-1, 1]³ at n³ samples: n − 1 cells along each axis
    bounds = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    methods = [m for m in ("octree", "mc") if m in getattr(isotrace, "METHODS", ["mc"])]
    for method in methods:
        t, mesh = best(lambda: isotrace.polygonize(f, bounds=bounds, resolution=n - 1, method=method), reps=3)
        row(name, f"isotrace.polygonize({method})", t, len(mesh), "watertight" if mesh.is_watertight() else "NOT watertight")
    measure = optional("skimage.measure")
    if measure is not None and (balls, n) != (1024, 1024):
        from skimage import measure

        def run():
            vol = W.metaball_volume(n, balls)
            return measure.marching_cubes(vol, W.ISO)

        t, (v, faces, _, _) = best(run, reps=1)
        row(name, "numpy field + skimage", t, len(faces))


ANIMATE = """
import sys, time, numpy as np
sys.path.insert(0, {bench!r})
import workloads as W, isotrace
method = {method!r}
fields = []
for k in range(120):
    f = isotrace.Blobby(kernel="metaball", threshold=0.5)
    for c in W.two_metaballs(k):
        f.add_ball(c, radius=3.0)
    fields.append(f)
bounds = ((-3.0, -3.0, -3.0), (3.0, 3.0, 3.0))
kw = dict(depth=5) if method == "octree" else dict(resolution=32)
tris = [len(isotrace.polygonize(f, bounds=bounds, method=method, **kw)) for f in fields]
best = 1e9
for _ in range(5):
    t = time.perf_counter()
    for f in fields:
        isotrace.polygonize(f, bounds=bounds, method=method, **kw)
    best = min(best, time.perf_counter() - t)
print(best, min(tris), max(tris))
"""


def animate():
    methods = [m for m in ("octree", "mc") if m in getattr(isotrace, "METHODS", ["mc"])]
    for method in methods:
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        script = ANIMATE.format(bench=os.path.dirname(os.path.abspath(__file__)), method=method)
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"  animate ({method}) failed: {out.stderr.strip().splitlines()[-1]}")
            continue
        seconds, lo, hi = out.stdout.split()
        fps = 120 / float(seconds)
        row("animate", f"isotrace {method}, 1 thread, 120 frames", float(seconds), None, f"{fps:,.0f} frames/s, {lo}-{hi} triangles a frame")


SHARED_DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")


def rays_table(w, v, f, structures=None):
    """Build, 1024x1024 primary rays and 1M incoherent rays (closest hit and any hit) on the mesh
    (v, f) for every structure of isotrace.Accel (the BVH best of 3, the others once), embreex
    (its closest hit and its occlusion query) beside them when it is installed."""
    structures = structures or list(getattr(isotrace, "STRUCTURES", ["bvh"]))
    lo, hi = v.min(0), v.max(0)
    eye = (lo + hi) / 2 + np.array([0, 0, 1.5 * (hi - lo).max()], np.float32)
    ray_sets = [("primary", W.primary_rays(1024, 1024, eye)), ("incoherent", W.incoherent_rays(lo, hi))]
    for s in structures:
        reps = 3 if s == "bvh" else 1
        t, accel = best(lambda: isotrace.Accel(v, f, structure=s), reps)
        row(f"{w} build", f"isotrace.Accel({s})", t, len(f), f"{accel.nbytes / 1e6:.1f} MB")
        for what, (o, d) in ray_sets:
            t, hits = best(lambda: accel.intersect(o, d), reps)
            row(f"{w} {what}", f"isotrace.Accel({s}) closest", t, None, f"{len(o) / t / 1e6:.2f} Mrays/s, {np.mean(hits.prim >= 0):.1%} hit")
            t, _ = best(lambda: accel.occluded(o, d), reps)
            row(f"{w} {what} any", f"isotrace.Accel({s}) any hit", t, None, f"{len(o) / t / 1e6:.2f} Mrays/s")
        del accel
    embree = optional("embreex.rtcore_scene")
    if embree is not None:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh

        def build():
            scene = rtcs.EmbreeScene()
            TriangleMesh(scene, v[f])
            o, d = W.primary_rays(8, 8)
            scene.run(o, d)  # the first query commits (builds) the BVH
            return scene

        t, scene = best(build)
        row(f"{w} build", "embreex build+copy", t, len(f))
        for what, (o, d) in ray_sets:
            t, _ = best(lambda: scene.run(o, d))
            row(f"{w} {what}", "embreex closest", t, None, f"{len(o) / t / 1e6:.2f} Mrays/s")
            t, _ = best(lambda: scene.run(o, d, query="OCCLUDED"))
            row(f"{w} {what} any", "embreex any hit", t, None, f"{len(o) / t / 1e6:.2f} Mrays/s")
    else:
        print(f"  {w}: embreex is not installed; no anchor")


def rays(name):
    """rays:<mesh>: rays_table on the mesh <mesh>.obj of the data folder SHARED_DATA (not in the repository)."""
    path = os.path.join(SHARED_DATA, f"{name}.obj")
    if not os.path.exists(path):
        print(f"  rays:{name}: {path} is not there (the team's shared data sits beside the clone); skipped")
        return
    if not hasattr(isotrace, "Accel"):
        print(f"  rays:{name}: isotrace.Accel is not available in this build")
        return
    v, f = W.load_obj(path)
    rays_table(f"rays:{name}", v, f)


def rays_blobs(n):
    """rays:blobs<n>: rays_table on the marching-cubes mesh of metaball_volume(n) (the volume workload's)."""
    if not hasattr(isotrace, "Accel"):
        print(f"  rays:blobs{n}: isotrace.Accel is not available in this build")
        return
    v, f, _, _ = isotrace.marching_cubes(W.metaball_volume(n), W.ISO)
    rays_table(f"rays:blobs{n}", np.ascontiguousarray(v, np.float32), f)


def cornell(res=256, spp=64):
    """cornell256@64: isotrace.render("cornell") (Mitsuba 3's cornell_box(), box filter, max depth 8)
    and Mitsuba 3 scalar_rgb on the same scene when installed: seconds, samples/s and the RMSE
    against the 8192-sample reference in SHARED_DATA (Mitsuba's own render); then the tera-ray
    projection (the original demo's 2048² image of 317² samples a pixel, and 10¹² rays, at this
    run's rates)."""
    name = f"cornell{res}@{spp}"
    ref_path = os.path.join(SHARED_DATA, "cornell_ref_256_box_8192spp.npy")
    ref = np.load(ref_path) if res == 256 and os.path.exists(ref_path) else None
    rmse = (lambda img: f", RMSE {float(np.sqrt(np.mean((img - ref) ** 2))):.4f}") if ref is not None else (lambda img: "")
    t, result = best(lambda: isotrace.render_with_stats("cornell", res, res, spp, max_depth=8), reps=3)
    img = result.image
    samples = res * res * spp
    rays_per_s = result.rays / result.seconds
    row(name, "isotrace.render(cornell)", t, None, f"{samples / t / 1e6:.2f} M samples/s, {rays_per_s / 1e6:.1f} M rays/s{rmse(img)}")
    mi = optional("mitsuba")
    if mi is not None:
        mi.set_variant("scalar_rgb")
        d = mi.cornell_box()
        d["sensor"]["film"].update(width=res, height=res, rfilter={"type": "box"})
        d["integrator"] = {"type": "path", "max_depth": 8}
        scene = mi.load_dict(d)
        t, img = best(lambda: np.array(mi.render(scene, spp=spp)), reps=1)
        row(name, "mitsuba scalar_rgb", t, None, f"{samples / t / 1e6:.2f} M samples/s{rmse(img)}")
    else:
        print(f"  {name}: mitsuba is not installed (pip install mitsuba); no anchor")
    seed_samples = 2048 * 2048 * 317 * 317
    rays_per_sample = result.rays / result.samples
    print(
        f"  tera-ray: {rays_per_sample:.2f} rays a sample here; the seed's 2048² × 317² samples "
        f"({seed_samples * rays_per_sample:.2e} rays) would take {seed_samples / (result.samples / result.seconds) / 3600:.1f} h, "
        f"10¹² rays {1e12 / rays_per_s / 3600:.1f} h on {os.cpu_count()} cores"
    )


def trace1001():
    """trace1001: direct ray casting (isotrace.raycast, no mesh) of the 1,001 cubic-kernel blobs of
    workloads.trace_scene from 512² primary rays: rays/s, march steps and field evaluations a ray,
    the hit fraction; plain sphere tracing (one global Lipschitz constant) beside it on every
    256th ray, its steps a ray and whether it found the same hits."""
    centers, radius = W.trace_scene()
    blobby = isotrace.Blobby(kernel="cubic", threshold=0.5)
    for c in centers:
        blobby.add_ball(tuple(map(float, c)), float(radius), 1.0)
    o, d = W.primary_rays(512, 512, eye=(0.0, 0.0, 3.0))
    t, cast = best(lambda: isotrace.raycast_with_stats(blobby, o, d), reps=1)
    hits, cost = cast.t, {"steps": cast.steps, "evaluations": cast.evaluations}
    row("trace1001", "isotrace.raycast", t, None,
        f"{len(o) / t / 1e6:.3f} M rays/s, {cost['steps'].mean():.2f} steps a ray, "
        f"{cost['evaluations'].mean():.2f} field evaluations a ray, {np.isfinite(hits).mean():.1%} hit")
    few = slice(None, None, 256)
    ts, cast_s = best(lambda: isotrace.raycast_with_stats(blobby, o[few], d[few], marching="sphere"), reps=1)
    hits_s, cost_s = cast_s.t, {"steps": cast_s.steps, "evaluations": cast_s.evaluations}
    same = np.isfinite(hits_s) == np.isfinite(hits[few])
    close = np.allclose(hits_s[np.isfinite(hits_s)], hits[few][np.isfinite(hits_s)], atol=1e-5) if same.all() else False
    row("trace1001", "isotrace.raycast(marching=sphere)", ts * 256, None,
        f"plain sphere tracing on every 256th ray ({len(hits_s)} rays, seconds scaled to all): "
        f"{len(hits_s) / ts / 1e6:.4f} M rays/s, {cost_s['steps'].mean():.0f} steps a ray, "
        f"same hits as segment tracing: {bool(same.all() and close)}")
    print("  trace1001: the anchor is published (segment tracing, Galin et al. 2020: 0.32 M rays/s, 5.4 steps a ray;"
          " plain sphere tracing 26,000 steps a ray)")


# ---------------------------------------------------------------------------------------------
# GPU workloads: isotrace-gpu through its benchmark driver, the CPU renderer beside it

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
GPU_BUILD = ["cargo", "build", "--release", "-p", "isotrace-gpu", "--example", "bench_gpu"]
# the render workloads: scene, full image side and samples a pixel, and the smaller image and
# samples a software adapter (lavapipe) renders instead unless --gpu-full is given
GPU_RENDERS = {
    "gpu:cornell256@64": dict(scene="cornell", res=256, spp=64, small=(256, 8)),
    "gpu:cornell-blobs": dict(scene="cornell-blobs", res=256, spp=16, small=(128, 2)),
}
GPU_GOAL_SOFTWARE = 5.0  # on lavapipe: no slower than the CPU renderer by more than this


class GpuDriver:
    """The bench_gpu example, serving one command a line (crates/isotrace-gpu/examples/bench_gpu.rs):
    one process for the run, so that its pipelines compile once. BENCH_GPU names a prebuilt
    binary; otherwise cargo builds it on first use."""

    def __init__(self):
        self.proc = None
        self.adapter = None
        self.why = None  # why the GPU workloads are skipped, once known
        self.full = False  # --gpu-full: the full sizes even on a software adapter
        self.tmp = tempfile.mkdtemp(prefix="isotrace-bench-gpu-")
        self.stderr = None

    def executable(self):
        if os.environ.get("BENCH_GPU"):
            return os.path.abspath(os.environ["BENCH_GPU"])
        print(f"  (building the GPU driver: {' '.join(GPU_BUILD)})", flush=True)
        try:
            out = subprocess.run(GPU_BUILD + ["--message-format=json-render-diagnostics"], cwd=ROOT,
                                 capture_output=True, text=True)
        except FileNotFoundError:
            self.why = "cargo is not on PATH, so the GPU driver cannot be built (or set BENCH_GPU to a built bench_gpu)"
            return None
        if out.returncode != 0:
            tail = "\n".join(out.stderr.strip().splitlines()[-15:])
            self.why = f"the GPU driver did not build:\n{tail}"
            return None
        for line in out.stdout.splitlines():
            try:
                msg = json.loads(line)
            except ValueError:
                continue
            if msg.get("reason") == "compiler-artifact" and msg.get("target", {}).get("name") == "bench_gpu" and msg.get("executable"):
                return msg["executable"]
        self.why = "cargo built the GPU driver but did not say where"
        return None

    def start(self):
        """The adapter's report, or None with self.why set."""
        if self.proc is not None or self.why is not None:
            return self.adapter
        exe = self.executable()
        if exe is None:
            return None
        self.stderr = open(os.path.join(self.tmp, "stderr.txt"), "w+")
        self.proc = subprocess.Popen([exe, "serve"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.stderr, text=True, cwd=ROOT)
        first = self.read()
        if "error" in first:
            self.why = ("no GPU adapter: " if first.get("no_adapter") else "the GPU would not open: ") + first["error"]
            self.close()
            return None
        self.adapter = first["adapter"]
        return self.adapter

    def read(self):
        line = self.proc.stdout.readline()
        if not line:
            self.stderr.seek(0)
            noise = "XDG_RUNTIME_DIR"  # the Vulkan loader's, harmless
            err = [ln for ln in self.stderr.read().splitlines() if noise not in ln]
            return {"error": "the GPU driver stopped: " + ("\n".join(err[-10:]) or f"exit status {self.proc.wait()}")}
        return json.loads(line)

    def ask(self, *words):
        self.proc.stdin.write(" ".join(map(str, words)) + "\n")
        self.proc.stdin.flush()
        answer = self.read()
        if "error" in answer:
            raise RuntimeError(answer["error"])
        return answer

    @property
    def software(self):
        return self.adapter is not None and self.adapter["device_type"] == "Cpu"

    def reps(self):
        return 2 if self.software else 3

    def close(self):
        if self.proc is not None:
            self.proc.stdin.close()
            self.proc.wait()
            self.proc = None
        if self.stderr is not None:
            self.stderr.close()
            self.stderr = None
        shutil.rmtree(self.tmp, ignore_errors=True)


GPU = GpuDriver()


def gpu_ready(name):
    """The driver with its adapter printed, or None (and why printed) when there is no GPU."""
    adapter = GPU.start()
    if adapter is None:
        print(f"  {name}: skipped: {GPU.why}")
        return None
    kind = "a software GPU on the CPU cores" if GPU.software else adapter["device_type"]
    print(f"  {name}: adapter {adapter['name']} ({kind}; {adapter['backend']}, {adapter['driver']})", flush=True)
    return GPU


def span(seconds):
    """A duration for people: seconds to years."""
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.1f} {unit}"
    return f"{seconds:.1f} s"


def warm_up(answer):
    """What the driver's untimed first call of a kind took (the pipeline compiled), if it made one."""
    return f" after a warm-up call of {answer['first_call_s']:.1f} s" if answer["first_call_s"] > 0 else ""


def gpu_vs_cpu(name, gpu_s, cpu_s):
    """The line that sets the GPU's time against the CPU renderer's, with the goal that applies."""
    slower = gpu_s / cpu_s
    if GPU.software:
        verdict = "reached" if slower <= GPU_GOAL_SOFTWARE else "not reached"
        print(f"  {name}: GPU time / CPU time {slower:.2f}x (goal on a software GPU: at most {GPU_GOAL_SOFTWARE:g}x): {verdict}")
    else:
        print(f"  {name}: the GPU is {cpu_s / gpu_s:.2f}x the CPU renderer's speed (GPU time / CPU time {slower:.3f}x)")


def mitsuba_cuda(name, res, spp, rmse):
    """Mitsuba 3's cuda_ad_rgb on cornell256@64's scene (as cornell() sets it up), where it loads."""
    mi = optional("mitsuba")
    if mi is None:
        print(f"  {name}: Mitsuba cuda_ad_rgb unavailable: mitsuba is not installed (pip install mitsuba; the variant needs an NVIDIA GPU and driver)")
        return
    try:
        mi.set_variant("cuda_ad_rgb")
        d = mi.cornell_box()
        d["sensor"]["film"].update(width=res, height=res, rfilter={"type": "box"})
        d["integrator"] = {"type": "path", "max_depth": 8}
        scene = mi.load_dict(d)
        np.array(mi.render(scene, spp=spp))  # the first render compiles its kernels
        t, img = best(lambda: np.array(mi.render(scene, spp=spp)), reps=3)
    except Exception as e:  # noqa: BLE001 (no CUDA: each Mitsuba version fails its own way)
        print(f"  {name}: Mitsuba cuda_ad_rgb unavailable: {type(e).__name__}: {str(e).strip().splitlines()[0] if str(e).strip() else ''}")
        return
    row(name, "mitsuba cuda_ad_rgb", t, None, f"{res * res * spp / t / 1e6:.2f} M samples/s{rmse(img)}")


def gpu_render(name):
    """gpu:cornell256@64 and gpu:cornell-blobs: a built-in scene path traced (max depth 8, seed 0)
    by isotrace-gpu and by the CPU renderer (isotrace.render_with_stats), the same image and
    samples (the smaller ones of GPU_RENDERS on a software adapter unless --gpu-full); for
    cornell256@64 also Mitsuba cuda_ad_rgb and the GPU's tera-ray projection."""
    g = gpu_ready(name)
    if g is None:
        return
    w = GPU_RENDERS[name]
    scene, res, spp = w["scene"], w["res"], w["spp"]
    if g.software and not g.full:
        res, spp = w["small"]
        print(f"  {name}: on a software GPU at {res}² with {spp} samples a pixel, not {w['res']}² × {w['spp']} "
              f"(--gpu-full for those); the CPU renders the same")
    image_path = os.path.join(g.tmp, "image.f32")
    try:
        r = g.ask("render", scene, res, res, spp, "max_depth=8", f"reps={g.reps()}", f"image={image_path}")
    except RuntimeError as e:
        print(f"  {name}: the GPU render failed: {e}")
        return
    gpu_img = np.fromfile(image_path, "<f4").reshape(res, res, 3)
    ref_path = os.path.join(SHARED_DATA, "cornell_ref_256_box_8192spp.npy")
    ref = np.load(ref_path) if scene == "cornell" and res == 256 and os.path.exists(ref_path) else None
    rmse = (lambda img: f", RMSE {float(np.sqrt(np.mean((img - ref) ** 2))):.4f}") if ref is not None else (lambda img: "")
    t_gpu, samples = r["seconds"], r["samples"]
    row(name, f"isotrace-gpu render({scene})", t_gpu, None,
        f"{samples / t_gpu / 1e6:.3f} M samples/s, {r['rays'] / t_gpu / 1e6:.3f} M rays/s{rmse(gpu_img)}, best of "
        f"{len(r['times'])}{warm_up(r)}, {r['adapter']['name']}")
    t_cpu, cpu = best(lambda: isotrace.render_with_stats(scene, res, res, spp, max_depth=8), reps=3)
    cpu_img = np.asarray(cpu.image)
    diff = float(np.sqrt(np.mean((gpu_img - cpu_img) ** 2)))
    row(name, f"cpu: isotrace.render({scene})", t_cpu, None,
        f"{cpu.samples / t_cpu / 1e6:.3f} M samples/s, {cpu.rays / t_cpu / 1e6:.3f} M rays/s{rmse(cpu_img)}, "
        f"{os.cpu_count()} cores; RMSE GPU image vs CPU image {diff:.4f}")
    gpu_vs_cpu(name, t_gpu, t_cpu)
    if scene != "cornell":
        return
    mitsuba_cuda(name, res, spp, rmse)
    seed_samples = 2048 * 2048 * 317 * 317
    per_sample = r["rays"] / samples
    gpu_rays_s, cpu_rays_s = r["rays"] / t_gpu, cpu.rays / t_cpu
    print(
        f"  gpu:tera-ray: {per_sample:.2f} rays a sample on the GPU; the seed's 2048² × 317² samples "
        f"({seed_samples * per_sample:.2e} rays) at its {gpu_rays_s / 1e6:.3f} M rays/s would take "
        f"{span(seed_samples * per_sample / gpu_rays_s)}, 10¹² rays {span(1e12 / gpu_rays_s)}, on {r['adapter']['name']} "
        f"(the CPU renderer, same run, {cpu_rays_s / 1e6:.1f} M rays/s: {span(seed_samples * cpu.rays / cpu.samples / cpu_rays_s)} "
        f"and {span(1e12 / cpu_rays_s)} on {os.cpu_count()} cores; goal: under 5 minutes on one data-centre GPU)"
    )


def gpu_trace1001():
    """gpu:trace1001: trace1001's cast (workloads.trace_scene, segment tracing, primary_rays with
    the eye at (0, 0, 3)) by isotrace-gpu and by the CPU (isotrace.raycast_with_stats), at 512²
    (trace1001's own size) and at 1920 × 1080: rays/s, frames/s, steps and evaluations a ray, the
    hit fraction, and whether the GPU found the CPU's hits."""
    g = gpu_ready("gpu:trace1001")
    if g is None:
        return
    centers, radius = W.trace_scene()
    centers_path, hits_path = os.path.join(g.tmp, "centers.f64"), os.path.join(g.tmp, "hits.f32")
    np.concatenate([[float(radius)], centers.astype(np.float64).ravel()]).astype("<f8").tofile(centers_path)
    blobby = isotrace.Blobby(kernel="cubic", threshold=0.5)
    for c in centers:
        blobby.add_ball(tuple(map(float, c)), float(radius), 1.0)
    for name, (w, h) in (("gpu:trace1001", (512, 512)), ("gpu:trace1001@1080p", (1920, 1080))):
        try:
            r = g.ask("raycast", centers_path, w, h, f"reps={g.reps()}", f"hits={hits_path}")
        except RuntimeError as e:
            print(f"  {name}: the GPU cast failed: {e}")
            continue
        t_gpu, n = r["seconds"], r["rays"]
        gpu_t = np.fromfile(hits_path, "<f4").astype(np.float64)
        row(name, "isotrace-gpu raycast", t_gpu, None,
            f"{n / t_gpu / 1e6:.3f} M rays/s, {1 / t_gpu:.2f} frames/s, {r['steps_mean']:.2f} steps a ray, "
            f"{r['evaluations_mean']:.2f} field evaluations a ray, {r['hit_fraction']:.1%} hit, best of {len(r['times'])}{warm_up(r)}, "
            f"{r['adapter']['name']}")
        o, d = W.primary_rays(w, h, eye=(0.0, 0.0, 3.0))
        t_cpu, cast = best(lambda: isotrace.raycast_with_stats(blobby, o, d), reps=3)
        cpu_t = cast.t
        same = np.isfinite(gpu_t) == np.isfinite(cpu_t)
        both = np.isfinite(gpu_t) & np.isfinite(cpu_t)
        dt = float(np.max(np.abs(gpu_t[both] - cpu_t[both]))) if both.any() else 0.0
        row(name, "cpu: isotrace.raycast", t_cpu, None,
            f"{n / t_cpu / 1e6:.3f} M rays/s, {1 / t_cpu:.2f} frames/s, {cast.steps.mean():.2f} steps a ray, "
            f"{cast.evaluations.mean():.2f} field evaluations a ray, {np.isfinite(cpu_t).mean():.1%} hit, {os.cpu_count()} cores; "
            f"GPU vs CPU: the same hit or miss on {same.mean():.4%} of the rays, hit distances within {dt:.1e}")
        gpu_vs_cpu(name, t_gpu, t_cpu)
    if not g.software:
        print("  gpu:trace1001: goal on a real GPU: at least 1,000 frames/s at 1920 × 1080")


WORKLOADS = {
    "volume512": lambda: volume(512),
    "volume256": lambda: volume(256),
    "blobs32@512": lambda: blobs(32, 512),
    "blobs32@256": lambda: blobs(32, 256),
    "blobs1024@1024": lambda: blobs(1024, 1024),
    "animate": animate,
    "rays:sponza": lambda: rays("sponza"),
    "rays:blobs256": lambda: rays_blobs(256),
    "rays:blobs512": lambda: rays_blobs(512),
    "cornell256@64": lambda: cornell(256, 64),
    "trace1001": trace1001,
    "gpu:cornell256@64": lambda: gpu_render("gpu:cornell256@64"),
    "gpu:cornell-blobs": lambda: gpu_render("gpu:cornell-blobs"),
    "gpu:trace1001": gpu_trace1001,
}
# names that stand for several workloads
GROUPS = {"gpu": ["gpu:cornell256@64", "gpu:cornell-blobs", "gpu:trace1001"]}
DEFAULT = ["volume512", "blobs32@512", "blobs1024@1024", "animate"]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("workloads", nargs="*", default=DEFAULT)
    parser.add_argument("--list", action="store_true", help="list the workloads")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    parser.add_argument("--gpu-full", action="store_true",
                        help="run the gpu: render workloads at their full sizes on a software GPU (lavapipe) too")
    args = parser.parse_args()
    if args.list:
        print("\n".join(list(WORKLOADS) + [f"{g} (= {' '.join(ws)})" for g, ws in GROUPS.items()]))
        return
    GPU.full = args.gpu_full
    names = [x for w in args.workloads for x in GROUPS.get(w, [w])]
    for w in names:
        if w not in WORKLOADS:
            sys.exit(f"unknown workload {w!r}; known: {', '.join(list(WORKLOADS) + list(GROUPS))}")
    print(f"isotrace {isotrace.__version__}, {os.cpu_count()} cores")
    try:
        for w in names:
            WORKLOADS[w]()
    finally:
        GPU.close()
    print("\nratios (anchor seconds / isotrace seconds, same run):")
    by = {}
    for r in ROWS:
        by.setdefault(r["workload"], []).append(r)
    for w, rows in by.items():
        ours = [r for r in rows if r["tool"].startswith("isotrace")]
        # the rays tables hold every structure; the goals are the BVH's
        ours = [r for r in ours if r["tool"].startswith("isotrace.Accel(bvh)")] or ours
        if not ours:
            continue
        o = min(ours, key=lambda r: r["seconds"])
        for r in rows:
            if not r["tool"].startswith("isotrace"):
                ratio = r["seconds"] / o["seconds"]
                # the gpu: workloads' CPU rows on a software GPU fall far below 0.1
                print(f"  {w:<16} {r['tool']:<34} {ratio:>7.1f}x  (isotrace: {o['tool']})" if ratio >= 0.1 else
                      f"  {w:<16} {r['tool']:<34} {ratio:>7.4f}x  (isotrace: {o['tool']})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(ROWS, fh, indent=1)


if __name__ == "__main__":
    main()
