#!/usr/bin/env bash
# Set up (if needed) and start the web app on http://localhost:${PORT:-8501}, with the
# built-in grid-2 scenario loaded. The command-line solver is `.venv/bin/python -m core solve`.
#   bash scripts/run.sh notebooks   starts JupyterLab on the teaching notebooks instead
#                                   (http://localhost:${PORT:-8888}, the URL with its token is printed)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = "notebooks" ]; then
  shift
  bash scripts/setup.sh notebooks
  # the notebooks are stored as percent-format .py files; their .ipynb twins (git-ignored) are
  # made here and kept in sync by jupytext as you edit either
  .venv/bin/jupytext --quiet --sync examples/notebooks/[0-9]*.py
  echo "Starting JupyterLab on examples/notebooks (Ctrl-C stops it)."
  root=()
  if [ "$(id -u)" = 0 ]; then root=(--allow-root); fi  # e.g. in a container
  exec .venv/bin/jupyter lab --notebook-dir examples/notebooks --port "${PORT:-8888}" --no-browser "${root[@]}" "$@"
fi
bash scripts/setup.sh
echo "Starting the app: open http://localhost:${PORT:-8501} in a browser (Ctrl-C stops it)."
exec .venv/bin/python -m streamlit run app/main.py --server.port "${PORT:-8501}" --server.headless true \
  --browser.gatherUsageStats false "$@"
