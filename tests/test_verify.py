from dataclasses import replace

import numpy as np
import pytest

from core.io.export import write_trajectories_csv
from core.model.contacts import ContactSpan
from core.model.limits import JointLimits
from core.model.plan import Plan, TaskRecord
from core.model.timing import min_duration, rest_to_rest
from core.planning.ik import TaskSolver
from core.verify.verifier import verify, verify_csv


@pytest.fixture(scope="module")
def goals(grid2):
    solver = TaskSolver(grid2.scene, seed=0)
    return {(i, a): solver.solve(grid2.tasks[i], a, i) for i in (0, 5) for a in (0, 1)}


def _there_and_back(arm, goal, t_go=0.0, hold=0.5, limits=None, task="dot-00"):
    """Rest, the approach pose, straight down to the dot, `hold` there, back up, rest: the
    trajectory, the touch time and the task's record with its designed-contact span."""
    limits = limits or arm.limits
    (q,), (pre,) = goal.configurations, goal.approaches
    path = [arm.rest, pre, q] + ([q] if hold else []) + [pre, arm.rest]
    times = [t_go]
    for a, b in zip(path, path[1:]):
        times.append(times[-1] + (hold if np.array_equal(a, b) else float(min_duration(b - a, limits))))
    tr = rest_to_rest(np.array(times), np.vstack(path), limits)
    t_touch, t_up = times[2], times[-2]
    record = TaskRecord(task, arm.name, t_go, t_up, (("touch", t_touch),),
                        contacts=(ContactSpan("touch", times[1], t_up),))
    return tr, t_touch, record


def test_a_correct_single_task_plan_passes(grid2, goals):
    a = grid2.scene.arms[0]
    tr, t_touch, rec = _there_and_back(a, goals[(0, 0)])
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=rec)
    rep = verify(plan, [grid2.tasks[0]], clearance_m=0.005)
    assert rep.ok and rep.certified, rep.summary()
    assert rep.samples > 100


def test_the_pen_on_the_paper_outside_its_designed_contact_is_a_collision(grid2, goals):
    """Without the touch's span the tip on the paper is a contact like any other; with a
    span whose tool leaves its approach axis, the span is named and not exempted."""
    a = grid2.scene.arms[0]
    tr, t_touch, rec = _there_and_back(a, goals[(0, 0)])
    bare = replace(rec, contacts=())
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr, task=bare), [grid2.tasks[0]])
    assert any(v.kind == "collision" and set(v.pair) == {"left:tool", "table"} for v in rep.violations), rep.summary()
    wide = replace(rec, contacts=(ContactSpan("touch", 0.0, rec.finish_s),))  # from rest: far off the axis
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr, task=wide), [grid2.tasks[0]])
    assert any(v.kind == "contact" and "approach axis" in v.what for v in rep.violations), rep.summary()
    assert any(v.kind == "collision" for v in rep.violations)


def test_two_arms_on_the_same_dot_collide_and_the_report_says_who_and_when(grid2, goals):
    arms = grid2.scene.arms
    tr0, t0, _ = _there_and_back(arms[0], goals[(5, 0)])
    tr1, t1, _ = _there_and_back(arms[1], goals[(5, 1)])
    plan = Plan.initial(grid2.scene).with_arm(0, tr0).with_arm(1, tr1)
    rep = verify(plan, [])
    hits = [v for v in rep.violations if v.kind == "collision" and "robot-robot" in v.what]
    assert hits and "left:" in hits[0].what and "right:" in hits[0].what
    # typed: the robots and the pair of geometries, not just text
    assert hits[0].robots == ("left", "right") and hits[0].pair[0].startswith("left:")
    assert hits[0].pair[1].startswith("right:")
    assert 0.0 < hits[0].time_s <= max(t0, t1) + 0.5


def test_pen_through_the_table_is_reported(grid2, goals):
    a = grid2.scene.arms[0]
    q = goals[(0, 0)].configurations[0].copy()
    q[1] += 0.4  # lean further forward: the tool goes below the paper
    tr = rest_to_rest(np.array([0.0, 2.0, 4.0]), np.vstack([a.rest, q, a.rest]), a.limits)
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr), [])
    assert any(v.kind == "collision" and v.pair is not None and "table" in v.pair and v.robots == ("left",)
               for v in rep.violations), rep.summary()


@pytest.mark.parametrize("kind", ["velocity", "acceleration", "jerk"])
def test_velocity_acceleration_and_jerk_limits_are_checked(grid2, goals, kind):
    a = grid2.scene.arms[0]
    lim = a.limits
    factor = {"velocity": (3.0, 1.0, 1.0), "acceleration": (1.0, 3.0, 1.0), "jerk": (1.0, 1.0, 30.0)}[kind]
    fast = JointLimits(lim.velocity * factor[0], lim.acceleration * factor[1], lim.jerk * factor[2])
    tr, _, rec = _there_and_back(a, goals[(0, 0)], limits=fast)
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr, task=rec), [grid2.tasks[0]])
    bad = [v for v in rep.violations if v.kind == f"{kind}-limit"]
    assert bad and "left/" in bad[0].what and "limit" in bad[0].what and bad[0].robots == ("left",), rep.summary()
    tr, _, rec = _there_and_back(a, goals[(0, 0)])
    assert verify(Plan.initial(grid2.scene).with_arm(0, tr, task=rec), [grid2.tasks[0]]).ok


