# Issue 12, 2026-12-24: the measurement docs/bvh.md owed, taken while the machine was quiet
# (nothing else of ours running; the load average is printed before every run).  Same runs as
# traversal-2026-12-20.sh without its A/B: bench-trace on the bunny (subdivided once) and the
# car stand-in for Table 1's recommended tree (BVH2) and BVH4/BVH8 with leaves of at most 4
# (each record also holds the embree-like tree at the same width: kernel_ratio), then
# bench-render on every stand-in.  One thread each side, rounds interleaved, medians.
cd "$(dirname "$0")/../.."
for C in '{}' '{"branchingFactor": 4, "maxLeafSize": 4}' '{"branchingFactor": 8, "maxLeafSize": 4}'; do
  echo "=== bunny $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --mesh scenes/meshes/bunny.obj --subdivide 1 --config "$C" --repeats 9 --compact-json
  echo "=== car $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --scene scenes/car.yaml --config "$C" --repeats 9 --compact-json
done
echo "=== render $(cat /proc/loadavg)"
.venv/bin/bvhtune bench-render --repeats 5 --compact-json
echo "=== done $(cat /proc/loadavg)"
