"""Editing a scenario as data: place arms around the table, set the dots or the objects.

Everything here maps a scenario dict (the schema of `assets/scenarios/README.md`) to a new
one, so what the app shows, what `from_dict` validates and what the user downloads are one
and the same thing. Nothing is modified in place.
"""
from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import yaml

READY = (-0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
"""Joints 2-7 of the Panda's folded 'ready' pose (joint 1 turns it away from the table)."""
OBJECT_SPACING_M = 0.09


def table_box(data: dict) -> tuple[np.ndarray, np.ndarray]:
    """(centre (2,), size (2,)) of the obstacle named 'table' (or of all obstacles)."""
    boxes = [o for o in data.get("obstacles", []) if o.get("name") == "table"] or data.get("obstacles", [])
    if not boxes:
        return np.array([0.0, 0.3]), np.array([1.8, 1.0])
    b = boxes[0]
    return np.asarray(b.get("xyz", [0, 0, 0])[:2], float), np.asarray(b["size"][:2], float)


def base_slots(n: int, centre: np.ndarray, size: np.ndarray) -> list[tuple[float, float, float]]:
    """(x, y, yaw_deg) for n arms along the table's near edge (n <= 2) or at its corners,
    the way the built-in scenarios place them."""
    cx, cy = centre
    if n == 1:
        return [(cx, cy - size[1] / 2 + 0.2, 90.0)]
    if n == 2:
        return [(cx - 0.4, cy - 0.3, 90.0), (cx + 0.4, cy - 0.3, 90.0)]
    hx, hy = size[0] / 2 - 0.2, size[1] / 2 - 0.2
    corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)][:n]
    return [(cx + x, cy + y, round(math.degrees(math.atan2(-y, -x)), 1)) for x, y in corners]


def outward_rest(rest: list[float], xy: tuple[float, float], yaw_deg: float, centre: np.ndarray) -> list[float]:
    """A built-in arm's rest pose folded away from the table centre (keeps out of everyone's way)."""
    away = math.atan2(xy[1] - centre[1], xy[0] - centre[0]) - math.radians(yaw_deg)
    q1 = (away + math.pi) % (2 * math.pi) - math.pi
    q1 = float(np.clip(q1, -2.8, 2.8))
    return [round(q1, 4)] + list(rest[1:]) if len(rest) == 7 else list(rest)


def with_arms(data: dict, arms: list[dict[str, Any]]) -> dict:
    """Set the arms from rows {name, x, y, yaw_deg, velocity_scale}; an existing arm keeps its
    URDF and options, a new one copies the first arm's, and built-in arms fold outward at rest.

    Rows beyond 4 or without a name are an error for `from_dict` to report, not dropped here."""
    out = copy.deepcopy(data)
    old = {r["name"]: r for r in data.get("robots", [])}
    template = data["robots"][0] if data.get("robots") else {"urdf": "builtin:pen", "rest": [0.0, *READY]}
    centre, _ = table_box(data)
    robots = []
    for row in arms:
        r = copy.deepcopy(old.get(row["name"], template))
        r["name"] = str(row["name"])
        xyz = list(r.get("base", {}).get("xyz", [0, 0, 0]))
        xyz[0], xyz[1] = float(row["x"]), float(row["y"])
        r["base"] = {"xyz": xyz, "yaw_deg": float(row["yaw_deg"])}
        if str(r.get("urdf", "")).startswith("builtin:"):
            r["rest"] = outward_rest(r.get("rest", [0.0, *READY]), (xyz[0], xyz[1]), float(row["yaw_deg"]), centre)
        scale = float(row.get("velocity_scale", 1.0))
        if scale != 1.0 or "velocity_scale" in r:
            r["velocity_scale"] = scale
        robots.append(r)
    out["robots"] = robots
    return out


def arm_rows(data: dict) -> list[dict[str, Any]]:
    """The arms of a scenario as editable rows."""
    rows = []
    for r in data.get("robots", []):
        base = r.get("base", {})
        xyz = base.get("xyz", [0, 0, 0])
        yaw = base.get("yaw_deg", math.degrees(base.get("rpy", [0, 0, 0])[2]))
        rows.append({"name": r["name"], "x": float(xyz[0]), "y": float(xyz[1]), "yaw_deg": float(yaw),
                     "velocity_scale": float(r.get("velocity_scale", 1.0))})
    return rows


def with_arm_count(data: dict, n: int) -> dict:
    """Keep the first n arms, or add arms until there are n, all re-placed around the table."""
    if not 1 <= n <= 4:
        raise ValueError("a scenario has 1 to 4 arms")
    rows = arm_rows(data)[:n]
    centre, size = table_box(data)
    slots = base_slots(n, centre, size)
    names = {r["name"] for r in rows}
    while len(rows) < n:
        rows.append({"name": _fresh_name("arm", names), "x": 0.0, "y": 0.0, "yaw_deg": 0.0,
                     "velocity_scale": rows[0]["velocity_scale"] if rows else 1.0})
    if len(rows) != len(data.get("robots", [])):
        for row, (x, y, yaw) in zip(rows, slots):
            row.update(x=round(x, 3), y=round(y, 3), yaw_deg=yaw)
    return with_arms(data, rows)


def stipple_points(data: dict) -> np.ndarray:
    """(N, 2) dot positions [m] of the stipple tasks, in task order."""
    pts = [t["point"][:2] for t in data.get("tasks", []) if t.get("type") == "stipple"]
    return np.asarray(pts, float).reshape(-1, 2)


def stroke_lines(data: dict) -> list[np.ndarray]:
    """(P, 2) polylines [m] of the short-form strokes (`strokes:`), in order."""
    return [np.asarray([p[:2] for p in pts], float).reshape(-1, 2) for pts in data.get("strokes", [])]


