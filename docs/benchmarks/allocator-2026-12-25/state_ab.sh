#!/usr/bin/env bash
# usage: state_ab.sh RUN_DIR OLD_PYTHON NEW_PYTHON ROUNDS OUT.jsonl
# RUN_DIR: a finished default run (its scenes/, results/<scene>/cameras.csv, results/tune/).
# Alternates the two interpreters (each with its own checkout of bvhtune installed), one
# process per round and version, on the car and on sponza, nothing else running.
set -euo pipefail
run=$1 old=$2 new=$3 rounds=$4 out=$5
here="$(cd "$(dirname "$0")" && pwd)"
out="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"
cd "$run"
: > "$out"
for r in $(seq "$rounds"); do
  for scene in car sponza; do
    for version in old new; do
      py=$old; [ "$version" = new ] && py=$new
      line=$("$py" "$here/state.py" "scenes/$scene.yaml" "results/$scene/cameras.csv" \
             "results/tune/$scene" 12)
      echo "{\"round\": $r, \"scene\": \"$scene\", \"version\": \"$version\", \"data\": $line}" >> "$out"
    done
  done
done
