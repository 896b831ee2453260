"""The result run with delays: one seeded perturbation (each arm late, slower, paused once),
executed honouring the plan graph and by the clock alone, each run checked by the verifier;
shown as the two runs' Gantt charts on the wall clock, and each arm's progress."""
from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import streamlit as st

from app.views import gantt
from core import SolveResult
from core.execution.graph import SLACK_M
from core.execution.simulate import Perturbation, execute, on_the_wall

state = st.session_state


def delay_panel(res: SolveResult) -> None:
    with st.expander("Run it with delays: arms that keep their own clocks"):
        if res.schedule is None:
            why = "; ".join(n for n in res.notes if "schedule" in n)
            st.info("This result has no plan graph (schedule.json), so only the clock can be tried"
                    + (f": {why}" if why else "."))
        st.caption("Each arm starts late, runs slower and pauses once, as real controllers do. *By the plan graph*: "
                   "an arm waits at a node until the nodes its edges name are reached. *By the clock*: each arm "
                   "replays its own trajectory, as a controller given trajectories.csv would. Both are checked by "
                   "the verifier over continuous time.")
        c = st.columns(4)
        delay = c[0].slider("Start delay up to [s]", 0.0, 3.0, 1.0, 0.1, key="delay_max")
        speed = c[1].slider("Speed scale from", 0.2, 1.0, 0.6, 0.05, key="delay_speed")
        pause = c[2].slider("One pause up to [s]", 0.0, 3.0, 1.0, 0.1, key="delay_pause")
        seed = c[3].number_input("Seed", 0, 10_000, 0, key="delay_seed")
        if st.button("Run with delays", key="delay_go"):
            pert = Perturbation.draw(np.random.default_rng(int(seed)), res.plan, max_delay_s=delay, min_speed=speed,
                                     max_pause_s=pause)
            runs = {}
            with st.spinner("running and checking both executions"):
                for mode in ("graph", "clock") if res.schedule is not None else ("clock",):
                    runs[mode] = execute(res.plan, res.scenario.tasks, res.schedule, pert, mode,
                                         clearance_m=max(res.clearance_m - SLACK_M, 0.0))
            state["delay_runs"] = {"_for": res, "perturbation": pert, "runs": runs}
        shown = state.get("delay_runs")
        if shown is None or shown["_for"] is not res:
            return
        names = [a.name for a in res.plan.scene.arms]
        st.caption(shown["perturbation"].describe(names))
        label = {"graph": "By the plan graph", "clock": "By the clock"}
        cols = st.columns(len(shown["runs"]))
        for col, (mode, run) in zip(cols, shown["runs"].items()):
            first = next((str(v) for v in run.violations), "")
            verdict = ("collided: " if run.collided else "too near: ") + first if first else "no collision"
            (col.error if first else col.success)(f"{label[mode]}: {verdict}")
            col.metric("makespan reached", f"{run.makespan_s:.2f} s", delta=f"{run.makespan_s - res.makespan:+.2f} s",
                       delta_color="inverse")
            col.caption("waited at nodes: " + ", ".join(f"{n} {w:.2f} s" for n, w in zip(names, run.waited_s)))
            fig = gantt(on_the_wall(res.plan, run))
            fig.update_layout(title=f"{label[mode]}: tasks on the wall clock")
            col.plotly_chart(fig, key=f"delay-gantt-{mode}")
        st.plotly_chart(progress_figure(shown["runs"], names), key="delay-progress")


def progress_figure(runs: dict, names: list[str]) -> go.Figure:
    """Each arm's position on its own plan clock against the wall clock, per mode: flat
    stretches are delays, pauses and (through the graph) waits."""
    fig = go.Figure()
    for mode, run in runs.items():
        for r, name in enumerate(names):
            fig.add_trace(go.Scatter(x=run.wall, y=run.progress[r], mode="lines", name=f"{name}, {mode}",
                                     line=dict(dash="solid" if mode == "graph" else "dot")))
    fig.update_layout(title="how far each arm has got", xaxis_title="wall clock [s]", yaxis_title="plan clock [s]",
                      template="plotly_white", height=320, margin=dict(l=10, r=10, t=40, b=40))
    return fig
