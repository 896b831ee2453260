"""The product's main job: find a low-makespan plan for a scenario and write it out.

`solve` computes the baselines and the lower bound alongside the chosen method, keeps the
best plan that passes the independent verifier (trying the next best ones if needed),
smooths it where that keeps it verified, and writes the result directory.
"""
from __future__ import annotations

import json
import math
import os
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from core.io.animation import animation_html
from core.io.export import (
    DEFAULT_RATE_HZ,
    copy_scenario,
    finite_or_none,
    makespan_figure,
    plan_to_dict,
    scene_description,
    write_figure,
    write_progress_csv,
    write_tasks_csv,
    write_trajectories_csv,
)
from core.io.scenario import Scenario
from core.model.contacts import DEFAULT_CLEARANCE_M
from core.model.errors import CoreError
from core.model.plan import Plan
from core.planning.task_planner import PlannerSettings
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import Progress, Search, SearchSettings
from core.search.sequence import Evaluation, Problem, evaluate
from core.verify.verifier import VerificationReport, verify, verify_csv

METHODS = ("descent", "greedy", "single-arm")


@dataclass
class SolveResult:
    scenario: Scenario
    method: str
    seed: int
    plan: Plan | None
    evaluation: Evaluation | None
    report: VerificationReport | None
    lower_bound: float
    greedy: Evaluation | None
    single_arm: Evaluation | None
    log: list[Progress] = field(default_factory=list)
    evaluations: int = 0
    cache_hit_rate: float = 0.0
    seconds: float = 0.0
    smoothing: str = ""
    notes: list[str] = field(default_factory=list)
    stopped: bool = False
    """The run was stopped early (`stop` set): the best plan found by then."""
    interrupted: str = ""
    """Set by the caller: the signal that stopped the run ('SIGINT', 'SIGTERM'), for the files."""
    deadline: float | None = None
    """`time.perf_counter()` by which a descent's budget is used up (what `write` may skip after)."""
    serial: bool = True
    """Sequences were evaluated under the serial rule (`Problem.serial`)."""
    pose_options: int = 1
    """Goals kept per task and arm (`Problem.pose_options`)."""
    clearance_m: float = DEFAULT_CLEARANCE_M
    """The clearance planned for and verified [m]."""

    @property
    def makespan(self) -> float:
        return self.plan.makespan if self.plan is not None else math.inf

    @property
    def greedy_makespan(self) -> float | None:
        """The greedy baseline's makespan; None when it was not run or found no plan."""
        return _complete_makespan(self.greedy)

    @property
    def single_arm_makespan(self) -> float | None:
        """The best single arm's makespan; None when no arm reaches every task (or not run)."""
        return _complete_makespan(self.single_arm)

    @property
    def gap(self) -> float:
        """Makespan over the lower bound (1.0 would be provably optimal; inf without a plan)."""
        return self.makespan / self.lower_bound if self.lower_bound > 0 and self.plan is not None else math.inf


