"""Certified motion checks: a graze too short for any sampling grid is caught by the
planner's certified check and by the verifier alike; a pass at a gap at least the clearance
is proven; one just under it is named."""
import numpy as np
import pytest

from core.collision.certify import certify
from core.collision.checker import CollisionChecker, WorldBatch
from core.collision.worlds import PlanWorld
from core.model.inverse_kinematics import solve_target
from core.model.plan import Plan
from core.model.scene import Box, Scene
from core.model.tasks import ToolTarget
from core.model.timing import rest_to_rest
from core.model.transforms import rot_z
from core.verify import verifier
from core.verify.verifier import verify

TIP_RADIUS_M = 0.004  # the built-in pen's tip (assets/arm/make_arm.py)


def _swing(grid2):
    """The left pen arm swinging about its first joint alone, the pen vertical 0.1 m above
    the table: every point of the tip moves on a horizontal circle, fastest mid-way."""
    arm = grid2.scene.arms[0]
    base = arm.base[:3, 3]
    target = ToolTarget(base + np.array([0.5, 0.0, 0.1 - base[2]]), np.diag([1.0, -1.0, -1.0]))
    q0 = solve_target(arm, target, arm.rest[None])[0]
    q1 = q0.copy()
    q1[0] += 1.5
    traj = rest_to_rest(np.array([0.0, 1.0]), np.vstack([q0, q1]), arm.limits)
    return arm, traj


def _wedge_at(arm, traj, t_star: float, gap_m: float) -> Box:
    """A 1 cm square post, 12 mm tall around the pen's tip (below its shaft), turned so that
    one vertical edge points at the swing's axis, that edge `gap_m` outside the tip's surface
    when the tip passes it at t_star (gap < 0: inside)."""
    T = arm.tcp_pose(traj.at(t_star))
    base = arm.base[:3, 3]
    radial = T[:2, 3] - base[:2]
    rho = float(np.linalg.norm(radial))
    angle = float(np.arctan2(radial[1], radial[0]))
    half = 0.005
    # the edge at radius rho + r + gap; the square's centre one half-diagonal further out
    r_edge = rho + TIP_RADIUS_M + gap_m
    centre_r = r_edge + half * np.sqrt(2.0)
    pose = np.eye(4)
    pose[:3, :3] = rot_z(angle + np.pi / 4)
    pose[:3, 3] = [base[0] + centre_r * np.cos(angle), base[1] + centre_r * np.sin(angle), T[2, 3] + 0.003]
    return Box("post", np.array([2 * half, 2 * half, 0.012]), pose)


def _world(arm, traj, post):
    scene = Scene((arm,), (post,))
    plan = Plan.initial(scene).with_arm(0, traj)
    return scene, plan


def _mid_gap_instant(plan) -> float:
    """The middle of the verifier's widest sampling interval around the fastest instant of
    the swing (so that no instant it looks at falls inside a short contact there)."""
    times = verifier._sample_times(plan, plan.configurations_at, verifier.DEFAULT_RESOLUTION_S,
                                   verifier.DEFAULT_MAX_STEP_M, [tr.times for tr in plan.trajectories])
    k = int(np.searchsorted(times, 0.5))
    return float((times[k - 1] + times[k]) / 2)


@pytest.fixture(scope="module")
def graze(grid2):
    arm, traj = _swing(grid2)
    far = np.eye(4)
    far[:3, 3] = 10.0
    _, probe = _world(arm, traj, Box("far", np.full(3, 0.01), far))
    t_star = _mid_gap_instant(probe)
    post = _wedge_at(arm, traj, t_star, -5e-5)  # 0.05 mm deep
    scene, plan = _world(arm, traj, post)
    return arm, traj, scene, plan, t_star


def test_the_graze_lasts_about_a_millisecond_and_falls_between_the_verifiers_samples(graze):
    arm, traj, scene, plan, t_star = graze
    chk = CollisionChecker(scene)
    dense = np.linspace(t_star - 0.01, t_star + 0.01, 20001)
    hit = chk.check(WorldBatch((traj.at(dense),)))
    assert hit.any()
    inside = dense[hit]
    assert 1e-4 < inside[-1] - inside[0] < 2e-3  # contact for about a millisecond
    times = verifier._sample_times(plan, plan.configurations_at, verifier.DEFAULT_RESOLUTION_S,
                                   verifier.DEFAULT_MAX_STEP_M, [tr.times for tr in plan.trajectories])
    assert not chk.check(WorldBatch((traj.at(times),))).any()  # every instant the verifier samples is free
    grid = np.arange(0.0, 1.0, 0.005)
    assert not chk.check(WorldBatch((traj.at(grid),))).any()  # and so is a 5 ms grid


