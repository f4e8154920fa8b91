#!/usr/bin/env bash
# The randomized property-test search: runs the workspace tests RUNS times (default 10); the property
# tests draw a fresh random seed each run, where scripts/test.sh (and CI) replays one fixed seed.
# Each run prints its seed first (replay a failure with that PROPTEST_RNG_SEED); proptest saves the shrunk case under the
# test's `proptest-regressions/` folder; commit that file with the fix, so the case is replayed forever.
#     bash scripts/proptest-random.sh            # 10 runs
#     RUNS=50 bash scripts/proptest-random.sh
set -euo pipefail
cd "$(dirname "$0")/.."
unset PROPTEST_RNG_SEED
cargo test --workspace --exclude isotrace-py --no-run --quiet
for run in $(seq "${RUNS:-10}"); do
  seed=$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')
  echo "== run $run of ${RUNS:-10}: PROPTEST_RNG_SEED=$seed"
  PROPTEST_RNG_SEED=$seed cargo test --workspace --exclude isotrace-py --quiet
done
