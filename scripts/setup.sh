#!/usr/bin/env bash
# Create .venv and install the pinned requirements: "dev" adds the test tools, Ray and the
# notebook tools; "cluster" adds Ray only (for `solve --ray` on a cluster machine);
# "notebooks" adds JupyterLab and the notebook tools only.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
if [ "${1:-}" = "dev" ]; then
  .venv/bin/python -m pip install --quiet -r requirements-dev.txt -r requirements-cluster.txt \
    -r requirements-notebooks.txt
elif [ "${1:-}" = "notebooks" ]; then
  .venv/bin/python -m pip install --quiet -r requirements-notebooks.txt
elif [ "${1:-}" = "cluster" ]; then
  .venv/bin/python -m pip install --quiet -r requirements-cluster.txt
else
  .venv/bin/python -m pip install --quiet -r requirements.txt
fi
# a headless browser for plotly's PNG export (and, later, the app's browser tests): Debian's
# chromium, when this machine has apt and we may use it; without it everything else still works
if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  if ! (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null 2>&1; then
    echo "note: could not install chromium; makespan.png will not be written" >&2
  fi
fi
# the project itself, editable, so `import core` works from examples and notebooks anywhere
log=$(mktemp)
if ! .venv/bin/python -m pip install --quiet --no-deps -e . >"$log" 2>&1; then
  cat "$log"; exit 1
fi
rm -f "$log"
