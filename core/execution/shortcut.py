"""Plan-graph shortcutting: each arm's slow motions replaced by quicker ones where they are
free, and the plan re-timed as early as its graph then allows.

A motion the search's planner made (one arm at a time, among the arms already planned) is
often slower than it needs to be: it went round an arm that was there then, or through
waypoints an earlier plan needed. Each motion between two rests of an arm, slowest against
its quickest possible first, gets a replacement: the quickest static path between its ends
(`core.motion.static_paths`, the planner's own cache, among the objects resting then and
with what the arm carries), timed straight through its waypoints without stopping where the
limits allow, else stopping at each. The replacement is taken where, run at the start of the
old motion (the arm then waits at its end) or at its end (it waits first), it passes the
verifier's certified check over the old motion's time against everything else at its own
time. That leaves the plan's timing as it was, with longer rests; the plan graph of the
result (`core.execution.graph`) then says which other arm's motions each rest really waits
for, and `core.execution.retime` moves every motion as early as that allows, waiting only
at rest. The result is verified like any plan and kept only when it ends earlier.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

from core.execution.graph import SLACK_M, build_schedule
from core.execution.retime import earliest, pieces
from core.model.budget import Deadline
from core.model.errors import CoreError
from core.model.passage import pass_through, through_velocities
from core.model.plan import Plan
from core.model.timing import follow, min_duration
from core.model.trajectory import Trajectory
from core.motion.static_paths import StaticPaths
from core.planning.pair_context import layout_at
from core.verify.verifier import VerificationReport, collisions_within, verify

MIN_GAIN_S = 0.02
"""A replacement must be at least this much quicker than the motion it replaces [s]."""
SCALES = (2.0, 1.0, 0.5)
"""Through-velocity scales tried for a replacement (`core.model.passage`), quickest first."""


@dataclass(frozen=True)
class ShortcutReport:
    makespan_before_s: float
    makespan_after_s: float
    tried: int
    """Motions a replacement was looked for."""
    taken: int
    """Replacements that passed their check."""
    seconds: float
    verification: VerificationReport | None = None
    """The shortcut plan's report (None when nothing was taken or it ran out of time)."""
    why_not: str = ""
    """Why the plan was kept as it was, if it was."""

    def message(self) -> str:
        if self.why_not:
            return f"graph shortcutting: plan kept ({self.why_not}; {self.tried} motions tried, {self.seconds:.1f} s)"
        return (f"graph shortcutting: {self.taken} of {self.tried} motions replaced, makespan "
                f"{self.makespan_before_s:.2f} -> {self.makespan_after_s:.2f} s ({self.seconds:.1f} s)")


def shortcut_plan(plan: Plan, tasks, paths: StaticPaths, clearance_m: float,
                  precedence: tuple[tuple[str, str], ...] = (), *, deadline: Deadline = Deadline(),
                  finish_s: float = 0.0, rounds: int = 2) -> tuple[Plan, ShortcutReport]:
    """`plan` with its slow motions shortcut and re-timed on its graph, verified at
    `clearance_m`; or `plan` itself with the reason, when that is not earlier or not verified.

    Args:
        paths: static paths of the plan's scene (the search's, whose cache it reuses).
        precedence: the scenario's (task, task) precedence by name, kept by the graph.
        finish_s: what a pass's plan graph and verification take [s]: a pass whose
            replacements leave less than that before `deadline` stops there.
        rounds: shortcut-and-re-time passes (each starts from the last one's plan).
    """
    clock = time.perf_counter()
    before = plan.makespan
    best, tried, taken, report, why = plan, 0, 0, None, ""
    for _ in range(rounds):
        if deadline.left() < finish_s:
            why = why or "out of time"
            break
        changed, t, k = _replace_motions(best, tasks, paths, clearance_m, deadline)
        tried, taken = tried + t, taken + k
        if k == 0:
            why = why or "no quicker motion fits"
            break
        if deadline.left() < finish_s:
            why = "out of time"
            break
        try:
            graph = build_schedule(changed, clearance_m + SLACK_M, precedence)
        except CoreError as exc:
            why = f"no plan graph: {exc}"
            break
        retimed = earliest(changed, graph)
        if retimed is None:
            why = "the re-timing did not settle"
            break
        candidate = retimed.plan(changed)
        if candidate.makespan >= best.makespan - 1e-6:
            why = why or "no earlier finish"
            break
        rep = verify(candidate, tasks, clearance_m=clearance_m)
        if not rep.ok:
            why = f"the shortcut plan failed verification ({rep.violations[0]})"
            break
        best, report, why = candidate, rep, ""
    if best is plan:
        why = why or "no earlier finish"
    return best, ShortcutReport(before, best.makespan, tried, taken, time.perf_counter() - clock,
                                report, "" if best is not plan else why)


