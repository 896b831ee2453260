"""The verifier's own collision and clearance check, certified over continuous time.

Nothing is shared with the planner's checker (`core.collision`): every shape of the scene is
its own FCL object with a bounding sphere about its origin (boxes are measured exactly as
boxes), candidate pairs follow the project's world rules, and the proof is this module's.

The proof is conservative advancement. At the sampled instants the distance of every pair
is bounded from below (bounding spheres, box distances) and, where that does not settle an
interval, measured (FCL). Between two instants no point of a shape travels farther than
L = sum_j v_j dt lever_j, where v_j bounds joint j's speed on the interval (the maximum of
the trajectory's own velocity polynomial, or the slope of the CSV rows) and lever_j bounds
how far a point of that link moves per unit of the joint (joint offsets down the chain plus
the shape's radius: true in every configuration). So a pair d_k and d_{k+1} apart at the
ends of an interval is at least (d_k + d_{k+1} - L_a - L_b) / 2 apart inside it; an interval
where that is below the clearance is split at its middle until it is proven or a pair is
found nearer than the clearance. Designed contacts (`core.model.contacts`) are exempt for
their spans, and only while the tool stays on its approach axis, which is checked here.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import fcl
import numpy as np

from core.model.contacts import ZONE_M, designed_contacts
from core.model.polyline import polyline_distance
from core.verify.pair_bounds import PairBounds
from core.verify.report import ClearanceRecord, Violation
from core.verify.shapes import Shape, World, candidate_pairs, pair_names, scene_shapes

FCL_SLACK_M = 1e-6
"""Taken off every FCL distance (its convergence tolerance is about 1e-9 m)."""
CERTIFY_TOL_M = 1e-5
"""A pair proven at least the clearance less this apart counts as keeping it: a pair exactly
at the clearance would otherwise need endless splitting."""
MAX_SPLITS = 40
CLASSES = ("self", "arm-arm", "arm-obstacle", "arm-object", "object-obstacle", "object-object")


@dataclass
class CollisionResult:
    violations: list[Violation] = field(default_factory=list)
    clearance: dict[str, ClearanceRecord] = field(default_factory=dict)
    certified: bool = True
    intervals: int = 0
    distance_queries: int = 0


def certified_collisions(plan, tasks, times: np.ndarray, positions: Callable, speeds: Callable, clearance_m: float,
                         max_per_pair: int = 1) -> CollisionResult:
    """Prove every pair keeps its clearance (`clearance_m`; links of one arm: apart) over
    [times[0], times[-1]], or report where it does not; and measure, per pair class, the
    smallest distance at the instants looked at.

    Args:
        times: (T,) sorted instants to start from (every knot or row among them).
        positions: times (T,) -> per arm (T, n_r) joint positions.
        speeds: (t0 (I,), t1 (I,)) -> per arm (I, n_r) bounds on each joint's speed inside
            each interval.
    """
    scene = plan.scene
    shapes = scene_shapes(scene)
    pairs = candidate_pairs(scene, shapes)
    out = CollisionResult(clearance={c: ClearanceRecord(c, clearance_m if c != "self" else 0.0) for c in CLASSES})
    spans = _exemptions(plan, tasks, shapes, positions, out)
    cuts = [t for sp in spans.values() for a, b in sp for t in (a, b)]
    cuts += [t for tr in plan.objects for c in tr.carries for t in (c.t_pick, c.t_place)]
    cuts = np.array([t for t in cuts if times[0] < t < times[-1]])
    T = np.unique(np.concatenate([times, cuts]))
    world = World(plan, shapes, positions, speeds)
    P, holder, _ = world.poses(T)
    L = world.travel(T[:-1], T[1:])
    mid = (T[:-1] + T[1:]) / 2
    req = fcl.DistanceRequest()
    lows = []  # (class, lower bound, pair, instant) of checked instants nearer than the clearance plus the margin
    classes = [pair_names(shapes[i], shapes[j])[0] for i, j in pairs]
    need = np.array([0.0 if c == "self" else clearance_m for c in classes])
    bounds = PairBounds(shapes, pairs)
    lb_all = bounds.cheap(P)  # (T, N)
    Lab = L[:, bounds.I] + L[:, bounds.J]  # (T-1, N): how much nearer each pair can come per interval
    # the dearer bounds where the cheap ones are near enough to matter: an instant whose bound
    # could leave one of its intervals undecided, or its pair among the nearest
    zero = np.zeros((1, len(pairs)))
    reach = np.maximum(np.vstack([Lab, zero]), np.vstack([zero, Lab]))
    te, pe = np.nonzero(lb_all < need + REPORT_MARGIN_M + reach)
    lb_all[te, pe] = bounds.tighter(P, te, pe, lb_all[te, pe])
    # a pair checked at every instant (not objects alone, no designed contact) whose bounds
    # decide every interval and come nowhere near: proven here, for all such pairs at once
    iv_bound = (lb_all[:-1] + lb_all[1:] - Lab) / 2  # (T-1, N)
    plain = np.array([shapes[i].owner == "robot" or shapes[j].owner == "robot" for i, j in pairs], bool)
    plain &= np.array([(i, j) not in spans for i, j in pairs], bool)
    settled = plain & (iv_bound >= need - CERTIFY_TOL_M).all(axis=0) & (lb_all >= need + REPORT_MARGIN_M).all(axis=0)
    out.intervals += len(mid) * int(settled.sum())
    if len(mid):
        for cls in {classes[p] for p in np.flatnonzero(settled)}:
            of = settled & np.array([c == cls for c in classes], bool)
            out.clearance[cls].bound(float(iv_bound[:, of].min()))
    for p in np.flatnonzero(~settled):
        i, j = pairs[p]
        a, b = shapes[i], shapes[j]
        cls = classes[p]
        record = out.clearance[cls]
        lb = lb_all[:, p]
        at, iv = _checked(a, b, holder, T, mid, spans.get((i, j), ()))
        out.intervals += int(iv.sum())
        exact: dict[int, float] = {}

        def dist(k: int, a=a, b=b, i=i, j=j, exact=exact, record=record, at=at) -> float:
            if k not in exact:
                exact[k] = _fcl_distance(a, b, P[k, i], P[k, j], req)
                out.distance_queries += 1
                if at[k]:
                    record.note(exact[k], a.name, b.name, float(T[k]))
            return exact[k]

        undecided = iv & (iv_bound[:, p] < need[p] - CERTIFY_TOL_M)
        bad = [(float(T[k]), dist(int(k))) for k in np.flatnonzero(at & (lb < need[p]))
               if dist(int(k)) < need[p] - CERTIFY_TOL_M]
        work = []
        for k in np.flatnonzero(undecided):
            d0, d1 = dist(int(k)), dist(int(k) + 1)
            bound = (d0 + d1 - Lab[k, p]) / 2
            if bound >= need[p] - CERTIFY_TOL_M:
                record.bound(bound)
            else:
                work.append((float(T[k]), float(T[k + 1]), d0, d1))
        certain = iv & ~undecided
        if certain.any():
            record.bound(float(iv_bound[certain, p].min()))
        bad += _split(world, a, b, i, j, work, need[p], req, out, record)
        near = np.flatnonzero(at & (lb < need[p] + REPORT_MARGIN_M))
        lows += [(cls, float(lb[k]), i, j, int(k)) for k in near if int(k) not in exact]
        if bad:
            out.certified = False
            # collisions by time, the first ones first; a pair only too near, at its nearest
            bad.sort(key=lambda x: (x[1] > 0, x[0] if x[1] <= 0 else x[1]))
            out.violations += [_violation(scene, a, b, cls, t, d, need[p]) for t, d in bad[:max_per_pair]]
    _measure_nearest(out, lows, shapes, P, T, req)
    return out


REPORT_MARGIN_M = 0.02
"""Per class, the smallest distance is measured exactly among the instants whose lower bound
is within the clearance plus this; a class with no pair that near reports its bound."""


def _measure_nearest(out: CollisionResult, lows, shapes, P, T, req) -> None:
    """Per class, measure the instants whose lower bound is below the smallest distance
    measured so far, nearest first, until none is: the class's smallest sampled distance."""
    lows.sort(key=lambda x: x[1])
    for cls, lb, i, j, k in lows:
        record = out.clearance[cls]
        if lb >= record.min_m:
            continue
        d = _fcl_distance(shapes[i], shapes[j], P[k, i], P[k, j], req)
        out.distance_queries += 1
        record.note(d, shapes[i].name, shapes[j].name, float(T[k]))