def test_joint_limits_are_checked(grid2):
    a = grid2.scene.arms[0]
    beyond = a.rest.copy()
    beyond[6] = a.model.upper[6] + 0.1
    slow = rest_to_rest(np.array([0.0, 5.0]), np.vstack([a.rest, beyond]), a.limits)
    rep = verify(Plan.initial(grid2.scene).with_arm(0, slow), [])
    assert any(v.kind == "joint-limit" for v in rep.violations)


def test_a_task_must_be_done_at_rest_and_held_for_its_dwell(grid2, goals):
    from core.model.tasks import Stipple

    a = grid2.scene.arms[0]
    tr, t_touch, rec = _there_and_back(a, goals[(0, 0)], hold=0.0)
    dot = grid2.tasks[0]
    long_dwell = Stipple(dot.name, dot.point, 0.3)
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=rec)
    rep = verify(plan, [long_dwell])
    assert any("dwell" in v.what for v in rep.violations), rep.summary()
    moving = replace(rec, events=(("touch", t_touch - 0.05),))
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr, task=moving), [dot], position_tol_m=0.05)
    assert any("not at rest" in v.what for v in rep.violations), rep.summary()


def test_the_exported_csv_is_checked_as_a_controller_runs_it(grid2, goals, tmp_path):
    a = grid2.scene.arms[0]
    tr, t_touch, rec = _there_and_back(a, goals[(0, 0)])
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=rec)
    for rate in (100.0, 1000.0):
        path = tmp_path / f"ok-{rate:g}.csv"
        write_trajectories_csv(str(path), plan, rate, ("position", "velocity"))
        rep = verify_csv(str(path), plan, [grid2.tasks[0]])
        assert rep.ok, rep.summary()
    # every time divided by 5: five times too fast
    rows = path.read_text().splitlines()
    sped = [rows[0]] + [",".join([f"{float(r.split(',')[0]) / 5:.6f}"] + r.split(",")[1:]) for r in rows[1:]]
    bad = tmp_path / "sped-up.csv"
    bad.write_text("\n".join(sped) + "\n")
    rep = verify_csv(str(bad), plan, [grid2.tasks[0]])
    kinds = {v.kind for v in rep.violations}
    assert {"velocity-limit", "acceleration-limit", "jerk-limit"} <= kinds, rep.summary()
    assert any(v.kind == "file" and "end" in v.what for v in rep.violations)


def test_missing_or_unreached_tasks_are_reported(grid2, goals):
    a = grid2.scene.arms[0]
    rep = verify(Plan.initial(grid2.scene), [grid2.tasks[0]])
    assert any(v.kind == "task" and "not done" in v.what for v in rep.violations)
    tr, t_touch, rec = _there_and_back(a, goals[(5, 0)])  # touches dot-05, claims dot-00
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=rec)
    rep = verify(plan, [grid2.tasks[0]])
    assert any(v.kind == "task" and "does not reach" in v.what for v in rep.violations)


@pytest.mark.parametrize("name", ["bin-2", "grid-2"])
def test_the_verifiers_bounds_never_exceed_the_distance(name):
    """What the certificate stands on: at random configurations (objects carried and
    resting), the verifier's cheap and tighter lower bounds of every candidate pair are at
    most FCL's distance (capsules, containing boxes and separating axes included), and the
    tighter ones decide many pairs the cheap ones leave to FCL."""
    import fcl

    from core.io.scenario import load
    from core.verify.pair_bounds import PairBounds
    from core.verify.shapes import candidate_pairs, scene_shapes

    scene = load(name).scene
    shapes = scene_shapes(scene)
    pairs = candidate_pairs(scene, shapes)
    rng = np.random.default_rng(5)
    T = 40
    qs = [a.rest + rng.normal(scale=0.5, size=(T, a.model.dof)) for a in scene.arms]
    lps = [a.fk(q) for a, q in zip(scene.arms, qs)]
    P = np.empty((T, len(shapes), 4, 4))
    for s, sh in enumerate(shapes):
        if sh.owner == "robot":
            P[:, s] = lps[sh.index][:, sh.link] @ sh.local
        elif sh.owner == "static":
            P[:, s] = sh.local
        else:  # objects: half of the instants in the first arm's hand, the others where they rest
            P[:, s] = scene.objects[sh.index].pose
            P[::2, s] = scene.arms[0].tcp_pose(qs[0][::2])
    req = fcl.DistanceRequest()
    bounds = PairBounds(shapes, pairs)
    cheap_all = bounds.cheap(P)
    t_all, p_all = np.nonzero(np.ones_like(cheap_all, bool))
    tight_all = bounds.tighter(P, t_all, p_all, cheap_all[t_all, p_all]).reshape(cheap_all.shape)
    assert np.all(tight_all >= cheap_all)
    near, tighter = 0, 0
    for p, (i, j) in enumerate(pairs):
        a, b = shapes[i], shapes[j]
        cheap, tight = cheap_all[:, p], tight_all[:, p]
        for k in range(0, T, 3):
            a.obj.setTransform(fcl.Transform(P[k, i, :3, :3], P[k, i, :3, 3]))
            b.obj.setTransform(fcl.Transform(P[k, j, :3, :3], P[k, j, :3, 3]))
            d = fcl.distance(a.obj, b.obj, req, fcl.DistanceResult())
            exact = d if d >= 0 else 0.0
            assert tight[k] <= exact + 1e-7, (a.name, b.name, k, tight[k], exact)
            near += cheap[k] < 0.02
            tighter += cheap[k] < 0.02 <= tight[k]
    assert near > 50 and tighter > near // 10