def _replace_motions(plan: Plan, tasks, paths: StaticPaths, clearance_m: float, deadline: Deadline):
    """(plan with every replacement that passed, motions tried, replacements taken); the
    plan's timing unchanged, the arms waiting at the rests the replacements leave."""
    todo = []
    for r, arm in enumerate(plan.scene.arms):
        tr, ps = plan.trajectories[r], pieces(plan, r)
        for s, e in zip(ps.starts, ps.ends):
            if _in_contact(plan, arm.name, s, e):
                continue
            qa, qb = tr.at(s), tr.at(e)
            quickest = float(min_duration(qb - qa, arm.limits))
            if e - s - quickest > MIN_GAIN_S:
                todo.append((quickest - (e - s), r, float(s), float(e)))
    tried = taken = 0
    for _, r, s, e in sorted(todo):
        if deadline.passed():
            break
        tried += 1
        for motion in _replacements(plan, r, s, e, paths):
            better = _fitted(plan, tasks, r, s, e, motion, clearance_m)
            if better is not None:
                plan, taken = better, taken + 1
                break
    return plan, tried, taken


def _in_contact(plan: Plan, name: str, s: float, e: float) -> bool:
    return any(c.t0 < e - 1e-9 and s + 1e-9 < c.t1 for rec in plan.tasks if rec.robot == name for c in rec.contacts)


def _replacements(plan: Plan, r: int, s: float, e: float, paths: StaticPaths) -> list[Trajectory]:
    """Quicker motions from arm r's configuration at s to the one at e, from t = 0, quickest
    first: along the static path among what rests then, carrying what the arm carries."""
    arm, tr = plan.scene.arms[r], plan.trajectories[r]
    qa, qb = tr.at(s), tr.at(e)
    carry = next(((m, c.grasp_in_tcp) for m, track in enumerate(plan.objects) for c in track.carries
                  if c.arm == r and c.t_pick <= s + 1e-9 and e - 1e-9 <= c.t_place), None)
    layout = _layout(plan, s, e, carry)
    path = paths.path(r, qa, qb, carry, layout)
    if path is None:
        return []
    out = [follow(path, arm.limits)]
    if len(path) > 2:
        for scale in SCALES:
            p = pass_through(path, through_velocities(path, arm.limits, scale), arm.limits, arm.model.lower,
                             arm.model.upper)
            if p is not None:
                out.append(p)
    return sorted((m for m in out if m.end_time < e - s - MIN_GAIN_S), key=lambda m: m.end_time)


def _layout(plan: Plan, s: float, e: float, carry):
    """Per object, where it rests over [s, e] (`layout_at` at both ends; None: carried at
    either, or the one `carry`ed), or None without objects."""
    first, last = layout_at(plan, s, carry), layout_at(plan, e, carry)
    if first is None:
        return None
    return tuple(a if b is not None else None for a, b in zip(first, last))


def _fitted(plan: Plan, tasks, r: int, s: float, e: float, motion: Trajectory, clearance_m: float) -> Plan | None:
    """The plan with arm r's motion over [s, e] replaced by `motion`, run first (the arm
    waits at the end) or last (it waits first), whichever passes the certified check over
    [s, e] first; None if neither does."""
    tr = plan.trajectories[r]
    head, tail = tr.until(s), tr.since(e)
    d = motion.end_time
    for start in (s, e - d):
        moved = motion.shifted(start)
        new = head.then(moved).then(tail)
        candidate = replace(plan, trajectories=plan.trajectories[:r] + (new,) + plan.trajectories[r + 1:])
        if not collisions_within(candidate, tasks, s, e, clearance_m=clearance_m):
            return candidate
    return None