def _split(world, a, b, i, j, work, need, req, out, record) -> list[tuple[float, float]]:
    """Halve the undecided intervals [(t0, t1, d0, d1)] of one pair until each is proven;
    returns the instants found nearer than `need` (with their distances)."""
    bad = []
    for _ in range(MAX_SPLITS):
        if not work:
            return bad
        t0 = np.array([w[0] for w in work])
        t1 = np.array([w[1] for w in work])
        mid = (t0 + t1) / 2
        P, _, _ = world.poses(mid)
        dm = np.array([_fcl_distance(a, b, P[k, i], P[k, j], req) for k in range(len(mid))])
        out.distance_queries += len(mid)
        Lh = world.travel(np.concatenate([t0, mid]), np.concatenate([mid, t1]))
        n = len(work)
        nxt = []
        for k, (s0, s1, d0, d1) in enumerate(work):
            record.note(float(dm[k]), a.name, b.name, float(mid[k]))
            if dm[k] < need - CERTIFY_TOL_M:
                bad.append((float(mid[k]), float(dm[k])))
                continue
            for (u0, u1, e0, e1), lab in (((s0, mid[k], d0, dm[k]), Lh[k, i] + Lh[k, j]),
                                          ((mid[k], s1, dm[k], d1), Lh[n + k, i] + Lh[n + k, j])):
                bound = (e0 + e1 - lab) / 2
                if bound >= need - CERTIFY_TOL_M:
                    record.bound(bound)
                else:
                    nxt.append((u0, u1, e0, e1))
        work = nxt
    for w in work:  # undecided after every split: the pair is within a hair of the clearance
        bad.append((w[0], min(w[2], w[3])))
    return bad


