#!/usr/bin/env bash
# Set up (if needed) and run the main job: search for a low-makespan plan of a scenario
# (default grid-2) for 60 s and write the result to ./result. The Streamlit app (issue 5)
# will take this command over.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m core solve "${1:-grid-2}" --time-limit "${TIME_LIMIT:-60}" --out "${OUT:-result}"
