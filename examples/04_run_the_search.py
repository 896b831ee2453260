"""Run the greedy-descent search for a few seconds and watch the best makespan fall.

The first descent starts from the greedy sequence; restarts from random round-robin ones.
Every evaluation calls back with a progress line: the anytime log the app plots.

    .venv/bin/python examples/04_run_the_search.py
"""
from core.io import scenario
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import Search, SearchSettings
from core.search.sequence import Problem, describe, evaluate

sc = scenario.load("grid-2")
problem = Problem.build(sc, seed=1)
greedy = evaluate(problem, greedy_sequence(problem))
single = min((evaluate(problem, s) for s in single_arm_sequences(problem)), key=lambda e: e.makespan)
print(f"lower bound {lower_bound(problem):.2f} s, greedy {greedy.makespan:.2f} s, single arm {single.makespan:.2f} s")


def show(p):
    if p.status == "complete" or p.evaluation % 5 == 0:
        print(f"  {p.wall_s:5.1f} s  #{p.evaluation:3d}  {p.status:8s}  current {p.current:6.2f} s  "
              f"best {p.best:6.2f} s  cache hits {p.cache_hit_rate:.0%}  pruned {p.pruned}")


search = Search(problem, SearchSettings(time_limit_s=10), seed=1, callback=show,
                starts=(greedy_sequence(problem),))
result = search.run()
best = result.best
print(f"best makespan {best.makespan:.2f} s after {result.evaluations} sequences ({result.stopped}): "
      f"{100 * (1 - best.makespan / greedy.makespan):.0f}% below greedy")
print("best sequence:", " ".join(describe(problem, best.sequence)))
