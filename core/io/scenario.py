"""Scenario files (YAML or JSON): arms, obstacles, objects and tasks.

The schema is documented in `assets/scenarios/README.md`. The loader checks every field and
raises `ScenarioError(file, field, reason)` on the first problem, so the user learns exactly
what to fix; nothing half-loaded is returned.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import yaml

from core.model.contacts import DEFAULT_CLEARANCE_M
from core.model.errors import CoreError, ScenarioError, URDFError
from core.model.limits import build_limits, read_limits_file, resolve_limits_entry
from core.model.robot_model import RobotModel
from core.model.scene import Arm, Box, Scene
from core.model.tasks import DRAW_SPEED_M_S, PickPlace, Stipple, Stroke, Task, stroke_problem
from core.model.transforms import pose

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO_DIR = os.path.join(ROOT, "assets", "scenarios")
ARM_DIR = os.path.join(ROOT, "assets", "arm")
BUILTIN_URDFS = {"pen": "pen_arm.urdf", "gripper": "gripper_arm.urdf"}
BUILTIN_TOUCH_LINKS = ("tool", "left_finger", "right_finger")
BUILTIN_LIMITS = os.path.join(ARM_DIR, "joint_limits.yaml")
"""The built-in arms' datasheet velocity, acceleration and jerk limits."""


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    scene: Scene
    tasks: tuple[Task, ...]
    source: str
    """Path of the file it came from."""
    precedence: tuple[tuple[int, int], ...] = ()
    """(before, after) task indices: `before` must be finished first (stacking)."""
    clearance_m: float | None = None
    """The scenario's own clearance (`clearance_mm` in the file) [m]; None: the tool's default."""

    def clearance(self, override_m: float | None = None) -> float:
        """The clearance to plan and verify for [m]: `override_m` when given (the command
        line, the app), else the file's `clearance_mm`, else `DEFAULT_CLEARANCE_M`."""
        if override_m is not None:
            if not 0 <= override_m <= MAX_CLEARANCE_MM / 1000:
                raise CoreError(f"the clearance must be from 0 to {MAX_CLEARANCE_MM:g} mm, "
                                f"got {override_m * 1000:g} mm")
            return float(override_m)
        return self.clearance_m if self.clearance_m is not None else DEFAULT_CLEARANCE_M

    def named_precedence(self) -> tuple[tuple[str, str], ...]:
        """`precedence` by task name."""
        return tuple((self.tasks[a].name, self.tasks[b].name) for a, b in self.precedence)

    def task_index(self, name: str) -> int:
        for i, t in enumerate(self.tasks):
            if t.name == name:
                return i
        raise CoreError(f"no task named '{name}' in scenario '{self.name}'")


MAX_CLEARANCE_MM = 50.0
"""Largest clearance a scenario or the command line may ask for [mm]."""


def builtin_names() -> list[str]:
    return sorted(os.path.splitext(f)[0] for f in os.listdir(SCENARIO_DIR) if f.endswith((".yaml", ".yml", ".json")))


def resolve(name_or_path: str) -> str:
    """A built-in scenario name or a file path -> file path."""
    if os.path.isfile(name_or_path):
        return name_or_path
    for ext in (".yaml", ".yml", ".json"):
        p = os.path.join(SCENARIO_DIR, name_or_path + ext)
        if os.path.isfile(p):
            return p
    raise CoreError(
        f"no scenario '{name_or_path}': not a file, and the built-in ones are: {', '.join(builtin_names())}"
    )


def load(name_or_path: str) -> Scenario:
    path = resolve(name_or_path)
    try:
        with open(path) as f:
            text = f.read()
    except OSError as exc:
        raise ScenarioError(path, "(file)", f"cannot read: {exc}") from exc
    try:
        data = json.loads(text) if path.endswith(".json") else yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise ScenarioError(path, "(file)", f"not valid {'JSON' if path.endswith('.json') else 'YAML'}: {exc}") from exc
    return from_dict(data, source=path)


