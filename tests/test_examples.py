import glob
import os
import re
import subprocess
import sys

import pytest

from .conftest import ROOT

EXAMPLES = sorted(glob.glob(os.path.join(ROOT, "examples", "[0-9]*.py")))

# what each example claims to show, as it prints it: the test fails when the claim does
CLAIMS = {
    "01_load_arm_and_check_collisions.py": [r"both arms at rest: no contact",
                                            r"leaning forward: robot-environment collision between left:\S+ and table",
                                            r"pen tip at \[-0\.05\s+0\.25\s+0\.\s*\]",
                                            r"rest -> goal motion is free: True"],
    "02_plan_one_task_among_moving_arms.py": [r"left arm touches dot-05 at", r"verified: no violation"],
    "03_evaluate_one_sequence.py": [r"makespan [\d.]+ s, planned 16 pairs",
                                    r"variant: makespan [\d.]+ s, 8 pairs from the cache",
                                    r"pruned at pair \d+", r"verified: no violation"],
    "04_run_the_search.py": [r"best makespan [\d.]+ s after \d+ sequences", r"\d+% below greedy"],
    "05_stipple_a_word_and_watch_it.py": [r"greedy plan: makespan [\d.]+ s, verified: True",
                                          r"3D animation: examples/out/word-HI\.html"],
}


def test_every_example_has_its_claims():
    assert sorted(CLAIMS) == [os.path.basename(p) for p in EXAMPLES]


@pytest.mark.parametrize("path", EXAMPLES, ids=[os.path.basename(p) for p in EXAMPLES])
def test_example_shows_what_it_says(path):
    r = subprocess.run([sys.executable, path], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    for claim in CLAIMS[os.path.basename(path)]:
        assert re.search(claim, r.stdout), f"{os.path.basename(path)} no longer prints /{claim}/:\n{r.stdout}"
    if os.path.basename(path).startswith("03"):
        # the variant reuses the first half from the cache and plans only the rest
        first = float(re.search(r"planned 16 pairs in ([\d.]+) s", r.stdout).group(1))
        second = float(re.search(r"8 planned in ([\d.]+) s", r.stdout).group(1))
        assert second < first
    if os.path.basename(path).startswith("05"):
        page = os.path.join(ROOT, "examples", "out", "word-HI.html")
        assert os.path.getsize(page) > 100_000  # meshcat's viewer bundle plus the recorded scene
