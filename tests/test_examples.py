import glob
import os
import subprocess
import sys

import pytest

from .conftest import ROOT

EXAMPLES = sorted(glob.glob(os.path.join(ROOT, "examples", "[0-9]*.py")))


@pytest.mark.parametrize("path", EXAMPLES, ids=[os.path.basename(p) for p in EXAMPLES])
def test_example_runs(path):
    r = subprocess.run([sys.executable, path], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip()
