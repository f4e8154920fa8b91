#!/usr/bin/env bash
# Checks and tests everything: the gates (rustfmt, clippy with warnings denied, rustdoc with warnings
# denied, so broken intra-doc links fail), the Rust workspace (unit, property, integration and doc
# tests), then the Python package as users get it: the abi3 wheel built once by
# scripts/build-wheel.sh (checked with auditwheel), installed into a fresh virtual environment with
# no cargo on PATH, and the pytest suite run against it (stubtest included).
# Needs only Rust (cargo) and Python 3.9+; installs maturin and auditwheel into .venv, and numpy,
# pytest, Hypothesis (the hostile-input property tests), scikit-image (the reference
# isotrace.marching_cubes is tested against, and whose own marching-cubes tests run against it),
# trimesh (for Mesh.to_trimesh) and mypy (stubtest) into the fresh environment. Last, the fuzz
# targets of fuzz/ for FUZZ_SECONDS each (scripts/fuzz.sh; 0 skips them). The GPU tests run on
# whatever Vulkan adapter there is; scripts/gpu-driver.sh installs lavapipe (mesa-vulkan-drivers)
# where there is none and the user is root.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv"
  "$PYTHON" -m venv .venv
fi
# the Python test tools, installed into the fresh environment the wheel is tested in
PY_TEST_TOOLS=("numpy>=1.21" "pytest>=7" "hypothesis>=6.100" "scikit-image>=0.19" "trimesh>=4" "mypy>=1.10")

echo "== gates: cargo fmt --check"
cargo fmt --all --check
echo "== gates: cargo clippy (warnings denied)"
cargo clippy --workspace --all-targets -- -D warnings
echo "== gates: cargo doc (warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

# a Vulkan adapter for the GPU tests (lavapipe where there is no GPU; scripts/gpu-driver.sh)
bash scripts/gpu-driver.sh

echo "== Rust: cargo test (workspace)"
# Property tests replay one fixed seed here, so a run fails only for a reason; the randomized,
# longer search is scripts/proptest-random.sh.
export PROPTEST_RNG_SEED=${PROPTEST_RNG_SEED:-1524}
cargo test --workspace --exclude isotrace-py

echo "== Python: the wheel (scripts/build-wheel.sh: maturin, release, auditwheel)"
wheel=$(bash scripts/build-wheel.sh | tail -n 1)

echo "== Python: a fresh virtual environment with $wheel, no cargo on PATH"
# PATH without cargo (nor .venv, which holds maturin): nothing can build from source there
no_cargo_path=$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e '/\.cargo/' -e "^$PWD/\.venv/bin\$" | paste -sd: -)
fresh="$PWD/target/wheel-venv"
rm -rf "$fresh"
env PATH="$no_cargo_path" "$PYTHON" -m venv "$fresh"
run_fresh() { env PATH="$fresh/bin:$no_cargo_path" VIRTUAL_ENV="$fresh" "$@"; }
if run_fresh sh -c 'command -v cargo' >/dev/null; then
  echo "error: cargo is still on PATH for the wheel test: $(run_fresh sh -c 'command -v cargo')" >&2
  exit 1
fi
run_fresh "$fresh/bin/python" -m pip install --quiet --disable-pip-version-check --only-binary :all: "$wheel" "${PY_TEST_TOOLS[@]}"

echo "== Python: pytest (against the installed wheel)"
# Run from the tests folder so `import isotrace` finds the installed package, not ./python.
(cd tests/python && run_fresh "$fresh/bin/python" -m pytest -q -p no:cacheprovider .)

# The fuzz targets (fuzz/, see fuzz/README.md): each for FUZZ_SECONDS (default 60), two at a time;
# FUZZ_SECONDS=0 skips them.
if [ "${FUZZ_SECONDS:-60}" != 0 ]; then
  echo "== fuzz: every target for ${FUZZ_SECONDS:-60} s (scripts/fuzz.sh)"
  bash scripts/fuzz.sh
fi
