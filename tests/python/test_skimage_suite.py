"""scikit-image's OWN marching-cubes tests (skimage/measure/tests/test_marching_cubes.py), run with
`isotrace.marching_cubes` in place of `skimage.measure.marching_cubes`.

The file is scikit-image's, not copied into this repository: it is read from the installed
scikit-image when that ships its tests, else from a cache folder, else taken from the wheel of the
newest scikit-image that ships them (fetched with pip into the cache, once). Outside CI, a machine
that cannot fetch it skips these tests, saying why; in CI (CI=true) that is a failure.
"""

import importlib.util
import os
import pathlib
import subprocess
import sys
import tempfile
import types
import zipfile

import pytest

import isotrace

MEMBER = "skimage/measure/tests/test_marching_cubes.py"
# the newest release whose wheels still carry the package's tests (later ones keep them out)
SHIPPING_TESTS = "scikit-image==0.25.2"
# scikit-image's eight tests, by name: all of them must be found and run
EXPECTED = {
    "test_marching_cubes_isotropic",
    "test_marching_cubes_anisotropic",
    "test_invalid_input",
    "test_both_algs_same_result_ellipse",
    "test_both_algs_same_result_donut",
    "test_masked_marching_cubes",
    "test_masked_marching_cubes_empty",
    "test_masked_marching_cubes_all_true",
}


def cache_dir() -> pathlib.Path:
    if os.environ.get("ISOTRACE_SKIMAGE_TESTS"):
        return pathlib.Path(os.environ["ISOTRACE_SKIMAGE_TESTS"])
    return pathlib.Path(os.environ.get("XDG_CACHE_HOME", pathlib.Path.home() / ".cache")) / "isotrace" / "skimage-tests"


def find_source():
    """(text, where it came from) of scikit-image's test file, or (None, why not)."""
    spec = importlib.util.find_spec("skimage")
    if spec is not None and spec.origin:
        installed = pathlib.Path(spec.origin).parent / "measure" / "tests" / "test_marching_cubes.py"
        if installed.is_file():
            return installed.read_text(), str(installed)
    cached = cache_dir() / "test_marching_cubes.py"
    if cached.is_file():
        return cached.read_text(), str(cached)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            subprocess.run(
                [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check", "--no-deps",
                 "--only-binary", ":all:", "--dest", tmp, SHIPPING_TESTS],
                check=True, capture_output=True, timeout=300,
            )  # fmt: skip
        except (subprocess.SubprocessError, OSError) as e:
            detail = getattr(e, "stderr", b"") or b""
            return None, f"could not fetch {SHIPPING_TESTS} with pip: {e} {detail.decode(errors='replace')[-300:]}"
        wheel = next(pathlib.Path(tmp).glob("*.whl"))
        text = zipfile.ZipFile(wheel).read(MEMBER).decode()
    cached.parent.mkdir(parents=True, exist_ok=True)
    cached.write_text(text)
    return text, f"{SHIPPING_TESTS} ({cached})"


def load_suite():
    text, where = find_source()
    if text is None:
        return None, where
    original = "from skimage.measure import marching_cubes, mesh_surface_area"
    assert original in text, f"scikit-image's test file no longer imports {original!r}: {where}"
    module = types.ModuleType("skimage_test_marching_cubes")
    module.__file__ = where
    exec(compile(text, where, "exec"), module.__dict__)
    # the substitution: every test calls the name it imported, now isotrace's
    module.marching_cubes = isotrace.marching_cubes
    return module, where


SUITE, WHERE = load_suite()


def test_the_suite_is_there_with_all_its_tests():
    if SUITE is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"scikit-image's test_marching_cubes.py is not available: {WHERE}")
        pytest.skip(f"scikit-image's test_marching_cubes.py is not available: {WHERE}")
    found = {name for name in vars(SUITE) if name.startswith("test_")}
    assert found == EXPECTED, f"{WHERE}: {sorted(found ^ EXPECTED)}"
    assert SUITE.marching_cubes is isotrace.marching_cubes


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_scikit_image_own_test(name):
    if SUITE is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"scikit-image's test_marching_cubes.py is not available: {WHERE}")
        pytest.skip(f"scikit-image's test_marching_cubes.py is not available: {WHERE}")
    getattr(SUITE, name)()
