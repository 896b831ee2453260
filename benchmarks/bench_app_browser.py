"""The app at 16 and at 300 dots in a real browser (Debian's chromium driven by Playwright,
against `streamlit run`): seconds from a click on the table to the redrawn top view with
one more dot, and from "Replace the tasks by these dots" to 300 dots drawn. The
server-side figures are `bench_app`'s; these add the websocket round trip and plotly's
drawing.

    .venv/bin/python -m benchmarks.bench_app_browser [--dots 300]
"""
from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import subprocess
import sys
import time

from playwright.sync_api import sync_playwright

from benchmarks.results import recorded

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _clicks(page, first_count: int, x0: float, n: int = 3) -> list[float]:
    """Seconds per click that adds a dot, each until the top view says it has one more."""
    out = []
    for k in range(n):
        area = page.locator(".js-plotly-plot .nsewdrag").first.bounding_box()
        x, y = area["x"] + area["width"] * (x0 + 0.05 * k), area["y"] + area["height"] * 0.8
        page.mouse.move(x, y)
        page.wait_for_timeout(300)
        clock = time.perf_counter()
        page.mouse.click(x, y)
        page.get_by_text(f"top view: {first_count + k} tasks").wait_for()
        out.append(time.perf_counter() - clock)
        page.wait_for_timeout(500)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dots", type=int, default=300)
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "streamlit", "run", "app/main.py", "--server.headless", "true",
                               "--server.port", str(port), "--browser.gatherUsageStats", "false"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"),
                                        args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.set_default_timeout(120_000)
            deadline = time.time() + 60
            while True:
                try:
                    page.goto(f"http://127.0.0.1:{port}")
                    break
                except Exception:
                    if time.time() > deadline:
                        raise
                    time.sleep(0.5)
            page.get_by_text("top view: 16 tasks").wait_for()
            small = _clicks(page, 17, 0.6)
            page.get_by_text("Dots from a picture").first.click()
            word = page.get_by_label("Word", exact=True).and_(page.get_by_test_id("stTextInputField"))
            word.fill("ROBOT")
            word.press("Enter")
            page.wait_for_timeout(1500)
            count = page.get_by_label("Dots", exact=True).and_(page.locator("input[type=number]"))
            count.fill(str(args.dots))
            count.press("Enter")
            page.wait_for_timeout(1500)
            clock = time.perf_counter()
            page.get_by_role("button", name="Replace the tasks by these dots").click()
            page.get_by_text(f"top view: {args.dots} tasks").wait_for()
            made = time.perf_counter() - clock
            large = _clicks(page, args.dots + 1, 0.2)
            browser.close()
    finally:
        server.terminate()
    print(f"{args.dots} dots from a word, drawn: {made:.2f} s (stippling and IK of every dot, once)")
    print(f"a click adds a dot, redrawn: 16 dots median {statistics.median(small):.2f} s, {args.dots} dots "
          f"{statistics.median(large):.2f} s ({statistics.median(large) / statistics.median(small):.1f}x)")


if __name__ == "__main__":
    with recorded("bench_app_browser"):
        main()
