cd /work/main
for C in '{}' '{"branchingFactor": 4, "maxLeafSize": 4}' '{"branchingFactor": 8, "maxLeafSize": 4}'; do
  echo "=== bunny $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --mesh scenes/meshes/bunny.obj --subdivide 1 --config "$C" --repeats 9 --compact-json
  echo "=== car $C $(cat /proc/loadavg)"
  .venv/bin/bvhtune bench-trace --scene scenes/car.yaml --config "$C" --repeats 9 --compact-json
done
echo "=== render $(cat /proc/loadavg)"
.venv/bin/bvhtune bench-render --repeats 5 --compact-json
echo "=== done $(cat /proc/loadavg)"
