#!/usr/bin/env bash
# Runs every fuzz target of fuzz/ (cargo-fuzz, libFuzzer; see fuzz/README.md) for FUZZ_SECONDS
# each, two at a time, each from a copy of its committed seed corpus in a temporary folder (the
# repository is left as it was). Exits non-zero when a target crashed, aborted, leaked, ran out of
# memory, broke its allocation bound or ran past its time bound, naming the target and printing
# the input that did it, as hex and as the path of its copy.
#
# Installs cargo-fuzz if it is missing (`cargo install cargo-fuzz --locked`: about 2.5 minutes on
# two cores). libFuzzer needs nightly Rust for sanitizers; without a nightly toolchain the targets
# are built on stable with `--sanitizer none`. The default is `none` on either toolchain: the
# readers are safe Rust, which the address sanitizer has little to add to, and on two cores it
# costs about half the executions (fuzz/README.md has the measurements); FUZZ_SANITIZER=address
# asks for it (nightly only).
#
#   FUZZ_SECONDS=60      seconds per target (default 60)
#   FUZZ_JOBS=2          targets at a time (default 2, one per core)
#   FUZZ_TARGETS="a b"   which targets (default: all of fuzz/fuzz_targets/)
#   FUZZ_SANITIZER=none  or address (nightly)
#   FUZZ_WORK=DIR        keep the working corpora, logs and crashes in DIR (default: a temporary
#                        folder, removed when every target passed, kept when one failed)
set -euo pipefail
cd "$(dirname "$0")/.."

FUZZ_SECONDS=${FUZZ_SECONDS:-60}
FUZZ_JOBS=${FUZZ_JOBS:-2}
FUZZ_SANITIZER=${FUZZ_SANITIZER:-none}
if [ -z "${FUZZ_TARGETS:-}" ]; then
  FUZZ_TARGETS=$(cd fuzz/fuzz_targets && ls ./*.rs | sed 's|^\./||; s|\.rs$||' | tr '\n' ' ')
fi

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== fuzz: installing cargo-fuzz"
  cargo install cargo-fuzz --locked
fi
toolchain=()
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
  toolchain=(+nightly)
elif [ "$FUZZ_SANITIZER" != none ]; then
  echo "== fuzz: no nightly toolchain, so no sanitizer: building with --sanitizer none"
  FUZZ_SANITIZER=none
fi

echo "== fuzz: building the targets (${toolchain[*]:-stable}, sanitizer $FUZZ_SANITIZER)"
(cd fuzz && cargo "${toolchain[@]}" fuzz build --sanitizer "$FUZZ_SANITIZER")
bin=fuzz/target/x86_64-unknown-linux-gnu/release

if [ -n "${FUZZ_WORK:-}" ]; then
  work=$FUZZ_WORK
  mkdir -p "$work"
  keep=1
else
  work=$(mktemp -d "${TMPDIR:-/tmp}/isotrace-fuzz.XXXXXX")
  keep=0
fi

# per-target libFuzzer options: the time bound of one input, the longest input, the dictionary
options() {
  local target=$1
  # one input takes milliseconds; the bound is far above that, so that a loaded machine does not
  # report a slow input as a hang, and far below anything a user would wait for
  local timeout=10 max_len=4096 dict=
  case $target in
    scene) timeout=30 max_len=16384 dict=scene ;;
    animation) timeout=30 ;;
    ply_*) dict=ply ;;
    stl_*) dict=stl ;;
    obj | glb | npy | checkpoint) dict=$target ;;
  esac
  echo "-timeout=$timeout -max_len=$max_len -rss_limit_mb=2048 -malloc_limit_mb=1024"
  [ -n "$dict" ] && echo "-dict=fuzz/dict/$dict.dict"
  return 0
}

run_target() {
  local target=$1 dir=$work/$1
  mkdir -p "$dir/corpus" "$dir/crashes"
  cp fuzz/corpus/"$target"/seed-* "$dir/corpus/"
  local status=0
  # shellcheck disable=SC2046 # the options are words
  "$bin/$target" "$dir/corpus" $(options "$target") -max_total_time="$FUZZ_SECONDS" \
    -artifact_prefix="$dir/crashes/" -print_final_stats=1 >"$dir/log" 2>&1 || status=$?
  echo "$status" >"$dir/rc"
}

echo "== fuzz: $FUZZ_SECONDS s per target, $FUZZ_JOBS at a time, in $work"
start=$SECONDS
for target in $FUZZ_TARGETS; do
  if [ ! -x "$bin/$target" ]; then
    echo "error: no fuzz target $target (fuzz/fuzz_targets/$target.rs)" >&2
    exit 2
  fi
  while [ "$(jobs -rp | wc -l)" -ge "$FUZZ_JOBS" ]; do
    wait -n || true
  done
  run_target "$target" &
done
wait

stat() { sed -n "s/^stat::$2: *//p" "$work/$1/log" | tail -n 1; }
failed=()
printf '%-12s %8s %12s %10s %8s %s\n' target seconds executions exec/s corpus result
for target in $FUZZ_TARGETS; do
  result=ok
  status=$(cat "$work/$target/rc" 2>/dev/null || echo "no exit status")
  if [ "$status" != 0 ]; then
    result="FAILED (exit $status)"
    failed+=("$target")
  fi
  printf '%-12s %8s %12s %10s %8s %s\n' "$target" "$FUZZ_SECONDS" "$(stat "$target" number_of_executed_units)" \
    "$(stat "$target" average_exec_per_sec)" "$(find "$work/$target/corpus" -type f | wc -l)" "$result"
done
echo "== fuzz: $((SECONDS - start)) s of fuzzing"

if [ ${#failed[@]} -gt 0 ]; then
  for target in "${failed[@]}"; do
    echo
    echo "== fuzz target $target failed; the end of its log ($work/$target/log):"
    tail -n 40 "$work/$target/log"
    for input in "$work/$target"/crashes/*; do
      [ -e "$input" ] || continue
      echo "-- the input: $input ($(wc -c <"$input") bytes; the first 1024 as hex)"
      head -c 1024 "$input" | od -A x -t x1z -v
      echo "-- replay it: fuzz/target/x86_64-unknown-linux-gnu/release/$target $input"
    done
  done
  echo
  echo "error: fuzz targets failed: ${failed[*]} (logs, corpora and inputs kept in $work)" >&2
  exit 1
fi
[ "$keep" = 1 ] || rm -rf "$work"