def from_dict(data: Any, *, source: str = "<scenario>") -> Scenario:
    v = _Validator(source)
    if not isinstance(data, dict):
        v.fail("(top level)", f"expected a mapping, got {type(data).__name__}")
    v.known(data, "(top level)", {"name", "description", "robots", "obstacles", "objects", "tasks", "strokes",
                                  "split_strokes_m", "precedence", "clearance_mm"})
    name = v.string(data, "name", "name")
    description = v.string(data, "description", "description", default="")
    base_dir = os.path.dirname(os.path.abspath(source)) if os.path.exists(source) else os.getcwd()

    robots = v.list(data, "robots", "robots", min_len=1, max_len=4)
    arms = []
    for i, r in enumerate(robots):
        arms.append(_arm(v, r, f"robots[{i}]", base_dir))
    _unique(v, [a.name for a in arms], "robots", "robot")

    obstacles = tuple(
        _box(v, o, f"obstacles[{i}]") for i, o in enumerate(v.list(data, "obstacles", "obstacles", default=[]))
    )
    objects = tuple(_box(v, o, f"objects[{i}]") for i, o in enumerate(v.list(data, "objects", "objects", default=[])))
    _unique(v, [b.name for b in obstacles + objects], "obstacles/objects", "box")
    scene = Scene(tuple(arms), obstacles, objects)

    tasks = []
    strokes = v.list(data, "strokes", "strokes", default=[])
    listed = v.list(data, "tasks", "tasks", default=[]) if strokes else v.list(data, "tasks", "tasks", min_len=1)
    for i, t in enumerate(listed):
        tasks.append(_task(v, t, f"tasks[{i}]", i, scene))
    for i, pts in enumerate(strokes):  # the short form: a list of point lists
        tasks.append(_stroke(v, {"points": pts}, f"strokes[{i}]", f"stroke-{i}", scene))
    if "split_strokes_m" in data:
        tasks = _split(v, data, tasks, len(arms))
    _unique(v, [t.name for t in tasks], "tasks", "task")
    names = [t.name for t in tasks]
    precedence = []
    for i, pair in enumerate(v.list(data, "precedence", "precedence", default=[])):
        field = f"precedence[{i}]"
        if not (isinstance(pair, (list, tuple)) and len(pair) == 2 and all(isinstance(x, str) for x in pair)):
            v.fail(field, "expected [task done first, task done after], two task names")
        for x in pair:
            if x not in names:
                v.fail(field, f"no task named '{x}'; tasks: {', '.join(names)}")
        if pair[0] == pair[1]:
            v.fail(field, "a task cannot come before itself")
        precedence.append((names.index(pair[0]), names.index(pair[1])))
    cycle = precedence_cycle(precedence, len(names))
    if cycle:
        v.fail("precedence", "contradicts itself: " + " before ".join(names[i] for i in cycle)
               + "; no order of the tasks can keep all of it")
    clearance_m = None
    if "clearance_mm" in data:
        mm = v.number(data, "clearance_mm", "clearance_mm")
        if not 0 <= mm <= MAX_CLEARANCE_MM:
            v.fail("clearance_mm", f"expected a clearance from 0 to {MAX_CLEARANCE_MM:g} mm, got {mm:g}")
        clearance_m = mm / 1000.0
    return Scenario(
        name,
        description,
        scene,
        tuple(tasks),
        os.path.abspath(source) if os.path.exists(source) else source,
        tuple(precedence),
        clearance_m,
    )


def precedence_cycle(pairs, n: int) -> list[int]:
    """A cycle of (before, after) task pairs as task indices, first repeated at the end
    ([a, b, a]), or [] when some order keeps every pair."""
    after: dict[int, list[int]] = {}
    for a, b in pairs:
        after.setdefault(a, []).append(b)
    state = [0] * n  # 0 new, 1 on the path, 2 done
    for root in range(n):
        if state[root]:
            continue
        path, stack = [], [(root, iter(after.get(root, ())))]
        state[root] = 1
        path.append(root)
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state[nxt] == 1:
                return path[path.index(nxt):] + [nxt]
            elif state[nxt] == 0:
                state[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(after.get(nxt, ()))))
    return []


