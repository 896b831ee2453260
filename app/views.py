"""Plotly views of `core` results for the app: Gantt chart and joint plots."""
from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from core.model.plan import Plan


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


def joints(plan: Plan, robot: int, dt_s: float = 0.01) -> go.Figure:
    """Joint positions, and (in the legend) velocities and accelerations as fractions of
    their limits, of one arm against time."""
    arm = plan.scene.arms[robot]
    t = np.arange(0.0, plan.end_time + dt_s, dt_s)
    tr = plan.trajectories[robot]
    q, v, a = tr.at(t), tr.velocity_at(t) / arm.velocity_limits, tr.acceleration_at(t) / arm.acceleration_limits
    fig = go.Figure()
    for j, name in enumerate(arm.model.joint_names):
        fig.add_trace(go.Scatter(x=t, y=q[:, j], name=f"{name} [rad]", mode="lines"))
    for j, name in enumerate(arm.model.joint_names):
        fig.add_trace(go.Scatter(x=t, y=v[:, j], name=f"{name} velocity / limit", mode="lines", line=dict(dash="dot"),
                                 visible="legendonly"))
        fig.add_trace(go.Scatter(x=t, y=a[:, j], name=f"{name} acceleration / limit", mode="lines",
                                 line=dict(dash="dash"), visible="legendonly"))
    fig.update_layout(title=f"{arm.name}: joint positions (velocity and acceleration against their limits in the "
                      "legend)", xaxis_title="time [s]", template="plotly_white", height=360,
                      margin=dict(l=10, r=10, t=40, b=40))
    return fig


GRID_M = 0.01
"""Spacing of the click grid on the table top [m] (new dots snap to it)."""


