"""The app in a real headless browser (Debian's chromium driven by Playwright) against a
running `streamlit run`: draw 2 dots and 2 strokes on grid-2 with the mouse, run a short
search, wait for the 3D animation and its ink, download the CSV, and save screenshots under
test-output/browser/."""
import os
import socket
import subprocess
import sys
import time

import pytest

from .conftest import CHROMIUM, CHROMIUM_ARGS, ROOT, free_port

OUTPUT = os.environ.get("TEST_OUTPUT", os.path.join(ROOT, "test-output", "browser"))

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (scripts/setup.sh installs it)")


@pytest.fixture(scope="module")
def server():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "streamlit", "run", os.path.join(ROOT, "app", "main.py"),
                             "--server.headless", "true", "--server.port", str(port),
                             "--browser.gatherUsageStats", "false"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                break
        except OSError:
            time.sleep(0.3)
    else:
        proc.kill()
        pytest.fail("streamlit did not start: " + proc.stdout.read())
    yield url
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def page(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        pg = browser.new_page(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        pg.set_default_timeout(90_000)
        pg.goto(server)
        yield pg
        browser.close()


_TO_PIXELS = """([x, y]) => {
    const gd = document.querySelector('.js-plotly-plot'), r = gd.getBoundingClientRect();
    const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
    return [r.left + xa._offset + xa.d2p(x), r.top + ya._offset + ya.d2p(y)];
}"""
"""Table coordinates [m] -> page pixels of the top view (plotly's own axis mapping)."""


def test_draw_dots_run_watch_and_download(page, tmp_path):
    os.makedirs(OUTPUT, exist_ok=True)
    page.get_by_text("top view: 16 tasks").wait_for()
    page.screenshot(path=os.path.join(OUTPUT, "01-problem.png"), full_page=True)

    # draw 2 dots: clicks on the table, above the grid of dots, each waiting for the rerun
    area = page.locator(".js-plotly-plot .nsewdrag").first.bounding_box()
    for k in range(2):
        x, y = area["x"] + area["width"] * (0.34 + 0.24 * k), area["y"] + area["height"] * 0.3
        page.mouse.move(x, y)
        page.wait_for_timeout(300)
        page.mouse.click(x, y)
        page.get_by_text(f"top view: {17 + k} tasks").wait_for()
        page.wait_for_timeout(500)
        area = page.locator(".js-plotly-plot .nsewdrag").first.bounding_box()
    assert page.get_by_text("No arm can reach").count() == 0

    # draw 2 strokes: clicks at table coordinates (plotly's own axis mapping), then finish each
    page.get_by_role("radiogroup", name="A click on the table").get_by_text("adds a stroke point").click()
    page.get_by_text("Click the points of a stroke on the table").wait_for()
    strokes = [[(-0.16, 0.08), (-0.06, 0.08), (-0.06, 0.01)], [(0.05, 0.01), (0.12, 0.06), (0.2, 0.06)]]
    for n, line in enumerate(strokes):
        for k, xy in enumerate(line):
            x, y = page.evaluate(_TO_PIXELS, list(xy))
            page.mouse.move(x, y)
            page.wait_for_timeout(300)
            page.mouse.click(x, y)
            page.get_by_text(f"then finish it: {k + 1} so far.").wait_for()
            page.wait_for_timeout(500)
        page.get_by_role("button", name="Finish the stroke").click()
        page.get_by_text(f"top view: {19 + n} tasks").wait_for()
        page.wait_for_timeout(500)
    assert page.get_by_text("No arm can reach").count() == 0
    assert page.get_by_text("was not added").count() == 0

    # a short search: descent, 5 s budget (the slider thumb moved with the keyboard)
    thumb = page.get_by_test_id("stSidebar").get_by_role("slider").first
    thumb.focus()
    for _ in range(5):
        thumb.press("ArrowLeft")
    page.wait_for_timeout(500)
    page.get_by_role("button", name="Run").click()
    page.get_by_text("searching grid-2").wait_for()
    # the live makespan plot, once a sequence is planned (on a loaded machine the baselines can
    # use the short budget up, and the result comes first)
    page.locator(".js-plotly-plot").nth(1).or_(page.get_by_text("verified: collision-free")).first.wait_for(
        timeout=240_000)
    page.screenshot(path=os.path.join(OUTPUT, "02-searching.png"), full_page=True)

    # the result: verified, and the meshcat animation has drawn its WebGL canvas
    page.get_by_text("verified: collision-free").wait_for(timeout=240_000)
    frame = page.frame_locator("iframe").first
    frame.locator("canvas").first.wait_for()
    page.wait_for_function("() => [...document.querySelectorAll('iframe')].some(f => f.contentDocument && "
                           "f.contentDocument.body && f.contentDocument.body.dataset.ready === 'true')")
    page.wait_for_timeout(3000)  # let the arms move a little
    anim = next(f for f in page.frames if f.evaluate("() => !!(document.body && document.body.dataset.ready)"))
    inked = anim.evaluate("() => { const s = new Set(); viewer.scene.traverse(o => { if (o.parent && "
                          "o.parent.parent && o.parent.parent.name === 'ink') s.add(o.parent.name); }); "
                          "return s.size; }")
    assert inked == 2  # both strokes have their ink, shown piece by piece as the pens draw
    page.get_by_text("The arms in 3D").evaluate("e => e.scrollIntoView({block: 'start'})")
    page.wait_for_timeout(500)
    page.screenshot(path=os.path.join(OUTPUT, "03-result-3d.png"))

    with page.expect_download() as dl:
        page.get_by_role("button", name="Download trajectories.csv").click()
    path = tmp_path / "trajectories.csv"
    dl.value.save_as(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "left/joint1" in header and "right/joint7" in header
    assert len(path.read_text().splitlines()) > 100
