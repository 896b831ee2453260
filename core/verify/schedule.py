"""The verifier's check of a plan graph (`schedule.json`, `core.model.schedule`) against its
plan: that its nodes lie on the plan's trajectories and cover them, that no arm can wait
forever (no cycle), and that every pair of segments not proven apart whatever their timing
(`core.verify.sweeps`) is ordered by its edges. A needed edge that is missing is named: the
two arms, their nodes, how near they may come and which shapes."""
from __future__ import annotations

import numpy as np

from core.model.plan import Plan
from core.model.schedule import Schedule, segments_ordered
from core.verify.report import Violation
from core.verify.sweeps import SegmentBounds, segment_conflicts

POSITION_TOL_RAD = 1e-6
TIME_TOL_S = 1e-9


def check_schedule(plan: Plan, schedule: Schedule) -> list[Violation]:
    """Violations of kind 'schedule' (none: every execution honouring the graph keeps the
    graph's clearance between the arms, and none gets stuck)."""
    scene = plan.scene
    names = tuple(a.name for a in scene.arms)
    if schedule.arms != names:
        return [Violation("schedule", None, f"the graph's arms {list(schedule.arms)} are not the plan's {list(names)}")]
    out: list[Violation] = []
    for arm, tr, t, q in zip(scene.arms, plan.trajectories, schedule.times, schedule.positions):
        if q.shape != (len(t), arm.model.dof):
            out.append(Violation("schedule", None, f"{arm.name}: node positions have shape {q.shape}, "
                                 f"expected ({len(t)}, {arm.model.dof})", (arm.name,)))
            continue
        if len(t) < 2 or abs(t[0]) > TIME_TOL_S or t[-1] < tr.end_time - TIME_TOL_S:
            out.append(Violation("schedule", None, f"{arm.name}: its nodes span {t[0]:.3f}-{t[-1]:.3f} s, not its "
                                 f"whole trajectory (0-{tr.end_time:.3f} s)", (arm.name,)))
        off = np.abs(tr.at(t) - q).max(axis=1)
        if off.max(initial=0.0) > POSITION_TOL_RAD:
            k = int(np.argmax(off))
            out.append(Violation("schedule", float(t[k]), f"{arm.name}: node {k} is {off[k]:.2e} rad off its "
                                 "trajectory", (arm.name,)))
    if out:
        return out
    V, cycle = schedule.knowledge()
    if V is None:
        steps = ", ".join(f"{names[i]} node {k}" for i, k in cycle[:6])
        return [Violation("schedule", None, f"the edges wait for each other in a cycle ({steps}): an execution "
                          "honouring them gets stuck", tuple(sorted({names[i] for i, _ in cycle})))]
    sb = SegmentBounds(plan)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            ti, tj = schedule.times[i], schedule.times[j]

            after_j, after_i = V[i][:-1, j], V[j][:-1, i]

            def ordered(k, b, after_j=after_j, after_i=after_i):
                return bool(segments_ordered(after_j, after_i, k, k + 1, b, b + 1))

            def skip(k0, k1, b0, b1, after_j=after_j, after_i=after_i):
                return segments_ordered(after_j, after_i, k0, k1, b0, b1)

            for c in segment_conflicts(sb, i, j, ti, tj, schedule.clearance_m, ordered, skip=skip):
                if ordered(c.k, c.b):
                    continue
                out.append(Violation(
                    "schedule", float(ti[c.k]),
                    f"{names[i]} nodes {c.k}-{c.k + 1} ({ti[c.k]:.3f}-{ti[c.k + 1]:.3f} s) and {names[j]} nodes "
                    f"{c.b}-{c.b + 1} ({tj[c.b]:.3f}-{tj[c.b + 1]:.3f} s) are not ordered by the edges and may "
                    f"come within {max(c.bound_m, 0.0) * 1000:.1f} mm ({c.pair[0]} / {c.pair[1]}; the graph "
                    f"keeps {schedule.clearance_m * 1000:g} mm)", (names[i], names[j]), c.pair))
    return out
