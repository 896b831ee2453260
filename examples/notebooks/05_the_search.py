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
# # 5. The search: greedy descent over sequences, against the baselines and the bound
#
# **What this shows.** The search moves from a sequence to a better neighbour, one of three
# moves: give a task to another robot (*swap-robot*), swap two pairs (*swap-two*), reverse
# a stretch (*reverse*). It starts from greedy's sequence and restarts from random
# round-robin ones; every candidate is evaluated as in notebook 4. The plot is its anytime
# log: the current and the best makespan against computation time, with the greedy and
# single-arm baselines and a lower bound no plan can beat.
#
# **Change and re-run:** `BUDGET_S` (more time, more sequences), `SEED`, the scenario
# (`"logo-large"`: 31 dots, 2 arms).

# %%
import numpy as np
import pandas as pd
import plotly.io as pio

from core.io import scenario
from core.io.export import makespan_figure
from core.model.budget import Deadline
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import Search, SearchSettings, neighbour, random_round_robin
from core.search.sequence import Problem, describe, evaluate

pio.renderers.default = "plotly_mimetype+notebook"
SCENARIO, BUDGET_S, SEED = "grid-2", 10, 1

# %% [markdown]
# ## The three moves, on one sequence

# %%
sc = scenario.load(SCENARIO)
problem = Problem.build(sc, seed=SEED)
rng = np.random.default_rng(SEED)
start = random_round_robin(problem, rng)
moves = {}
while len(moves) < 3:
    cand, move = neighbour(problem, start, rng)
    moves.setdefault(move, cand)
columns = {"start": describe(problem, start)}
for move, cand in sorted(moves.items()):
    columns[move] = [x if x == s else f"[{x}]" for x, s in zip(describe(problem, cand), columns["start"])]
print("a random round-robin start and one neighbour per move (changed pairs in [ ])")
pd.DataFrame(columns).rename_axis("pair")

# %% [markdown]
# ## Baselines and the bound

# %%
greedy = evaluate(problem, greedy_sequence(problem))
single = min((evaluate(problem, s) for s in single_arm_sequences(problem)), key=lambda e: e.makespan)
bound = lower_bound(problem)
print(f"lower bound {bound:.2f} s, greedy {greedy.makespan:.2f} s, single arm {single.makespan:.2f} s")

# %% [markdown]
# ## The search, anytime

# %%
search = Search(problem, SearchSettings(), seed=SEED, starts=(greedy_sequence(problem),))
result = search.run(Deadline.after(BUDGET_S))
best = result.best
print(f"best makespan {best.makespan:.2f} s after {result.evaluations} sequences ({result.stopped}): "
      f"{100 * (1 - best.makespan / greedy.makespan):.0f}% below greedy, "
      f"{100 * (1 - best.makespan / single.makespan):.0f}% below single arm, {best.makespan / bound:.2f}x the bound")
print(f"median {np.median(result.seconds_per_sequence):.2f} s per sequence, "
      f"{result.log[-1].pruned} stopped early, {result.log[-1].screened} screened out on their estimate")
makespan_figure(result.log, greedy=greedy.makespan, single_arm=single.makespan, lower_bound=bound,
                title=f"{SCENARIO}: makespan against computation time").show()
print("best sequence:", " ".join(describe(problem, best.sequence)))