def solve(scenario: Scenario, *, method: str = "descent", time_limit_s: float = 60.0, seed: int = 0, workers: int = 1,
          baselines: bool = True, smooth: bool = True, max_evaluations: int | None = None,
          callback: Callable[[Progress], None] | None = None, search_hook: Callable[[Search], None] | None = None,
          stop: threading.Event | None = None, ray_address: str | None = None, serial: bool = True,
          pose_options: int = 1, clearance_m: float | None = None) -> SolveResult:
    """Args:
        time_limit_s: for the descent, the whole wall-clock budget: the baselines, the search,
            verification, smoothing and the files `write` then writes all fit in it (to a few
            percent); what did not fit is skipped and said in `notes`.
        ray_address: evaluate the search's sequences on Ray ('local', 'auto', 'HOST:PORT'; see
            `core.search.ray_pool`), with `workers` actors (1: one per CPU of the cluster).
        serial: each pair of a sequence finishes no earlier than the one before it (the
            paper's rule); False: only after its arm's previous task and the user's
            precedence (`Problem.serial`).
        pose_options: goals kept per task and arm; a pair held up by the other arms is also
            planned to the others (`Problem.pose_options`).
        clearance_m: how far every arm keeps from the other arms, the obstacles and the
            objects, the tasks' designed contacts aside (`core.model.contacts`) [m]; None:
            the scenario's `clearance_mm`, else `DEFAULT_CLEARANCE_M`.
        stop: set from another thread or a signal handler to end the run early: the
            evaluation under way finishes, nothing new starts, and the best plan found so
            far is verified and returned (smoothing is skipped then).
    """
    stop = stop if stop is not None else threading.Event()
    if method not in METHODS:
        raise CoreError(f"unknown method '{method}'; choose one of: {', '.join(METHODS)}")
    clock = time.perf_counter()
    deadline = clock + time_limit_s if method == "descent" else None
    after_smoothing = 0.0  # seconds smoothing leaves for the verifications and files after it
    notes: list[str] = []
    verified: dict[int, VerificationReport] = {}  # id(evaluation) -> its report, verified once
    clearance = scenario.clearance(clearance_m)
    problem = Problem.build(scenario, seed=seed, serial=serial, pose_options=pose_options,
                            settings=PlannerSettings(clearance_m=clearance))

    def check(plan: Plan) -> VerificationReport:
        return verify(plan, scenario.tasks, clearance_m=clearance)

    lb = lower_bound(problem)
    greedy = single = None
    greedy_seq = greedy_sequence(problem)
    if (baselines or method == "greedy") and not stop.is_set():
        greedy = evaluate(problem, greedy_seq) if greedy_seq else None
    if (baselines or method == "single-arm") and not stop.is_set():
        evs = []
        for seq in single_arm_sequences(problem):
            if stop.is_set():
                break
            # a descent keeps at least half its budget for the search: a plan a single arm
            # would take as long as greedy to plan is skipped past that point
            est = greedy.seconds if greedy is not None else 0.0
            if deadline is not None and time.perf_counter() + est > clock + 0.5 * time_limit_s:
                notes.append("single-arm baseline skipped: it would have used more than half the time budget")
                break
            evs.append(evaluate(problem, seq))
        evs = [e for e in evs if e.ok]
        single = min(evs, key=lambda e: e.makespan) if evs else None
    log, evaluations, hit_rate = [], 0, 0.0
    if method == "descent" and stop.is_set():
        candidates = []
    elif method == "descent":
        # every descent starts from a random round-robin sequence polished over estimates, or
        # from the perturbed best: on grid-2 that beat starting from the baselines' sequences
        # (120 s, one core: 3.25 s against 4.08 s, which stalled in the single arm's basin);
        # only the first may start from greedy's instead, when the estimate prefers it
        candidates = []
        search_s, after_smoothing = 0.0, 1.0
        if deadline - time.perf_counter() >= max(2.0, 0.2 * time_limit_s):
            search = Search(problem, SearchSettings(time_limit_s=time_limit_s, workers=workers,
                                                    max_evaluations=max_evaluations, ray_address=ray_address),
                            seed=seed, callback=callback, stop=stop, rival=greedy_seq)
            # what the search may take is decided after its estimate table is built (seconds
            # on bin-2, for the static paths), so the table counts against the budget
            search_s, after_smoothing = _search_budget(deadline, greedy, check, verified, smooth)
            search.settings = replace(search.settings, time_limit_s=search_s)
        if search_s <= 0:
            notes.append("the baselines used up the time budget: no search")
        else:
            if search_hook is not None:
                search_hook(search)
            res = search.run()
            log, evaluations = res.log, res.evaluations
            hit_rate = log[-1].cache_hit_rate if log else 0.0
            candidates = list(res.complete)
    elif method == "greedy":
        candidates = [greedy] if greedy else []
    else:
        candidates = [single] if single else []
    if method == "descent":  # the baselines are sequences too: never return worse than them
        candidates += [e for e in (greedy, single) if e is not None and e.ok]
    candidates = sorted((e for e in candidates if e is not None and e.ok), key=lambda e: e.makespan)
    chosen, report = None, None
    for ev in candidates:
        rep = verified.get(id(ev)) or check(ev.plan)
        if rep.ok:
            chosen, report = ev, rep
            break
        notes.append(f"a plan of makespan {ev.makespan:.2f} s failed verification ({rep.violations[0]}); "
                     "taking the next best")
        if report is None:
            report = rep
    plan = chosen.plan if chosen is not None else None
    smoothing = ""
    if stop.is_set():
        notes.append("stopped early: the best plan found by then" + (", not smoothed" if smooth and plan else ""))
    elif plan is not None and smooth:
        from core.smooth_plan import smooth_plan

        plan, srep = smooth_plan(plan, scenario.tasks, checker=problem.checker, clearance_m=clearance,
                                 deadline=deadline - after_smoothing if deadline is not None else None)
        smoothing = srep.message()
        if srep.verification is not None:
            report = srep.verification
    if chosen is None:
        notes.append("no sequence could be planned" if not candidates else "no plan passed verification")
    return SolveResult(scenario, method, seed, plan, chosen, report, lb, greedy, single, log, evaluations, hit_rate,
                       time.perf_counter() - clock, smoothing, notes, stop.is_set(), deadline=deadline,
                       serial=serial, pose_options=pose_options, clearance_m=clearance)


def _search_budget(deadline: float, greedy: Evaluation | None, check, verified: dict,
                   smooth: bool) -> tuple[float, float]:
    """(seconds the search may take, seconds to keep after smoothing) so that everything after
    the search fits before `deadline`: the verification of the chosen plan, smoothing (a
    tenth of the budget at most), its verification, the CSV's and the files. A verification
    is timed on the greedy plan (whose report is kept); the reserve is at most 40% of what
    is left."""
    left = deadline - time.perf_counter()
    total = max(left, 0.0)
    per_verify = 0.5
    if greedy is not None and greedy.ok:
        t = time.perf_counter()
        verified[id(greedy)] = check(greedy.plan)
        per_verify = time.perf_counter() - t
        left -= per_verify
    after_smoothing = 2 * per_verify + 1.0
    reserve = min(per_verify + (min(0.1 * total, 30.0) if smooth else 0.0) + after_smoothing, 0.4 * max(left, 0.0))
    return max(left - reserve, 0.0), after_smoothing


