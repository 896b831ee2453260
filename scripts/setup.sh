#!/usr/bin/env bash
# Create .venv and install the pinned requirements (add "dev" for the test tools).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
if [ "${1:-}" = "dev" ]; then
  .venv/bin/python -m pip install --quiet -r requirements-dev.txt
else
  .venv/bin/python -m pip install --quiet -r requirements.txt
fi
# the project itself, editable, so `import core` works from examples and notebooks anywhere
log=$(mktemp)
if ! .venv/bin/python -m pip install --quiet --no-deps -e . >"$log" 2>&1; then
  cat "$log"; exit 1
fi
rm -f "$log"
