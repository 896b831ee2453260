#!/usr/bin/env bash
# Set up (if needed) and run the main job on the default scenario.
# Until the planner and app land (issues 3-5) the main job is the reachability check.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m core check "${1:-grid-2}"
