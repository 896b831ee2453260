#!/usr/bin/env bash
# Set up (if needed) and start the web app on http://localhost:${PORT:-8501}, with the
# built-in grid-2 scenario loaded. The command-line solver is `.venv/bin/python -m core solve`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "Starting the app: open http://localhost:${PORT:-8501} in a browser (Ctrl-C stops it)."
exec .venv/bin/python -m streamlit run app/main.py --server.port "${PORT:-8501}" --server.headless true \
  --browser.gatherUsageStats false "$@"
