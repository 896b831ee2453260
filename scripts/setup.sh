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
case "${1:-}" in
  dev) reqs=(-r requirements-dev.txt -r requirements-cluster.txt -r requirements-notebooks.txt) ;;
  notebooks) reqs=(-r requirements-notebooks.txt) ;;
  cluster) reqs=(-r requirements-cluster.txt) ;;
  *) reqs=(-r requirements.txt) ;;
esac
# uv installs the same pinned requirements as pip would, downloading in parallel: a fresh
# set-up in a fraction of the time. Where uv cannot be had or fails, pip does it. Both leave
# the packages compiled to bytecode, as pip does by default: with PYTHONDONTWRITEBYTECODE set,
# every new process (a CLI run, a worker, a notebook kernel) would otherwise compile them again.
if [ -n "${PIP_CERT:-}" ]; then export SSL_CERT_FILE="$PIP_CERT" UV_NATIVE_TLS=1; fi
if .venv/bin/python -m pip install --quiet uv==0.13.15 && [ -x .venv/bin/uv ] \
    && .venv/bin/uv pip install --quiet --compile-bytecode --python .venv/bin/python "${reqs[@]}"; then
  :
else
  echo "note: uv was not available; installing with pip" >&2
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet "${reqs[@]}"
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
# and the project's own modules, for the same reason (quietly; a file that does not compile
# fails at its import with the real error)
.venv/bin/python -m compileall -q -j 0 core app >/dev/null 2>&1 || true
# the compiled kernels (numba, cached beside their modules), once here: a new machine would
# otherwise compile them during its first plan (about 12 s, a third of the app's default
# budget). A bin-picking plan runs every kernel; quietly, as a failure shows in the first run.
# Caches of another version of the code go first: numba checks a kernel's own file for
# changes, not those of the kernels it calls from other modules, so after an update it could
# run a stale one. The sources the caches were built from are stamped in .venv.
stamp=$(find core -name '*.py' -print0 | sort -z | xargs -0 cat | sha1sum | cut -d' ' -f1)
if [ "$(cat .venv/.kernels-built-from 2>/dev/null)" != "$stamp" ]; then
  find core app -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -delete 2>/dev/null || true
  warm=$(mktemp -d)
  .venv/bin/python -m core solve bin-2 --method greedy --no-baselines --no-png --no-ros2 --no-schedule -q \
    --out "$warm" >/dev/null 2>&1 && echo "$stamp" > .venv/.kernels-built-from
  rm -rf "$warm"
fi
