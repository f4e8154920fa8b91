#!/usr/bin/env bash
# Builds the isotrace wheel as users install it (`pip install isotrace`): one abi3 wheel (every
# CPython from 3.9) built by maturin in release mode into dist/, with the manylinux tag that the
# compiled module's symbol versions allow, then checked with auditwheel: `auditwheel show` must
# find the wheel consistent with its own tag, and `auditwheel repair --plat TAG` must accept that
# tag (the extension links nothing outside the manylinux policy, so nothing is grafted in).
#
# Usage: scripts/build-wheel.sh           (prints the wheel's path as its last line)
# Needs: cargo, and a Python with pip; the tools (maturin, auditwheel, patchelf) go into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check "maturin>=1.7,<2" "auditwheel>=6" "patchelf>=0.17"
export PATH="$PWD/.venv/bin:$PATH"

rm -rf dist
echo "== wheel: maturin build --release (abi3)" >&2
# --compatibility manylinux_2_28 is not forced: maturin picks the lowest manylinux tag the
# symbols allow and refuses to tag a wheel that would break the policy (its own audit is on)
maturin build --release --out dist --auditwheel check >&2
wheel=$(ls dist/isotrace-*.whl)
case "$wheel" in
  *-cp39-abi3-manylinux*) ;;
  *) echo "error: $wheel is not an abi3 manylinux wheel" >&2; exit 1 ;;
esac
tag=$(basename "$wheel" .whl | sed 's/.*-abi3-//; s/\..*//')

echo "== wheel: auditwheel show" >&2
shown=$(auditwheel show "$wheel")
echo "$shown" >&2
if ! echo "$shown" | tr -s ' \n' ' ' | grep -q "consistent with the following platform tag: \"$tag\""; then
  echo "error: auditwheel does not find $wheel consistent with its tag $tag" >&2
  exit 1
fi
echo "== wheel: auditwheel repair --plat $tag (must accept the tag)" >&2
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
auditwheel repair --plat "$tag" --wheel-dir "$scratch" "$wheel" >&2
echo "$wheel"