# ---------------------------------------------------------------------- pieces
def _arm(v: _Validator, r: Any, field: str, base_dir: str) -> Arm:
    v.mapping(r, field)
    v.known(r, field, {"name", "urdf", "srdf", "base", "rest", "tcp_link", "touch_links", "velocity_scale",
                       "joint_limits"})
    name = v.string(r, "name", f"{field}.name")
    urdf = v.string(r, "urdf", f"{field}.urdf")
    if urdf.startswith("builtin:"):
        key = urdf.split(":", 1)[1]
        if key not in BUILTIN_URDFS:
            v.fail(
                f"{field}.urdf",
                f"unknown built-in arm '{key}'; choose one of: {', '.join('builtin:' + k for k in BUILTIN_URDFS)}",
            )
        urdf_path = os.path.join(ARM_DIR, BUILTIN_URDFS[key])
        default_touch = BUILTIN_TOUCH_LINKS
        default_limits = BUILTIN_LIMITS
    else:
        urdf_path = urdf if os.path.isabs(urdf) else os.path.join(base_dir, urdf)
        default_touch = ()
        default_limits = None
    if not os.path.isfile(urdf_path):
        v.fail(f"{field}.urdf", f"URDF file not found: {urdf_path}")
    srdf = v.string(r, "srdf", f"{field}.srdf", default="")
    srdf_path = None
    if srdf:
        srdf_path = srdf if os.path.isabs(srdf) else os.path.join(base_dir, srdf)
        if not os.path.isfile(srdf_path):
            v.fail(f"{field}.srdf", f"SRDF file not found: {srdf_path}")
    try:
        model = _load_model(os.path.abspath(urdf_path), srdf_path and os.path.abspath(srdf_path))
    except URDFError as exc:
        v.fail(f"{field}.urdf", f"robot '{name}': {exc}")
    base = _pose(v, v.get(r, "base", f"{field}.base"), f"{field}.base")
    rest = v.vector(r, "rest", f"{field}.rest", model.dof)
    bad = [
        model.joint_names[j]
        for j in range(model.dof)
        if not (model.lower[j] - 1e-9 <= rest[j] <= model.upper[j] + 1e-9)
    ]
    if bad:
        v.fail(f"{field}.rest", f"outside the joint limits for {', '.join(bad)}")
    tcp_name = v.string(r, "tcp_link", f"{field}.tcp_link", default="tcp")
    if tcp_name not in model.link_names:
        v.fail(f"{field}.tcp_link", f"no link '{tcp_name}' in {urdf_path}; links: {', '.join(model.link_names)}")
    touch = r.get("touch_links", [t for t in default_touch if t in model.link_names])
    if not isinstance(touch, list) or not all(isinstance(t, str) and t in model.link_names for t in touch):
        v.fail(f"{field}.touch_links", f"expected a list of link names of {urdf_path}")
    scale = v.number(r, "velocity_scale", f"{field}.velocity_scale", default=1.0)
    if not 0 < scale <= 1:
        v.fail(f"{field}.velocity_scale", f"must be in (0, 1], got {scale}")
    try:
        if "joint_limits" in r:
            given, label = resolve_limits_entry(r["joint_limits"], base_dir)
        elif default_limits is not None:
            given, label = read_limits_file(default_limits), os.path.basename(default_limits)
        else:
            given, label = None, "scenario"
        limits = build_limits(model.joint_names, model.velocity, given, source=label, scale=scale)
    except CoreError as exc:
        v.fail(f"{field}.joint_limits", str(exc))
    return Arm(name, model, base, rest, model.link_index(tcp_name), tuple(model.link_index(t) for t in touch), scale,
               limits)


@lru_cache(maxsize=32)
def _load_model(urdf_path: str, srdf_path: str | None) -> RobotModel:
    return RobotModel.from_urdf(urdf_path, srdf_path=srdf_path)


