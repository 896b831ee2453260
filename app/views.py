"""Plotly views of `core` results for the app: Gantt chart and joint plots."""
from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from core.plan import Plan


def gantt(plan: Plan) -> go.Figure:
    """Which arm does which task when: one bar per task, from setting off to done."""
    fig = go.Figure()
    for rec in sorted(plan.tasks, key=lambda r: r.start_s):
        fig.add_trace(go.Bar(y=[rec.robot], x=[rec.finish_s - rec.start_s], base=[rec.start_s], orientation="h",
                             name=rec.task, text=rec.task, textposition="inside", showlegend=False,
                             hovertemplate=f"{rec.task} by {rec.robot}<br>%{{base:.2f}} - {rec.finish_s:.2f} s"
                                           + (" (fallback)" if rec.fallback else "") + "<extra></extra>"))
    fig.update_layout(barmode="overlay", xaxis_title="time [s]", template="plotly_white", height=120 + 60 *
                      len(plan.scene.arms), margin=dict(l=10, r=10, t=30, b=40), title="tasks per arm")
    return fig


def joints(plan: Plan, robot: int, dt_s: float = 0.02) -> go.Figure:
    """Joint positions and velocities of one arm against time."""
    arm = plan.scene.arms[robot]
    t = np.arange(0.0, plan.end_time + dt_s, dt_s)
    q = plan.trajectories[robot].at(t)
    v = plan.trajectories[robot].velocity_at(t)
    fig = go.Figure()
    for j, name in enumerate(arm.model.joint_names):
        fig.add_trace(go.Scatter(x=t, y=q[:, j], name=f"{name} [rad]", mode="lines"))
        fig.add_trace(go.Scatter(x=t, y=v[:, j], name=f"{name} [rad/s]", mode="lines", line=dict(dash="dot"),
                                 visible="legendonly"))
    fig.update_layout(title=f"{arm.name}: joint positions (velocities in the legend)", xaxis_title="time [s]",
                      template="plotly_white", height=360, margin=dict(l=10, r=10, t=40, b=40))
    return fig
