"""Designed contacts: the only pairs allowed nearer than the clearance, each named, for the
span of the tool's straight way down to its task pose and back up."""
import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.model.contacts import approach_height, designed_contacts, supports_of, surfaces_under
from core.model.plan import Plan
from core.motion.static_paths import StaticPaths
from core.planning.ik import TaskSolver
from core.planning.task_planner import PlannerSettings, plan_task
from core.verify.verifier import verify

CLEARANCE = 0.005


def test_surfaces_and_supports(grid2, bin2):
    table = [b.name for b in grid2.scene.obstacles].index("table")
    assert surfaces_under(grid2.scene, grid2.tasks[0].point) == (table,)
    assert surfaces_under(grid2.scene, grid2.tasks[0].point + np.array([0, 0, 0.01])) == ()
    sc = bin2.scene
    m = sc.object_index("cube-0")
    on_table = supports_of(sc, m, sc.objects[m].pose)
    assert on_table == (("static", [b.name for b in sc.obstacles].index("table")),)
    lifted = sc.objects[m].pose.copy()
    lifted[2, 3] += 0.01
    assert supports_of(sc, m, lifted) == ()
    stacked = sc.objects[m].pose.copy()
    other = sc.objects[1].pose
    stacked[:3, 3] = other[:3, 3] + np.array([0.0, 0.0, 0.06])
    resting = [o.pose for o in sc.objects]
    assert ("object", 1) in supports_of(sc, m, stacked, resting)


def test_approach_height_grows_with_the_clearance():
    assert approach_height(0.0) == pytest.approx(0.01) and approach_height(0.005) == pytest.approx(0.01)
    assert approach_height(0.02) == pytest.approx(0.025)


def _alone(sc, i: int, arm: int):
    """Task i planned for `arm` alone in the scene, at the clearance."""
    task = sc.tasks[i]
    goal = TaskSolver(sc.scene, seed=0, clearance_m=CLEARANCE).solve(task, arm, i)
    chk = CollisionChecker(sc.scene, clearance_m=CLEARANCE)
    return task, plan_task(Plan.initial(sc.scene), chk, task, goal, arm, rng=np.random.default_rng(0),
                           paths=StaticPaths(sc.scene, seed=0, clearance_m=CLEARANCE),
                           settings=PlannerSettings(clearance_m=CLEARANCE))


def test_a_stipple_touches_the_paper_only_on_its_axis(grid2):
    task, out = _alone(grid2, 5, 0)
    (span,) = out.record.contacts
    (t_touch,) = [t for k, t in out.record.events if k == "touch"]
    assert span.event == "touch" and span.t0 < t_touch < span.t1 == pytest.approx(out.record.finish_s)
    (dc,) = designed_contacts(out.plan, [task])
    assert dc.kind == "pen-on-paper" and (dc.t0, dc.t1) == (span.t0, span.t1) and "left on table" in dc.describe(
        grid2.scene)
    # outside the span the pen keeps the clearance: the tip is at its approach height at both ends
    arm = grid2.scene.arms[0]
    for t in (span.t0, span.t1):
        assert arm.tcp_pose(out.plan.trajectories[0].at(t))[2, 3] == pytest.approx(approach_height(CLEARANCE),
                                                                                  abs=3e-4)
    rep = verify(out.plan, [task], clearance_m=CLEARANCE)
    assert rep.ok and rep.certified, rep.summary()


def test_a_pick_and_place_names_its_grip_and_its_supports(bin2):
    task, out = _alone(bin2, 0, 0)
    pick, place = out.record.contacts
    assert (pick.event, place.event) == ("pick", "place") and pick.t1 < place.t0
    contacts = designed_contacts(out.plan, [task])
    kinds = sorted((c.kind, round(c.t0, 6), round(c.t1, 6)) for c in contacts)
    assert ("hand-on-object", round(pick.t0, 6), round(place.t1, 6)) in kinds
    supports = [c for c in contacts if c.kind == "object-on-support"]
    assert {(c.t0, c.t1) for c in supports} == {(pick.t0, pick.t1), (place.t0, place.t1)}
    assert all(bin2.scene.obstacles[c.target[1]].name == "table" for c in supports)
    (carry,) = out.plan.objects[bin2.scene.object_index(task.object)].carries
    assert pick.t0 < carry.t_pick < pick.t1 and place.t0 < carry.t_place < place.t1
    rep = verify(out.plan, [task], clearance_m=CLEARANCE)
    assert rep.ok and rep.certified, rep.summary()
    cube = next(r for r in rep.clearances if r.pair_class == "arm-object")
    assert cube.min_m >= CLEARANCE - 1e-5  # the other fingers, the other cubes: all clear