def _fcl_distance(a: Shape, b: Shape, Pa: np.ndarray, Pb: np.ndarray, req) -> float:
    a.obj.setTransform(fcl.Transform(Pa[:3, :3], Pa[:3, 3]))
    b.obj.setTransform(fcl.Transform(Pb[:3, :3], Pb[:3, 3]))
    d = fcl.distance(a.obj, b.obj, req, fcl.DistanceResult())
    return -1.0 if d < 0 else max(float(d) - FCL_SLACK_M, 0.0)  # FCL says -1 when they overlap


def _checked(a, b, holder, T, mid, exempt_spans) -> tuple[np.ndarray, np.ndarray]:
    """Whether the pair is checked at each instant (T,) and on each interval (by its middle,
    T-1,): objects meet static boxes and each other only while one is held; a designed
    contact's pair is exempt inside its spans (at their ends the tool is at its approach
    pose, where every pair keeps its clearance)."""
    at = np.ones(len(T), bool)
    iv = np.ones(len(mid), bool)
    if a.owner != "robot" and b.owner != "robot":
        held = np.zeros(len(T), bool)
        for s in (a, b):
            if s.owner == "object":
                held |= holder[:, s.index] >= 0
        at &= held
        iv &= held[:-1] | held[1:]
    for t0, t1 in exempt_spans:
        at &= ~((T > t0 + 1e-12) & (T < t1 - 1e-12))
        iv &= ~((mid > t0) & (mid < t1))
    return at, iv


APPROACH_REACH_M = 0.2
"""How far above a stroke's ends its allowed zone reaches along the tool axis [m] (more than
any approach height: the span ends at the approach poses)."""


def _exemptions(plan, tasks, shapes, positions, out) -> dict[tuple[int, int], list[tuple[float, float]]]:
    """Per shape pair, the spans its designed contacts exempt it for: those whose tool kept
    to its approach axis (the others are reported and not exempt)."""
    scene = plan.scene
    valid = {}
    by_name = {t.name: t for t in tasks}
    for rec in plan.tasks:
        for span in rec.contacts:
            valid[(rec.task, span.event)] = _on_axis(plan, rec, span, positions, out, by_name.get(rec.task))
    robot_of = {(sh.index, sh.link): [] for sh in shapes if sh.owner == "robot"}
    for s, sh in enumerate(shapes):
        if sh.owner == "robot":
            robot_of[(sh.index, sh.link)].append(s)
    index = {(sh.owner, sh.index): s for s, sh in enumerate(shapes) if sh.owner != "robot"}
    spans: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for c in designed_contacts(plan, tasks):
        rec_ok = all(v for (task, _e), v in valid.items() if task == c.task)
        if not rec_ok:
            continue
        target = index[c.target]
        mine = ([index[("object", c.obj)]] if c.kind == "object-on-support"
                else [s for l in c.links for s in robot_of.get((c.arm, l), [])])
        for s in mine:
            spans.setdefault((min(s, target), max(s, target)), []).append((c.t0, c.t1))
    # the grip: an arm's touch links and the object it holds, while it holds it
    for m, track in enumerate(plan.objects):
        for car in track.carries:
            for l in scene.arms[car.arm].touch_links:
                for s in robot_of.get((car.arm, l), []):
                    o = index[("object", m)]
                    spans.setdefault((min(s, o), max(s, o)), []).append((car.t_pick, car.t_place))
    return spans


