"""isotrace.render: the Cornell box as a float32 (H, W, 3) linear image, row 0 at the top."""

import os

import numpy as np
import pytest

import isotrace

REFERENCE = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data", "cornell_ref_256_box_8192spp.npy")


def test_render_returns_a_linear_float_image_with_the_light_at_the_top():
    img = isotrace.render("cornell", width=64, height=48, spp=4)
    assert img.shape == (48, 64, 3) and img.dtype == np.float32
    assert np.isfinite(img).all() and (img >= 0).all()
    # the light is near the top edge: the brightest pixel is in the top fifth
    row = np.unravel_index(np.argmax(img.sum(axis=2)), img.shape[:2])[0]
    assert row < 48 // 5
    # the field of view spans the height: the box fills the middle 48 columns, black beside it;
    # the red wall is on the left, the green one on the right
    mid = img[20:28].mean(axis=0)
    assert mid[:6].max() == 0 and mid[-6:].max() == 0
    assert mid[9:14, 0].mean() > 3 * mid[9:14, 1].mean()
    assert mid[50:55, 1].mean() > 1.5 * mid[50:55, 0].mean()


def test_the_same_seed_gives_the_same_image():
    a = isotrace.render("cornell", 32, 32, spp=2, seed=4)
    b = isotrace.render("cornell", 32, 32, spp=2, seed=4)
    c = isotrace.render("cornell", 32, 32, spp=2, seed=5)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_integrators_and_depths():
    emit_only = isotrace.render("cornell", 32, 32, spp=1, max_depth=1)
    # depth 1 sees only the light: everything else is black
    assert (emit_only.sum(axis=2) > 0).mean() < 0.05
    normals = isotrace.render("cornell", 32, 32, spp=1, integrator="normals")
    assert normals.max() <= 1.0 and normals.min() >= 0.0
    unlimited = isotrace.render("cornell", 16, 16, spp=2, max_depth=None)
    assert np.isfinite(unlimited).all()


def test_cornell_is_close_to_mitsubas_reference():
    if not os.path.exists(REFERENCE):
        if os.environ.get("CI") == "true":
            pytest.fail(f"{REFERENCE} is absent, and CI=true: the shared test data must sit beside the checkout")
        pytest.skip("the shared Mitsuba reference is absent (the shared test data sits beside the checkout)")
    ref = np.load(REFERENCE)
    img = isotrace.render("cornell", 256, 256, spp=16)
    rmse = float(np.sqrt(np.mean((img - ref) ** 2)))
    assert rmse < 0.04, rmse


def test_bad_arguments_are_value_errors():
    with pytest.raises(ValueError, match="no built-in render scene"):
        isotrace.render("nowhere")
    with pytest.raises(ValueError, match="integrator"):
        isotrace.render("cornell", integrator="magic")
    with pytest.raises(ValueError, match="at least 1"):
        isotrace.render("cornell", spp=0)
    with pytest.raises(ValueError, match="pixels"):
        isotrace.render("cornell", width=100000, height=100000)


SCENE = """
[nodes.ball]
type = "sphere"
radius = 1

[render]
camera = { eye = [0, 0, 5], target = [0, 0, 0] }

[[render.objects]]
shape = "field"
material = { type = "diffuse", reflectance = [0.9, 0.2, 0.2] }

[[render.objects]]
shape = "rectangle"
rotate = [90, 0, 0]
translate = [0, 3, 2]
emission = [10, 10, 10]
"""


def test_a_scene_file_or_a_loaded_scene_with_a_render_section(tmp_path):
    path = tmp_path / "ball.toml"
    path.write_text(SCENE)
    a = isotrace.render(str(path), 24, 24, spp=2)
    b = isotrace.render(isotrace.parse_scene(SCENE), 24, 24, spp=2)
    assert np.array_equal(a, b)
    # the red ball is lit from above: red dominates in its upper half
    top = a[6:12, 8:16]
    assert top[..., 0].mean() > 2 * top[..., 1].mean() > 0
    with pytest.raises(ValueError, match="no \\[render\\] section"):
        isotrace.render(isotrace.builtin_scene("csg-part"))
    with pytest.raises(ValueError, match="did you mean"):
        isotrace.parse_scene(SCENE.replace('"field"', '"feild"'))
    with pytest.raises(ValueError, match="no such file"):
        isotrace.render(str(tmp_path / "nothing.toml"))


def test_render_with_stats_returns_the_same_image_and_its_counts():
    plain = isotrace.render("cornell", 24, 16, spp=3, seed=2)
    result = isotrace.render_with_stats("cornell", 24, 16, spp=3, seed=2)
    assert isinstance(result, isotrace.RenderResult)
    np.testing.assert_array_equal(result.image, plain)
    assert result.samples == 24 * 16 * 3
    # every sample traces its camera ray, and most bounce and cast shadow rays
    assert result.rays > 2 * result.samples
    assert result.seconds > 0
    assert "samples=1152" in repr(result)
