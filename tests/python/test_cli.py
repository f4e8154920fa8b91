"""The `isotrace` command that the wheel installs: the Rust command line (crates/isotrace-cli),
run by the compiled core through isotrace._cli:main."""

import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig

import pytest

import isotrace
from isotrace import _cli


def command():
    """The installed console script beside this interpreter, or on PATH."""
    scripts = pathlib.Path(sysconfig.get_path("scripts"))
    found = next((str(p) for p in (scripts / "isotrace", scripts / "isotrace.exe") if p.exists()), None)
    found = found or shutil.which("isotrace")
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no `isotrace` console script: the package was installed without its entry points")
        pytest.skip("no `isotrace` console script installed")
    return found


def test_help_and_version_from_the_console_script():
    run = subprocess.run([command(), "--help"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("isotrace: the command-line interface") and "Usage: isotrace <COMMAND>" in run.stdout
    for sub in ("mesh", "render", "check-mesh", "scenes"):
        assert f"  {sub}" in run.stdout, sub
    version = subprocess.run([command(), "--version"], capture_output=True, text=True, timeout=60)
    assert version.returncode == 0 and version.stdout.strip() == f"isotrace {isotrace.__version__}"


def test_a_real_command_meshes_a_scene_and_checks_it(tmp_path):
    out = tmp_path / "two-metaballs.ply"
    run = subprocess.run(
        [command(), "mesh", "two-metaballs", "-o", str(out), "--resolution", "24"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert run.returncode == 0, run.stderr
    mesh = isotrace.Mesh.load(out)
    assert len(mesh) > 500 and mesh.is_watertight()
    check = subprocess.run([command(), "check-mesh", str(out)], capture_output=True, text=True, timeout=60)
    assert check.returncode == 0 and "watertight" in check.stdout, check.stdout + check.stderr


def test_mistakes_exit_with_status_2_or_1_and_do_not_end_the_interpreter(tmp_path, capfd):
    # in-process: clap's refusal returns 2 instead of exiting the interpreter
    assert _cli.main(["isotrace", "no-such-command"]) == 2
    assert "no-such-command" in capfd.readouterr().err
    # a command that fails returns 1 with one error line
    assert _cli.main(["isotrace", "check-mesh", str(tmp_path / "missing.ply")]) == 1
    assert capfd.readouterr().err.startswith("error: ")
    run = subprocess.run([command(), "mesh", "no-such-scene", "-o", "x.ply"], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 1 and run.stderr.startswith("error: ")
    assert not (tmp_path / "x.ply").exists()
    # python -m isotrace._cli is the same command
    run = subprocess.run([sys.executable, "-m", "isotrace._cli", "scenes"], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0 and "two-metaballs" in run.stdout
