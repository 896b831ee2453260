"""The problem editor: where the scenario comes from, and drawing dots, objects and arms on it.

The problem is a scenario dict in `st.session_state["problem"]` (the file schema), edited
only through `core.io.authoring` and accepted only if `core.io.scenario.from_dict` validates it,
so a bad edit shows a message and leaves the last good problem in place.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile

import numpy as np
import streamlit as st
import yaml
from PIL import Image, UnidentifiedImageError

from app.views import GRID_M, table_view
from core.io import authoring as au
from core.io.scenario import Scenario, builtin_names, from_dict, resolve
from core.io.stipple import picture_dots, word_image
from core.model.errors import CoreError
from core.model.tasks import stroke_problem
from core.planning.reachability import Reachability, analyse

state = st.session_state
DEFAULT_SCENARIO = "grid-2"


# ------------------------------------------------------------------ the problem in session state
def set_problem(data: dict, folder: str | None = None) -> bool:
    """Accept `data` as the problem if it is a valid scenario; otherwise say why and keep the old one."""
    try:
        scenario_of(data, folder or state.get("problem_dir"))
    except (CoreError, ValueError, KeyError, TypeError) as exc:
        state["edit_error"] = f"That change was not applied: {exc}"
        return False
    state["problem"] = data
    if folder is not None:
        state["problem_dir"] = folder
    state["rev"] = state.get("rev", 0) + 1
    state.pop("edit_error", None)
    return True


def scenario_of(data: dict, folder: str | None) -> Scenario:
    """The validated scenario of a problem dict, written to a file so results can copy it
    (one file per content: a run's source never changes under it while the user edits).
    Cached on the file's text: rebuilding arm models on every rerun would make the page slow."""
    text = au.to_yaml(data)
    cache = state.setdefault("_scenarios", {})
    if text not in cache:
        folder = folder or tempfile.mkdtemp(prefix="problem-")
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        path = os.path.join(folder, f"{_safe(str(data.get('name', 'problem')))}-{digest}.yaml")
        with open(path, "w") as f:  # first, so relative URDF paths resolve next to it
            f.write(text)
        scenario = from_dict(yaml.safe_load(text), source=path)
        cache.clear()
        cache[text] = scenario
    return cache[text]


def current() -> Scenario | None:
    data = state.get("problem")
    return None if data is None else scenario_of(data, state.get("problem_dir"))


def reachability(scenario: Scenario) -> Reachability:
    """IK for every task on every arm, cached per problem (grid-4 takes about 2 s)."""
    key = au.to_yaml(state["problem"])
    if state.get("_reach_key") != key:
        with st.spinner("checking which arm reaches which task..."):
            state["_reach"] = analyse(scenario, memo=state.setdefault("_ik_memo", {}))
        state["_reach_key"] = key
    return state["_reach"]


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in name) or "problem"


# ------------------------------------------------------------------ sidebar: where the problem comes from
def problem_source() -> None:
    st.sidebar.header("Problem")
    source = st.sidebar.radio("Start from", ["built-in scenario", "my scenario file"], key="source", horizontal=True)
    if source == "built-in scenario":
        names = builtin_names()
        name = st.sidebar.selectbox("Scenario", names, index=names.index(DEFAULT_SCENARIO), key="scenario")
        if state.get("problem_from") != ("builtin", name):
            with open(resolve(name)) as f:
                set_problem(yaml.safe_load(f), tempfile.mkdtemp(prefix="problem-"))
            state["problem_from"] = ("builtin", name)
    else:
        up = st.sidebar.file_uploader("Scenario file (YAML or JSON)", type=["yaml", "yml", "json"], key="upload")
        if up is not None and state.get("problem_from") != ("upload", up.file_id):
            state["problem_from"] = ("upload", up.file_id)
            data, error = parse_upload(up.name, up.getvalue())
            if error:
                state["edit_error"] = error
            elif not set_problem(data, tempfile.mkdtemp(prefix="upload-")):
                state["edit_error"] = state["edit_error"].replace("That change was not applied",
                                                                  f"{up.name} is not a usable scenario")
        elif up is None and "problem" not in state:
            st.info("Upload a scenario file (the schema is in assets/scenarios/README.md), or pick a built-in one.")
    if "problem" in state:
        st.sidebar.download_button("Download this problem (scenario.yaml)", au.to_yaml(state["problem"]),
                                   file_name=f"{_safe(state['problem'].get('name', 'problem'))}.yaml",
                                   key="dl-scenario")