def _pose(v: _Validator, p: Any, field: str) -> np.ndarray:
    v.mapping(p, field)
    v.known(p, field, {"xyz", "rpy", "yaw_deg"})
    xyz = v.vector(p, "xyz", f"{field}.xyz", 3)
    if "rpy" in p and "yaw_deg" in p:
        v.fail(field, "give either 'rpy' (radians) or 'yaw_deg', not both")
    if "rpy" in p:
        rpy = v.vector(p, "rpy", f"{field}.rpy", 3)
    else:
        rpy = np.array([0.0, 0.0, math.radians(v.number(p, "yaw_deg", f"{field}.yaw_deg", default=0.0))])
    return pose(xyz, rpy)


def _box(v: _Validator, b: Any, field: str) -> Box:
    v.mapping(b, field)
    v.known(b, field, {"name", "size", "xyz", "rpy", "yaw_deg"})
    name = v.string(b, "name", f"{field}.name")
    size = v.vector(b, "size", f"{field}.size", 3)
    if np.any(size <= 0):
        v.fail(f"{field}.size", "every extent must be positive")
    return Box(name, size, _pose(v, {k: b[k] for k in ("xyz", "rpy", "yaw_deg") if k in b}, field))


def _task(v: _Validator, t: Any, field: str, index: int, scene: Scene) -> Task:
    v.mapping(t, field)
    kind = v.string(t, "type", f"{field}.type")
    dwell = v.number(t, "dwell_s", f"{field}.dwell_s", default=0.0)
    if dwell < 0:
        v.fail(f"{field}.dwell_s", "must not be negative")
    if kind == "stipple":
        v.known(t, field, {"type", "name", "point", "dwell_s"})
        raw = v.get(t, "point", f"{field}.point")
        if isinstance(raw, list) and len(raw) == 2:
            raw = list(raw) + [0.0]
        point = v.vector({"point": raw}, "point", f"{field}.point", 3)
        return Stipple(v.string(t, "name", f"{field}.name", default=f"dot-{index}"), point, dwell)
    if kind == "pick_place":
        v.known(t, field, {"type", "name", "object", "goal", "dwell_s"})
        obj_name = v.string(t, "object", f"{field}.object")
        names = [o.name for o in scene.objects]
        if obj_name not in names:
            v.fail(f"{field}.object", f"no object '{obj_name}'; objects: {', '.join(names) or 'none'}")
        obj = scene.objects[names.index(obj_name)]
        goal = _pose(v, v.get(t, "goal", f"{field}.goal"), f"{field}.goal")
        return PickPlace(
            v.string(t, "name", f"{field}.name", default=f"move-{obj_name}"), obj_name, obj.pose, goal, obj.size, dwell
        )
    if kind == "stroke":
        v.known(t, field, {"type", "name", "points", "draw_speed", "either_way", "dwell_s"})
        return _stroke(v, t, field, v.string(t, "name", f"{field}.name", default=f"stroke-{index}"), scene, dwell)
    v.fail(f"{field}.type", f"unknown task type '{kind}'; choose 'stipple', 'stroke' or 'pick_place'")
    raise AssertionError


def _split(v: _Validator, data: dict, tasks: list[Task], n_arms: int) -> list[Task]:
    """Strokes longer than `split_strokes_m` cut into pieces (`Stroke.pieces`); 'auto': longer
    than the drawing's length over twice the number of arms (a stroke that is a large share
    of one arm's work, so that another arm can take part of it)."""
    raw = data["split_strokes_m"]
    strokes = [t for t in tasks if t.kind == "stroke"]
    if raw == "auto":
        longest = sum(t.length_m for t in strokes) / (2 * n_arms) if strokes else math.inf
    else:
        longest = v.number(data, "split_strokes_m", "split_strokes_m")
        if longest <= 0:
            v.fail("split_strokes_m", f"expected a positive length [m] or 'auto', got {raw!r}")
    named = {x for pair in data.get("precedence", []) if isinstance(pair, list) for x in pair}
    out: list[Task] = []
    for t in tasks:
        pieces = t.pieces(longest) if t.kind == "stroke" else [t]
        if len(pieces) > 1 and t.name in named:
            v.fail("split_strokes_m", f"stroke '{t.name}' would be split, but the precedence names it")
        out += pieces
    return out


