"""Writes the built-in scenarios as YAML (the geometry of the reference setup).

    python assets/scenarios/make_scenarios.py

Metres, table top at z = 0. Edit the numbers here, not the YAML files.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))
from core.io.stroke_sources import svg_strokes, text_strokes  # noqa: E402

READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]  # the Panda's folded "ready" pose


def rest(q1: float) -> list[float]:
    """The ready pose turned about the first joint, so the arm folds away from the table."""
    return [round(q1, 4)] + READY[1:]


def table(cx: float, cy: float, sx: float, sy: float) -> dict:
    return {"name": "table", "size": [sx, sy, 0.05], "xyz": [cx, cy, -0.025]}


def arm(name: str, tool: str, x: float, y: float, yaw_deg: float, q1: float) -> dict:
    return {"name": name, "urdf": f"builtin:{tool}", "base": {"xyz": [x, y, 0.0], "yaw_deg": yaw_deg}, "rest": rest(q1)}


def dots(points, dwell_s: float = 0.0) -> list[dict]:
    return [{"type": "stipple", "name": f"dot-{i:02d}", "point": [round(float(x), 4), round(float(y), 4)],
             **({"dwell_s": dwell_s} if dwell_s else {})} for i, (x, y) in enumerate(points)]


def grid(cx: float, cy: float, span: float, n: int = 4) -> np.ndarray:
    s = np.linspace(-span / 2, span / 2, n)
    return np.array([(cx + x, cy + y) for y in s for x in s])


def logo(scale: float = 1.0) -> np.ndarray:
    """31 dots: an 8 cm x 9 cm elliptic ring of 20 dots with a cross of 11 inside."""
    t = 2 * np.pi * np.arange(20) / 20
    ring = np.stack([0.040 * np.sin(t), 0.045 * np.cos(t)], axis=1)
    bar = np.array([(x, 0.0) for x in (-0.02, -0.01, 0.0, 0.01, 0.02)])
    stem = np.array([(0.0, y) for y in (-0.03, -0.02, -0.01, 0.01, 0.02, 0.03)])
    return np.vstack([ring, bar, stem]) * scale


TWO_ARMS = [arm("left", "pen", -0.4, 0.0, 90.0, math.pi / 2), arm("right", "pen", 0.4, 0.0, 90.0, -math.pi / 2)]
TABLE_TWO = table(0.0, 0.3, 1.8, 1.0)


def scenarios() -> dict[str, dict]:
    out = {}
    out["grid-2"] = {
        "name": "grid-2",
        "description": "Two pens side by side, 0.8 m apart; a 4x4 grid of dots (0.3 m square) between them.",
        "robots": TWO_ARMS,
        "obstacles": [TABLE_TWO],
        "tasks": dots(grid(0.0, 0.3, 0.3)),
    }
    corners = [(-0.5, -0.45, 45.0), (0.5, -0.45, 135.0), (0.5, 0.45, -135.0), (-0.5, 0.45, -45.0)]
    out["grid-4"] = {
        "name": "grid-4",
        "description": "Four pens at the corners of a 1.0 m x 0.9 m rectangle, turned to the centre; "
        "16 dots over 0.7 m.",
        "robots": [arm(f"arm{i}", "pen", x, y, yaw, -math.pi / 2) for i, (x, y, yaw) in enumerate(corners)],
        "obstacles": [table(0.0, 0.0, 1.4, 1.3)],
        "tasks": dots(grid(0.0, 0.0, 0.7)),
    }
    out["logo-small"] = {
        "name": "logo-small",
        "description": "31 dots of a small logo (8 cm x 9 cm) between two pens: they can hardly work at once.",
        "robots": TWO_ARMS,
        "obstacles": [TABLE_TWO],
        "tasks": dots(logo() + np.array([0.0, 0.35])),
    }
    out["logo-large"] = {
        "name": "logo-large",
        "description": "The same 31 dots scaled to 30 cm x 34 cm, so some can be made at the same time.",
        "robots": TWO_ARMS,
        "obstacles": [TABLE_TWO],
        "tasks": dots(logo(3.75) + np.array([0.0, 0.33])),
    }
    out["bin-2"] = bin2()
    out["strokes-2"] = {
        "name": "strokes-2",
        "description": "Two pens write ROBOT, 0.4 m wide, in single strokes of a Hershey font.",
        "robots": TWO_ARMS,
        "obstacles": [TABLE_TWO],
        "strokes": strokes(text_strokes("ROBOT", width_m=0.4, centre=(0.0, 0.3))),
    }
    out["svg-2"] = {
        "name": "svg-2",
        "description": "Two pens draw assets/drawings/wave.svg (a wave, a sun, a house), 0.4 m wide; the long "
        "wave is cut in pieces that either pen can draw.",
        "robots": TWO_ARMS,
        "obstacles": [TABLE_TWO],
        "split_strokes_m": "auto",
        "strokes": strokes(svg_strokes(os.path.join(HERE, "..", "drawings", "wave.svg"), width_m=0.4,
                                       centre=(0.0, 0.3))),
    }
    return out


def strokes(lines) -> list[list[list[float]]]:
    return [[[round(float(x), 4), round(float(y), 4)] for x, y in ln] for ln in lines]


def bin_walls(name: str, cx: float, cy: float, size: float = 0.5, height: float = 0.1, t: float = 0.01) -> list[dict]:
    h = size / 2
    z = height / 2
    return [
        {"name": f"{name}-wall-s", "size": [size, t, height], "xyz": [cx, cy - h + t / 2, z]},
        {"name": f"{name}-wall-n", "size": [size, t, height], "xyz": [cx, cy + h - t / 2, z]},
        {"name": f"{name}-wall-w", "size": [t, size - 2 * t, height], "xyz": [cx - h + t / 2, cy, z]},
        {"name": f"{name}-wall-e", "size": [t, size - 2 * t, height], "xyz": [cx + h - t / 2, cy, z]},
    ]


def bin2() -> dict:
    side = 0.06
    starts = [(-0.12, 0.15), (0.12, 0.27), (0.0, 0.39), (0.12, -0.15), (-0.12, -0.27), (0.0, -0.39)]
    goals = [(0.0, -0.15), (0.12, -0.39), (-0.12, -0.15), (-0.12, 0.39), (0.0, 0.15), (0.12, -0.27)]
    objects = [{"name": f"cube-{i}", "size": [side] * 3, "xyz": [x, y, side / 2]} for i, (x, y) in enumerate(starts)]
    tasks = [{"type": "pick_place", "name": f"move-cube-{i}", "object": f"cube-{i}", "goal": {"xyz": [x, y, side / 2]}}
             for i, (x, y) in enumerate(goals)]
    return {
        "name": "bin-2",
        "description": "Two grippers facing each other across two 0.5 m bins; six 6 cm cubes to move.",
        "robots": [arm("left", "gripper", -0.5, -0.1, 0.0, 2.5), arm("right", "gripper", 0.5, 0.1, 180.0, 2.5)],
        "obstacles": [table(0.0, 0.0, 1.4, 1.4)] + bin_walls("bin-n", 0.0, 0.3) + bin_walls("bin-s", 0.0, -0.3),
        "objects": objects,
        "tasks": tasks,
    }


def main() -> None:
    for name, data in scenarios().items():
        with open(os.path.join(HERE, f"{name}.yaml"), "w") as f:
            f.write("# generated by assets/scenarios/make_scenarios.py; schema in assets/scenarios/README.md\n")
            yaml.safe_dump(data, f, sort_keys=False, default_flow_style=None, width=120)


if __name__ == "__main__":
    main()
