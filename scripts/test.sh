#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite on both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh dev
# architecture and lint first: they take seconds and name the offending import or line
.venv/bin/lint-imports --no-cache
.venv/bin/ruff check .
.venv/bin/python -m pytest -n 2 -q "$@"