def _stroke(v: _Validator, t: dict, field: str, name: str, scene: Scene, dwell: float = 0.0) -> Stroke:
    """A stroke from its points ([x, y] on the table, or [x, y, z]) and options."""
    raw = v.get(t, "points", f"{field}.points")
    if not isinstance(raw, list) or len(raw) < 2:
        v.fail(f"{field}.points", f"stroke '{name}' needs a list of at least two points")
    pts = []
    for k, p in enumerate(raw):
        if isinstance(p, list) and len(p) == 2:
            p = list(p) + [0.0]
        pts.append(v.vector({"p": p}, "p", f"{field}.points[{k}]", 3))
    points = np.array(pts)
    why = stroke_problem(points)
    if why:
        v.fail(f"{field}.points", f"stroke '{name}' {why}")
    speed = v.number(t, "draw_speed", f"{field}.draw_speed", default=DRAW_SPEED_M_S)
    if speed <= 0:
        v.fail(f"{field}.draw_speed", f"stroke '{name}': the drawing speed must be positive, got {speed:g} m/s")
    either = t.get("either_way", True)
    if not isinstance(either, bool):
        v.fail(f"{field}.either_way", f"stroke '{name}': expected true or false, got {either!r}")
    return Stroke(name, points, speed, either, dwell)


def _unique(v: _Validator, names: list[str], field: str, what: str) -> None:
    seen = set()
    for n in names:
        if n in seen:
            v.fail(field, f"{what} name '{n}' is used twice")
        seen.add(n)


class _Validator:
    """Field accessors that raise `ScenarioError` naming the file and the field."""

    _MISSING = object()

    def __init__(self, source: str):
        self.source = source

    def fail(self, field: str, reason: str):
        raise ScenarioError(self.source, field, reason)

    def mapping(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            self.fail(field, f"expected a mapping, got {type(value).__name__}")

    def known(self, d: dict, field: str, allowed: set[str]) -> None:
        extra = sorted(set(d) - allowed)
        if extra:
            self.fail(field, f"unknown key(s) {', '.join(map(str, extra))}; allowed: {', '.join(sorted(allowed))}")

    def get(self, d: dict, key: str, field: str, default: Any = _MISSING) -> Any:
        if key in d:
            return d[key]
        if default is self._MISSING:
            self.fail(field, "is required")
        return default

    def string(self, d, key, field, default: Any = _MISSING) -> str:
        val = self.get(d, key, field, default)
        if not isinstance(val, str) or (default is self._MISSING and not val):
            self.fail(field, f"expected a non-empty string, got {val!r}")
        return val

    def number(self, d, key, field, default: Any = _MISSING) -> float:
        val = self.get(d, key, field, default)
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            self.fail(field, f"expected a number, got {val!r}")
        return float(val)

    def list(self, d, key, field, default: Any = _MISSING, min_len: int = 0, max_len: int | None = None) -> list:
        val = self.get(d, key, field, default)
        if not isinstance(val, list):
            self.fail(field, f"expected a list, got {type(val).__name__}")
        if len(val) < min_len:
            self.fail(field, f"needs at least {min_len} entr{'y' if min_len == 1 else 'ies'}")
        if max_len is not None and len(val) > max_len:
            self.fail(field, f"has {len(val)} entries; at most {max_len} are supported")
        return val

    def vector(self, d, key, field, n: int) -> np.ndarray:
        val = self.get(d, key, field)
        if not isinstance(val, list) or len(val) != n:
            got = f"{len(val)} values" if isinstance(val, list) else repr(val)
            self.fail(field, f"expected a list of {n} numbers, got {got}")
        for x in val:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                self.fail(field, f"expected numbers, got {x!r}")
        return np.array(val, dtype=float)
