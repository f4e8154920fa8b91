"""device="gpu": render and raycast on the GPU (isotrace-gpu, WGSL through wgpu), each checked
against the CPU, and isotrace.devices().

The GPU runs the CPU's algorithms in single precision where the CPU works in double: ray casts
agree to about 1e-5 of the distance (a ray that only grazes the surface may hit on one and miss
on the other); the direct-light images ("preview", "normals") agree pixel by pixel; path-traced
images follow the same sample streams but drift apart along each path, so they are compared as
estimates of the same picture (their means within their noise).

Without an adapter the module is skipped, with the reason; with CI=true it fails instead (a CI
machine must have one: lavapipe, `apt-get install mesa-vulkan-drivers`, is enough). The process
opens its one GPU on first use (15 to 20 seconds on lavapipe) and every test shares it; the images
are small because lavapipe runs on the CPU.
"""

import os
import threading

import numpy as np
import pytest

import isotrace

DEVICES = isotrace.devices()
NO_DEVICE = (
    "no GPU adapter (isotrace.devices() is empty): install a GPU driver or a software Vulkan driver "
    "(Debian and Ubuntu: apt-get install mesa-vulkan-drivers)"
)
if not DEVICES and os.environ.get("CI") != "true":
    pytest.skip(NO_DEVICE, allow_module_level=True)


@pytest.fixture(autouse=True)
def a_device_is_present():
    """In CI (CI=true) a missing adapter fails every test here, rather than skipping them (and,
    unlike an error while collecting the module, leaves the rest of the suite running)."""
    if not DEVICES:
        pytest.fail(f"{NO_DEVICE}, and CI=true: the GPU tests must run in CI", pytrace=False)


SIZE = 32


def test_devices_describe_the_adapters():
    keys = {
        "name": str,
        "backend": str,
        "device_type": str,
        "driver": str,
        "max_storage_buffer_binding_size": int,
        "max_buffer_size": int,
        "max_compute_workgroups_per_dimension": int,
        "max_compute_invocations_per_workgroup": int,
    }
    for d in DEVICES:
        assert set(d) == set(keys), d
        for key, kind in keys.items():
            assert isinstance(d[key], kind), (key, d)
        assert d["name"] and d["max_buffer_size"] > 0 and d["max_compute_workgroups_per_dimension"] > 0


def random_blobby(seed):
    rng = np.random.default_rng(seed)
    b = isotrace.Blobby(kernel="soft", threshold=0.5)
    for center in rng.uniform(-1.2, 1.2, (30, 3)):
        b.add_ball(tuple(center), float(rng.uniform(0.4, 0.8)), float(rng.uniform(0.7, 1.3)))
    return b


def random_rays(seed, n):
    """Rays from a sphere of radius 4 toward points near the field, so that about half hit."""
    rng = np.random.default_rng(seed)
    towards = rng.normal(size=(n, 3))
    origins = 4.0 * towards / np.linalg.norm(towards, axis=1, keepdims=True)
    targets = rng.uniform(-1.5, 1.5, (n, 3))
    return origins.astype(np.float32), (targets - origins).astype(np.float32)


def assert_casts_agree(gpu, cpu):
    """`gpu` and `cpu` (RaycastResults of the same rays) agree: the same rays hit but for a few
    grazing ones, at distances within 1e-4 relative and with the same normals where both hit."""
    hit_gpu, hit_cpu = np.isfinite(gpu.t), np.isfinite(cpu.t)
    assert 0.2 < hit_cpu.mean() < 0.9, hit_cpu.mean()  # the rays test both hits and misses
    # a grazing ray's hit turns on the last bits of its march: a tiny fraction may differ
    assert (hit_gpu != hit_cpu).mean() <= 0.01, (hit_gpu != hit_cpu).sum()
    both = hit_gpu & hit_cpu
    np.testing.assert_allclose(gpu.t[both], cpu.t[both], rtol=1e-4)
    # normals (unit gradients) agree but where the gradient is nearly zero (a saddle between balls)
    close = np.linalg.norm(gpu.normals[both] - cpu.normals[both], axis=1) < 1e-2
    assert close.mean() >= 0.99, (~close).sum()
    assert (gpu.normals[~hit_gpu] == 0).all()
    # every ray's march costs something where it hits, and nothing where it misses the field's box
    assert gpu.steps.dtype == gpu.evaluations.dtype == np.int64
    assert (gpu.steps[hit_gpu] > 0).all() and (gpu.evaluations[hit_gpu] > 0).all()


