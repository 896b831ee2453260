"""Serialized sequences of (task, robot) pairs and their evaluation into plans.

A sequence lists every task once with the robot that does it; its order is a precedence:
each pair finishes no earlier than the one before it (the paper's serialized sequences;
`Problem.serial`). `evaluate` plans the pairs one by one with the space-time planner (every
earlier trajectory fixed, an escape path after each task, dropped when that robot's next
task is planned). With `serial=False` the order is only the planning priority: a pair
waits for its arm's previous task and the user's precedence, not for the pairs of other
arms before it (see `Problem.serial`). Two things make many evaluations cheap:

* a prefix cache: the plan after the first m pairs depends only on those m pairs (each
  pair's random seed is derived from the user's seed and the prefix up to it), so a
  sequence sharing a prefix with one evaluated before starts from that plan;
* an optimistic bound: every motion as quick as any motion between two rest states can be
  under the joint limits (`timing.joint_min_duration`), no collisions, no waiting except
  for the precedence. As soon as it cannot beat a given makespan, the evaluation stops (it
  can never prune a sequence that would have been better: every planned motion respects
  the same limits and every task is done at rest).
"""
from __future__ import annotations

import hashlib
import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from core.collision.checker import CollisionChecker
from core.io.scenario import Scenario, precedence_cycle
from core.model.errors import CoreError
from core.model.plan import Plan
from core.motion.static_paths import StaticPaths
from core.planning.pair_planner import chain_time, plan_pair, set_off, time_through
from core.planning.reachability import Reachability, analyse
from core.planning.task_planner import PlannerSettings, PlanningError, TaskStats, certify_escapes
from core.search.timeline import FinishRule, Timeline

Pair = tuple[int, int]
"""(task index, robot index)."""