def parse_upload(name: str, content: bytes) -> tuple[dict | None, str]:
    """(scenario dict, '') or (None, a message naming the file and the problem)."""
    try:
        data = json.loads(content) if name.endswith(".json") else yaml.safe_load(content)
    except (yaml.YAMLError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        return None, f"{name} is not valid {'JSON' if name.endswith('.json') else 'YAML'}: {exc}"
    if not isinstance(data, dict):
        return None, f"{name} is not a usable scenario: expected a mapping at the top level"
    return data, ""


# ------------------------------------------------------------------ the editor
def editor(scenario: Scenario) -> None:
    """Top view with click-to-edit, and the tables and tools beside it."""
    data = state["problem"]
    rev = state.get("rev", 0)
    reach = reachability(scenario)
    stippling = any(t.get("type") in ("stipple", "stroke") for t in data.get("tasks", [])) or bool(
        data.get("strokes"))
    pen = state.setdefault("pen_points", [])
    left, right = st.columns([3, 2])
    with right:
        if stippling:
            mode = st.radio("A click on the table", ["adds a dot", "adds a stroke point",
                                                     "deletes dots and strokes (click, box or lasso)"],
                            key="click_mode", horizontal=True)
            if mode.startswith("adds a stroke"):
                _stroke_tools(data, pen)
            targets: list[str] = []
        else:
            names = [r["object"] for r in au.object_rows(data)]
            targets = [f"start of {n}" for n in names] + [f"goal of {n}" for n in names]
            mode = st.selectbox("A click on the table places the", targets, key="click_target")
    with left:
        fig = table_view(scenario, reach, clickable=True, pending=pen)
        event = st.plotly_chart(fig, key=f"canvas-{rev}", on_select="rerun",
                                selection_mode=("points", "box", "lasso"), config={"displaylogo": False})
        points = [dict(p) for p in (event.selection.points if event and event.selection else [])]
        if points and mode.startswith("adds a stroke"):
            grid = [p for p in points if p.get("curve_number") == fig.layout.meta.get("grid")]
            if len(points) == 1 and len(grid) == 1:
                xy = [round(float(grid[0]["x"]), 3), round(float(grid[0]["y"]), 3)]
                if not pen or xy != pen[-1]:
                    pen.append(xy)
                    st.rerun()
        elif points:
            new = apply_selection(data, mode, points, fig.layout.meta)
            if new is not None:
                _apply(new)
        unreachable = reach.unreachable_tasks(len(scenario.tasks))
        if unreachable:
            arms = [a.name for a in scenario.scene.arms]
            st.warning("No arm can reach: " + "; ".join(
                f"**{scenario.tasks[t].name}** ({reach.why(t, arms)})" for t in unreachable)
                + ". Move or delete these before searching.")
        for c in reach.rest_conflicts:
            st.warning(c)
    with right:
        tabs = st.tabs(["Dots" if stippling else "Objects", "Strokes", "Arms", "Dots from a picture",
                        "Strokes from text, SVG or a picture"])
        with tabs[0]:
            (_dots_table if stippling else _objects_table)(data, rev)
        with tabs[1]:
            _strokes_table(data, rev)
        with tabs[2]:
            _arms_table(data, rev)
        with tabs[3]:
            _from_picture(data, rev)
        with tabs[4]:
            _strokes_from(data, rev)
    if state.get("edit_error"):
        st.error(state["edit_error"])


def apply_selection(data: dict, mode: str, points: list[dict], meta: dict) -> dict | None:
    """A plotly selection on the top view -> the edited problem (None: nothing to do).

    `meta` names the trace numbers of the click grid and the dots (`table_view`). Adding or
    placing takes one clicked grid point; deleting takes every selected dot."""
    grid = [p for p in points if p.get("curve_number") == meta.get("grid")]
    picked = [p for p in points if p.get("curve_number") == meta.get("dots")]
    dots = au.stipple_points(data)
    one_click = len(points) == 1 and len(grid) == 1
    if mode.startswith("adds"):
        if not one_click:
            return None
        xy = np.array([[grid[0]["x"], grid[0]["y"]]])
        if len(dots) and np.min(np.linalg.norm(dots - xy, axis=1)) < GRID_M / 2:
            return None  # already a dot there
        return au.with_dots(data, np.vstack([dots, xy]))
    if mode.startswith("deletes"):
        gone = {int(p.get("customdata", p.get("point_index"))) for p in picked}
        named = meta.get("strokes") or {}
        cut = {named[str(p.get("curve_number"))] for p in points if str(p.get("curve_number")) in named}
        lines = au.stroke_lines(data)
        whole = {f"stroke-{k}" for k in range(len(lines))} | {t.get("name") for t in data.get("tasks", [])}
        cut = {n if n in whole else n.rsplit(".", 1)[0] for n in cut}  # a piece of a cut stroke: the stroke
        keep = [ln for k, ln in enumerate(lines) if f"stroke-{k}" not in cut]
        others = [t for t in data.get("tasks", []) if t.get("type") == "stroke" and t.get("name") not in cut]
        if (not gone and not cut) or len(dots) - len(gone) + len(keep) + len(others) < 1:
            return None  # a scenario needs at least one task
        out = au.with_strokes(data, keep)
        out["tasks"] = [t for t in out.get("tasks", []) if not (t.get("type") == "stroke" and t.get("name") in cut)]
        return au.with_dots(out, np.delete(dots, sorted(gone), axis=0)) if gone else out
    if mode.startswith(("start of ", "goal of ")):
        if not one_click:
            return None
        which, name = mode.split(" of ", 1)
        rows = au.object_rows(data)
        for r in rows:
            if r["object"] == name:
                keys = ("x", "y") if which == "start" else ("goal_x", "goal_y")
                r[keys[0]], r[keys[1]] = round(float(grid[0]["x"]), 3), round(float(grid[0]["y"]), 3)
        return au.with_objects(data, rows)
    return None


def _stroke_tools(data: dict, pen: list) -> None:
    """The stroke being drawn: how many points it has, and finishing or dropping it."""
    st.caption(f"Click points of a stroke on the table, then finish it: {len(pen)} so far." if pen else
               "Click the points of a stroke on the table, one after the other; then finish it.")
    a, b = st.columns(2)
    if a.button("Finish the stroke", key="stroke-finish", disabled=len(pen) < 2):
        line = np.array(pen, float)
        why = stroke_problem(np.column_stack([line, np.zeros(len(line))]))
        if why:
            state["edit_error"] = f"The stroke you drew {why}; it was not added."
        else:
            pen.clear()
            state["edit_error"] = ""
            _apply(au.with_strokes(data, au.stroke_lines(data) + [line]))
    if b.button("Drop it", key="stroke-drop", disabled=not pen):
        pen.clear()
        st.rerun()


def _apply(data: dict) -> None:
    """Take an edit (if it validates) and redraw the page with it."""
    if set_problem(data):
        st.rerun()


def _dots_table(data: dict, rev: int) -> None:
    pts = au.stipple_points(data)
    rows = [{"x [m]": float(x), "y [m]": float(y)} for x, y in pts]
    edited = st.data_editor(rows, key=f"dots-{rev}", num_rows="dynamic", hide_index=False, height=260,
                            column_config={"x [m]": st.column_config.NumberColumn(format="%.3f", step=0.005),
                                           "y [m]": st.column_config.NumberColumn(format="%.3f", step=0.005)})
    new = np.array([[r["x [m]"], r["y [m]"]] for r in edited if r.get("x [m]") is not None
                    and r.get("y [m]") is not None], float).reshape(-1, 2)
    st.caption(f"{len(pts)} dots. Edit a cell to move a dot, select rows and press delete to remove them, "
               "or add rows at the bottom.")
    if len(new) and (new.shape != pts.shape or not np.allclose(new, pts)):
        _apply(au.with_dots(data, new))
    if st.button("Clear all but the first dot", key=f"clear-{rev}") and len(pts) > 1:
        _apply(au.with_dots(data, pts[:1]))


def _strokes_table(data: dict, rev: int) -> None:
    """The strokes' points, one row each: edit a cell to move a point, delete rows to drop
    points (a stroke left with fewer than two goes), add rows to extend a stroke."""
    lines = au.stroke_lines(data)
    rows = [{"stroke": k, "x [m]": float(x), "y [m]": float(y)} for k, ln in enumerate(lines) for x, y in ln]
    num = st.column_config.NumberColumn
    edited = st.data_editor(rows, key=f"strokes-{rev}", num_rows="dynamic", hide_index=True, height=260,
                            column_config={"stroke": num(format="%d", step=1, min_value=0),
                                           "x [m]": num(format="%.3f", step=0.005),
                                           "y [m]": num(format="%.3f", step=0.005)})
    st.caption(f"{len(lines)} strokes, {len(rows)} points, in drawing order per stroke. Draw one on the table "
               "with *adds a stroke point*.")
    if edited != rows:
        new: dict[int, list] = {}
        for r in edited:
            if None not in (r.get("stroke"), r.get("x [m]"), r.get("y [m]")):
                new.setdefault(int(r["stroke"]), []).append([r["x [m]"], r["y [m]"]])
        _apply(au.with_strokes(data, [np.array(v, float) for _, v in sorted(new.items()) if len(v) >= 2]))
    split = st.checkbox("Cut long strokes so that another arm can share them", value="split_strokes_m" in data,
                        key=f"strokes-split-{rev}", help="Strokes longer than the drawing's length over twice the "
                        "number of arms are drawn in pieces, each by whichever arm the search gives it.")
    if split != ("split_strokes_m" in data):
        new_data = dict(data, split_strokes_m="auto") if split else {k: x for k, x in data.items()
                                                                      if k != "split_strokes_m"}
        _apply(new_data)
    if lines and st.button("Delete every stroke", key=f"strokes-clear-{rev}"):
        _apply(au.with_strokes(data, []))


def _strokes_from(data: dict, rev: int) -> None:
    """Strokes made from text in a single-line font, an SVG file's paths, or a picture's
    outlines or centre lines, added to the problem."""
    from core.io.stroke_sources import strokes_from

    kind = st.radio("Make strokes from", ["text", "an SVG file", "a picture's outlines", "a picture's centre lines"],
                    horizontal=True, key="strokes_kind")
    up = None
    if kind == "text":
        text = st.text_input("Text", "HELLO", key="strokes_text")
    else:
        types = ["svg"] if kind == "an SVG file" else ["png", "jpg", "jpeg", "gif", "bmp", "webp"]
        up = st.file_uploader("SVG file" if kind == "an SVG file" else "Image", type=types, key=f"strokes_file_{kind}")
    centre, _ = au.table_box(data)
    c1, c2, c3 = st.columns(3)
    width = c1.number_input("Width [m]", 0.05, 1.5, 0.3, step=0.05, key="strokes_width")
    cx = c2.number_input("Centre x [m]", -2.0, 2.0, float(round(centre[0], 2)), step=0.05, key="strokes_cx")
    cy = c3.number_input("Centre y [m]", -2.0, 2.0, float(round(centre[1], 2)), step=0.05, key="strokes_cy")
    if st.button("Add these strokes", key="strokes_go"):
        at = dict(width_m=float(width), centre=(float(cx), float(cy)))
        tmp = None  # an uploaded SVG's temporary file, named as the upload in messages
        try:
            if kind == "text":
                new = strokes_from("text", text, **at)
            elif up is None:
                raise CoreError("upload a file first")
            elif kind == "an SVG file":
                with tempfile.NamedTemporaryFile(suffix=".svg") as f:
                    f.write(up.getvalue())
                    f.flush()
                    tmp = f.name
                    new = strokes_from("svg", f.name, **at)
            else:
                new = strokes_from("outline" if "outline" in kind else "centre", Image.open(io.BytesIO(up.getvalue())),
                                   **at)
        except (CoreError, ValueError, UnidentifiedImageError, OSError) as exc:
            why = str(exc).replace(tmp, up.name) if tmp and up is not None else str(exc)
            state["edit_error"] = f"No strokes made: {why}"
            return
        _apply(au.with_strokes(data, au.stroke_lines(data) + new))
    st.caption("Text in a Hershey single-line font; an SVG's paths and shapes; a picture's dark shapes as outlines "
               "or centre lines. Added to the tasks there are.")


def _objects_table(data: dict, rev: int) -> None:
    rows = au.object_rows(data)
    n = st.number_input("Objects", 1, 16, len(rows), key=f"n-objects-{rev}")
    if n != len(rows):
        _apply(au.with_object_count(data, int(n)))
    edited = st.data_editor(rows, key=f"objects-{rev}", hide_index=True, disabled=["object"], height=260,
                            column_config={k: st.column_config.NumberColumn(format="%.3f", step=0.01)
                                           for k in ("x", "y", "goal_x", "goal_y", "size")})
    st.caption("Positions in metres: where each cube starts and where it must end. Click the table to place one.")
    if edited != rows:
        _apply(au.with_objects(data, edited))


def _arms_table(data: dict, rev: int) -> None:
    rows = au.arm_rows(data)
    n = st.number_input("Arms", 1, 4, len(rows), key=f"n-arms-{rev}")
    if n != len(rows):
        _apply(au.with_arm_count(data, int(n)))
    edited = st.data_editor(rows, key=f"arms-{rev}", hide_index=True, height=190,
                            column_config={"x": st.column_config.NumberColumn("x [m]", format="%.3f", step=0.01),
                                           "y": st.column_config.NumberColumn("y [m]", format="%.3f", step=0.01),
                                           "yaw_deg": st.column_config.NumberColumn("yaw [deg]", step=5),
                                           "velocity_scale": st.column_config.NumberColumn(
                                               "velocity scale", min_value=0.05, max_value=1.0, step=0.05)})
    st.caption("Base positions and headings on the table; the velocity scale multiplies the URDF joint speed limits. "
               "Rest poses fold away from the table centre.")
    if edited != rows:
        _apply(au.with_arms(data, edited))


def _from_picture(data: dict, rev: int) -> None:
    kind = st.radio("Make dots from", ["a word", "an image"], horizontal=True, key="picture_kind")
    if kind == "a word":
        word = st.text_input("Word", "HI", key="picture_word")
        image = None
    else:
        up = st.file_uploader("Image (PNG, JPEG)", type=["png", "jpg", "jpeg", "gif", "bmp", "webp"], key="picture")
        word, image = None, up
    pts = au.stipple_points(data)
    centre, size = au.table_box(data)
    default = pts.mean(axis=0) if len(pts) else centre
    c1, c2, c3 = st.columns(3)
    n = c1.number_input("Dots", 1, 300, 30, key="picture_n")
    width = c2.number_input("Width [m]", 0.05, 1.5, 0.3, step=0.05, key="picture_width")
    cx = c3.number_input("Centre x [m]", -2.0, 2.0, float(round(default[0], 2)), step=0.05, key="picture_cx")
    cy = c3.number_input("Centre y [m]", -2.0, 2.0, float(round(default[1], 2)), step=0.05, key="picture_cy")
    if st.button("Replace the tasks by these dots", key="picture_go"):
        try:
            img = word_image(word) if word is not None else Image.open(io.BytesIO(image.getvalue())) if image else None
            if img is None:
                raise ValueError("upload an image first")
            new = picture_dots(img, int(n), centre=(cx, cy), width_m=float(width), seed=int(state.get("seed", 0)))
        except (ValueError, UnidentifiedImageError, OSError) as exc:
            state["edit_error"] = f"No dots made: {exc}"
            return
        _apply(au.with_dots(data, new))
    st.caption("Weighted Voronoi stippling: dark areas get more dots, spread evenly. Replaces every task.")
