#!/usr/bin/env bash
# Makes sure a Vulkan adapter exists for the GPU tests: where none is found and the user is root
# with apt-get, installs Debian's software Vulkan driver (mesa-vulkan-drivers: lavapipe, a GPU
# that runs on the CPU); elsewhere it says that the GPU tests will skip, and fails under CI=true,
# where they must run. Finds adapters the way the renderer does: through `isotrace devices`.
set -euo pipefail
cd "$(dirname "$0")/.."

has_vulkan_icd() {
  for f in /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json; do
    [ -e "$f" ] && return 0
  done
  return 1
}

if ! has_vulkan_icd; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== GPU: no Vulkan driver; installing mesa-vulkan-drivers (lavapipe)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q mesa-vulkan-drivers >/dev/null ||
      { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q mesa-vulkan-drivers >/dev/null; }
  fi
fi
cargo build --quiet -p isotrace-cli
if devices=$(./target/debug/isotrace devices 2>/dev/null); then
  echo "== GPU: the tests run on:"
  echo "$devices" | sed 's/^/   /'
elif [ "${CI:-}" = true ]; then
  echo "error: CI=true and no GPU adapter: the GPU tests must run (install mesa-vulkan-drivers)" >&2
  exit 1
else
  echo "== GPU: SKIPPING the GPU tests: no adapter (install mesa-vulkan-drivers, Debian's lavapipe)"
fi
