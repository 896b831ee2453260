"""Perturbed executions of a plan: each arm starts late, runs slower and pauses once, as real
controllers do (a speed slider, a protective stop, a late start), either honouring the plan
graph (an arm waits at a node until the nodes its edges name are reached) or by the clock
alone (each arm replays its own trajectory, as a controller given the CSV would). Every run
is checked with the verifier's own certified collision check (`core.verify.collisions`).

An arm's progress is a time on its own plan clock, advanced in steps of `step_s` of the
wall clock at its speed scale, held where a pause, a delay or an edge holds it, and taken as
linear between steps. Its joints follow the planned trajectory at that clock time, so every
run moves along the planned paths; only the timing changes. In graph mode the arms advance
on what they saw at the start of each step, so no arm leaves a node in the same step the
node it waits for is reached: the edges hold over continuous time, not only at the steps.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.schedule import Schedule
from core.verify.collisions import certified_collisions
from core.verify.report import Violation

STEP_S = 0.005
MODES = ("graph", "clock")


@dataclass(frozen=True)
class Perturbation:
    """Per arm (R,) each: start delay [s], speed scale (0, 1], when on its plan clock it
    pauses [s] (inf: never) and for how long [s]."""

    delay_s: np.ndarray
    speed: np.ndarray
    pause_at_s: np.ndarray
    pause_s: np.ndarray

    @staticmethod
    def draw(rng: np.random.Generator, plan: Plan, *, max_delay_s: float = 1.0, min_speed: float = 0.6,
             max_pause_s: float = 1.0) -> Perturbation:
        """Delays uniform in [0, max_delay_s], speeds in [min_speed, 1], and one pause per arm
        of up to `max_pause_s` at a uniform instant of its trajectory."""
        if not (0.0 < min_speed <= 1.0) or max_delay_s < 0 or max_pause_s < 0:
            raise CoreError(f"perturbations need 0 < min speed <= 1 (got {min_speed}) and delays and pauses of "
                            f"at least 0 s (got {max_delay_s}, {max_pause_s})")
        R = len(plan.trajectories)
        ends = np.array([tr.end_time for tr in plan.trajectories])
        return Perturbation(rng.uniform(0.0, max_delay_s, R), rng.uniform(min_speed, 1.0, R),
                            rng.uniform(0.0, 1.0, R) * ends, rng.uniform(0.0, max_pause_s, R))

    def describe(self, names) -> str:
        return "; ".join(f"{n}: {d:.2f} s late, x{v:.2f} speed, {p:.2f} s pause at {a:.2f} s"
                         for n, d, v, a, p in zip(names, self.delay_s, self.speed, self.pause_at_s, self.pause_s))


@dataclass(frozen=True)
class Execution:
    """One perturbed run."""

    mode: str
    wall: np.ndarray
    """(N,) wall-clock instants [s]."""
    progress: np.ndarray
    """(R, N) each arm's plan-clock time at those instants [s]."""
    waited_s: np.ndarray
    """(R,) how long each arm stood at a node waiting for the others [s]."""
    makespan_s: float
    """When the last task was done, on the wall clock [s]."""
    violations: tuple[Violation, ...] = ()
    """What the verifier's check found ('collision': in contact; 'clearance': nearer than asked)."""

    @property
    def collided(self) -> bool:
        return any(v.kind == "collision" for v in self.violations)


def execute(plan: Plan, tasks, schedule: Schedule | None, perturbation: Perturbation, mode: str = "graph", *,
            step_s: float = STEP_S, clearance_m: float | None = None, check: bool = True) -> Execution:
    """Run `plan` (of the scenario's `tasks`) under `perturbation` ('graph': honouring
    `schedule`; 'clock': each arm on its own clock) and check it (at `clearance_m`, default
    the graph's)."""
    if mode not in MODES:
        raise CoreError(f"unknown execution mode {mode!r}: one of {', '.join(MODES)}")
    if mode == "graph" and schedule is None:
        raise CoreError("a graph execution needs the plan graph (schedule.json)")
    wall, tau, waited = _simulate(plan, schedule if mode == "graph" else None, perturbation, step_s)
    run = Execution(mode, wall, tau, waited, _makespan(plan, wall, tau))
    if not check:
        return run
    need = clearance_m if clearance_m is not None else (schedule.clearance_m if schedule is not None else 0.0)
    return replace(run, violations=tuple(check_run(plan, tasks, run, need)))


