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
# # 4. A sequence becomes a plan: makespan, the prefix cache, stopping early
#
# **What this shows.** The search works on *serialized sequences*: an ordered list of
# (task, robot) pairs, each finishing no earlier than the one before. `evaluate` plans the
# pairs one by one (notebook 2) and the makespan is when the last arm finishes. Two things
# make evaluating thousands of sequences affordable: a **prefix cache** (a sequence that
# shares its first pairs with one planned before starts from that plan) and an **early
# stop** (a bound on the rest says when a sequence cannot beat the best one any more).
#
# **Change and re-run:** `SPLIT` (how much of the sequence the variant keeps: more shared,
# less planned), the scenario, or the order of `seq`.

# %%
import time

import pandas as pd
import plotly.io as pio

from app.views import gantt
from core.io import scenario
from core.model.plan import Plan
from core.search.sequence import PrefixCache, Problem, describe, evaluate, optimistic_makespan
from core.verify.verifier import verify

pio.renderers.default = "plotly_mimetype+notebook"
SCENARIO, SPLIT = "grid-2", 8

# %%
sc = scenario.load(SCENARIO)
clock = time.perf_counter()
problem = Problem.build(sc, seed=0)  # IK for every (task, robot), collision checker, path cache
print(f"{len(sc.tasks)} tasks, {len(sc.scene.arms)} arms; problem built in {time.perf_counter() - clock:.2f} s")

# robots take turns, tasks in file order
seq = tuple((t, t % len(sc.scene.arms)) for t in range(len(sc.tasks)))
print("sequence:", " ".join(describe(problem, seq)[:6]), "...")
print(f"optimistic bound (quickest motions, nobody in the way): "
      f"{optimistic_makespan(problem, Plan.initial(sc.scene), 0.0, seq):.2f} s")

# %% [markdown]
# ## Planned pair by pair: who does what, when

# %%
cache = PrefixCache()
first = evaluate(problem, seq, cache=cache)
print(f"makespan {first.makespan:.2f} s, planned {first.planned} pairs in {first.seconds:.2f} s, "
      f"{first.fallbacks} fallbacks")
print(verify(first.plan, sc.tasks).summary())
gantt(first.plan).update_layout(title=f"makespan {first.makespan:.2f} s").show()

# %% [markdown]
# ## The prefix cache and the early stop at work
# The variant keeps the first `SPLIT` pairs and reverses the rest: those pairs come from the
# cache. Against a bound it cannot beat, the evaluation stops as soon as the plan so far
# plus the quickest way through the remaining pairs reaches the bound.

# %%
other = seq[:SPLIT] + seq[SPLIT:][::-1]
second = evaluate(problem, other, cache=cache)
pruned = evaluate(problem, other, bound=first.makespan * 0.7)
rows = [("the sequence, empty cache", first), (f"variant: first {SPLIT} pairs shared", second),
        (f"variant against a bound of {first.makespan * 0.7:.2f} s", pruned)]
table = pd.DataFrame([{"evaluation": name, "status": e.status, "makespan [s]": round(e.makespan, 2),
                       "pairs from the cache": e.reused, "pairs planned": e.planned, "seconds": round(e.seconds, 3),
                       "why it stopped": e.reason} for name, e in rows])
print(f"variant: makespan {second.makespan:.2f} s, {second.reused} pairs from the cache, "
      f"{second.planned} planned in {second.seconds:.2f} s")
print(f"against the bound: {pruned.status} at pair {pruned.stopped_at} ({pruned.reason})")
table
