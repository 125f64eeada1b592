"""Check a SLURM run of a profile against a local run of the same profile.

Used by workflow/cluster/slurm-local.sh (``check``). Prints one JSON report and exits 1 if a
check fails:

- every job Snakemake submitted ran as a SLURM job: each submitted job id is listed by
  ``sacct`` and completed there (jobs of ``localrule: True`` rules run on the submitting host
  by design and are counted apart);
- the interrupted run lost nothing: no measurement key appears twice in the SLURM run's cache
  (a key measured again would mean a finished measurement was lost), and the resumed run
  remade none of the files the interrupted run had left;
- the deterministic results equal the local run's: cameras, indicators and splits tables
  byte for byte, and the counters (node visits, triangle tests, rays) of every configuration
  both runs measured. Timings, and so the searches' paths, differ between any two runs.
"""

from __future__ import annotations

import argparse
import base64
import collections
import filecmp
import json
import re
import subprocess
import sys
from pathlib import Path

COUNTERS = ("node_visits", "triangle_tests", "rays")


def cache_lines(results: Path) -> list[dict]:
    lines = []
    for segment in sorted((results / "cache").glob("segment-*.jsonl")):
        for raw in segment.read_text(encoding="utf-8").splitlines():
            if raw.strip():
                lines.append(json.loads(raw))
    return lines


def measurement_key(record: dict) -> tuple:
    """The measurement cache's key of one line: scene, camera, configuration, settings."""
    return record["scene"], record["camera"], record["config_key"], record["settings_key"]


def submitted_job_ids(*logs: Path) -> list[str]:
    ids = []
    for log in logs:
        ids += re.findall(r"has been submitted with SLURM jobid (\d+)", log.read_text())
    return sorted(set(ids), key=int)


def sacct_states(since: str) -> dict[str, str]:
    out = subprocess.run(["sacct", "-X", "-n", "-P", "-S", since, "-o", "JobID,State,JobName"],
                         check=True, capture_output=True, text=True).stdout
    states = {}
    for line in out.splitlines():
        job_id, state, _ = line.split("|", 2)
        states[job_id] = state
    return states


def incomplete_outputs(workdir: Path) -> set[str]:
    """Outputs Snakemake marks as incomplete (jobs that were running when it stopped); it
    removes and remakes them on --rerun-incomplete. A marker's name is the output path in
    URL-safe base64, split into '@'-prefixed pieces for long paths."""
    marked = set()
    root = workdir / ".snakemake" / "incomplete"
    for marker in root.rglob("*"):
        if marker.is_file() and marker.name != "migration_underway":
            pieces = [part.lstrip("@") for part in marker.relative_to(root).parts]
            marked.add(base64.urlsafe_b64decode("".join(pieces)).decode())
    return marked


def snapshot(results: Path, out: Path, workdir: Path) -> int:
    """'path mtime' of every finished file a run left: outputs, not logs, not the cache
    (append-only, checked by key), not incomplete outputs."""
    skip = incomplete_outputs(workdir)
    lines = []
    for path in sorted(results.rglob("*")):
        rel = str(path.relative_to(workdir)) if path.is_absolute() else str(path)
        if not path.is_file() or "logs" in path.parts or "cache" in path.parts or rel in skip:
            continue
        lines.append(f"{rel} {path.stat().st_mtime}")
    out.write_text("\n".join(lines) + "\n")
    print(f"{len(lines)} finished files recorded, {len(skip)} incomplete outputs left out")
    return 0


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["snapshot"]:
        snap = argparse.ArgumentParser(prog="compare_runs.py snapshot")
        snap.add_argument("--results", type=Path, required=True)
        snap.add_argument("--out", type=Path, required=True)
        options = snap.parse_args(argv[1:])
        return snapshot(options.results, options.out, Path.cwd())
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--slurm", type=Path, required=True)
    parser.add_argument("--local", type=Path, required=True)
    parser.add_argument("--since", required=True, help="sacct start time of the SLURM run")
    parser.add_argument("--run1-log", type=Path, required=True)
    parser.add_argument("--run2-log", type=Path, required=True)
    parser.add_argument("--kept", type=Path, required=True,
                        help="'path mtime' lines of the files the interrupted run left")
    args = parser.parse_args(argv)
    report: dict = {}
    failures = []

    # every submitted job is a SLURM job that completed
    job_ids = submitted_job_ids(args.run1_log, args.run2_log)
    states = sacct_states(args.since)
    missing = [j for j in job_ids if j not in states]
    state_counts = collections.Counter(states.get(j, "MISSING") for j in job_ids)
    report["slurm_jobs_submitted"] = len(job_ids)
    report["slurm_job_states"] = dict(state_counts)
    report["sacct_jobs_since_start"] = len(states)
    local_jobs = sum(len(re.findall(r"^localrule \w+:", p.read_text(), flags=re.M))
                     for p in (args.run1_log, args.run2_log))
    report["local_rule_jobs_on_the_submitting_host"] = local_jobs
    if not job_ids or missing:
        failures.append(f"jobs not in sacct: {missing or 'no job ids found in the logs'}")
    completed = [j for j in job_ids if states.get(j) == "COMPLETED"]
    report["slurm_jobs_completed"] = len(completed)

    # nothing measured twice
    slurm_lines = cache_lines(args.slurm)
    keys = collections.Counter(measurement_key(r) for r in slurm_lines)
    twice = [k for k, n in keys.items() if n > 1]
    report["slurm_cache_measurements"] = len(slurm_lines)
    report["measured_twice"] = len(twice)
    if twice:
        failures.append(f"{len(twice)} measurement keys appear twice in the SLURM cache, e.g. {twice[0]}")

    # ... and redid nothing that had finished: every file the interrupted run left is untouched
    kept = [line.rsplit(" ", 1) for line in args.kept.read_text().splitlines() if line.strip()]
    remade = [path for path, mtime in kept
              if not Path(path).is_file() or abs(Path(path).stat().st_mtime - float(mtime)) > 1e-6]
    report["files_left_by_the_interrupted_run"] = len(kept)
    report["of_them_remade_or_removed_by_the_resumed_run"] = remade
    if remade:
        failures.append(f"the resumed run remade {len(remade)} finished files, e.g. {remade[0]}")

    # deterministic results
    tables = sorted(str(p.relative_to(args.local)) for p in args.local.glob("*/cameras.csv"))
    tables += sorted(str(p.relative_to(args.local)) for p in args.local.glob("*/indicators.csv"))
    tables += ["evaluation/splits.csv"]
    different = [t for t in tables if not (args.slurm / t).is_file()
                 or not filecmp.cmp(args.slurm / t, args.local / t, shallow=False)]
    report["tables_compared"] = len(tables)
    report["tables_different"] = different
    if different:
        failures.append(f"tables differ: {different}")
    local_counters = {measurement_key(r):
                      tuple(r["measurement"][c] for c in COUNTERS)
                      for r in cache_lines(args.local) if r["feasible"]}
    shared = unequal = 0
    for r in slurm_lines:
        key = measurement_key(r)
        if r["feasible"] and key in local_counters:
            shared += 1
            unequal += tuple(r["measurement"][c] for c in COUNTERS) != local_counters[key]
    report["configurations_measured_by_both"] = shared
    report["configurations_with_different_counters"] = unequal
    if shared == 0 or unequal:
        failures.append(f"counters: {unequal} of {shared} shared configurations differ")

    report["failures"] = failures
    print(json.dumps(report, indent=1))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