def _simulate(plan, schedule, pert, step_s):
    R = len(plan.trajectories)
    ends = np.array([tr.end_time for tr in plan.trajectories])
    if schedule is not None:  # an arm is done at the end of its chain (the graph may wait for that)
        ends = np.maximum(ends, [t[-1] for t in schedule.times])
    gates = _gates(schedule) if schedule is not None else [[] for _ in range(R)]
    ptr = [0] * R
    tau = np.zeros(R)
    waited = np.zeros(R)
    pause_end = np.full(R, -np.inf)
    paused = np.zeros(R, bool)
    limit = float(ends.max() / max(pert.speed.min(), 1e-3) + pert.delay_s.max() + pert.pause_s.sum()) * 3 + 10
    walls, taus = [0.0], [tau.copy()]
    w = 0.0
    while np.any(tau < ends - 1e-12):
        if w > limit:
            raise CoreError(f"the execution did not finish within {limit:.0f} s of wall clock: the arms wait for "
                            "each other (a cycle in the graph?)")
        seen = tau.copy()
        nxt = tau.copy()
        for r in range(R):
            if w < pert.delay_s[r] or w < pause_end[r] or tau[r] >= ends[r]:
                continue
            target = min(tau[r] + pert.speed[r] * step_s, ends[r])
            if not paused[r] and target >= pert.pause_at_s[r]:
                target = max(tau[r], pert.pause_at_s[r])
                paused[r] = True
                pause_end[r] = w + step_s + pert.pause_s[r]
            g = gates[r]
            while ptr[r] < len(g) and g[ptr[r]][0] < target - 1e-12:
                t_node, needs = g[ptr[r]]
                if all(seen[j] >= t_need - 1e-12 for j, t_need in needs):
                    ptr[r] += 1
                    continue
                if t_node < tau[r] - 1e-12:  # already past (the timed plan starts on it): let it go
                    ptr[r] += 1
                    continue
                waited[r] += (target - t_node) / pert.speed[r]
                target = t_node
                break
            nxt[r] = target
        tau = nxt
        w += step_s
        walls.append(w)
        taus.append(tau.copy())
    return np.array(walls), np.array(taus).T, waited


def _gates(schedule: Schedule):
    """Per arm, [(node time, [(arm, arrival time needed), ...])] in time order: where it may
    have to wait."""
    R = len(schedule.arms)
    by_node: list[dict[int, list[tuple[int, float]]]] = [{} for _ in range(R)]
    for sa, sn, ta, tn in schedule.edges.tolist():
        by_node[ta].setdefault(tn, []).append((sa, float(schedule.times[sa][sn])))
    return [[(float(schedule.times[r][k]), needs) for k, needs in sorted(by_node[r].items())] for r in range(R)]


