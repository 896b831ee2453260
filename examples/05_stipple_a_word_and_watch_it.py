"""Stipple a word with two pens and watch it in 3D: the app's pipeline without the app.

1. `core.io.stipple` turns a word (or any image) into dots: weighted Voronoi stippling puts
   more dots where the picture is dark and spreads them evenly.
2. `core.io.authoring` writes those dots into a copy of the grid-2 scenario (same arms, same
   table): a scenario is plain data, validated by `from_dict`.
3. `core.solve` plans it (greedy here, to stay quick) and verifies the plan independently.
4. `core.io.animation` writes the plan as one HTML page: open it in a browser, offline.

    .venv/bin/python examples/05_stipple_a_word_and_watch_it.py [WORD]
"""
import os
import sys

import yaml

from core.io import authoring
from core.io.animation import animation_html
from core.io.scenario import from_dict, resolve
from core.io.stipple import darkness, fit, stipple, word_image
from core.solve import solve

word = sys.argv[1] if len(sys.argv) > 1 else "HI"
picture = darkness(word_image(word))                    # (H, W) ink density in [0, 1]
unit = stipple(picture, 14, seed=0)                     # 14 dots in the unit square
height, width = picture.shape
dots = fit(unit, centre=(0.0, 0.35), width_m=0.3, aspect=width / height)   # metres on the table

with open(resolve("grid-2")) as f:
    data = yaml.safe_load(f)
data = authoring.with_dots(data, dots)
data["name"] = f"word-{word}"
scenario = from_dict(data)
print(f"'{word}' as {len(scenario.tasks)} dots, x {dots[:, 0].min():.2f}..{dots[:, 0].max():.2f} m, "
      f"y {dots[:, 1].min():.2f}..{dots[:, 1].max():.2f} m")

result = solve(scenario, method="greedy", time_limit_s=30, seed=0, baselines=False)
print(f"greedy plan: makespan {result.makespan:.2f} s, verified: {result.report.ok}")
for rec in sorted(result.plan.tasks, key=lambda r: r.finish_s)[:4]:
    print(f"  {rec.robot:5s} {rec.task}: {rec.start_s:.2f} -> {rec.finish_s:.2f} s")

out = os.path.join("examples", "out")
os.makedirs(out, exist_ok=True)
path = os.path.join(out, f"word-{word}.html")
with open(path, "w", encoding="utf-8") as f:
    f.write(animation_html(result.plan, scenario.tasks))
print(f"3D animation: {path} (open it in a browser)")