def _on_axis(plan, rec, span, positions, out, task=None, step_s: float = 0.002) -> bool:
    """Whether the tool centre point stays within `ZONE_M` of its approach axis (the tool's
    axis at the task pose) throughout a designed-contact span; reported when it does not.
    A stroke's span allows its line too: down the axis at one end, along the line, up the
    axis at the other (`_stroke_zone`)."""
    scene = plan.scene
    r = scene.arm_index(rec.robot)
    arm = scene.arms[r]
    t_event = next((t for k, t in rec.events if k == span.event), None)
    if t_event is None or not (span.t0 - 1e-9 <= t_event <= span.t1 + 1e-9):
        out.violations.append(Violation("contact", span.t0, f"{rec.task}: the {span.event} span "
                                        f"{span.t0:.3f}-{span.t1:.3f} s does not contain its {span.event}",
                                        (rec.robot,)))
        return False
    T = arm.tcp_pose(positions(np.array([t_event]))[r])[0]
    ts = np.linspace(span.t0, span.t1, max(2, int(np.ceil((span.t1 - span.t0) / step_s)) + 1))
    tcp = arm.tcp_pose(positions(ts)[r])[:, :3, 3]
    if task is not None and task.kind == "stroke":
        off = _stroke_zone(arm, rec, task, positions, r, tcp)
        what = "stroke's line and its ends' approach axes"
    else:
        p = tcp - T[:3, 3]
        axis = T[:3, 2]
        off = np.linalg.norm(p - (p @ axis)[:, None] * axis, axis=1)
        what = "approach axis"
    # between samples the tool moves at most its speed bound times the step
    if off.max() > ZONE_M:
        k = int(np.argmax(off))
        out.violations.append(Violation("contact", float(ts[k]), f"{rec.task}: {rec.robot}'s tool leaves its "
                                        f"{what} by {off[k] * 1000:.1f} mm during the {span.event}'s designed "
                                        f"contact (at most {ZONE_M * 1000:.1f} mm)", (rec.robot,)))
        return False
    return True


def _stroke_zone(arm, rec, task, positions, r, tcp: np.ndarray) -> np.ndarray:
    """(T,) distances of the tool centre points tcp (T, 3) from where a stroke's pen may be
    during its span: the tool axis above where it touched down, the line in the direction
    it was drawn, the tool axis above where it lifted."""
    times = dict(rec.events)
    ends = arm.tcp_pose(positions(np.array([times.get("touch", 0.0), times.get("lift", 0.0)]))[r])
    line = min(task.directions(), key=lambda p: float(np.linalg.norm(p[0] - ends[0][:3, 3])))
    up = APPROACH_REACH_M
    path = np.vstack([ends[0][:3, 3] - up * ends[0][:3, 2], line, ends[1][:3, 3] - up * ends[1][:3, 2]])
    return polyline_distance(tcp, path)


def _violation(scene, a, b, cls, t, d, need) -> Violation:
    robots = tuple(dict.fromkeys(scene.arms[x.index].name for x in (a, b) if x.owner == "robot"))
    if d <= 0:
        return Violation("collision", t, f"{pair_names(a, b)[1]}: {a.name} and {b.name}", robots, (a.name, b.name))
    return Violation("clearance", t, f"{cls}: {a.name} and {b.name} {d * 1000:.2f} mm apart, less than the "
                     f"{need * 1000:g} mm clearance", robots, (a.name, b.name))