def reach_circle(arm, table_top_m: float = 0.0) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius [m] of the circle on the table top beyond which the arm's tool
    cannot get (`core.planning.ik.reach_bound`, an upper bound computed from the arm's own
    chain): drawn around each base and bounding the click grid; inside it, IK decides."""
    from core.planning.ik import reach_bound

    anchor, reach = reach_bound(arm)
    dz = anchor[2] - table_top_m
    return anchor[:2], float(np.sqrt(max(reach * reach - dz * dz, 0.0)))


def _hex(c: int) -> str:
    return f"#{c:06x}"


def _box_outline(size, pose) -> tuple[list[float], list[float]]:
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[-hx, -hy, 0, 1], [hx, -hy, 0, 1], [hx, hy, 0, 1], [-hx, hy, 0, 1], [-hx, -hy, 0, 1]])
    w = corners @ np.asarray(pose).T
    return w[:, 0].tolist(), w[:, 1].tolist()


def table_view(scenario, reach=None, *, clickable: bool = False, height: int = 480, pending=None) -> go.Figure:
    """Top view of the table: obstacles, arm bases with heading and reach, the tasks (dots,
    or objects with their goals); tasks no arm reaches in red. With `clickable`, a faint
    1 cm grid over the table turns clicks anywhere into selectable points.

    `layout.meta` gives the trace numbers of the click grid ('grid') and the dots ('dots',
    whose points carry the dot's number as customdata), and the stroke of each stroke's
    trace ('strokes': trace number as a string -> task name), to read a selection back.
    `pending` (P, 2): the points of a stroke being drawn, dashed."""
    from core.io.animation import ARM_COLOURS, OBJECT_COLOUR

    scene = scenario.scene
    fig = go.Figure()
    meta: dict[str, int] = {}
    table = next((b for b in scene.obstacles if b.name == "table"), None)
    top = float(table.pose[2, 3] + table.size[2] / 2) if table is not None else 0.0
    for b in scene.obstacles:
        x, y = _box_outline(b.size, b.pose)
        fig.add_trace(go.Scatter(x=x, y=y, fill="toself", mode="lines", hoverinfo="skip", showlegend=False,
                                 fillcolor="#f4f1ea" if b is table else "#9a9a9a",
                                 line=dict(color="#d8d2c4" if b is table else "#777", width=1)))
    if clickable:
        if table is not None:
            lo = table.pose[:2, 3] - table.size[:2] / 2
            hi = table.pose[:2, 3] + table.size[:2] / 2
        else:
            lo, hi = np.array([-0.9, -0.2]), np.array([0.9, 0.8])
        gx = np.arange(np.ceil(lo[0] / GRID_M), np.floor(hi[0] / GRID_M) + 1) * GRID_M
        gy = np.arange(np.ceil(lo[1] / GRID_M), np.floor(hi[1] / GRID_M) + 1) * GRID_M
        X, Y = np.meshgrid(gx, gy)
        circles = [reach_circle(a, top) for a in scene.arms]
        centres, radii = np.array([c for c, _ in circles]), np.array([r for _, r in circles])
        near = np.any(np.linalg.norm(np.stack([X.ravel(), Y.ravel()], 1)[:, None] - centres[None], axis=-1)
                      <= radii[None], axis=1)
        X, Y = X.ravel()[near].round(3), Y.ravel()[near].round(3)
        meta["grid"] = len(fig.data)
        fig.add_trace(go.Scattergl(x=X, y=Y, mode="markers", name="click grid", showlegend=False,
                                   marker=dict(size=5, color="rgba(60,60,60,0.012)"),
                                   hovertemplate="(%{x:.2f}, %{y:.2f}) m<extra></extra>"))
    t = np.linspace(0, 2 * np.pi, 73)
    for r, arm in enumerate(scene.arms):
        colour = _hex(ARM_COLOURS[r % len(ARM_COLOURS)])
        p = arm.base[:2, 3]
        c, rad = reach_circle(arm, top)
        fig.add_trace(go.Scatter(x=c[0] + rad * np.cos(t), y=c[1] + rad * np.sin(t), mode="lines",
                                 line=dict(color=colour, width=1, dash="dot"), hoverinfo="skip", showlegend=False))
        head = p + 0.12 * arm.base[:2, 0]
        fig.add_trace(go.Scatter(x=[p[0], head[0]], y=[p[1], head[1]], mode="lines+markers+text", name=arm.name,
                                 text=[arm.name, ""], textposition="bottom center",
                                 marker=dict(size=[18, 6], color=colour), line=dict(color=colour, width=3),
                                 hovertemplate=f"{arm.name} base (%{{x:.2f}}, %{{y:.2f}}) m<extra></extra>"))
    n_arms = len(scene.arms)

    def who(i):
        if reach is None:
            return ""
        arms = reach.arms_for(i)
        return ("reached by " + ", ".join(scene.arms[a].name for a in arms)) if arms else "NO ARM REACHES IT"

    dots = [(i, tk) for i, tk in enumerate(scenario.tasks) if tk.kind == "stipple"]
    if dots:
        bad = [reach is not None and not reach.arms_for(i) for i, _ in dots]
        meta["dots"] = len(fig.data)
        fig.add_trace(go.Scatter(
            x=[tk.point[0] for _, tk in dots], y=[tk.point[1] for _, tk in dots], mode="markers", name="dots",
            marker=dict(size=[13 if b else 8 for b in bad], color=["#d62728" if b else "#111" for b in bad],
                        symbol=["x" if b else "circle" for b in bad]),
            customdata=list(range(len(dots))), text=[f"{tk.name}: {who(i)}" for i, tk in dots],
            hovertemplate="%{text}<br>(%{x:.3f}, %{y:.3f}) m<extra></extra>", showlegend=False))
    meta["strokes"] = {}
    for i, tk in ((i, tk) for i, tk in enumerate(scenario.tasks) if tk.kind == "stroke"):
        bad = reach is not None and not reach.arms_for(i)
        p = np.asarray(tk.points, float)
        meta["strokes"][str(len(fig.data))] = tk.name
        fig.add_trace(go.Scatter(x=p[:, 0], y=p[:, 1], mode="lines+markers",
                                 line=dict(color="#d62728" if bad else "#111", width=3, dash="dot" if bad else "solid"),
                                 marker=dict(size=4, color="#d62728" if bad else "#111"),
                                 text=[f"{tk.name}: {who(i)}, {tk.length_m * 1000:.0f} mm"] * len(p), hoverinfo="text",
                                 showlegend=False))
    if pending is not None and len(pending):
        p = np.asarray(pending, float).reshape(-1, 2)
        fig.add_trace(go.Scatter(x=p[:, 0], y=p[:, 1], mode="lines+markers", name="stroke being drawn",
                                 line=dict(color="#1f77b4", width=2, dash="dash"), marker=dict(size=7),
                                 hoverinfo="skip", showlegend=False))
    picks = [(i, tk) for i, tk in enumerate(scenario.tasks) if tk.kind == "pick_place"]
    for i, tk in picks:
        s, g = tk.start[:2, 3], tk.goal[:2, 3]
        bad = reach is not None and not reach.arms_for(i)
        colour = "#d62728" if bad else _hex(OBJECT_COLOUR)
        fig.add_trace(go.Scatter(x=[s[0], g[0]], y=[s[1], g[1]], mode="lines", line=dict(color=colour, dash="dot"),
                                 hoverinfo="skip", showlegend=False))
        x, y = _box_outline(tk.size, tk.start)
        fig.add_trace(go.Scatter(x=x, y=y, fill="toself", mode="lines", fillcolor=colour, line=dict(color="#7a5c00"),
                                 text=f"{tk.object}: {who(i)}", hoverinfo="text", showlegend=False))
        x, y = _box_outline(tk.size, tk.goal)
        fig.add_trace(go.Scatter(x=x, y=y, mode="lines", line=dict(color=colour, width=2), hoverinfo="text",
                                 text=f"goal of {tk.object}", showlegend=False))
        fig.add_annotation(x=s[0], y=s[1], text=tk.object.replace("cube-", ""), showarrow=False, font=dict(size=10))
    pts = np.array([a.base[:2, 3] for a in scene.arms])
    if table is not None:
        pts = np.vstack([pts, table.pose[:2, 3] - table.size[:2] / 2, table.pose[:2, 3] + table.size[:2] / 2])
    lo, hi = pts.min(axis=0) - 0.12, pts.max(axis=0) + 0.12
    fig.update_layout(
        meta=meta,
        template="plotly_white",
        height=height,
        margin=dict(l=10, r=10, t=30, b=10),
        showlegend=False,
        title=f"top view: {len(scenario.tasks)} tasks, {n_arms} arm{'s' if n_arms > 1 else ''}",
        xaxis=dict(title="x [m]", zeroline=False, range=[lo[0], hi[0]]),
        dragmode="zoom",
        yaxis=dict(title="y [m]", scaleanchor="x", scaleratio=1, zeroline=False, range=[lo[1], hi[1]]),
        clickmode="event+select",
    )
    return fig


def _shape_mesh(shape) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) in the link frame and faces (F, 3) of one collision shape."""
    import trimesh

    if shape.kind == "box":
        m = trimesh.creation.box(extents=shape.size)
    elif shape.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=shape.size[0], height=shape.size[1], sections=24)
    elif shape.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=shape.size[0])
    else:
        m = trimesh.Trimesh(shape.vertices, shape.faces)
    v = np.asarray(m.vertices) @ shape.origin[:3, :3].T + shape.origin[:3, 3]
    return v, np.asarray(m.faces)


