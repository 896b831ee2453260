"""A plan as one self-contained meshcat page: arms, objects and dots animated over time.

meshcat's `Visualizer.static_html()` asks its zmq server for the scene. Here the same
commands go to an in-process recorder instead (`_Recorder`, a stand-in for meshcat's
`ViewerWindow` with the same `send` / `get_scene` pair, keeping meshcat's own scene tree), so
no server process or port is needed: the page works inside a Streamlit iframe, from a file,
or offline. What is drawn is the collision geometry the planner and the verifier use.
"""
from __future__ import annotations

import base64
import os

import meshcat.geometry as g
import numpy as np
import umsgpack
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from meshcat.path import Path
from meshcat.servers.tree import SceneTree, find_node
from meshcat.visualizer import Visualizer
from scipy.spatial.transform import Rotation

from core.model.collision_shapes import CollisionShape
from core.model.plan import Plan
from core.model.polyline import drawn_along, resampled

ARM_COLOURS = (0x4C72B0, 0xDD8452, 0x55A868, 0xC44E52)
"""One colour per arm (the same order as the app's plots)."""
OBJECT_COLOUR = 0xE8B931
DOT_RADIUS_M = 0.006
INK_PIECE_M = 0.005
"""A stroke's ink appears in pieces this long as the pen draws them [m]."""
_VIEWER_JS = os.path.join(os.path.dirname(__import__("meshcat").__file__), "viewer", "dist", "main.min.js")


class _Recorder:
    """Receives meshcat commands like a viewer window would, and keeps meshcat's scene tree."""

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        node = find_node(self.tree, [p for p in data["path"].split("/") if p])
        packed = umsgpack.packb(data)
        kind = data["type"]
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:  # pragma: no cover - the animation never deletes
            raise ValueError(f"unsupported meshcat command {kind}")

    def packets(self) -> list[bytes]:
        """Every recorded command, parents before children, the animation last."""
        out, anim = [], []
        stack = [self.tree]
        while stack:
            node = stack.pop(0)
            out += ([node.object] if node.object is not None else []) + list(node.properties)
            out += [node.transform] if node.transform is not None else []
            anim += [node.animation] if node.animation is not None else []
            stack.extend(node.values())
        return out + anim

    def get_scene(self) -> str:
        """The page: meshcat's viewer bundle plus the recorded commands, replayed in order."""
        with open(_VIEWER_JS, encoding="utf-8") as f:
            viewer_js = f.read()
        calls = "\n".join(f'run("{base64.b64encode(p).decode()}");' for p in self.packets())
        return (
            "<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>Multi-arm plan</title>"
            "<style>body{margin:0} #meshcat-pane{width:100vw;height:100vh;overflow:hidden}</style>"
            '</head><body><div id="meshcat-pane"></div>\n<script>' + viewer_js + "</script>\n<script>\n"
            "var viewer = new MeshCat.Viewer(document.getElementById('meshcat-pane'));\n"
            "function run(b64) { viewer.handle_command_bytearray(Uint8Array.from(atob(b64), c => c.charCodeAt(0))); }\n"
            + calls
            + "\ndocument.body.dataset.ready = 'true';\n</script></body></html>\n"
        )


