"""Streamlit app: set up a multi-arm problem, run the search in the background, watch it,
see the arms in 3D, download the result.

    .venv/bin/streamlit run app/main.py

State lives in `st.session_state`; planning lives in `core`; this file only wires widgets
to them (`editor.py` for the problem, `job.py` for the background search, `views.py` for plots).
"""
from __future__ import annotations

import os
from collections import Counter

import streamlit as st

from app import editor
from app.delays import delay_panel
from app.job import Job
from app.views import gantt, joints
from core import METHODS, SolveResult, SolveSettings
from core.io.export import makespan_figure
from core.io.scenario import MAX_CLEARANCE_MM
from core.model.contacts import DEFAULT_CLEARANCE_M
from core.model.errors import CoreError

ORDERS = {"auto": None, "serial": True, "free": False}
"""The sidebar's finishing orders, as `SolveSettings.serial`."""

st.set_page_config(page_title="Multi-arm task planner", page_icon="🦾", layout="wide")
state = st.session_state
DOWNLOADS = ("trajectories.csv", "tasks.csv", "summary.json", "schedule.json", "animation.html")
METHOD_HELP = {"descent": "greedy descent over task sequences, with restarts (the search)",
               "greedy": "each arm in turn takes the nearest task left",
               "single-arm": "the best single arm does every task"}


def search_settings(scenario) -> None:
    st.sidebar.header("Search")
    method = st.sidebar.radio("Method", METHODS, key="method", horizontal=True, help="; ".join(
        f"{k}: {v}" for k, v in METHOD_HELP.items()))
    budget = st.sidebar.slider("Time budget [s]", 5, 600, 30, step=5, key="time_limit",
                               help="wall-clock time for the search; the baselines are computed alongside")
    seed = st.sidebar.number_input("Seed", 0, 10_000, 0, key="seed", help="same seed, same plan")
    workers = st.sidebar.number_input("Workers", 1, max(1, os.cpu_count() or 1), 1, key="workers",
                                      help="candidate sequences evaluated in parallel processes")
    order = st.sidebar.radio("Finishing order", list(ORDERS), 0, key="order", horizontal=True,
                             help="serial: a task finishes no earlier than every task before it in the sequence "
                                  "(the paper's rule); free: it waits only for its own arm's previous task and the "
                                  "precedence; auto: serial up to two arms, free with more (arms taking turns)")
    poses = st.sidebar.number_input("Poses per task", 1, 6, 1, key="pose_options",
                                    help="other IK solutions or grasps per task and arm, tried when the other arms "
                                         "hold the first one up (more planning per sequence)")
    default_mm = (scenario.clearance() if scenario is not None else DEFAULT_CLEARANCE_M) * 1000
    clearance = st.sidebar.number_input("Clearance [mm]", 0.0, MAX_CLEARANCE_MM, float(default_mm), step=1.0,
                                        key="clearance_mm",
                                        help="how far every arm keeps from the other arms, the obstacles and the "
                                             "objects, over the whole motion (the pen on its dot and the hand on "
                                             "its object excepted)")
    job: Job | None = state.get("job")
    running = job is not None and job.running
    c1, c2 = st.sidebar.columns(2)
    if c1.button("Run", type="primary", disabled=running or scenario is None, key="run", width="stretch"):
        settings = SolveSettings(method=method, time_limit_s=float(budget), seed=int(seed), workers=int(workers),
                                 serial=ORDERS[order], pose_options=int(poses), clearance_m=float(clearance) / 1000)
        state["job"] = Job(scenario, settings).start()
        state.pop("result_view", None)
        st.rerun()
    if c2.button("Stop", disabled=not running, key="stop", width="stretch"):
        job.stop()


