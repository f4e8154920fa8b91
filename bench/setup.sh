#!/usr/bin/env bash
# Installs the benchmark anchors into .venv (after scripts/test.sh made it and installed isotrace):
# scikit-image, PyMCubes, VTK (Flying Edges), trimesh, embreex and Mitsuba 3, all from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || { echo "run bash scripts/test.sh first (it makes .venv and installs isotrace)"; exit 1; }
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r bench/requirements-anchors.txt