def _mesh(vertices: list, faces: list, **style) -> go.Mesh3d:
    """One Mesh3d trace from lists of (V_k, 3) vertex and (F_k, 3) face arrays."""
    offsets = np.cumsum([0] + [len(v) for v in vertices[:-1]])
    v = np.vstack(vertices)
    f = np.vstack([fk + o for fk, o in zip(faces, offsets)])
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], **style)


def scene_traces(scene, configurations, *, spheres=None, highlight=()) -> list:
    """3D plotly traces of a scene in one configuration per arm: the static boxes and
    objects, every arm's collision shapes (the FCL narrow phase's geometry) and, with
    `spheres` (a `core.collision.model.CollisionModel`), the conservative sphere covers of
    the broad phase, translucent. Links named in `highlight` ('left:link5') are drawn red."""
    import trimesh

    from core.io.animation import ARM_COLOURS, OBJECT_COLOUR

    traces = []
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    for boxes, colour, name in ((scene.obstacles, "#bdb6a6", "obstacles"), (scene.objects, _hex(OBJECT_COLOUR),
                                                                          "objects")):
        if boxes:
            vs = [(np.asarray(box.vertices) * b.size) @ b.pose[:3, :3].T + b.pose[:3, 3] for b in boxes]
            traces.append(_mesh(vs, [np.asarray(box.faces)] * len(boxes), color=colour, opacity=0.35 if
                                name == "obstacles" else 1.0, name=name, flatshading=True, hoverinfo="name"))
    for r, (arm, q) in enumerate(zip(scene.arms, configurations)):
        poses = arm.fk(np.asarray(q, float))
        colour = _hex(ARM_COLOURS[r % len(ARM_COLOURS)])
        groups: dict[bool, tuple[list, list]] = {False: ([], []), True: ([], [])}
        for shape in arm.model.shapes:
            v, f = _shape_mesh(shape)
            P = poses[shape.link]
            hot = f"{arm.name}:{arm.model.link_names[shape.link]}" in highlight
            groups[hot][0].append(v @ P[:3, :3].T + P[:3, 3])
            groups[hot][1].append(f)
        for hot, (vs, fs) in groups.items():
            if vs:
                traces.append(_mesh(vs, fs, color="#d62728" if hot else colour, opacity=1.0, flatshading=True,
                                    name=f"{arm.name}{' (in contact)' if hot else ''}", hoverinfo="name"))
        if spheres is not None:
            ball = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
            centres, radii = spheres.arm_spheres(r, poses)
            vs = [np.asarray(ball.vertices) * rad + ck for ck, rad in zip(centres, radii)]
            traces.append(_mesh(vs, [np.asarray(ball.faces)] * len(vs), color=colour, opacity=0.18,
                                name=f"{arm.name}: {len(vs)} covering spheres", hoverinfo="name"))
    return traces


def scene_figure(scene, configurations, *, spheres=None, highlight=(), title: str = "", height: int = 520):
    """`scene_traces` in one 3D figure with equal axes."""
    fig = go.Figure(scene_traces(scene, configurations, spheres=spheres, highlight=highlight))
    fig.update_layout(title=title, height=height, margin=dict(l=0, r=0, t=40, b=0),
                      scene=dict(aspectmode="data", xaxis_title="x [m]", yaxis_title="y [m]", zaxis_title="z [m]"))
    return fig
