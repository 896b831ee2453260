"""Another revision of the code, run beside this one in the same benchmark run (this
machine's speed drifts, so only figures taken side by side are compared).

    with checkout("f57c8de") as tree:
        result = run_in(tree, SCRIPT, "bin-2", json.dumps(...))   # SCRIPT prints one JSON line last
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@contextmanager
def checkout(rev: str) -> Iterator[str]:
    """A fresh directory holding revision `rev`'s files, removed when the block ends."""
    tree = tempfile.mkdtemp(prefix="base-")
    try:
        archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tree], input=archive, check=True)
        yield tree
    finally:
        shutil.rmtree(tree, ignore_errors=True)


def run_in(tree: str, script: str, *args: str):
    """Run `script` with the code of `tree` (this interpreter and its packages); the JSON
    value of its last printed line."""
    env = dict(os.environ, PYTHONPATH=tree)
    r = subprocess.run([sys.executable, "-c", script, *args], cwd=tree, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"the code in {tree} failed ({' '.join(args)[:80]}):\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])
