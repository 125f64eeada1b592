#!/usr/bin/env bash
# bench-render on every stand-in (128x128, 1 spp, 3 bounces, one thread; Table 1's `{}` unless
# CFG is set), ROUNDS rounds, each round three processes in turn:
#   v0: as shipped; v1: with the LLVM option OPT; v2: as shipped again (the control).
# Each variant compiles into its own numba cache (NUMBA_CACHE_DIR): numba's cache key does
# not include LLVM options.  Run once first to fill the caches (compilation is not timed by
# bench-render, but a first run per cache pays it).  Summarise with summarise.py TAG.
# Example: OPT=-x86-cmov-converter=false TAG=off bash ab.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
CFG=${CFG:-'{}'}
TAG=${TAG:?set TAG}
OPT=${OPT:?set OPT, e.g. -x86-cmov-converter=false}
ROUNDS=${ROUNDS:-6}
OUT=${OUT:-/tmp/cmov-ab}
mkdir -p "$OUT"
HERE=docs/benchmarks/cmov-2026-12-25
for r in $(seq 1 "$ROUNDS"); do
  for v in 0 1 2; do
    if [ "$v" = 1 ]; then export LLVMOPT="$OPT"; else unset LLVMOPT; fi
    NUMBA_CACHE_DIR="$OUT/${TAG}_cache$v" .venv/bin/python "$HERE/run_with_llvm_option.py" \
      bench-render --repeats 5 --compact-json --config "$CFG" > "$OUT/${TAG}_r${r}_v${v}.json"
  done
done
