# Issue 12, 2026-12-20: the targets (traversal-targets.sh), then an A/B against the previous
# kernels (924f190).
cd "$(dirname "$0")/../.."
bash docs/benchmarks/traversal-targets.sh
echo "=== A/B against the previous kernels (924f190) $(cat /proc/loadavg)"
.venv/bin/python docs/benchmarks/traversal-ab-2026-12-20.py
echo "=== A/B done $(cat /proc/loadavg)"
