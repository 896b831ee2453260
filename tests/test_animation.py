"""The meshcat page of a plan: self-contained, every arm link and object animated over the
whole plan, every stippled dot appearing when the pen touches it."""
import base64
import re

import numpy as np
import pytest
import umsgpack

from core.io.animation import animation_html
from core.search.baselines import greedy_sequence
from core.search.sequence import Problem, evaluate


def packets(html: str) -> list[dict]:
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'run\("([A-Za-z0-9+/=]+)"\);', html)]


@pytest.fixture(scope="module")
def five_dot_plan(grid2):
    from dataclasses import replace

    sc = replace(grid2, tasks=grid2.tasks[:5])
    problem = Problem.build(sc, seed=0)
    ev = evaluate(problem, greedy_sequence(problem))
    assert ev.ok
    return sc, ev.plan


def test_page_is_self_contained_and_animates_the_whole_plan(five_dot_plan):
    sc, plan = five_dot_plan
    html = animation_html(plan, sc.tasks, fps=20)
    assert "MeshCat.Viewer" in html and "http://" not in html.split("<script>")[0]
    cmds = packets(html)
    assert cmds[-1]["type"] == "set_animation"  # the animation comes after every object it moves
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/arms/left/") for p in objects)
    assert any(p.startswith("/meshcat/arms/right/") for p in objects)
    assert "/meshcat/obstacles/table" in objects
    clips = {a["path"]: a["clip"] for a in cmds[-1]["animations"]}
    assert {f"/meshcat/dots/{t.name}" for t in sc.tasks} <= set(clips)
    # every moving link has a pose track spanning the plan, and follows forward kinematics
    arm = sc.scene.arms[0]
    link = max(s.link for s in arm.model.shapes)
    tracks = {t["name"]: t for t in clips[f"/meshcat/arms/left/{link}"]["tracks"]}
    keys = tracks[".position"]["keys"]
    assert keys[0]["time"] == 0 and keys[-1]["time"] / 20 >= plan.end_time
    k = keys[len(keys) // 2]
    expected = arm.fk(plan.trajectories[0].at(np.array([k["time"] / 20])))[0, link, :3, 3]
    np.testing.assert_allclose(k["value"], expected, atol=1e-9)
    # a dot turns visible exactly when its pen touches the paper
    rec = plan.tasks[0]
    touch = dict(rec.events)["touch"]
    vis = clips[f"/meshcat/dots/{rec.task}"]["tracks"][0]
    assert vis["type"] == "boolean" and [key["value"] for key in vis["keys"]] == [False, True, True]
    assert vis["keys"][1]["time"] / 20 == pytest.approx(touch)


def test_objects_and_goals_of_a_bin_scene(bin2):
    from core.model.plan import Plan

    html = animation_html(Plan.initial(bin2.scene), bin2.tasks)
    cmds = packets(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {f"/meshcat/objects/{o.name}" for o in bin2.scene.objects} <= objects
    assert {f"/meshcat/goals/{t.name}" for t in bin2.tasks} <= objects
