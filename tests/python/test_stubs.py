"""The type stubs (python/isotrace/_isotrace.pyi, and the package's annotated Python modules)
checked against the compiled module as installed, with mypy's stubtest: every function, class,
method, argument name, default and property the stubs declare must be there at run time, and the
other way round. Entries stubtest may not check are in stubtest-allowlist.txt, each with its reason."""

import importlib.util
import os
import pathlib
import subprocess
import sys

import pytest

import isotrace

ALLOWLIST = pathlib.Path(__file__).with_name("stubtest-allowlist.txt")


def test_stubs_match_the_compiled_module(tmp_path):
    if importlib.util.find_spec("mypy") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("mypy is not installed (scripts/test.sh installs it)")
        pytest.skip("mypy is not installed: pip install mypy")
    # run outside the repository, so that `isotrace` is the installed package, not ./python
    run = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "isotrace", "--allowlist", str(ALLOWLIST),
         "--mypy-config-file", str(tmp_path / "none.ini"), "--ignore-unused-allowlist"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, f"stubtest of {isotrace.__file__}:\n{run.stdout}\n{run.stderr}"
    assert "Success" in run.stdout, run.stdout