def write(result: SolveResult, out_dir: str, *, rate_hz: float = DEFAULT_RATE_HZ,
          csv_columns: tuple[str, ...] = ("position",), png: bool = True) -> list[str]:
    """Write the result directory; returns the files written. The trajectories CSV is
    checked by the independent verifier as written (`verify_csv`): `summary.json` says
    `verified` only if both the plan and the file pass."""
    os.makedirs(out_dir, exist_ok=True)
    sc = result.scenario
    ev = result.evaluation
    secs = [p.seconds for p in result.log if p.status == "complete"] or ([ev.seconds] if ev else [])
    fig = makespan_figure(result.log, greedy=result.greedy_makespan, single_arm=result.single_arm_makespan,
                          lower_bound=result.lower_bound, title=f"{sc.name}: {result.method}")
    late = result.deadline is not None and time.perf_counter() > result.deadline
    png_note = write_figure(fig, os.path.join(out_dir, "makespan.html"),
                            os.path.join(out_dir, "makespan.png") if png and not late else None)
    notes = list(result.notes) + ([png_note] if png_note else [])
    if png and late:
        notes.append("makespan.png skipped: the time budget was used up (makespan.html has the same plot)")
    files = []
    csv_report = None
    if result.plan is not None:
        with open(os.path.join(out_dir, "plan.json"), "w") as f:
            json.dump(plan_to_dict(result.plan), f)
        csv_path = os.path.join(out_dir, "trajectories.csv")
        write_trajectories_csv(csv_path, result.plan, rate_hz, csv_columns)
        csv_report = verify_csv(csv_path, result.plan, sc.tasks, clearance_m=result.clearance_m)
        if not csv_report.ok:
            notes.append(f"trajectories.csv failed verification: {csv_report.violations[0]}")
        write_tasks_csv(os.path.join(out_dir, "tasks.csv"), result.plan)
        with open(os.path.join(out_dir, "animation.html"), "w", encoding="utf-8") as f:
            f.write(animation_html(result.plan, sc.tasks))
        files += ["plan.json", "trajectories.csv", "tasks.csv", "animation.html"]
    from_file = os.path.isfile(sc.source)
    if not from_file:  # built in memory (`from_dict` without a file): nothing to copy, say so
        notes.append(f"scenario.yaml not written: the scenario was not read from a file (source {sc.source!r})")
    problem_names = [(t.name) for t in sc.tasks]
    plan_ok = bool(result.report is not None and result.report.ok and result.plan is not None)
    summary = {
        "scenario": sc.name,
        "method": result.method,
        "seed": result.seed,
        "serial": result.serial,
        "pose_options": result.pose_options,
        "makespan": finite_or_none(result.makespan),
        "lower_bound": finite_or_none(result.lower_bound),
        "gap": finite_or_none(result.gap),
        "greedy_makespan": result.greedy_makespan,
        "single_arm_makespan": result.single_arm_makespan,
        "sequences_evaluated": result.evaluations if result.method == "descent" else 1,
        "mean_seconds_per_sequence": finite_or_none(statistics.fmean(secs)) if secs else None,
        "median_seconds_per_sequence": finite_or_none(statistics.median(secs)) if secs else None,
        "cache_hit_rate": result.cache_hit_rate,
        "verified": plan_ok and csv_report is not None and csv_report.ok,
        "violations": [str(v) for v in result.report.violations] if result.report is not None else [],
        "csv": {"file": "trajectories.csv", "rate_hz": rate_hz, "columns": list(csv_columns),
                "verified": bool(csv_report is not None and csv_report.ok),
                "certified": bool(csv_report is not None and csv_report.certified),
                "violations": [str(v) for v in csv_report.violations] if csv_report is not None else [],
                "clearance": csv_report.clearance_table() if csv_report is not None else {}},
        "clearance": {"setting_m": result.clearance_m,
                      "certified": bool(plan_ok and result.report.certified and csv_report is not None
                                        and csv_report.certified),
                      "plan": result.report.clearance_table() if result.report is not None else {}},
        "sequence": [{"task": problem_names[t], "robot": sc.scene.arms[r].name} for t, r in ev.sequence] if ev else [],
        "scene": scene_description(sc.scene),
        "seconds": result.seconds,
        "stopped_early": result.stopped,
        "interrupted": result.interrupted or None,
        "smoothing": result.smoothing,
        "notes": notes,
    }
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    files.insert(0, "summary.json")
    if from_file:
        files.insert(1, os.path.basename(copy_scenario(sc.source, out_dir)))
    write_progress_csv(os.path.join(out_dir, "progress.csv"), result.log)
    files += ["progress.csv", "makespan.html"] + (["makespan.png"] if png and not late and not png_note else [])
    return files


def _complete_makespan(ev: Evaluation | None) -> float | None:
    return finite_or_none(ev.makespan) if ev is not None and ev.ok else None
