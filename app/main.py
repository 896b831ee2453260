"""Streamlit app: pick a problem, run the search in the background, watch it, get the result.

    .venv/bin/streamlit run app/main.py

State lives in `st.session_state`; planning lives in `core`; this file only wires widgets
to them. (First version: built-in or uploaded scenarios, the live makespan plot, results and
downloads. Drawing dots, bin layouts and the 3D animation come with issue 5.)
"""
from __future__ import annotations

import json
import os
import sys
import tempfile

import streamlit as st
import yaml

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from app.job import Job  # noqa: E402
from app.views import gantt, joints  # noqa: E402
from core.errors import CoreError  # noqa: E402
from core.export import makespan_figure  # noqa: E402
from core.scenario import builtin_names, from_dict, load  # noqa: E402
from core.solve import METHODS, write  # noqa: E402

st.set_page_config(page_title="Multi-arm task planner", layout="wide")
state = st.session_state


def load_problem():
    """The scenario chosen in the sidebar (built-in or uploaded), or None with a message."""
    source = st.sidebar.radio("Problem", ["built-in scenario", "upload a scenario file"], key="source")
    if source == "built-in scenario":
        names = builtin_names()
        name = st.sidebar.selectbox("Scenario", names, index=names.index("grid-2"), key="scenario")
        return load(name)
    up = st.sidebar.file_uploader("Scenario file (YAML or JSON)", type=["yaml", "yml", "json"], key="upload")
    if up is None:
        st.info("Upload a scenario file (the schema is in assets/scenarios/README.md), or pick a built-in one.")
        return None
    try:
        data = json.loads(up.getvalue()) if up.name.endswith(".json") else yaml.safe_load(up.getvalue())
        path = os.path.join(tempfile.mkdtemp(), up.name)
        with open(path, "wb") as f:
            f.write(up.getvalue())
        return from_dict(data, source=path)
    except (CoreError, yaml.YAMLError, json.JSONDecodeError) as exc:
        st.error(f"That file is not a usable scenario: {exc}")
        return None


st.title("Multi-arm task planner")
st.caption("Which arm does which task, in which order, on collision-free trajectories, so that the last arm "
           "finishes as early as possible.")

scenario = load_problem()
st.sidebar.header("Search")
method = st.sidebar.radio("Method", METHODS, key="method", horizontal=True)
time_limit = st.sidebar.slider("Time budget [s]", 5, 600, 30, step=5, key="time_limit")
seed = st.sidebar.number_input("Seed", 0, 10_000, 0, key="seed")
job: Job | None = state.get("job")
running = job is not None and job.running
c1, c2 = st.sidebar.columns(2)
if c1.button("Run", type="primary", disabled=running or scenario is None, key="run"):
    state["job"] = job = Job(scenario, method, float(time_limit), int(seed)).start()
    running = True
if c2.button("Stop", disabled=not running, key="stop"):
    job.stop()

if scenario is not None:
    kinds = sorted({type(t).__name__ for t in scenario.tasks})
    st.write(f"**{scenario.name}**: {scenario.description}  \n{len(scenario.scene.arms)} arms "
             f"({', '.join(a.name for a in scenario.scene.arms)}), {len(scenario.tasks)} tasks ({', '.join(kinds)})")


@st.fragment(run_every=1.0)
def live():
    job: Job | None = state.get("job")
    if job is None:
        st.info("Press **Run** to start the search.")
        return
    if job.error:
        st.error(job.error)
        return
    log = list(job.log)
    if job.running:
        elapsed = log[-1].wall_s if log else 0.0
        best = f"{log[-1].best:.2f} s" if log and log[-1].best < float("inf") else "-"
        st.progress(min(1.0, elapsed / max(job.time_limit_s, 1e-9)),
                    text=f"searching {job.scenario.name}: {len(log)} sequences, best makespan {best}")
    res = job.result
    greedy = res.greedy.makespan if res is not None and res.greedy is not None and res.greedy.ok else None
    single = res.single_arm.makespan if res is not None and res.single_arm is not None and res.single_arm.ok else None
    if log:
        st.plotly_chart(makespan_figure(log, greedy=greedy, single_arm=single,
                                        lower_bound=res.lower_bound if res is not None else None,
                                        title="makespan against computation time"), key="makespan")
    if res is None:
        if not job.running:
            st.warning("The search ended without a result.")
        return
    record(job, res)
    show_result(res)
    history = state.get("history", [])
    if len(history) > 1:
        st.subheader("Runs in this session")
        st.dataframe([{k: v for k, v in h.items() if k != "_id"} for h in history], hide_index=True)


def record(job: Job, res) -> None:
    """One row per finished run, for the comparison table."""
    history = state.setdefault("history", [])
    if any(h["_id"] == id(res) for h in history):
        return
    gap = f"{100 * (res.makespan / res.lower_bound - 1):.0f}%" if res.plan is not None and res.lower_bound > 0 else ""
    history.append({"_id": id(res), "scenario": job.scenario.name, "method": job.method, "seed": job.seed,
                    "makespan [s]": round(res.makespan, 2) if res.plan is not None else None,
                    "gap to bound": gap, "sequences": res.evaluations, "time [s]": round(res.seconds, 1)})


def show_result(res):
    if res.plan is None:
        st.error("No plan: " + "; ".join(res.notes or ["no sequence could be planned"]))
        return
    ok = res.report is not None and res.report.ok
    cols = st.columns(4)
    cols[0].metric("makespan", f"{res.makespan:.2f} s")
    cols[1].metric("greedy", f"{res.greedy.makespan:.2f} s" if res.greedy is not None and res.greedy.ok else "n/a")
    cols[2].metric("single arm",
                   f"{res.single_arm.makespan:.2f} s" if res.single_arm is not None and res.single_arm.ok else "n/a")
    cols[3].metric("lower bound", f"{res.lower_bound:.2f} s")
    (st.success if ok else st.error)("verified: no collision, every limit kept, every task done" if ok
                                      else "NOT verified: " + res.report.summary())
    if res.smoothing:
        st.caption(res.smoothing.replace("\n", "  \n"))
    st.plotly_chart(gantt(res.plan), key="gantt")
    names = [a.name for a in res.plan.scene.arms]
    arm = st.selectbox("Joint plots of", names, key="joint_arm")
    st.plotly_chart(joints(res.plan, names.index(arm)), key="joints")
    if "files" not in state or state.get("files_for") is not res:
        out = tempfile.mkdtemp()
        write(res, out, png=False)
        state["files"] = {n: open(os.path.join(out, n), "rb").read()
                          for n in ("trajectories.csv", "tasks.csv", "summary.json") if os.path.exists(os.path.join(out, n))}
        state["files_for"] = res
    cols = st.columns(3)
    for col, (name, data) in zip(cols, state["files"].items()):
        col.download_button(f"Download {name}", data, file_name=name, key=f"dl-{name}")


live()
