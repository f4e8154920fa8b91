"""isotrace's benchmark harness: every standard workload (bench/README.md describes them and their
goals), isotrace and the anchors in the same run, as a table of seconds and ratios (these machines
are noisy: compare ratios).

    .venv/bin/python bench/run.py                 # every workload
    .venv/bin/python bench/run.py volume512 animate
    .venv/bin/python bench/run.py --list

The anchors (VTK Flying Edges, scikit-image, PyMCubes, numpy + scikit-image) are used when they
are installed: `bash bench/setup.sh` installs them into .venv. Each time is the best of a few runs.
"""

import argparse
import json
import os
import subprocess
import sys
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
}
DEFAULT = ["volume512", "blobs32@512", "blobs1024@1024", "animate"]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("workloads", nargs="*", default=DEFAULT)
    parser.add_argument("--list", action="store_true", help="list the workloads")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args()
    if args.list:
        print("\n".join(WORKLOADS))
        return
    print(f"isotrace {isotrace.__version__}, {os.cpu_count()} cores")
    for w in args.workloads:
        if w not in WORKLOADS:
            sys.exit(f"unknown workload {w!r}; known: {', '.join(WORKLOADS)}")
        WORKLOADS[w]()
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
                print(f"  {w:<16} {r['tool']:<34} {r['seconds'] / o['seconds']:>7.1f}x  (isotrace: {o['tool']})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(ROWS, fh, indent=1)


if __name__ == "__main__":
    main()