def animation_html(plan: Plan, tasks: dict | list = (), *, fps: float = 25.0, tail_s: float = 0.5) -> str:
    """One HTML page that plays `plan` (press play again or scrub in the controls panel).

    Args:
        plan: the plan to show.
        tasks: the scenario's tasks (a list, or a dict by name): stipple dots are drawn as
            grey marks that turn black when the pen touches them, strokes as grey lines
            inked as the pen draws them, pick-place goals as outlines.
        fps: animation keyframes per second of plan time.
        tail_s: plan time shown after the last arm is parked [s].
    """
    tasks = list(tasks.values()) if isinstance(tasks, dict) else list(tasks)
    window = _Recorder()
    root = Visualizer.view_into(window, Path(("meshcat",)))
    scene = plan.scene
    duration = plan.end_time + tail_s
    frames = np.arange(int(np.ceil(duration * fps)) + 1, dtype=float)
    times = frames / fps
    anim = Animation(default_framerate=fps)

    for box in scene.obstacles:
        colour = 0xF4F1EA if box.name == "table" else 0x9A9A9A
        root["obstacles"][box.name].set_object(g.Box(np.asarray(box.size).tolist()),
                                               g.MeshLambertMaterial(color=colour))
        root["obstacles"][box.name].set_transform(np.asarray(box.pose))

    q = plan.configurations_at(times)
    for r, arm in enumerate(scene.arms):
        colour = ARM_COLOURS[r % len(ARM_COLOURS)]
        poses = arm.fk(q[r])  # (T, L, 4, 4)
        links = sorted({s.link for s in arm.model.shapes})
        for k, shape in enumerate(arm.model.shapes):
            geom = _geometry(shape)
            if geom is None:
                continue
            node = root["arms"][arm.name][str(shape.link)][str(k)]
            node.set_object(geom, g.MeshLambertMaterial(color=colour if shape.link > 1 else 0x555555))
            node.set_transform(_shape_origin(shape))
        for link in links:
            _pose_track(anim, root["arms"][arm.name][str(link)].path, frames, poses[:, link], fps)

    if scene.objects:
        obj_poses, _ = plan.objects_at(times, q)
        for m, obj in enumerate(scene.objects):
            node = root["objects"][obj.name]
            node.set_object(g.Box(np.asarray(obj.size).tolist()), g.MeshLambertMaterial(color=OBJECT_COLOUR))
            _pose_track(anim, node.path, frames, obj_poses[:, m], fps)

    touched = {rec.task: next((t for kind, t in rec.events if kind == "touch"), rec.finish_s) for rec in plan.tasks}
    for task in tasks:
        if task.kind == "stipple":
            p = np.asarray(task.point, float)
            pose = np.eye(4)
            pose[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # meshcat cylinders run along y
            mark = root["targets"][task.name]
            mark.set_object(g.Cylinder(0.0006, DOT_RADIUS_M * 0.8), g.MeshLambertMaterial(color=0xBBBBBB))
            pose[:3, 3] = p + [0, 0, 0.0003]
            mark.set_transform(pose.copy())
            if task.name in touched:
                ink = root["dots"][task.name]
                ink.set_object(g.Cylinder(0.0012, DOT_RADIUS_M), g.MeshLambertMaterial(color=0x111111))
                pose[:3, 3] = p + [0, 0, 0.0006]
                ink.set_transform(pose)
                ft = touched[task.name] * fps
                clip = AnimationClip(fps=fps)
                clip.tracks["visible"] = AnimationTrack(
                    "visible", "boolean", [0.0, ft, frames[-1]], [False, True, True]
                )
                anim.clips[ink.path] = clip
        elif task.kind == "stroke":
            _stroke_ink(anim, root, plan, task, frames, fps)
        elif task.kind == "pick_place":
            goal = root["goals"][task.name]
            goal.set_object(g.Box((np.asarray(task.size) * 1.02).tolist()),
                            g.MeshLambertMaterial(color=OBJECT_COLOUR, opacity=0.25, transparent=True))
            goal.set_transform(np.asarray(task.goal))

    cam = Visualizer.view_into(window, Path(("Cameras", "default", "rotated", "<object>")))
    if any(t.kind == "stroke" for t in tasks):  # above the bases' side, so that writing reads the right way up
        cam.set_property("position", [0.0, 1.5, 0.9])
    else:
        cam.set_property("position", [0.0, 0.8, -1.3])  # three.js frame (y up, z = -world y): across the table
    Visualizer.view_into(window, Path(("Axes",))).set_property("visible", False)
    root.set_animation(anim, play=True, repetitions=1)
    return root.static_html()


def _stroke_ink(anim: Animation, root, plan, task, frames: np.ndarray, fps: float) -> None:
    """A stroke's line, faint, and its ink in pieces of about `INK_PIECE_M`, each shown from
    the frame the pen tip has drawn it."""
    line = np.asarray(task.points, float) + [0, 0, 0.0003]
    root["targets"][task.name].set_object(g.Line(g.PointsGeometry(line.T), g.LineBasicMaterial(color=0xBBBBBB)))
    rec = next((r for r in plan.tasks if r.task == task.name), None)
    if rec is None:
        return
    times = dict(rec.events)
    arm_index = plan.scene.arm_index(rec.robot)
    arm = plan.scene.arms[arm_index]
    t = np.arange(times["touch"], times["lift"] + 1.0 / fps, 1.0 / fps)
    tip = arm.tcp_pose(plan.configurations_at(t)[arm_index])[:, :3, 3]
    drawn, _, along = drawn_along(tip, task.directions())
    reached = np.maximum.accumulate(along)
    pts, s, _ = resampled(drawn, INK_PIECE_M)
    for k in range(len(pts) - 1):
        seg = np.vstack([pts[k], pts[k + 1]]) + [0, 0, 0.0006]
        node = root["ink"][task.name][str(k)]
        node.set_object(g.Line(g.PointsGeometry(seg.T), g.LineBasicMaterial(color=0x111111, linewidth=3)))
        i = int(np.searchsorted(reached, s[k + 1] - 1e-4))
        ft = float(t[min(i, len(t) - 1)] * fps)
        clip = AnimationClip(fps=fps)
        clip.tracks["visible"] = AnimationTrack("visible", "boolean", [0.0, ft, float(frames[-1])], [False, True, True])
        anim.clips[node.path] = clip


def _pose_track(anim: Animation, path, frames: np.ndarray, poses: np.ndarray, fps: float) -> None:
    """Keyframes of a (T, 4, 4) pose sequence, dropping frames where nothing moves."""
    keep = np.ones(len(frames), bool)
    if len(frames) > 2:
        same = np.all(np.abs(np.diff(poses[:, :3, :], axis=0)).reshape(len(frames) - 1, -1) < 1e-6, axis=1)
        keep[1:-1] = ~(same[:-1] & same[1:])  # a frame is needed if it moved in from or out to a neighbour
    f, p = frames[keep], poses[keep]
    quat = Rotation.from_matrix(p[:, :3, :3]).as_quat()  # x, y, z, w: three.js order
    clip = AnimationClip(fps=fps)
    clip.tracks["position"] = AnimationTrack("position", "vector3", f.tolist(), p[:, :3, 3].tolist())
    clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", f.tolist(), quat.tolist())
    anim.clips[path] = clip


def _shape_origin(shape: CollisionShape) -> np.ndarray:
    origin = np.asarray(shape.origin, float)
    if shape.kind == "cylinder":  # URDF cylinders run along z, meshcat's along y
        turn = np.eye(4)
        turn[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
        origin = origin @ turn
    return origin


def _geometry(shape: CollisionShape):
    if shape.kind == "box":
        return g.Box(list(shape.size))
    if shape.kind == "cylinder":
        return g.Cylinder(shape.size[1], shape.size[0])
    if shape.kind == "sphere":
        return g.Sphere(shape.size[0])
    if shape.kind == "convex" and shape.vertices is not None:
        return g.TriangularMeshGeometry(np.asarray(shape.vertices), np.asarray(shape.faces))
    return None
