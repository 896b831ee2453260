"""Writing a solved problem to a directory, and reading it back for re-verification.

Files: `summary.json` (the figures, the best sequence, and a scene description any other
tool can replay), `plan.json` (the plan itself, exactly), `trajectories.csv` (one row per
time sample at a chosen rate, one column per `<robot>/<joint>`, optionally their velocities
and accelerations), `tasks.csv` (robot, task, start, finish), `animation.html` (the plan in 3D, see `animation`),
`progress.csv` (the anytime log), `makespan.html` / `makespan.png` (the search against
computation time), and a copy of the scenario file.
"""
from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence

import numpy as np

from core.model.contacts import ContactSpan
from core.model.errors import CoreError
from core.model.plan import Carry, ObjectTrack, Plan, TaskRecord
from core.model.scene import Scene
from core.model.trajectory import Trajectory


def finite_or_none(x):
    """A number for JSON: None for a missing or non-finite value."""
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def scene_description(scene: Scene) -> dict:
    return {
        "robots": [
            {
                "name": a.name,
                "urdf": os.path.abspath(a.model.urdf_path),
                "base_pose": np.asarray(a.base).tolist(),
                "joint_names": list(a.model.joint_names),
                "rest": np.asarray(a.rest).tolist(),
                "velocity_scale": a.velocity_scale,
                "velocity_limits": np.asarray(a.velocity_limits).tolist(),
                "acceleration_limits": np.asarray(a.acceleration_limits).tolist(),
                "jerk_limits": np.asarray(a.jerk_limits).tolist(),
                "limits": a.limits.describe(a.model.joint_names),
            }
            for a in scene.arms
        ],
        "obstacles": [
            {"name": b.name, "size": np.asarray(b.size).tolist(), "pose": np.asarray(b.pose).tolist()}
            for b in scene.obstacles
        ],
        "objects": [
            {"name": o.name, "size": np.asarray(o.size).tolist(), "pose": np.asarray(o.pose).tolist()}
            for o in scene.objects
        ],
    }


def plan_to_dict(plan: Plan) -> dict:
    def traj(tr: Trajectory):
        return {"times": tr.times.tolist(), "positions": tr.positions.tolist(),
                "velocities": tr.velocities.tolist(), "accelerations": tr.accelerations.tolist()}

    return {
        "trajectories": [traj(tr) for tr in plan.trajectories],
        "objects": [{"initial_pose": t.initial_pose.tolist(),
                     "carries": [{"arm": c.arm, "t_pick": c.t_pick, "t_place": c.t_place,
                                  "grasp_in_tcp": c.grasp_in_tcp.tolist(), "place_pose": c.place_pose.tolist()}
                                 for c in t.carries]} for t in plan.objects],
        "tasks": [{"task": r.task, "robot": r.robot, "start_s": r.start_s, "finish_s": r.finish_s,
                   "events": [[k, t] for k, t in r.events], "fallback": r.fallback,
                   "contacts": [[c.event, c.t0, c.t1] for c in r.contacts]} for r in plan.tasks],
        "escape_from": list(plan.escape_from),
    }


def plan_from_dict(scene: Scene, d: dict) -> Plan:
    try:
        trajs = []
        for t in d["trajectories"]:
            if "linear" in t or ("velocities" in t) != ("accelerations" in t):
                raise CoreError("plan.json was written by an older version of this tool (piecewise-linear "
                                "trajectories); solve the scenario again")
            trajs.append(Trajectory(np.array(t["times"], float), np.array(t["positions"], float),
                                    np.array(t["velocities"], float) if "velocities" in t else None,
                                    np.array(t["accelerations"], float) if "accelerations" in t else None))
        objs = tuple(ObjectTrack(np.array(o["initial_pose"]), tuple(
            Carry(int(c["arm"]), float(c["t_pick"]), float(c["t_place"]), np.array(c["grasp_in_tcp"]),
                  np.array(c["place_pose"])) for c in o["carries"])) for o in d["objects"])
        tasks = tuple(TaskRecord(r["task"], r["robot"], float(r["start_s"]), float(r["finish_s"]),
                                 tuple((k, float(t)) for k, t in r["events"]), bool(r.get("fallback", False)),
                                 tuple(ContactSpan(str(k), float(a), float(b)) for k, a, b in r.get("contacts", [])))
                      for r in d["tasks"])
    except CoreError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise CoreError(f"plan.json is not a plan written by this tool: {exc}") from exc
    if len(trajs) != len(scene.arms) or len(objs) != len(scene.objects):
        raise CoreError("plan.json does not match the scenario (different robot or object count)")
    return Plan(scene, tuple(trajs), objs, tasks, tuple(d.get("escape_from", [None] * len(trajs))))


