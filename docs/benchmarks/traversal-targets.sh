# Issue 12's targets, measured: bench-trace on the bunny (subdivided once) and the car stand-in
# for Table 1's recommended tree (BVH2) and BVH4/BVH8 with leaves of at most 4 (each record also
# holds the embree-like tree at the same width: kernel_ratio), then bench-render on every
# stand-in, on Table 1's recommended tree and on an embree-like BVH8.  One thread each side,
# rounds interleaved, medians; the load average is printed before every run (the machine is
# shared: only the same-run ratios are comparable).
# The runs of 2026-12-15, 2026-12-20 (before its A/B) and 2026-12-24 are this script's output.
cd "$(dirname "$0")/../.."
for C in '{}' '{"branchingFactor": 4, "maxLeafSize": 4}' '{"branchingFactor": 8, "maxLeafSize": 4}'; do
  echo "=== bunny $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --mesh scenes/meshes/bunny.obj --subdivide 1 --config "$C" --repeats 9 --compact-json
  echo "=== car $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --scene scenes/car.yaml --config "$C" --repeats 9 --compact-json
done
echo "=== render $(cat /proc/loadavg)"
.venv/bin/bvhtune bench-render --repeats 5 --compact-json
# the same frames on an Embree-like tree (BVH8, leaves of about four triangles, as Embree's own
# scene builder makes): separates the renderer's speed from Table 1's tree (since 2026-12-25)
echo "=== render embree-like BVH8 $(cat /proc/loadavg)"
.venv/bin/bvhtune bench-render --repeats 5 --compact-json \
  --config '{"branchingFactor": 8, "sahBlockSize": 4, "minLeafSize": 4, "maxLeafSize": 16}'
echo "=== done $(cat /proc/loadavg)"