@dataclass
class Problem:
    """Everything a sequence evaluation needs, built once per scenario and seed."""

    scenario: Scenario
    reach: Reachability
    checker: CollisionChecker
    paths: StaticPaths
    seed: int = 0
    settings: PlannerSettings = field(default_factory=PlannerSettings)
    precedence: tuple[tuple[int, int], ...] = ()
    """(before, after) task indices the user wants kept in order (stacking)."""
    serial: bool = True
    """Each pair finishes no earlier than the pair before it in the sequence (the paper's
    serialized sequences). False: a pair only finishes after the tasks the user's precedence
    puts before it, and its arm's previous one; the sequence still decides who is planned
    first (and so who makes way). Under the serial rule one arm's wait holds up every pair
    after it, of every arm (`benchmarks/bench_order.py` compares the two)."""
    pose_options: int = 1
    """Goals kept per task and arm (`TaskGoal.options`); a pair whose first goal is held
    up by the other arms is planned to each option as well and the earliest finish kept."""
    _chain_s: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    """(robot, task, goal choice) -> the chain's own quickest time (`_timed`)."""

    @staticmethod
    def build(scenario: Scenario, *, seed: int = 0, settings: PlannerSettings | None = None,
              precedence: tuple[tuple[int, int], ...] = (), serial: bool = True,
              pose_options: int = 1) -> Problem:
        settings = settings or PlannerSettings()
        reach = analyse(scenario, seed=seed, posture=True, options=pose_options, clearance_m=settings.clearance_m)
        missing = reach.unreachable_tasks(len(scenario.tasks))
        if missing:
            arms = [a.name for a in scenario.scene.arms]
            names = ", ".join(f"{scenario.tasks[i].name} ({reach.why(i, arms) or 'unreachable'})" for i in missing)
            raise CoreError(f"no robot can do: {names}")
        pairs = tuple(precedence) + tuple(scenario.precedence)
        cycle = precedence_cycle(pairs, len(scenario.tasks))
        if cycle:
            raise CoreError("the precedence contradicts itself: "
                            + " before ".join(scenario.tasks[i].name for i in cycle))
        return Problem(scenario, reach, CollisionChecker(scenario.scene, clearance_m=settings.clearance_m),
                       _static_paths(scenario, seed, settings), seed, settings, pairs, serial, pose_options)

    def with_fresh_paths(self) -> Problem:
        """The same problem with an empty static-path cache (to time planning from cold)."""
        return replace(self, paths=_static_paths(self.scenario, self.seed, self.settings))

    @property
    def n_tasks(self) -> int:
        return len(self.scenario.tasks)

    @property
    def n_robots(self) -> int:
        return len(self.scenario.scene.arms)

    def robots_for(self, task: int) -> list[int]:
        return self.reach.arms_for(task)

    def predecessors(self, task: int) -> tuple[int, ...]:
        """The tasks the user's precedence puts right before `task`."""
        return tuple(a for a, b in self.precedence if b == task)

    def ready(self, task: int, done: set[int]) -> bool:
        """Whether every task the precedence puts before `task` is in `done`."""
        return all(a in done for a, b in self.precedence if b == task)

    def feasible(self, seq: tuple[Pair, ...]) -> bool:
        """Every task once, each by a robot that reaches it, user precedence kept."""
        tasks = [t for t, _ in seq]
        if sorted(tasks) != list(range(self.n_tasks)):
            return False
        if any((t, r) not in self.reach.goals for t, r in seq):
            return False
        pos = {t: k for k, t in enumerate(tasks)}
        return all(pos[a] < pos[b] for a, b in self.precedence)

    def motion_time(self, robot: int, q_from: np.ndarray, task: int) -> tuple[float, np.ndarray]:
        """Optimistic duration of `task` from rest at configuration q_from (the quickest
        motions between rest states the joint limits allow, plus dwells) by its first goal,
        and the configuration it ends in."""
        return self._timed(robot, task, np.atleast_2d(q_from), 0)

    def quickest_time(self, robot: int, q_from: np.ndarray, task: int) -> tuple[float, np.ndarray]:
        """As `motion_time`, from the nearest of the configurations q_from (m, n) by the
        quickest of the task's goals (`TaskGoal.choices`): a lower bound whichever goal the
        planner takes, and every configuration the task may end in, (k, n)."""
        q_from = np.atleast_2d(q_from)
        timed = [self._timed(robot, task, q_from, k) for k in range(len(self.reach.goals[(task, robot)].choices()))]
        return min(t for t, _ in timed), np.stack([q for _, q in timed])

    def _timed(self, robot: int, task: int, q_from: np.ndarray, choice: int) -> tuple[float, np.ndarray]:
        """Quickest time from any row of q_from (m, n) through the chain (`TaskGoal.chain`)
        of goal `choice` of the pair, dwells included, each move as quick as any motion can
        be, and the configuration it ends in. The chain's own time is computed once per
        pair and goal (the bound asks for it after every pair of every sequence)."""
        goal = self.reach.goals[(task, robot)].choices()[choice]
        limits, dwell = self.scenario.scene.arms[robot].limits, self.scenario.tasks[task].dwell_s
        key = (robot, task, choice)
        if key not in self._chain_s:
            self._chain_s[key] = chain_time(goal, limits, dwell)
        return time_through(goal, limits, dwell, q_from, inner=self._chain_s[key])

    @cached_property
    def task_index(self) -> dict[str, int]:
        """Task name -> index."""
        return {t.name: i for i, t in enumerate(self.scenario.tasks)}

    @cached_property
    def rule(self) -> FinishRule:
        """When a pair of this problem's sequences may finish (`core.search.timeline`)."""
        return FinishRule(self.serial, tuple(self.predecessors(j) for j in range(self.n_tasks)))


