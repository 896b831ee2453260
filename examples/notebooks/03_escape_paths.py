# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 3. Escape paths: why planning one task at a time stays complete
#
# **What this shows.** Planning pairs one by one is greedy in time: an arm that finished its
# task would otherwise stay where it is *forever* in the eyes of every pair planned after it,
# and may sit on another arm's goal. So after each task the arm gets an **escape path** back
# to its rest pose (a pose that blocks nobody); the escape is dropped when that arm's next
# task is planned (it then sets off from where it finished). Because every other arm ends at
# rest, a pair whose space-time search fails can always fall back: follow the old escape to
# rest, wait until everything is parked, then move along static collision-free paths.
# Below: the same sequences planned with and without escapes.
#
# **Change and re-run:** `SCENARIO = "bin-2"` (pick and place: the parked gripper sits on the
# other's pick pose), the sequences' seeds `SEEDS`.

# %%
import numpy as np
import plotly.graph_objects as go
import plotly.io as pio

from app.views import gantt, scene_figure
from core.io import scenario
from core.model.errors import PlanningError
from core.model.plan import Plan
from core.planning.task_planner import plan_task
from core.search.descent import random_round_robin
from core.search.sequence import Problem, describe, pair_seed

pio.renderers.default = "plotly_mimetype+notebook"
SCENARIO, SEEDS = "grid-2", (0, 1, 2)

sc = scenario.load(SCENARIO)
problem = Problem.build(sc, seed=0)


def plan_pairs(seq, escapes=True):
    """Plan the pairs of `seq` one by one; without escapes each arm stays where its task
    ended. Returns the plans after each pair and the error that stopped it (or None)."""
    plan, t_lb, plans = Plan.initial(sc.scene), 0.0, []
    for k, (task, r) in enumerate(seq):
        try:
            out = plan_task(plan, problem.checker, sc.tasks[task], problem.reach.goals[(task, r)], r,
                            rng=pair_seed(0, seq[: k + 1]), t_min=t_lb, paths=problem.paths,
                            settings=problem.settings)
        except PlanningError as exc:
            return plans, exc
        plan, t_lb = out.plan, out.record.finish_s
        if not escapes:  # cut the escape: the arm holds its last task pose for good
            f = plan.escape_from[r]
            plan = plan.with_arm(r, plan.trajectories[r].until(f), escape_from=f)
        plans.append(plan)
    return plans, None


# %% [markdown]
# ## With and without escapes, same sequences

# %%
runs = {}
for s in SEEDS:
    seq = random_round_robin(problem, np.random.default_rng(s))
    for escapes in (True, False):
        plans, err = plan_pairs(seq, escapes)
        runs[s, escapes] = (seq, plans, err)
        what = f"makespan {plans[-1].makespan:.2f} s" if err is None else f"stuck at pair {len(plans)}: {err}"
        print(f"sequence {s}, {'with   ' if escapes else 'without'} escapes: {len(plans)}/{len(seq)} pairs, {what}")

# %% [markdown]
# ## What blocks: the arm parked at its task pose
# The first sequence without escapes: the arm that finished first stays on its goal, and the
# next arm's goal pose runs into it (red). No waiting can help: the obstacle never moves.

# %%
seq, plans, err = runs[SEEDS[0], False]
if err is not None:
    k = len(plans)
    task, r = seq[k]
    q = [tr.end for tr in plans[-1].trajectories]  # where every arm ends up for good
    q[r] = problem.reach.goals[(task, r)].configurations[0]
    contacts = problem.checker.check_configuration(q)
    print(f"pair {k}: {describe(problem, seq)[k]}; contacts: {[str(c) for c in contacts]}")
    scene_figure(sc.scene, q, highlight={c.a for c in contacts} | {c.b for c in contacts},
                 title=f"{describe(problem, seq)[k]}: its goal against the parked arm").show()

# %% [markdown]
# ## An escape, planned and then dropped
# With escapes: the joint-space distance of each arm from its rest pose, after the first pair
# and after the whole sequence. After the first pair the arm heads back to rest (its escape);
# in the final plan that escape is gone wherever the arm had another task.

# %%
seq, plans, _ = runs[SEEDS[0], True]
first, final = plans[0], plans[-1]
t = np.linspace(0.0, final.end_time, 600)
fig = go.Figure()
for r, arm in enumerate(sc.scene.arms):
    for p, dash, label in ((first, "dot", "after the first pair"), (final, "solid", "final plan")):
        q = p.configurations_at(t)[r]
        fig.add_trace(go.Scatter(x=t, y=np.linalg.norm(q - arm.rest, axis=1), name=f"{arm.name}: {label}",
                                 line=dict(dash=dash)))
rec = first.tasks[0]
fig.add_vline(x=rec.finish_s, line=dict(dash="dash", color="#888"),
              annotation_text=f"{rec.task} done: escape starts")
fig.update_layout(xaxis_title="time [s]", yaxis_title="|q - q_rest| [rad]", template="plotly_white", height=380,
                  margin=dict(t=30))
fig.show()
gantt(final).show()
