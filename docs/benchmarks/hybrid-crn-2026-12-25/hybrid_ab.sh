#!/usr/bin/env bash
# The hybrid-run job before and after 75188a1, on one fresh default run's measurement cache.
#
#   bash hybrid_ab.sh RUN_DIR OLD_SRC NEW_SRC TAG
#
# RUN_DIR: a checkout that has run the default profile (its results/ and .venv); OLD_SRC,
# NEW_SRC: the `src` folders of the two versions (e.g. `git archive 75188a1~1 src | tar -x`).
# The job's command is the workflow's (snakemake -n -p), on a copy of the run's cache without
# the hybrid run's own segment, so both versions find what the job found in the run.  Prints
# the wall time; the job's hybrid_run.json says how many measurements it rendered.
set -euo pipefail
run=$1 old=$2 new=$3 tag=$4
cd "$run"
dry=$(.venv/bin/snakemake -n -p -f tradeoff_hybrid_run 2>/dev/null)
cmd=$(echo "$dry" | grep -o "bvhtune tradeoff hybrid-run.*" | head -1 | sed "s/ > .*$//; s/'//g")
for side in old new; do
  src=$old; [ "$side" = new ] && src=$new
  cache=$(mktemp -d)
  cp results/cache/segment-*.jsonl "$cache"/ && rm -f "$cache"/segment-tradeoff-hybrid*
  out=$(mktemp -d)
  args=$(echo "$cmd" | cut -d' ' -f2- | sed "s#--cache [^ ]*#--cache $cache#; s#--drift [^ ]*#--drift $out/drift.csv#; s#--out [^ ]*#--out $out#")
  t0=$(date +%s.%N)
  PYTHONPATH=$src .venv/bin/python -c "import sys; from bvhtune.cli.main import main; sys.argv=['bvhtune']+sys.argv[1:]; sys.exit(main())" $args > "$out/log.txt" 2>&1
  t1=$(date +%s.%N)
  echo "$tag $side $(echo "$t1 - $t0" | bc) s  $(python3 -c "import json,sys; d=json.load(open('$out/hybrid_run.json')); print('rendered', d['rendered'], 'of', d['measurements'])")  out $out"
done