@dataclass(frozen=True)
class Evaluation:
    sequence: tuple[Pair, ...]
    status: str
    """'complete' | 'pruned' | 'failed' | 'partial' (only the first pairs asked for: `evaluate(upto=)`)."""
    makespan: float
    """Makespan of the plan (inf unless complete)."""
    plan: Plan | None = None
    reused: int = 0
    """Pairs taken from the prefix cache."""
    planned: int = 0
    """Pairs planned in this evaluation."""
    seconds: float = 0.0
    stopped_at: int | None = None
    """Pruned or failed: index of the pair where the evaluation stopped."""
    reason: str = ""
    fallbacks: int = 0
    task_stats: tuple[TaskStats, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status == "complete"


@dataclass
class _Entry:
    plan: Plan
    t_lb: float
    fallbacks: int


SHARE_MIN_S = 0.1
"""A prefix whose last pair took at least this long to plan is also offered to the other
workers (`PrefixCache.share`): a pick-and-place pair (tenths of a second) is worth the
millisecond its plan takes to pass, a dot (hundredths) mostly not."""


class PrefixTable:
    """Plans after prefixes, the least recently used dropped beyond `capacity`: a cache's own
    (`PrefixCache`) and the one workers share (`pools`, in their manager process, where one
    call finds the longest prefix, so a lookup costs one round trip)."""

    def __init__(self, capacity: int = 20000):
        self.capacity = capacity
        self._d: OrderedDict[tuple[Pair, ...], _Entry] = OrderedDict()

    def longest(self, seq: tuple[Pair, ...], longer_than: int = 0) -> tuple[int, _Entry | None]:
        """(m, entry) of the longest prefix of `seq` held, if longer than `longer_than`; else (0, None)."""
        for m in range(len(seq), longer_than, -1):
            e = self._d.get(seq[:m])
            if e is not None:
                self._d.move_to_end(seq[:m])
                return m, e
        return 0, None

    def put(self, prefix: tuple[Pair, ...], entry: _Entry) -> None:
        self._d[prefix] = entry
        self._d.move_to_end(prefix)
        while len(self._d) > self.capacity:
            self._d.popitem(last=False)

    def __len__(self) -> int:
        return len(self._d)


class PrefixCache:
    """Plans after each evaluated prefix (least recently used ones dropped beyond `capacity`)."""

    def __init__(self, capacity: int = 20000):
        self._table = PrefixTable(capacity)
        self.lookups = 0
        self.hits = 0
        """Pairs served from the cache / pairs asked for."""
        self.shared = None
        """Prefixes other processes hold as well (`share`)."""

    def share(self, store) -> None:
        """Also look prefixes up in `store`, and offer it the costly ones (`SHARE_MIN_S`): a
        `PrefixTable` (or a proxy of one) that other workers use too. A prefix's plan depends
        on the prefix only (`pair_seed`), so another worker's is the one this one would plan."""
        self.shared = store

    def longest(self, seq: tuple[Pair, ...]) -> tuple[int, _Entry | None]:
        m, e = self._table.longest(seq)
        if self.shared is not None and m < len(seq):
            try:
                k, got = self.shared.longest(seq, m)
            except (OSError, EOFError):  # the store's process is gone (the search is ending)
                self.shared, k = None, 0
            if k > m:
                self._table.put(seq[:k], got)
                return k, got
        return m, e

    def put(self, prefix: tuple[Pair, ...], entry: _Entry, cost_s: float = 0.0) -> None:
        """Keep `entry` as the plan after `prefix`, whose last pair took `cost_s` to plan."""
        self._table.put(prefix, entry)
        if self.shared is not None and cost_s >= SHARE_MIN_S:
            try:
                self.shared.put(prefix, entry)
            except (OSError, EOFError):
                self.shared = None

    @property
    def hit_rate(self) -> float:
        return self.hits / self.lookups if self.lookups else 0.0

    def __len__(self) -> int:
        return len(self._table)


class CachedEvaluator:
    """A problem with a prefix cache of its own: what the serial search, each worker process
    and each Ray actor hold. `evaluate` also returns the cache hits and lookups it took."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.cache = PrefixCache()

    def evaluate(self, seq: tuple[Pair, ...], bound: float, upto: int | None = None) -> tuple[Evaluation, int, int]:
        h, lookups = self.cache.hits, self.cache.lookups
        ev = evaluate(self.problem, seq, cache=self.cache, bound=bound, upto=upto)
        return ev, self.cache.hits - h, self.cache.lookups - lookups


def pair_seed(seed: int, prefix: tuple[Pair, ...]) -> np.random.Generator:
    """The random stream of the last pair of `prefix`: a function of the seed and the prefix
    only, which is what makes cached prefixes sound."""
    h = hashlib.sha1(repr((seed, prefix)).encode()).digest()
    return np.random.default_rng([seed, int.from_bytes(h[:8], "little")])


def optimistic_makespan(problem: Problem, plan: Plan, t_lb: float, rest: tuple[Pair, ...]) -> float:
    """Lower bound on the makespan of `plan` extended by the pairs `rest`: each arm sets off
    when its escape begins, every task as quick as the joint limits allow, no collisions."""
    t, q = (list(x) for x in zip(*(set_off(plan, r) for r in range(problem.n_robots))))
    line = _timeline(problem, plan, t_lb, free=t)
    for task, r in rest:
        dur, q[r] = problem.quickest_time(r, q[r], task)
        line.finish(task, r, line.free[r] + dur)
    return max(line.last, plan.makespan)


def _timeline(problem: Problem, plan: Plan, t_lb: float, free=None) -> Timeline:
    """The finish rule's timeline after `plan`, whose last pair finished at `t_lb`."""
    done = {} if problem.serial else {problem.task_index[rec.task]: rec.finish_s for rec in plan.tasks}
    return problem.rule.timeline(problem.n_robots, free=free, done=done, last=t_lb)


def evaluate(problem: Problem, sequence: tuple[Pair, ...], *, cache: PrefixCache | None = None,
             bound: float = math.inf, upto: int | None = None) -> Evaluation:
    """Plan `sequence`; stop early when its makespan cannot get below `bound`.

    Args:
        upto: plan only the first `upto` pairs (a probe of how the sequence starts): the
            result is 'partial', its makespan that of the prefix.
    """
    clock = time.perf_counter()
    seq = tuple((int(t), int(r)) for t, r in sequence)
    if not problem.feasible(seq):
        raise CoreError("infeasible sequence: every task once, by a robot that reaches it, precedence kept")
    end = len(seq) if upto is None else max(0, min(int(upto), len(seq)))
    m, entry = cache.longest(seq[:end]) if cache is not None else (0, None)
    if cache is not None:
        cache.lookups += end
        cache.hits += m
    plan, t_lb, fallbacks = (entry.plan, entry.t_lb, entry.fallbacks) if entry else (
        Plan.initial(problem.scenario.scene), 0.0, 0)
    stats = []
    for k in range(m, end):
        lb = optimistic_makespan(problem, plan, t_lb, seq[k:])
        if lb >= bound:
            return Evaluation(seq, "pruned", math.inf, None, m, k - m, time.perf_counter() - clock, k,
                              f"optimistic makespan {lb:.2f} s >= {bound:.2f} s", fallbacks, tuple(stats))
        task, r = seq[k]
        try:
            prefix = seq[: k + 1]
            out = plan_pair(plan, problem.checker, problem.scenario.tasks[task], problem.reach.goals[(task, r)], r,
                            rng=lambda prefix=prefix: pair_seed(problem.seed, prefix),
                            t_min=_timeline(problem, plan, t_lb).earliest(task), paths=problem.paths,
                            settings=problem.settings, serial=problem.serial)
        except PlanningError as exc:
            return Evaluation(seq, "failed", math.inf, None, m, k - m, time.perf_counter() - clock, k, str(exc),
                              fallbacks, tuple(stats))
        plan, t_lb = out.plan, max(t_lb, out.record.finish_s)
        fallbacks += int(out.stats.fallback)
        stats.append(out.stats)
        if cache is not None:
            cache.put(seq[: k + 1], _Entry(plan, t_lb, fallbacks), out.stats.seconds)
    if end < len(seq):
        return Evaluation(seq, "partial", plan.makespan, plan, m, end - m, time.perf_counter() - clock, end, "",
                          fallbacks, tuple(stats))
    if plan.makespan >= bound:
        return Evaluation(seq, "pruned", math.inf, None, m, len(seq) - m, time.perf_counter() - clock, len(seq),
                          f"makespan {plan.makespan:.2f} s >= {bound:.2f} s", fallbacks, tuple(stats))
    try:  # the escapes were checked at instants; the last one of each arm is executed: certified now
        plan = certify_escapes(plan, problem.checker, problem.settings, pair_seed(problem.seed, seq + ((-1, -1),)),
                               problem.paths)
    except PlanningError as exc:
        return Evaluation(seq, "failed", math.inf, None, m, len(seq) - m, time.perf_counter() - clock, len(seq),
                          str(exc), fallbacks, tuple(stats))
    return Evaluation(seq, "complete", plan.makespan, plan, m, len(seq) - m, time.perf_counter() - clock, None, "",
                      fallbacks, tuple(stats))


def _static_paths(scenario: Scenario, seed: int, settings: PlannerSettings) -> StaticPaths:
    return StaticPaths(scenario.scene, seed=seed, settings=settings.static, resolution_m=settings.resolution_m,
                       final_resolution_m=settings.final_resolution_m, clearance_m=settings.clearance_m)


def describe(problem: Problem, seq: tuple[Pair, ...]) -> list[str]:
    """Human-readable pairs: 'dot-03@left'."""
    return [f"{problem.scenario.tasks[t].name}@{problem.scenario.scene.arms[r].name}" for t, r in seq]
