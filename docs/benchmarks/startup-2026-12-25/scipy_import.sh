# Usage: bash scipy_import.sh   (from anywhere; makes a throw-away venv in a temp folder)
# The import of scipy.stats.qmc (what the search's Latin hypercube needs) per scipy version,
# with the .pyc files compiled at install (as the README's install does), three times each.
set -euo pipefail
D=$(mktemp -d)
python3 -m venv "$D/venv"
"$D/venv/bin/pip" install -q uv
for v in 1.15.3 1.16.2 1.17.1; do
  "$D/venv/bin/uv" pip install -q -p "$D/venv" --compile-bytecode "scipy==$v"
  for i in 1 2 3; do
    "$D/venv/bin/python" -c "import time, numpy; t = time.perf_counter(); from scipy.stats import qmc; print('scipy $v', round(time.perf_counter() - t, 3))"
  done
done
rm -rf "$D"