def wall_of(wall: np.ndarray, tau: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """The first wall-clock instant an arm with progress `tau` (N,) over `wall` (N,) reaches
    plan-clock time t (inf: never)."""
    t = np.atleast_1d(np.asarray(t, float))
    k = np.searchsorted(tau, t - 1e-12, side="left")
    out = np.full(len(t), np.inf)
    ok = k < len(tau)
    k0 = np.maximum(k[ok] - 1, 0)
    k1 = k[ok]
    span = tau[k1] - tau[k0]
    frac = np.where(span > 0, (t[ok] - tau[k0]) / np.where(span > 0, span, 1.0), 1.0)
    out[ok] = np.where(k1 == 0, wall[0], wall[k0] + np.clip(frac, 0, 1) * (wall[k1] - wall[k0]))
    return out


def _makespan(plan: Plan, wall, tau) -> float:
    index = {a.name: r for r, a in enumerate(plan.scene.arms)}
    done = [float(wall_of(wall, tau[index[rec.robot]], rec.finish_s)[0]) for rec in plan.tasks]
    return max(done, default=0.0)


def on_the_wall(plan: Plan, run: Execution) -> Plan:
    """The plan with its task records and carries at the run's wall-clock instants."""
    return plan.on_clock(lambda r, t, leave: float(wall_of(run.wall, run.progress[r], t)[0]))


def check_run(plan: Plan, tasks, run: Execution, clearance_m: float) -> list[Violation]:
    """The verifier's certified collision check of a run, over its whole wall-clock time."""
    trajs = plan.trajectories

    def positions(T):
        T = np.atleast_1d(np.asarray(T, float))
        return tuple(tr.at(np.interp(T, run.wall, run.progress[r])) for r, tr in enumerate(trajs))

    def speeds(t0, t1):
        t0, t1 = np.atleast_1d(t0), np.atleast_1d(t1)
        dt = np.maximum(t1 - t0, 1e-12)[:, None]
        return tuple(tr.variation(np.interp(t0, run.wall, run.progress[r]), np.interp(t1, run.wall, run.progress[r]))
                     / dt for r, tr in enumerate(trajs))

    done = {rec.task for rec in plan.tasks}
    result = certified_collisions(on_the_wall(plan, run), [t for t in tasks if t.name in done], run.wall,
                                  positions, speeds, clearance_m)
    return result.violations


@dataclass(frozen=True)
class ModeSummary:
    """The runs of one mode under the same perturbations, and what they came to."""

    mode: str
    runs: tuple[Execution, ...]
    plan_makespan_s: float
    clearance_m: float
    names: tuple[str, ...]

    @property
    def collided(self) -> int:
        return sum(r.collided for r in self.runs)

    @property
    def near(self) -> int:
        """Runs that came nearer than the clearance without touching."""
        return sum(bool(r.violations) and not r.collided for r in self.runs)

    @property
    def makespan_ratio(self) -> float:
        """The mean makespan reached over the plan's."""
        return float(np.mean([r.makespan_s for r in self.runs])) / max(self.plan_makespan_s, 1e-9)

    @property
    def mean_wait_s(self) -> np.ndarray:
        return np.mean([r.waited_s for r in self.runs], axis=0) if self.runs else np.zeros(len(self.names))

    def line(self) -> str:
        first = next((str(v) for r in self.runs if r.collided for v in r.violations if v.kind == "collision"), "")
        n = len(self.runs)
        return (f"{self.mode}: {self.collided}/{n} runs collided, {self.near} more came nearer than "
                f"{self.clearance_m * 1000:g} mm; makespan reached "
                f"{self.makespan_ratio * self.plan_makespan_s:.2f} s on average ({self.makespan_ratio:.2f}x the "
                "plan's), mean wait " + ", ".join(f"{m} {w:.2f} s" for m, w in zip(self.names, self.mean_wait_s))
                + (f"; first: {first}" if first else ""))


def run_many(plan: Plan, tasks, schedule: Schedule | None, modes=MODES, *, runs: int = 20, seed: int = 0,
             max_delay_s: float = 1.0, min_speed: float = 0.6, max_pause_s: float = 1.0,
             out_csv: str | None = None) -> list[ModeSummary]:
    """`runs` perturbed executions per mode, the same perturbations for every mode (drawn
    from `seed`), each mode's runs summed up. With `out_csv`, a row per run."""
    rng = np.random.default_rng(seed)
    perts = [Perturbation.draw(rng, plan, max_delay_s=max_delay_s, min_speed=min_speed, max_pause_s=max_pause_s)
             for _ in range(runs)]
    names = tuple(a.name for a in plan.scene.arms)
    clearance = schedule.clearance_m if schedule is not None else 0.0
    out = [ModeSummary(mode, tuple(execute(plan, tasks, schedule, p, mode) for p in perts), plan.makespan, clearance,
                       names) for mode in modes]
    if out_csv is not None:
        import csv

        with open(out_csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["mode", "run", "collided", "violations", "makespan_s"]
                       + [f"{n}/{what}" for what in ("delay_s", "speed", "pause_at_s", "pause_s", "waited_s")
                          for n in names])
            for summary in out:
                for k, (p, r) in enumerate(zip(perts, summary.runs)):
                    w.writerow([summary.mode, k, int(r.collided), len(r.violations), f"{r.makespan_s:.4f}"]
                               + [f"{x:.4f}" for x in (*p.delay_s, *p.speed, *p.pause_at_s, *p.pause_s,
                                                       *r.waited_s)])
    return out
