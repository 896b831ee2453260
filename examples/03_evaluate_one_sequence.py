"""Evaluate one serialized sequence: who does which dot, in which order, and how long it takes.

A sequence is an ordered list of (task, robot) pairs; each pair must finish no earlier than
the one before. `evaluate` plans them one by one with the space-time planner; a second
sequence sharing the first half reuses those plans from the prefix cache.

    .venv/bin/python examples/03_evaluate_one_sequence.py
"""
from core.io import scenario
from core.model.plan import Plan
from core.search.sequence import PrefixCache, Problem, describe, evaluate, optimistic_makespan
from core.verify.verifier import verify

sc = scenario.load("grid-2")
problem = Problem.build(sc, seed=0)  # IK for every (task, robot), collision checker, path cache

# robots take turns, left then right, dots in file order
seq = tuple((t, t % 2) for t in range(len(sc.tasks)))
print("sequence:", " ".join(describe(problem, seq)[:6]), "...")
print(f"optimistic bound (straight motions, no collisions): "
      f"{optimistic_makespan(problem, Plan.initial(sc.scene), 0.0, seq):.2f} s")

cache = PrefixCache()
first = evaluate(problem, seq, cache=cache)
print(f"makespan {first.makespan:.2f} s, planned {first.planned} pairs in {first.seconds:.2f} s, "
      f"{first.fallbacks} fallbacks")
for rec in first.plan.tasks[:4]:
    print(f"  {rec.task} by {rec.robot}: {rec.start_s:.2f} -> {rec.finish_s:.2f} s")

# the same first half, the second half reversed: only the second half is planned again
other = seq[:8] + seq[8:][::-1]
second = evaluate(problem, other, cache=cache)
print(f"variant: makespan {second.makespan:.2f} s, {second.reused} pairs from the cache, "
      f"{second.planned} planned in {second.seconds:.2f} s")

# stop early: against a makespan it cannot beat, the evaluation gives up as soon as it knows
pruned = evaluate(problem, other, bound=first.makespan * 0.7)
print(f"against a bound of {first.makespan * 0.7:.2f} s: {pruned.status} at pair {pruned.stopped_at} "
      f"({pruned.reason})")

print(verify(first.plan, sc.tasks).summary())