def progress_panel() -> None:
    """The search as it runs: progress bar and live makespan plot; a full rerun when it ends."""
    job: Job | None = state.get("job")
    if job is None:
        st.info("Set up the problem above, then press **Run** in the sidebar.")
        return
    log = list(job.log)
    if job.running:
        elapsed = log[-1].wall_s if log else 0.0
        best = f"{log[-1].best:.2f} s" if log and log[-1].best < float("inf") else "-"
        st.progress(
            min(1.0, elapsed / max(job.time_limit_s, 1e-9)),
            text=f"searching {job.scenario.name} ({job.method}): {len(log)} sequence{'s' if len(log) != 1 else ''}"
            f" planned{_skipped(log)}, best makespan {best}",
        )
    elif state.get("shown") is not job:
        state["shown"] = job
        st.rerun(scope="app")  # draw the result outside this auto-refreshing fragment
    if job.error:
        st.error(job.error)
    res = job.result
    if not log and not job.running and res is not None and res.plan is not None:
        st.caption(f"{job.method}: one sequence planned in {res.seconds:.1f} s.")
    if log:
        st.plotly_chart(makespan_figure(log, greedy=_ms(res, "greedy"), single_arm=_ms(res, "single_arm"),
                                        lower_bound=res.lower_bound if res is not None else None,
                                        title="makespan against computation time"), key="makespan")


def _skipped(log) -> str:
    n = log[-1].screened if log else 0
    return f" ({n} more skipped on their estimate)" if n else ""


def _ms(res: SolveResult | None, which: str) -> float | None:
    return getattr(res, f"{which}_makespan") if res is not None else None


def show_result(job: Job) -> None:
    res = job.result
    if res is None:
        if not job.error:
            st.warning("The search ended without a result.")
        return
    record(job, res)
    if res.plan is None:
        st.error("No plan: " + "; ".join(res.notes or ["no sequence could be planned"]))
        return
    view = result_view(res)
    cols = st.columns(5)
    cols[0].metric("makespan", f"{res.makespan:.2f} s")
    for col, (label, which) in zip(cols[1:3], [("greedy", "greedy"), ("single arm", "single-arm")]):
        ms = _ms(res, which.replace("-", "_"))
        col.metric(
            label,
            f"{ms:.2f} s" if ms is not None else "n/a",
            delta=f"{round(100 * (res.makespan / ms - 1)) or 0:+d}% for {job.method}"
            if ms and job.method != which
            else None,
            delta_color="inverse",
            help=None
            if ms is not None
            else ("no single arm reaches every task" if which == "single-arm" else "no greedy plan"),
        )
    cols[3].metric("lower bound", f"{res.lower_bound:.2f} s",
                   delta=f"makespan {res.gap:.2f}x" if res.gap < float("inf") else None, delta_color="off",
                   help="no plan within the joint limits can be faster: collisions and the order ignored, every "
                        "move between task poses as quick as the velocity, acceleration and jerk limits allow")
    cols[4].metric("sequences planned", f"{max(res.evaluations, 1)}", help=f"{res.seconds:.1f} s in all")
    if res.verified:
        st.success(f"verified: collision-free and {res.clearance_m * 1000:g} mm clear over the whole motion "
                   "(proven, not sampled), every task done at rest, every joint's position, velocity, acceleration "
                   "and jerk limit kept, in the plan and in trajectories.csv as exported")
    else:
        st.error("NOT verified: " + res.why_not_verified())
    with st.expander("How close the arms come"):
        st.caption("Per pair class, the smallest distance measured and the pair and instant where it happens; "
                   "the proof holds it above the clearance in between.")
        st.dataframe(clearance_rows(res.summary["clearance"]["plan"]), hide_index=True)
    with st.expander("Joint limits the plan was made for"):
        st.caption("From the scenario's `joint_limits` (MoveIt's joint_limits.yaml format), the URDF, or the "
                   "conservative default (full speed in 0.5 s, full acceleration in 0.1 s); velocity scale applied.")
        st.dataframe([dict(robot=a.name, **row) for a in res.plan.scene.arms
                      for row in a.limits.describe(a.model.joint_names)], hide_index=True)
    st.subheader("The arms in 3D")
    st.caption("Drag to orbit, scroll to zoom; *Open Controls* → Animations to replay, pause or scrub.")
    st.iframe(view["animation.html"], height=520)
    c1, c2 = st.columns(2)
    c1.plotly_chart(gantt(res.plan), key="gantt")
    names = [a.name for a in res.plan.scene.arms]
    arm = c2.selectbox("Joint plots of", names, key="joint_arm")
    c2.plotly_chart(joints(res.plan, names.index(arm)), key="joints")
    for line in (res.smoothing, res.shortcutting):
        if line:
            st.caption(line.replace("\n", "  \n"))
    delay_panel(res)
    cols = st.columns(5)
    for col, name in zip(cols, [n for n in DOWNLOADS if n in view]):
        col.download_button(f"Download {name}", view[name], file_name=name, key=f"dl-{name}", width="stretch")
    st.caption("trajectories.csv: one row every 10 ms from t = 0, `time` then `<robot>/<joint>` [rad]; the command "
               "line writes other rates and velocity / acceleration columns (`--rate`, `--csv-columns`).")


