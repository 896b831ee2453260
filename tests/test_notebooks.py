"""The teaching notebooks (examples/notebooks, jupytext percent scripts) run top to bottom
in a real kernel, print what they claim, show a figure, and say in their first cell what
they teach and what to change. Two of them are rendered to HTML and photographed in
Debian's chromium; the pictures, the rendered pages and each notebook's run time land in
test-output/notebooks/."""
import glob
import os
import re
import time

import pytest

from .conftest import CHROMIUM, CHROMIUM_ARGS, ROOT, free_port

FOLDER = os.path.join(ROOT, "examples", "notebooks")
NOTEBOOKS = sorted(glob.glob(os.path.join(FOLDER, "[0-9]*.py")))
OUTPUT = os.path.join(os.environ.get("TEST_OUTPUT", os.path.join(ROOT, "test-output")), "notebooks")
PHOTOGRAPHED = ("02_one_task_among_moving_arms.py", "05_the_search.py")

# what each notebook claims to show, as it prints it: the test fails when the claim does
CLAIMS = {
    "01_the_arm_model.py": [r"both arms at rest: no contact",
                            r"leaning forward: robot-environment collision between left:\S+ and table",
                            r"pen tip at \[-0\.05\s+0\.25\s+0\.\s*\]", r"approach pose: pen tip 10 mm above the dot",
                            r"rest -> approach pose motion is free: True",
                            r"\d+ covering spheres"],
    "02_one_task_among_moving_arms.py": [r"left arm touches dot-05 at", r"verified: no violation",
                                         r"smallest clearance [\d.]+ cm"],
    "03_escape_paths.py": [r"with    escapes: 16/16 pairs, makespan", r"without escapes: \d+/16 pairs, stuck at pair",
                           r"even with every other arm parked"],
    "04_a_sequence_becomes_a_plan.py": [r"makespan [\d.]+ s, planned 16 pairs", r"verified: no violation",
                                        r"variant: makespan [\d.]+ s, 8 pairs from the cache",
                                        r"against the bound: pruned at pair \d+"],
    "05_the_search.py": [r"lower bound [\d.]+ s, greedy [\d.]+ s, single arm [\d.]+ s",
                         r"best makespan [\d.]+ s after \d+ sequences", r"(?<![-\d])[1-9]\d*% below greedy"],
    "06_from_a_picture_to_a_drawing.py": [r"'HI' as 14 dots", r"verified: True",
                                          r"within 1\.02x of every limit: True"],
    "07_hundreds_of_dots.py": [r"96 dots; best sweep: arms left\+right", r"sweep planned at [\d.]+ s against greedy's"],
    "08_writing_with_strokes.py": [r"'HELLO' as \d+ strokes", r"verified: True",
                                   r"tip within 0\.\d+ mm of its line on every stroke, each drawn end to end"],
}


def test_every_notebook_has_its_claims():
    assert sorted(CLAIMS) == [os.path.basename(p) for p in NOTEBOOKS]


def _execute(path: str):
    import jupytext
    import nbclient

    nb = jupytext.read(path)
    clock = time.perf_counter()
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": FOLDER}}).execute()
    return nb, time.perf_counter() - clock


def _texts(nb) -> str:
    """Everything the notebook printed. Stream outputs are joined as written: the kernel may flush one
    print in several pieces ("both arms at rest:", " no contact"), and a separator between them would
    break the line a claim reads (it did once in CI)."""
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if o.get("output_type") == "stream":
                out.append(o.get("text", ""))
            else:
                out.append("\n" + o.get("data", {}).get("text/plain", "") + "\n")
        out.append("\n")
    return "".join(out)


def _figures(nb) -> int:
    """Plotly figures and embedded pages (the meshcat animation) among the outputs."""
    n = 0
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            data = o.get("data", {})
            n += "application/vnd.plotly.v1+json" in data or "<iframe srcdoc=" in data.get("text/html", "")
    return n


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[os.path.basename(p) for p in NOTEBOOKS])
def test_notebook_runs_and_shows_what_it_says(path):
    name = os.path.basename(path)
    nb, seconds = _execute(path)
    os.makedirs(OUTPUT, exist_ok=True)
    with open(os.path.join(OUTPUT, name.replace(".py", ".seconds")), "w") as f:
        f.write(f"{seconds:.1f}\n")
    first = nb.cells[0]
    assert first.cell_type == "markdown" and "What this shows" in first.source and "Change and re-run" in first.source
    text = _texts(nb)
    for claim in CLAIMS[name]:
        assert re.search(claim, text), f"{name} no longer prints /{claim}/:\n{text}"
    assert _figures(nb) >= 1, f"{name} shows no figure"
    if name in PHOTOGRAPHED and CHROMIUM is not None:
        _photograph(nb, name)


def _photograph(nb, name: str) -> None:
    """Render to HTML (offline: plotly.js is in the page) and take a full-page screenshot;
    the page must have drawn its plots (and, for an embedded animation, a WebGL canvas)."""
    from nbconvert import HTMLExporter
    from playwright.sync_api import sync_playwright

    body, _ = HTMLExporter(template_name="lab").from_notebook_node(nb)
    page_path = os.path.join(OUTPUT, name.replace(".py", ".html"))
    with open(page_path, "w", encoding="utf-8") as f:
        f.write(body)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.route("http*://**", lambda route: route.abort())  # offline, as in a lecture hall
        page.goto("file://" + page_path)
        page.wait_for_function("document.querySelectorAll('.plotly-graph-div .main-svg').length > 0", timeout=30000)
        if "<iframe srcdoc=" in body:
            page.wait_for_function("Array.from(document.querySelectorAll('iframe')).some(f => "
                                   "f.contentDocument && f.contentDocument.querySelector('canvas'))", timeout=30000)
        page.wait_for_timeout(1500)
        page.screenshot(path=os.path.join(OUTPUT, name.replace(".py", ".png")), full_page=True)
        browser.close()
    assert os.path.getsize(os.path.join(OUTPUT, name.replace(".py", ".png"))) > 50_000


def test_run_sh_notebooks_serves_them_in_jupyterlab(tmp_path):
    """The documented command starts JupyterLab on the notebooks, each with its .ipynb twin."""
    import json
    import subprocess
    import urllib.request

    port = free_port()
    env = dict(os.environ, PORT=str(port), JUPYTER_TOKEN="notebook-test", JUPYTER_RUNTIME_DIR=str(tmp_path))
    proc = subprocess.Popen(["bash", os.path.join(ROOT, "scripts", "run.sh"), "notebooks"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        url = f"http://127.0.0.1:{port}/api/contents?token=notebook-test"
        deadline, listing = time.time() + 120, None
        while time.time() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(url, timeout=2) as r:
                    listing = json.load(r)
                break
            except OSError:
                time.sleep(0.5)
        assert listing is not None, "JupyterLab did not answer:\n" + (proc.stdout.read() if proc.poll() else "")
        names = {c["name"] for c in listing["content"]}
        for path in NOTEBOOKS:
            base = os.path.basename(path)
            assert base in names and base.replace(".py", ".ipynb") in names, sorted(names)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/lab?token=notebook-test", timeout=10) as r:
            assert r.status == 200 and b"JupyterLab" in r.read()
    finally:
        os.killpg(proc.pid, 15)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
