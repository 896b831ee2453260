"""Graph shortcutting and re-timing on the plan graph: rigid motions, waits only at rest, every
edge honoured, never later, and a slow motion and a needless wait taken out."""
import numpy as np
import pytest

from core.execution.graph import build_schedule
from core.execution.retime import earliest, pieces
from core.execution.shortcut import shortcut_plan
from core.io.export import write_trajectories_csv
from core.model.plan import Plan
from core.model.timing import rest_to_rest
from core.model.trajectory import Trajectory
from core.motion.static_paths import StaticPaths
from core.verify.verifier import collisions_within, verify, verify_csv


@pytest.fixture(scope="module")
def problem(five_dots):
    from core.planning.task_planner import PlannerSettings
    from core.search.sequence import Problem

    sc = five_dots.scenario
    return Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))


@pytest.fixture(scope="module")
def crossing(problem):
    """Five dots planned greedily at the scenario's clearance (the arms take turns in the middle)."""
    from core.search.baselines import greedy_sequence
    from core.search.sequence import evaluate

    ev = evaluate(problem, greedy_sequence(problem))
    assert ev.ok
    return ev.plan


def test_re_timing_keeps_every_motion_whole_honours_every_edge_and_is_never_later(problem, crossing):
    sc = problem.scenario
    schedule = build_schedule(crossing, sc.clearance())
    assert len(schedule.edges) > 0
    retimed = earliest(crossing, schedule)
    assert retimed is not None
    new = retimed.plan(crossing)
    assert new.makespan <= crossing.makespan + 1e-9
    for r, (old, tr) in enumerate(zip(crossing.trajectories, new.trajectories)):
        ps = retimed.pieces[r]
        for s, e, S in zip(ps.starts, ps.ends, retimed.starts[r]):
            x = np.linspace(s, e, 23)
            np.testing.assert_allclose(tr.at(S + x - s), old.at(x), atol=1e-9)  # the motion as planned
    # at each node's arrival and leave the arm stands where the node says
    for r, tr in enumerate(new.trajectories):
        A, L = retimed.arrivals[r], retimed.leaves[r]
        np.testing.assert_allclose(tr.at(A), schedule.positions[r], atol=1e-9)
        np.testing.assert_allclose(tr.at(np.minimum(L, tr.end_time)), schedule.positions[r], atol=1e-9)
        assert np.all(L >= A - 1e-12) and np.all(np.diff(A) >= -1e-12)
    # an edge (j, m) -> (i, k): arm i leaves node k no earlier than arm j arrives at node m
    for sa, sn, ta, tn in schedule.edges:
        assert retimed.leaves[ta][tn] >= retimed.arrivals[sa][sn] - 1e-9
    assert verify(new, sc.tasks, clearance_m=schedule.clearance_m).ok


def _one_arm_plan(problem):
    """The five dots by the left arm alone (the right one stays at rest): no edge holds anything."""
    from core.search.sequence import evaluate

    left = [t for t in range(len(problem.scenario.tasks))]
    ev = evaluate(problem, tuple((t, 0) for t in left))
    assert ev.ok
    return ev.plan


def _slowed(plan: Plan, r: int, hold_s: float, stretch: float) -> tuple[Plan, float, float]:
    """Arm r waits `hold_s` at the rest before its longest motion up to the makespan and takes `stretch` times as
    long over it, straight rest to rest; everything after it later by as much."""
    tr = plan.trajectories[r]
    ps = pieces(plan, r)
    before = ps.ends <= plan.makespan + 1e-9  # a motion the makespan waits for
    k = int(np.argmax(np.where(before, ps.ends - ps.starts, -1.0)))
    s, e = float(ps.starts[k]), float(ps.ends[k])
    arm = plan.scene.arms[r]
    slow = rest_to_rest(np.array([s + hold_s, s + hold_s + stretch * (e - s)]), np.stack([tr.at(s), tr.at(e)]),
                        arm.limits)
    late = s + hold_s + stretch * (e - s) - e
    tail = tr.since(e)
    new = tr.until(s).then(Trajectory.hold(tr.at(s), s, s + hold_s)).then(slow).then(
        Trajectory(tail.times + late, tail.positions, tail.velocities, tail.accelerations))
    from dataclasses import replace

    def later(x):
        return x + late if x >= e - 1e-9 else x

    name = plan.scene.arms[r].name
    tasks = tuple(replace(rec, start_s=later(rec.start_s), finish_s=later(rec.finish_s),
                          events=tuple((n, later(x)) for n, x in rec.events),
                          contacts=tuple(replace(c, t0=later(c.t0), t1=later(c.t1)) for c in rec.contacts))
                  if rec.robot == name else rec for rec in plan.tasks)
    trajs = plan.trajectories[:r] + (new,) + plan.trajectories[r + 1:]
    return replace(plan, trajectories=trajs, tasks=tasks), s, late


def test_a_slow_motion_and_a_needless_wait_are_taken_out_verified_and_within_the_limits(problem, tmp_path):
    sc = problem.scenario
    plan = _one_arm_plan(problem)
    slowed, s, late = _slowed(plan, 0, 0.6, 2.0)
    assert verify(slowed, sc.tasks, clearance_m=sc.clearance()).ok
    assert slowed.makespan == pytest.approx(plan.makespan + late)
    paths = StaticPaths(sc.scene, seed=0, clearance_m=sc.clearance())
    fast, rep = shortcut_plan(slowed, sc.tasks, paths, sc.clearance(), sc.named_precedence())
    assert rep.taken >= 1 and rep.why_not == "" and rep.verification is not None and rep.verification.ok
    # the wait and the slow motion are gone: about the planned makespan again, at most a straight move's worth over
    assert fast.makespan < slowed.makespan - 0.8 * late
    assert fast.makespan <= plan.makespan + 0.05
    report = verify(fast, sc.tasks, clearance_m=sc.clearance())
    assert report.ok and report.certified
    path = tmp_path / "trajectories.csv"
    write_trajectories_csv(str(path), fast, 100.0)
    assert verify_csv(str(path), fast, sc.tasks, clearance_m=sc.clearance()).ok
    again, rep2 = shortcut_plan(plan, sc.tasks, paths, sc.clearance(), sc.named_precedence())
    assert again is plan and rep2.why_not  # nothing slow in the planned one: kept, with the reason


def test_the_window_check_finds_what_is_in_its_window_only(five_dots):
    """Planned without a clearance, the arms pass nearer than 5 mm: the certified check of that
    window says so, one of a window before any arm moves does not."""
    from core.search.baselines import greedy_sequence
    from core.search.sequence import evaluate

    plan = evaluate(five_dots, greedy_sequence(five_dots)).plan
    bad = [v for v in verify(plan, five_dots.scenario.tasks, clearance_m=0.005).violations
           if v.kind in ("collision", "clearance")]
    assert bad
    t = bad[0].time_s
    assert collisions_within(plan, five_dots.scenario.tasks, max(t - 0.2, 0.0), t + 0.2, clearance_m=0.005)
    assert not collisions_within(plan, five_dots.scenario.tasks, 0.0, 0.01, clearance_m=0.005)