DEFAULT_RATE_HZ = 100.0
COLUMNS = ("position", "velocity", "acceleration")


def trajectory_rows(plan: Plan, rate_hz: float = DEFAULT_RATE_HZ) -> np.ndarray:
    """(T,) sample times k / rate from 0 until the last sample at or after the plan's end."""
    if not rate_hz > 0:
        raise CoreError(f"the export rate must be positive, got {rate_hz}")
    n = int(math.ceil(plan.end_time * rate_hz - 1e-9))
    return np.arange(n + 1) / rate_hz


def write_trajectories_csv(path: str, plan: Plan, rate_hz: float = DEFAULT_RATE_HZ,
                           columns: Sequence[str] = ("position",)) -> None:
    """One row every 1 / rate_hz seconds from t = 0: `time`, then `<robot>/<joint>` for
    every joint (positions [rad]), then, when asked for, `<robot>/<joint>/velocity` [rad/s]
    and `<robot>/<joint>/acceleration` [rad/s^2]. The values are the plan's exactly at
    those instants (10 decimals), so differencing the rows stays within the joint limits."""
    bad = [c for c in columns if c not in COLUMNS]
    if bad or "position" not in columns:
        raise CoreError(
            f"CSV columns must include 'position' and be among {', '.join(COLUMNS)}; got {', '.join(columns)}"
        )
    times = trajectory_rows(plan, rate_hz)
    names = [f"{a.name}/{j}" for a in plan.scene.arms for j in a.model.joint_names]
    blocks, header = [], ["time"]
    for kind in COLUMNS:
        if kind not in columns:
            continue
        values = [
            getattr(tr, {"position": "at", "velocity": "velocity_at", "acceleration": "acceleration_at"}[kind])(times)
            for tr in plan.trajectories
        ]
        blocks.append(np.hstack(values))
        header += names if kind == "position" else [f"{n}/{kind}" for n in names]
    table = np.hstack(blocks)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for t, row in zip(times, table):
            w.writerow([f"{t:.6f}"] + [f"{x:.10f}" for x in row])


def write_tasks_csv(path: str, plan: Plan) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["robot", "task", "start", "finish", "fallback"])
        for r in sorted(plan.tasks, key=lambda r: r.finish_s):
            w.writerow([r.robot, r.task, f"{r.start_s:.4f}", f"{r.finish_s:.4f}", int(r.fallback)])


def write_progress_csv(path: str, log: Sequence) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["wall_s", "evaluation", "restart", "current_makespan", "best_makespan", "status", "makespan",
                    "cache_hit_rate", "pruned", "screened", "seconds"])
        for p in log:
            w.writerow([f"{p.wall_s:.3f}", p.evaluation, p.restart, _fmt(p.current), _fmt(p.best), p.status,
                        _fmt(p.makespan), f"{p.cache_hit_rate:.3f}", p.pruned, p.screened,
                        f"{p.seconds:.3f}"])


def _fmt(x: float) -> str:
    return f"{x:.4f}" if math.isfinite(x) else ""


def makespan_figure(log: Sequence, *, greedy: float | None, single_arm: float | None, lower_bound: float | None,
                    title: str = ""):
    """Plotly figure: current (dashed) and best (solid) makespan against computation time,
    baselines and the lower bound as horizontal lines."""
    import plotly.graph_objects as go

    t = [p.wall_s for p in log]
    cur = [p.current if math.isfinite(p.current) else None for p in log]
    best = [p.best if math.isfinite(p.best) else None for p in log]
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=t, y=cur, name="current sequence", mode="lines", line=dict(dash="dash", shape="hv")))
    fig.add_trace(go.Scatter(x=t, y=best, name="best so far", mode="lines", line=dict(width=3, shape="hv")))
    for value, name, color in ((greedy, "greedy", "#d62728"), (single_arm, "single arm", "#9467bd"),
                               (lower_bound, "lower bound", "#7f7f7f")):
        if value is not None and math.isfinite(value):
            fig.add_hline(y=value, line=dict(color=color, dash="dot"), annotation_text=f"{name} {value:.2f} s",
                          annotation_position="top right")
    fig.update_layout(title=title, xaxis_title="computation time [s]", yaxis_title="makespan [s]",
                      template="plotly_white", legend=dict(orientation="h", y=-0.2))
    return fig


