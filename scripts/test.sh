#!/usr/bin/env bash
# Checks and tests everything: the gates (rustfmt, clippy with warnings denied, rustdoc with warnings
# denied, so broken intra-doc links fail), the Rust workspace (unit, property, integration and doc
# tests), then the Python package, installed with `pip install .` into .venv, and its pytest suite.
# Needs only Rust (cargo) and Python 3.9+; installs maturin, numpy, pytest, scikit-image (the reference
# isotrace.marching_cubes is tested against) and trimesh (for Mesh.to_trimesh) into .venv itself.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
export PATH="$PWD/.venv/bin:$PATH"   # maturin, for pip install .
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv"
  "$PYTHON" -m venv .venv
fi
echo "== installing the Python build and test tools into .venv"
.venv/bin/python -m pip install --quiet --disable-pip-version-check "maturin>=1.7,<2" "numpy>=1.21" "pytest>=7" "scikit-image>=0.19" "trimesh>=4"

echo "== gates: cargo fmt --check"
cargo fmt --all --check
echo "== gates: cargo clippy (warnings denied)"
cargo clippy --workspace --all-targets -- -D warnings
echo "== gates: cargo doc (warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

echo "== Rust: cargo test (workspace)"
# Property tests replay one fixed seed here, so a run fails only for a reason; the randomized,
# longer search is scripts/proptest-random.sh.
export PROPTEST_RNG_SEED=${PROPTEST_RNG_SEED:-1524}
cargo test --workspace --exclude isotrace-py

echo "== Python: pip install . (maturin, release build)"
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps .

echo "== Python: pytest"
# Run from the tests folder so `import isotrace` finds the installed package, not ./python.
(cd tests/python && ../../.venv/bin/python -m pytest -q -p no:cacheprovider .)
