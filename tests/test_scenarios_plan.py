"""Every built-in scenario: a few tasks planned in a round-robin sequence, each arm's
motions smoothed where possible, and the result checked by the independent verifier."""
import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.io.scenario import builtin_names, load
from core.model.plan import Plan
from core.motion.static_paths import StaticPaths
from core.motion.strrt import STRRTSettings
from core.planning.reachability import analyse
from core.planning.task_planner import PlannerSettings, plan_task
from core.smooth_plan import smooth_plan
from core.verify.verifier import verify

# iteration budgets only: a wall-clock cap hit on a loaded CI machine would change the plan
SETTINGS = PlannerSettings(strrt=STRRTSettings(wall_cap_s=600.0))


@pytest.mark.parametrize("name", builtin_names())
def test_round_robin_prefix_plans_smooths_and_verifies(name):
    sc = load(name)
    reach = analyse(sc, seed=0)
    chk = CollisionChecker(sc.scene)
    paths = StaticPaths(sc.scene, seed=0)
    plan, rng, t_lb, done = Plan.initial(sc.scene), np.random.default_rng(0), 0.0, []
    R = len(sc.scene.arms)
    picks = list(dict.fromkeys((k * 5) % len(sc.tasks) for k in range(4 * len(sc.tasks))))[:4]  # distinct tasks
    for k, i in enumerate(picks):
        arms = reach.arms_for(i)
        a = arms[k % len(arms)] if (k % R) not in arms else k % R
        out = plan_task(plan, chk, sc.tasks[i], reach.goals[(i, a)], a, rng=rng, t_min=t_lb, paths=paths,
                        settings=SETTINGS)
        plan, t_lb = out.plan, out.record.finish_s
        done.append(sc.tasks[i])
    rep = verify(plan, done)
    assert rep.ok, rep.summary()
    smoothed, report = smooth_plan(plan, done, checker=chk)
    assert verify(smoothed, done).ok
    assert smoothed.makespan == pytest.approx(plan.makespan)
    # the report names an arm once at most, smoothed or kept with a reason; the others did no task
    names = [a.name for a in sc.scene.arms]
    kept = [r for r, _ in report.kept]
    named = list(report.smoothed) + kept
    assert len(named) == len(set(named)) and set(named) <= set(names), report.message()
    assert all(why for _, why in report.kept), report.message()
    changed = [a.name for a, b, c in zip(sc.scene.arms, plan.trajectories, smoothed.trajectories)
               if b.times.shape != c.times.shape or not np.array_equal(b.positions, c.positions)]
    assert set(changed) <= set(report.smoothed), (changed, report.message())  # a kept arm is as planned
    if changed:
        assert report.verification is not None and report.verification.ok
    if name == "bin-2":  # carries along guide paths stop at their corners: something to smooth
        assert changed, report.message()
