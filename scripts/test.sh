#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite on both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh dev
.venv/bin/python -m pytest -n 2 -q "$@"