def clearance_rows(table: dict) -> list[dict]:
    """One row per pair class of a clearance table (`summary.json`'s `clearance.plan`)."""
    rows = []
    for cls, r in table.items():
        if cls == "self":
            continue
        near = r.get("min_m") is not None
        rows.append({"pairs": cls, "closest [mm]": round(r["min_m"] * 1000, 1) if near else None,
                     "between": " / ".join(r["pair"]) if near else "never near",
                     "at [s]": r["time_s"] if near else None, "required [mm]": round(r["required_m"] * 1000, 1)})
    return rows


def result_view(res: SolveResult) -> dict[str, bytes | str]:
    """The files `solve` wrote for a result with a plan, read once per result (the animation
    as text, for the iframe)."""
    view = state.get("result_view")
    if view is None or view.get("_for") is not res:
        view = {"_for": res}
        for name in DOWNLOADS:
            path = os.path.join(res.out_dir, name)
            if os.path.isfile(path):
                with open(path, "rb") as f:
                    view[name] = f.read()
        view["animation.html"] = view["animation.html"].decode("utf-8")
        state["result_view"] = view
    return view


def record(job: Job, res: SolveResult) -> None:
    """One row per finished run, for the comparison table."""
    history = state.setdefault("history", [])
    if any(h["_id"] == id(res) for h in history):
        return
    gap = f"{res.gap:.2f}x" if res.gap < float("inf") else ""
    history.append({"_id": id(res), "scenario": job.scenario.name, "tasks": len(job.scenario.tasks),
                    "method": job.method, "seed": job.settings.seed,
                    "makespan [s]": round(res.makespan, 2) if res.plan is not None else None,
                    "makespan / bound": gap, "verified": res.verified,
                    "sequences": res.evaluations, "time [s]": round(res.seconds, 1)})


# ------------------------------------------------------------------ page
st.title("Multi-arm task planner")
st.caption("Which arm does which task, in which order, on collision-free trajectories, so that the last arm "
           "finishes as early as possible.")
editor.problem_source()
try:
    scenario = editor.current()
except CoreError as exc:  # a problem that validated once but no longer loads (e.g. a URDF removed)
    st.error(str(exc))
    scenario = None
search_settings(scenario)

if scenario is not None:
    kinds = Counter(t.label for t in scenario.tasks)
    with st.expander(f"**1 · Problem: {scenario.name}**: {', '.join(f'{n} {k}' for k, n in sorted(kinds.items()))}, "
                     f"{len(scenario.scene.arms)} arms", expanded=True):
        if scenario.description:
            st.caption(scenario.description)
        editor.editor(scenario)
elif state.get("edit_error"):
    st.error(state["edit_error"])

st.subheader("2 · Search")
job = state.get("job")
st.fragment(run_every=1.0 if job is not None and job.running else None)(progress_panel)()
if job is not None and not job.running:
    st.subheader("3 · Result")
    show_result(job)
history = state.get("history", [])
if history:
    st.subheader("Runs in this session")
    st.dataframe([{k: v for k, v in h.items() if k != "_id"} for h in history], hide_index=True)