def write_figure(fig, html_path: str, png_path: str | None) -> PngJob | None:
    """Write the HTML, and start the PNG (`PngJob`) unless `png_path` is None."""
    fig.write_html(html_path, include_plotlyjs="cdn")
    return PngJob(fig, png_path) if png_path is not None else None


_PNG_SCRIPT = (
    "import sys, plotly.io as pio\n"
    "with open(sys.argv[1]) as f:\n"
    "    fig = pio.from_json(f.read())\n"
    "fig.write_image(sys.argv[2], width=900, height=500)\n"
)


class PngJob:
    """A figure rendered to PNG by another process while the caller goes on: kaleido starts a
    Chromium for it, seconds of one core that the other files are written in meanwhile.
    Needs kaleido and a Chrome/Chromium; without them `finish` says why there is no PNG."""

    def __init__(self, fig, png_path: str):
        self.png_path = png_path
        self._note: str | None = None
        if os.path.exists(png_path):  # an old one must not pass for this one
            os.remove(png_path)
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            f.write(fig.to_json())
            self._json = f.name
        self._proc = subprocess.Popen([sys.executable, "-c", _PNG_SCRIPT, self._json, png_path],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    def finish(self, timeout_s: float | None = 120.0) -> str:
        """Wait for the PNG; '' when it was written, else why not (the HTML has the same plot).
        Asked again, the same answer."""
        if self._note is not None:
            return self._note
        try:
            _, err = self._proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.communicate()
            err = f"TimeoutExpired: no image after {timeout_s:.0f} s"
        finally:
            os.unlink(self._json)
        if self._proc.returncode == 0 and os.path.isfile(self.png_path):
            self._note = ""
        else:
            last = [ln for ln in (err or "").strip().splitlines() if ln.strip()]
            self._note = f"makespan.png not written ({(last[-1] if last else 'no reason given')[:160]})"
        return self._note


def copy_scenario(source: str, out_dir: str) -> str:
    """Copy the scenario file into the result, with relative URDF/SRDF paths made absolute
    (the copy lives elsewhere)."""
    import yaml

    with open(source) as f:
        data = json.load(f) if source.endswith(".json") else yaml.safe_load(f)
    base = os.path.dirname(os.path.abspath(source))
    for r in data.get("robots", []) if isinstance(data, dict) else []:
        for key in ("urdf", "srdf"):
            v = r.get(key) if isinstance(r, dict) else None
            if isinstance(v, str) and not v.startswith("builtin:") and not os.path.isabs(v):
                r[key] = os.path.join(base, v)
    dest = os.path.join(out_dir, "scenario.yaml")
    with open(dest, "w") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return dest


def read_result(out_dir: str):
    """(scenario, plan, summary) of a directory written by `solve`."""
    from core.io.scenario import load

    summary_path = os.path.join(out_dir, "summary.json")
    if not os.path.isfile(summary_path):
        raise CoreError(f"{out_dir}: no summary.json (not a directory written by `solve`)")
    with open(summary_path) as f:
        summary = json.load(f)
    scen = [os.path.join(out_dir, n) for n in os.listdir(out_dir) if n.startswith("scenario.")]
    if not scen:
        raise CoreError(f"{out_dir}: the scenario file copy is missing")
    sc = load(scen[0])
    plan_path = os.path.join(out_dir, "plan.json")
    if not os.path.isfile(plan_path):
        raise CoreError(f"{out_dir}: plan.json is missing")
    with open(plan_path) as f:
        plan = plan_from_dict(sc.scene, json.load(f))
    return sc, plan, summary
