"""The product's main job: find a low-makespan plan for a scenario and write it out.

`solve` computes the baselines and the lower bound alongside the chosen method, keeps the
best plan that passes the independent verifier (trying the next best ones if needed),
smooths it where that keeps it verified, and writes the result directory.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable

from core.api.files import start_png, write
from core.api.forked import Forked
from core.api.settings import SolveResult, SolveSettings, complete_makespan
from core.io.scenario import Scenario
from core.model.budget import Deadline, Stop
from core.model.plan import Plan
from core.planning.pair_context import FREE_ORDER_HOVER_S
from core.planning.task_planner import PlannerSettings
from core.search.baseline_plans import Baselines
from core.search.baselines import lower_bound
from core.search.descent import Progress, Search, SearchSettings
from core.search.pools import make_pool
from core.search.sequence import Evaluation, Problem
from core.verify.verifier import VerificationReport, verify


def solve(scenario: Scenario, settings: SolveSettings = SolveSettings(), *, stop: Stop | None = None,
          callback: Callable[[Progress], None] | None = None) -> SolveResult:
    """The product's front door: plan `scenario` as `settings` ask, verify the plan, and
    write the files when `settings.out_dir` is set.

    Args:
        stop: set from another thread or a signal handler to end the run early: the
            evaluation under way finishes, nothing new starts, and the best plan found so
            far is verified and returned (smoothing is skipped then). The greedy plan is
            made even then (unless the baselines are off): a stop never leaves the user
            without a plan.
        callback: called with the search's progress after every evaluated sequence.
    """
    s = settings
    stop = stop if stop is not None else Stop()
    clock = time.perf_counter()
    deadline = Deadline.after(s.time_limit_s) if s.method == "descent" else Deadline()
    after_smoothing = 0.0  # seconds smoothing leaves for the verifications and files after it
    notes: list[str] = []
    verified: dict[int, VerificationReport] = {}  # id(evaluation) -> its report, verified once
    clearance = scenario.clearance(s.clearance_m)
    serial = s.serial_for(len(scenario.scene.arms))
    # in free order an arm stays a while where it finished before its escape sets off: the
    # pairs planned before its next one then plan around it there, not around its way home
    problem = Problem.build(scenario, seed=s.seed, serial=serial, pose_options=s.pose_options,
                            settings=PlannerSettings(clearance_m=clearance,
                                                     escape_hover_s=0.0 if serial else FREE_ORDER_HOVER_S))

    def check(plan: Plan) -> VerificationReport:
        return verify(plan, scenario.tasks, clearance_m=clearance)

    lb = lower_bound(problem)
    descent = s.method == "descent"
    # a descent with workers plans the baselines on them first, and builds its tables meanwhile
    pool = make_pool(problem, workers=s.workers, ray_address=s.ray_address) if descent and not stop.is_set() else None
    log, evaluations, hit_rate, candidates = [], 0, 0.0, []
    try:
        baselines = Baselines(problem, greedy=s.baselines or s.method == "greedy",
                              single=s.baselines or s.method == "single-arm", stop=stop, pool=pool).start()

        def new_search() -> Search:
            # every descent starts from a random round-robin sequence polished over estimates, or
            # from the perturbed best (starting from the baselines' sequences stalls in the single
            # arm's basin); only the first may start from greedy's, when the estimate prefers it
            return Search(problem, SearchSettings(workers=s.workers, max_evaluations=s.max_evaluations,
                                                  ray_address=s.ray_address),
                          seed=s.seed, callback=callback, stop=stop, rival=baselines.greedy_seq, pool=pool)

        search = new_search() if pool is not None else None
        # a descent keeps at least half its budget for the search
        got = baselines.collect(clock + 0.5 * s.time_limit_s if deadline.bounded else math.inf)
        greedy, single = got.greedy, got.single
        notes += got.notes
        if descent and not stop.is_set():
            search_deadline, after_smoothing, searched = deadline, 1.0, False
            if deadline.left() >= max(2.0, 0.2 * s.time_limit_s):
                search = search or new_search()
                search.expected_s = greedy.seconds if greedy is not None else 0.0
                # what the search may take is decided after its estimate table is built (seconds
                # on bin-2, for the static paths), so the table counts against the budget
                search_deadline, after_smoothing = _search_deadline(deadline, greedy, check, verified, s.smooth)
                if search_deadline.left() > 0:
                    res = search.run(search_deadline)
                    log, evaluations = res.log, res.evaluations
                    hit_rate = log[-1].cache_hit_rate if log else 0.0
                    candidates = list(res.complete)
                    searched = True
            if not searched:
                notes.append("the baselines used up the time budget: no search")
        elif s.method == "greedy":
            candidates = [greedy] if greedy else []
        elif s.method == "single-arm":
            candidates = [single] if single else []
    finally:
        if pool is not None:
            pool.close()
    # makespan.png needs only the log and the baselines: it renders while the plan is finished
    png_job = (start_png(s.out_dir, scenario.name, s.method, log, greedy=complete_makespan(greedy),
                         single_arm=complete_makespan(single), lower_bound=lb)
               if s.out_dir is not None and s.png and not stop.is_set() and not deadline.passed() else None)
    try:
        if s.method == "descent":  # the baselines are sequences too: never return worse than them
            candidates += [e for e in (greedy, single) if e is not None and e.ok]
        candidates = sorted((e for e in candidates if e is not None and e.ok), key=lambda e: e.makespan)
        from core.smooth_plan import smooth_plan

        def smoothed(p: Plan):
            return smooth_plan(p, scenario.tasks, checker=problem.checker, clearance_m=clearance,
                               deadline=deadline.earlier(after_smoothing))

        chosen, report, done = None, None, None  # done: the chosen plan smoothed, if it was meanwhile
        for ev in candidates:
            rep = verified.get(id(ev))
            if rep is None and s.smooth and not stop.is_set():  # verified in another process while smoothed here
                job = Forked(check, ev.plan)
                try:
                    done = smoothed(ev.plan)
                except BaseException:
                    job.cancel()
                    raise
                rep = job.result()
            rep = rep or check(ev.plan)
            if rep.ok:
                chosen, report = ev, rep
                break
            done = None
            notes.append(f"a plan of makespan {ev.makespan:.2f} s failed verification ({rep.violations[0]}); "
                         "taking the next best")
            if report is None:
                report = rep
        plan = chosen.plan if chosen is not None else None
        smoothing = ""
        if stop.is_set():
            notes.append("stopped early: the best plan found by then" + (", not smoothed" if s.smooth and plan else ""))
        elif plan is not None and s.smooth:
            plan, srep = done or smoothed(plan)
            smoothing = srep.message()
            if srep.verification is not None:
                report = srep.verification
        shortcutting = ""
        if plan is not None and s.shortcut and not stop.is_set():
            plan, report, shortcutting = _shortcut(plan, report, scenario, problem, clearance,
                                                   deadline.earlier(after_smoothing))
        if chosen is None:
            notes.append("no sequence could be planned" if not candidates else "no plan passed verification")
        result = SolveResult(scenario, s, plan, chosen, report, lb, greedy, single, clearance, log=log,
                             evaluations=evaluations, cache_hit_rate=hit_rate, seconds=time.perf_counter() - clock,
                             smoothing=smoothing, shortcutting=shortcutting, notes=notes,
                             stopped=stop.reason if stop.is_set() else "", deadline=deadline)
        if s.out_dir is not None:
            write(result, s.out_dir, png_job)
        return result
    except BaseException:  # the PNG's process is not left behind
        if png_job is not None:
            png_job.finish(timeout_s=0.0)
        raise


def _search_deadline(deadline: Deadline, greedy: Evaluation | None, check, verified: dict,
                     smooth: bool) -> tuple[Deadline, float]:
    """(the search's deadline, seconds to keep after smoothing) so that everything after the
    search fits before `deadline`: the verification of the chosen plan and meanwhile its
    smoothing (a tenth of the budget at most), the smoothed plan's verification, the CSV's
    and the files (the plan graph is built meanwhile in another process, in about the time
    of the CSV's verification and the other files). A verification is timed on the greedy
    plan (whose report is kept); the reserve is at most 40% of what is left."""
    total = max(deadline.left(), 0.0)
    per_verify = 0.5
    if greedy is not None and greedy.ok:
        t = time.perf_counter()
        verified[id(greedy)] = check(greedy.plan)
        per_verify = time.perf_counter() - t
    left = max(deadline.left(), 0.0)
    after_smoothing = 2 * per_verify + 1.0
    first = max(per_verify, min(0.1 * total, 30.0)) if smooth else per_verify  # smoothed while verified
    reserve = min(first + after_smoothing, 0.4 * left)
    return deadline.earlier(reserve), after_smoothing


def _shortcut(plan: Plan, report: VerificationReport, scenario: Scenario, problem: Problem, clearance: float,
              deadline: Deadline) -> tuple[Plan, VerificationReport, str]:
    """The plan after graph shortcutting, its report and what happened (the plan as it was
    when that is not earlier, not verified or not done in time). It runs in the time the
    search left over and never takes any from it."""
    from core.execution.shortcut import shortcut_plan

    finish = 3.0 * report.seconds  # a plan graph and a verification, about three verifications' work
    if deadline.bounded and deadline.left() < 1.0 + finish:
        return plan, report, "graph shortcutting: skipped, no time left"
    new, rep = shortcut_plan(plan, scenario.tasks, problem.paths, clearance, scenario.named_precedence(),
                             deadline=deadline, finish_s=finish)
    if rep.verification is not None and new is not plan:
        return new, rep.verification, rep.message()
    return plan, report, rep.message()