def test_the_planners_certified_check_catches_the_graze(graze):
    arm, traj, scene, plan, t_star = graze
    world = PlanWorld(CollisionChecker(scene), Plan.initial(scene), 0)
    cert = world.certified(traj)
    assert not cert.ok
    assert abs(cert.time_s - t_star) < 2e-3
    names = {world.checker.model.geoms[g].name for g in cert.pair}
    assert names == {"left:tool", "post"}


def test_the_verifier_catches_the_graze(graze):
    arm, traj, scene, plan, t_star = graze
    rep = verify(plan, [])
    assert not rep.ok and not rep.certified
    hits = [v for v in rep.violations if v.kind == "collision"]
    assert hits and set(hits[0].pair) == {"left:tool", "post"} and abs(hits[0].time_s - t_star) < 2e-3


@pytest.mark.parametrize("gap_mm, ok", [(5.5, True), (4.7, False)])
def test_a_pass_at_the_clearance_is_proven_and_one_just_under_it_is_named(grid2, graze, gap_mm, ok):
    arm, traj, _, _, t_star = graze
    scene, plan = _world(arm, traj, _wedge_at(arm, traj, t_star, gap_mm / 1000))
    clearance = 0.005
    world = PlanWorld(CollisionChecker(scene, clearance_m=clearance), Plan.initial(scene), 0)
    assert world.certified(traj).ok == ok
    rep = verify(plan, [], clearance_m=clearance)
    assert rep.ok == ok and rep.certified == ok
    record = next(r for r in rep.clearances if r.pair_class == "arm-obstacle")
    assert record.min_m == pytest.approx(gap_mm / 1000, abs=2e-4)
    if ok:
        assert record.certified_m >= clearance - 1e-5
    else:
        (v,) = [v for v in rep.violations if v.kind == "clearance"]
        assert set(v.pair) == {"left:tool", "post"} and "4.7" in v.what


def test_certify_is_not_fooled_by_where_the_first_instants_fall(graze):
    """Started from only the two ends of the swing, the proof still finds the graze."""
    arm, traj, scene, plan, t_star = graze
    world = PlanWorld(CollisionChecker(scene), Plan.initial(scene), 0)
    from core.collision.worlds import _PlanMotion

    cert = certify(world.checker, _PlanMotion(world, traj), np.array([0.0, 1.0]), focus=0)
    assert not cert.ok and abs(cert.time_s - t_star) < 2e-3


def test_a_deferred_escape_that_grazes_is_planned_again_when_certified(graze):
    """A sequence's evaluation checks escapes at instants and certifies only the last one of
    each arm (`certify_escapes`): one that grazes is planned again, and the result proven."""
    from core.planning.task_planner import PlannerSettings, certify_escapes

    arm, traj, scene, plan, t_star = graze
    grazing = Plan.initial(scene).with_arm(0, traj, escape_from=0.0)
    checker = CollisionChecker(scene)
    fixed = certify_escapes(grazing, checker, PlannerSettings(), np.random.default_rng(0))
    assert fixed.trajectories[0] is not traj
    world = PlanWorld(checker, fixed, 0)
    assert world.certified(fixed.trajectories[0].since(0.0), forever=True).ok
    np.testing.assert_allclose(fixed.trajectories[0].end, arm.rest)
    assert verify(fixed, []).ok
    kept = Plan.initial(scene).with_arm(0, _swing_away(arm, traj), escape_from=0.0)
    assert certify_escapes(kept, checker, PlannerSettings(), np.random.default_rng(0)) is kept  # nothing to do


def _swing_away(arm, traj):
    """The same swing turned the other way: it never comes near the post."""
    q0, q1 = traj.at(0.0), traj.end.copy()
    q1[0] = q0[0] - (q1[0] - q0[0])
    return rest_to_rest(np.array([0.0, 1.0]), np.vstack([q0, q1]), arm.limits)