def test_raycast_on_a_blobby_field_matches_the_cpu():
    b = random_blobby(1)
    o, d = random_rays(2, 4000)
    cpu = isotrace.raycast_with_stats(b, o, d)
    gpu = isotrace.raycast_with_stats(b, o, d, device="gpu")
    assert len(gpu) == len(cpu) == 4000
    assert_casts_agree(gpu, cpu)
    # the plain call gives the same hits as the one with stats
    t, normals = isotrace.raycast(b, o, d, device="gpu")
    np.testing.assert_array_equal(t, gpu.t)
    np.testing.assert_array_equal(normals, gpu.normals)
    assert t.dtype == np.float64 and normals.shape == (4000, 3)
    # plain sphere tracing too (on fewer rays: it takes some 60 times the steps)
    o, d = o[:800], d[:800]
    cpu = isotrace.raycast_with_stats(b, o, d, marching="sphere")
    gpu = isotrace.raycast_with_stats(b, o, d, marching="sphere", device="gpu")
    assert_casts_agree(gpu, cpu)


def test_raycast_on_a_csg_field_matches_the_cpu_with_ranges_and_bad_rays():
    field = (
        (isotrace.Field.round_box((1.6, 1.2, 1.4), 0.1) - isotrace.Field.sphere(0.8))
        .union(isotrace.Field.torus(1.0, 0.25).rotate((90, 0, 0)).translate((0.3, 0.2, 0.0)), smooth=0.15)
        .union(isotrace.Field.capsule((-1.2, -0.8, 0.0), (1.2, 0.8, 0.3), 0.2))
        | isotrace.Field.cylinder(0.3, 2.4).translate((-0.9, 0.0, 0.6))
    )
    o, d = random_rays(3, 3000)
    rng = np.random.default_rng(4)
    # per-ray ranges: some start past the first hit, some end before it
    tmin = rng.uniform(0.0, 0.6, 3000)
    tmax = rng.uniform(0.6, 1.5, 3000)
    # rays that can hit nothing: NaN, infinite or zero directions, an empty range
    d[10] = (np.nan, 0, 1)
    d[11] = (np.inf, 0, 1)
    d[12] = 0
    tmin[13], tmax[13] = 1.0, 0.5
    cpu = isotrace.raycast_with_stats(field, o, d, tmin=tmin, tmax=tmax)
    gpu = isotrace.raycast_with_stats(field, o, d, tmin=tmin, tmax=tmax, device="gpu")
    assert_casts_agree(gpu, cpu)
    inside = np.isfinite(gpu.t)
    assert (gpu.t[inside] >= tmin[inside] - 1e-5).all() and (gpu.t[inside] <= tmax[inside] + 1e-5).all()
    for i in (10, 11, 12, 13):
        assert np.isinf(gpu.t[i]) and gpu.steps[i] == gpu.evaluations[i] == 0, i
    # no rays at all
    t, normals = isotrace.raycast(field, np.zeros((0, 3)), np.zeros((0, 3)), device="gpu")
    assert t.shape == (0,) and normals.shape == (0, 3)


def test_preview_and_normals_images_match_the_cpu_pixel_by_pixel():
    for integrator in ("preview", "normals"):
        cpu = isotrace.render("cornell", SIZE, SIZE, spp=16, integrator=integrator)
        gpu = isotrace.render("cornell", SIZE, SIZE, spp=16, integrator=integrator, device="gpu")
        assert gpu.shape == cpu.shape == (SIZE, SIZE, 3) and gpu.dtype == np.float32
        # the same samples, shaded in single precision: equal up to rounding (about 2e-6 seen)
        assert float(np.abs(gpu - cpu).max()) < 1e-3, (integrator, float(np.abs(gpu - cpu).max()))