def with_strokes(data: dict, lines: list[np.ndarray]) -> dict:
    """The short-form strokes replaced by `lines` (each (P, 2) [m]); dots stay, objects go."""
    out = copy.deepcopy(data)
    out["strokes"] = [[[round(float(x), 4), round(float(y), 4)] for x, y in np.asarray(ln)] for ln in lines]
    if not out["strokes"]:
        out.pop("strokes")
    out["tasks"] = [t for t in out.get("tasks", []) if t.get("type") != "pick_place"]
    out.pop("objects", None)
    out.pop("precedence", None)
    return out


def with_dots(data: dict, points: np.ndarray, *, dwell_s: float | None = None) -> dict:
    """Replace every dot and pick-place task by one stipple per point (named dot-00,
    dot-01, ...); strokes stay.

    Points keep a height only if the old dots had one (paper on a raised board)."""
    out = copy.deepcopy(data)
    old = [t for t in data.get("tasks", []) if t.get("type") == "stipple"]
    z = old[0]["point"][2] if old and len(old[0]["point"]) == 3 else None
    if dwell_s is None:
        dwell_s = old[0].get("dwell_s", 0.0) if old else 0.0
    width = max(2, len(str(len(points) - 1)))
    out["tasks"] = [t for t in data.get("tasks", []) if t.get("type") == "stroke"] + [
        {"type": "stipple", "name": f"dot-{i:0{width}d}",
         "point": [round(float(x), 4), round(float(y), 4)] + ([z] if z is not None else []),
         **({"dwell_s": dwell_s} if dwell_s else {})} for i, (x, y) in enumerate(np.asarray(points))]
    out.pop("objects", None)
    out.pop("precedence", None)
    return out


def object_rows(data: dict) -> list[dict[str, Any]]:
    """Pick-place tasks as rows {object, x, y, goal_x, goal_y, size}."""
    objects = {o["name"]: o for o in data.get("objects", [])}
    rows = []
    for t in data.get("tasks", []):
        if t.get("type") != "pick_place":
            continue
        o = objects.get(t["object"], {"xyz": [0, 0, 0], "size": [0.06] * 3})
        rows.append({"object": t["object"], "x": float(o["xyz"][0]), "y": float(o["xyz"][1]),
                     "goal_x": float(t["goal"]["xyz"][0]), "goal_y": float(t["goal"]["xyz"][1]),
                     "size": float(o["size"][0])})
    return rows


def with_objects(data: dict, rows: list[dict[str, Any]]) -> dict:
    """Replace objects and tasks by cubes moved from (x, y) to (goal_x, goal_y)."""
    out = copy.deepcopy(data)
    out["objects"] = [{"name": str(r["object"]), "size": [float(r["size"])] * 3,
                       "xyz": [round(float(r["x"]), 4), round(float(r["y"]), 4), float(r["size"]) / 2]} for r in rows]
    out["tasks"] = [
        {
            "type": "pick_place",
            "name": f"move-{r['object']}",
            "object": str(r["object"]),
            "goal": {"xyz": [round(float(r["goal_x"]), 4), round(float(r["goal_y"]), 4), float(r["size"]) / 2]},
        }
        for r in rows
    ]
    names = {f"move-{r['object']}" for r in rows}
    prec = [p for p in data.get("precedence", []) if set(p) <= names]
    if prec:
        out["precedence"] = prec
    else:
        out.pop("precedence", None)
    return out


def with_object_count(data: dict, n: int) -> dict:
    """Keep the first n objects, or add cubes on free spots next to the existing starts and
    goals (a 9 cm lattice), so a bin layout grows inside its bins."""
    if n < 1:
        raise ValueError("ask for at least one object")
    rows = object_rows(data)[:n]
    if not rows:
        centre, _ = table_box(data)
        rows = [{"object": "cube-0", "x": float(centre[0]) - 0.15, "y": float(centre[1]),
                 "goal_x": float(centre[0]) + 0.15, "goal_y": float(centre[1]), "size": 0.06}]
    names = {r["object"] for r in rows}
    while len(rows) < n:
        name = _fresh_name("cube-", names)
        taken = [(r["x"], r["y"]) for r in rows] + [(r["goal_x"], r["goal_y"]) for r in rows]
        start = _free_spot(np.array([(r["x"], r["y"]) for r in rows]), taken)
        goal = _free_spot(np.array([(r["goal_x"], r["goal_y"]) for r in rows]), taken + [start])
        rows.append({"object": name, "x": start[0], "y": start[1], "goal_x": goal[0], "goal_y": goal[1],
                     "size": rows[0]["size"]})
    return with_objects(data, rows)


def _fresh_name(prefix: str, names: set[str]) -> str:
    """The first `<prefix><k>` not in `names` (which it joins)."""
    k = 0
    while f"{prefix}{k}" in names:
        k += 1
    names.add(f"{prefix}{k}")
    return f"{prefix}{k}"


def _free_spot(group: np.ndarray, taken: list[tuple[float, float]]) -> tuple[float, float]:
    """The lattice point nearest the group's centroid that is at least one spacing from
    every taken spot."""
    c = group.mean(axis=0)
    s = OBJECT_SPACING_M
    g = np.arange(-6, 7) * s
    cand = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + group[0]
    taken_a = np.asarray(taken, float)
    free = np.min(np.linalg.norm(cand[:, None] - taken_a[None], axis=-1), axis=1) >= s - 1e-6
    cand = cand[free]
    best = cand[np.argmin(np.linalg.norm(cand - c, axis=1))]
    return round(float(best[0]), 4), round(float(best[1]), 4)


def to_yaml(data: dict) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)