def test_path_traced_mean_matches_the_cpu_within_its_noise():
    # Each image's mean over its P pixels estimates the same number (the picture's mean) with noise
    # whose variance is V = (1/P^2) * sum over pixels of Var(pixel). Var(pixel) is measured, not
    # guessed: two renders of one device with different seeds are independent draws of every pixel,
    # and E[(a - b)^2] = 2 Var(pixel), so V is about mean((a - b)^2) / (2 P). (The spread of the
    # pixels within one image would mix the picture's own contrast into the noise and make the
    # bound loose.) The GPU's two renders and the CPU's two use four different seeds, so all four
    # images are independent, and the difference of the devices' two-render means, D, has variance
    # (V_gpu + V_cpu) / 2. Under the hypothesis that both devices estimate the same picture D is
    # about normal (each mean sums P * spp samples) and |D| < 4 sd fails by chance with probability
    # 6e-5 per channel; a biased device (a missing bounce, a wrong albedo) moves D by many sd.
    spp = 16
    gpu = [isotrace.render("cornell", SIZE, SIZE, spp=spp, seed=s, device="gpu").astype(np.float64) for s in (1, 2)]
    cpu = [isotrace.render("cornell", SIZE, SIZE, spp=spp, seed=s).astype(np.float64) for s in (3, 4)]
    pixels = SIZE * SIZE

    def mean_and_variance(a, b):
        """Per channel, the two images' mean and the variance of that mean."""
        var_one = ((a - b) ** 2).reshape(-1, 3).mean(axis=0) / (2 * pixels)
        return (a + b).reshape(-1, 3).mean(axis=0) / 2, var_one / 2

    (mean_gpu, var_gpu), (mean_cpu, var_cpu) = mean_and_variance(*gpu), mean_and_variance(*cpu)
    z = (mean_gpu - mean_cpu) / np.sqrt(var_gpu + var_cpu)
    assert (np.abs(z) < 4).all(), (mean_gpu, mean_cpu, z)
    # the noise is what a 16-sample render has, not zero (the seeds do change the image)
    assert (var_gpu > 0).all() and (var_cpu > 0).all()


def test_the_same_gpu_render_is_the_same_image():
    # 20 samples: two calls onto the device (16, then 4), the same two every run
    a = isotrace.render("cornell", 16, 16, spp=20, seed=7, device="gpu")
    b = isotrace.render("cornell", 16, 16, spp=20, seed=7, device="gpu")
    assert np.array_equal(a, b)
    assert not np.array_equal(a, isotrace.render("cornell", 16, 16, spp=20, seed=8, device="gpu"))
    # "auto" runs on the same GPU: its image is the GPU's, bit for bit
    gpu = isotrace.render("cornell", 16, 16, spp=4, integrator="preview", device="gpu")
    assert np.array_equal(gpu, isotrace.render("cornell", 16, 16, spp=4, integrator="preview", device="auto"))


def test_render_with_stats_on_the_gpu_counts_its_work():
    result = isotrace.render_with_stats("cornell", 16, 12, spp=8, device="gpu")
    assert result.image.shape == (12, 16, 3)
    assert result.samples == 16 * 12 * 8 and result.rays >= result.samples and result.seconds > 0
    assert np.array_equal(result.image, isotrace.render("cornell", 16, 12, spp=8, device="gpu"))


def test_threads_share_the_device():
    b = random_blobby(5)
    o, d = random_rays(6, 500)
    want = isotrace.raycast(b, o, d, device="gpu")[0]
    got = [None] * 4

    def cast(k):
        got[k] = isotrace.raycast(b, o, d, device="gpu")[0]

    threads = [threading.Thread(target=cast, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for g in got:
        np.testing.assert_array_equal(g, want)


def test_an_unknown_device_is_a_value_error():
    b = random_blobby(1)
    o, d = random_rays(2, 4)
    for call in (
        lambda: isotrace.render("cornell", 8, 8, spp=1, device="nonsense"),
        lambda: isotrace.render_with_stats("cornell", 8, 8, spp=1, device="nonsense"),
        lambda: isotrace.raycast(b, o, d, device="nonsense"),
        lambda: isotrace.raycast_with_stats(b, o, d, device="nonsense"),
    ):
        with pytest.raises(ValueError, match="device") as e:
            call()
        assert isinstance(e.value, isotrace.Error) and not isinstance(e.value, isotrace.GpuError)
    with pytest.raises(TypeError):
        isotrace.render("cornell", 8, 8, spp=1, device=1)
