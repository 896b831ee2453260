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
import time
from collections.abc import Callable
from dataclasses import dataclass, field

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
from core.model.budget import Deadline, Stop
from core.model.errors import CoreError
from core.model.plan import Plan
from core.planning.task_planner import PlannerSettings
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import Progress, Search, SearchSettings
from core.search.sequence import Evaluation, Problem, evaluate
from core.verify.verifier import VerificationReport, verify, verify_csv

METHODS = ("descent", "greedy", "single-arm")
CSV_COLUMNS = ("position", "velocity", "acceleration")


@dataclass(frozen=True)
class SolveSettings:
    """Everything a run of `solve` can be asked; the CLI's options and the app's sidebar fill
    in the same fields."""

    method: str = "descent"
    """'descent' (the search), 'greedy' or 'single-arm'."""
    time_limit_s: float = 60.0
    """A descent's whole wall-clock budget: baselines, search, verification, smoothing and
    the files all fit in it; what did not fit is skipped and said in `notes`."""
    seed: int = 0
    """Every random choice flows from it."""
    max_evaluations: int | None = None
    """Stop the search after this many sequences (then the plan is the same on any machine)."""
    workers: int = 1
    """Processes evaluating sequences in parallel (with `ray_address`: Ray actors)."""
    ray_address: str | None = None
    """Evaluate on Ray: 'local', 'auto' or 'HOST:PORT' (`core.search.ray_pool`)."""
    baselines: bool = True
    """Also compute the greedy and single-arm baselines (a descent never returns worse)."""
    smooth: bool = True
    """Smooth the chosen plan where the verifier agrees."""
    serial: bool = True
    """Each pair of a sequence finishes no earlier than the one before it (the paper's rule);
    False: only after its arm's previous task and the precedence (`Problem.serial`)."""
    pose_options: int = 1
    """Goals kept per task and arm; a held-up pair is also planned to the others."""
    clearance_m: float | None = None
    """How far every arm keeps from the other arms, the obstacles and the objects, the
    tasks' designed contacts aside [m]; None: the scenario's `clearance_mm`, else
    `DEFAULT_CLEARANCE_M`."""
    out_dir: str | None = None
    """Write the result files there (`write`); None: write nothing."""
    rate_hz: float = DEFAULT_RATE_HZ
    """Rows per second of trajectories.csv."""
    csv_columns: tuple[str, ...] = ("position",)
    """What trajectories.csv holds per joint, of `CSV_COLUMNS`."""
    png: bool = True
    """Also write makespan.png (needs a headless chromium)."""

    def __post_init__(self):
        def bad(name, why):
            raise CoreError(f"solve settings: {name} {why}")

        if self.method not in METHODS:
            bad("method", f"'{self.method}' is unknown; choose one of: {', '.join(METHODS)}")
        if not self.time_limit_s > 0:
            bad("time_limit_s", f"must be positive, not {self.time_limit_s}")
        if self.workers < 1:
            bad("workers", f"must be at least 1, not {self.workers}")
        if self.max_evaluations is not None and self.max_evaluations < 1:
            bad("max_evaluations", f"must be at least 1, not {self.max_evaluations}")
        if self.pose_options < 1:
            bad("pose_options", f"must be at least 1, not {self.pose_options}")
        if self.clearance_m is not None and not self.clearance_m >= 0:
            bad("clearance_m", f"must be 0 or more, not {self.clearance_m}")
        if not self.rate_hz > 0:
            bad("rate_hz", f"must be positive, not {self.rate_hz}")
        if not self.csv_columns or any(c not in CSV_COLUMNS for c in self.csv_columns):
            bad("csv_columns", f"{list(self.csv_columns)} must be some of {', '.join(CSV_COLUMNS)}")


@dataclass
class SolveResult:
    """What `solve` found: the plan, its verification, the baselines and the bound, the
    search's log, and (when written) the files."""

    scenario: Scenario
    settings: SolveSettings
    plan: Plan | None
    evaluation: Evaluation | None
    report: VerificationReport | None
    """The verifier's report on `plan` (None without a plan)."""
    lower_bound: float
    greedy: Evaluation | None
    single_arm: Evaluation | None
    clearance_m: float
    """The clearance planned for and verified [m]."""
    log: list[Progress] = field(default_factory=list)
    evaluations: int = 0
    cache_hit_rate: float = 0.0
    seconds: float = 0.0
    smoothing: str = ""
    notes: list[str] = field(default_factory=list)
    stopped: str = ""
    """Why the run was stopped early ('' if it was not): `Stop.reason` ('SIGINT', 'SIGTERM',
    'stopped'); the plan is the best found by then."""
    deadline: Deadline = Deadline()
    """By when a descent's budget is used up (what `write` may skip after)."""
    out_dir: str | None = None
    """Where `write` put the files (None: not written)."""
    files: list[str] = field(default_factory=list)
    """The files written there."""
    csv_report: VerificationReport | None = None
    """The verifier's report on trajectories.csv as written (None: not written)."""
    summary: dict = field(default_factory=dict)
    """summary.json's content (empty until written)."""

    @property
    def method(self) -> str:
        return self.settings.method

    @property
    def seed(self) -> int:
        return self.settings.seed

    @property
    def makespan(self) -> float:
        return self.plan.makespan if self.plan is not None else math.inf

    @property
    def verified(self) -> bool:
        """The plan passed the verifier, and so did trajectories.csv if it was written."""
        plan_ok = self.plan is not None and self.report is not None and self.report.ok
        return plan_ok and (self.out_dir is None or (self.csv_report is not None and self.csv_report.ok))

    def why_not_verified(self) -> str:
        """What failed: '' when verified; else no plan, the plan's violations, or the CSV's."""
        if self.verified:
            return ""
        if self.plan is None or self.report is None:
            return "no plan"
        if not self.report.ok:
            return self.report.summary()
        return "trajectories.csv: " + "; ".join(str(v) for v in self.csv_report.violations[:3])

    @property
    def certified(self) -> bool:
        """Verified, and proven collision-free and clear over continuous time (plan and CSV)."""
        return self.verified and self.report.certified and (self.csv_report is None or self.csv_report.certified)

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


def solve(scenario: Scenario, settings: SolveSettings = SolveSettings(), *, stop: Stop | None = None,
          callback: Callable[[Progress], None] | None = None) -> SolveResult:
    """The product's front door: plan `scenario` as `settings` ask, verify the plan, and
    write the files when `settings.out_dir` is set.

    Args:
        stop: set from another thread or a signal handler to end the run early: the
            evaluation under way finishes, nothing new starts, and the best plan found so
            far is verified and returned (smoothing is skipped then).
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
    problem = Problem.build(scenario, seed=s.seed, serial=s.serial, pose_options=s.pose_options,
                            settings=PlannerSettings(clearance_m=clearance))

    def check(plan: Plan) -> VerificationReport:
        return verify(plan, scenario.tasks, clearance_m=clearance)

    lb = lower_bound(problem)
    greedy = single = None
    greedy_seq = greedy_sequence(problem)
    if (s.baselines or s.method == "greedy") and not stop.is_set():
        greedy = evaluate(problem, greedy_seq) if greedy_seq else None
    if (s.baselines or s.method == "single-arm") and not stop.is_set():
        evs = []
        for seq in single_arm_sequences(problem):
            if stop.is_set():
                break
            # a descent keeps at least half its budget for the search: a plan a single arm
            # would take as long as greedy to plan is skipped past that point
            est = greedy.seconds if greedy is not None else 0.0
            if deadline.bounded and time.perf_counter() + est > clock + 0.5 * s.time_limit_s:
                notes.append("single-arm baseline skipped: it would have used more than half the time budget")
                break
            evs.append(evaluate(problem, seq))
        evs = [e for e in evs if e.ok]
        single = min(evs, key=lambda e: e.makespan) if evs else None
    log, evaluations, hit_rate = [], 0, 0.0
    if s.method == "descent" and stop.is_set():
        candidates = []
    elif s.method == "descent":
        # every descent starts from a random round-robin sequence polished over estimates, or
        # from the perturbed best (starting from the baselines' sequences stalls in the single
        # arm's basin); only the first may start from greedy's, when the estimate prefers it
        candidates, search = [], None
        search_deadline, after_smoothing = deadline, 1.0
        if deadline.left() >= max(2.0, 0.2 * s.time_limit_s):
            search = Search(problem, SearchSettings(workers=s.workers, max_evaluations=s.max_evaluations,
                                                    ray_address=s.ray_address),
                            seed=s.seed, callback=callback, stop=stop, rival=greedy_seq)
            # what the search may take is decided after its estimate table is built (seconds
            # on bin-2, for the static paths), so the table counts against the budget
            search_deadline, after_smoothing = _search_deadline(deadline, greedy, check, verified, s.smooth)
        if search is None or search_deadline.left() <= 0:
            notes.append("the baselines used up the time budget: no search")
        else:
            res = search.run(search_deadline)
            log, evaluations = res.log, res.evaluations
            hit_rate = log[-1].cache_hit_rate if log else 0.0
            candidates = list(res.complete)
    elif s.method == "greedy":
        candidates = [greedy] if greedy else []
    else:
        candidates = [single] if single else []
    if s.method == "descent":  # the baselines are sequences too: never return worse than them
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
        notes.append("stopped early: the best plan found by then" + (", not smoothed" if s.smooth and plan else ""))
    elif plan is not None and s.smooth:
        from core.smooth_plan import smooth_plan

        plan, srep = smooth_plan(plan, scenario.tasks, checker=problem.checker, clearance_m=clearance,
                                 deadline=deadline.earlier(after_smoothing))
        smoothing = srep.message()
        if srep.verification is not None:
            report = srep.verification
    if chosen is None:
        notes.append("no sequence could be planned" if not candidates else "no plan passed verification")
    result = SolveResult(scenario, s, plan, chosen, report, lb, greedy, single, clearance, log=log,
                         evaluations=evaluations, cache_hit_rate=hit_rate, seconds=time.perf_counter() - clock,
                         smoothing=smoothing, notes=notes, stopped=stop.reason if stop.is_set() else "",
                         deadline=deadline)
    if s.out_dir is not None:
        write(result, s.out_dir)
    return result


def _search_deadline(deadline: Deadline, greedy: Evaluation | None, check, verified: dict,
                     smooth: bool) -> tuple[Deadline, float]:
    """(the search's deadline, seconds to keep after smoothing) so that everything after the
    search fits before `deadline`: the verification of the chosen plan, smoothing (a tenth
    of the budget at most), its verification, the CSV's and the files. A verification is
    timed on the greedy plan (whose report is kept); the reserve is at most 40% of what is
    left."""
    total = max(deadline.left(), 0.0)
    per_verify = 0.5
    if greedy is not None and greedy.ok:
        t = time.perf_counter()
        verified[id(greedy)] = check(greedy.plan)
        per_verify = time.perf_counter() - t
    left = max(deadline.left(), 0.0)
    after_smoothing = 2 * per_verify + 1.0
    reserve = min(per_verify + (min(0.1 * total, 30.0) if smooth else 0.0) + after_smoothing, 0.4 * left)
    return deadline.earlier(reserve), after_smoothing


def write(result: SolveResult, out_dir: str | None = None) -> list[str]:
    """Write the result directory (`out_dir`, else `result.settings.out_dir`) at the
    settings' CSV rate and columns; returns the files written and records them, the CSV's
    verification and the summary on `result`. The trajectories CSV is checked by the
    independent verifier as written (`verify_csv`): `summary.json` says `verified` only if
    both the plan and the file pass."""
    out_dir = out_dir if out_dir is not None else result.settings.out_dir
    if out_dir is None:
        raise CoreError("write: no output directory given, and the settings name none")
    rate_hz, csv_columns, png = result.settings.rate_hz, tuple(result.settings.csv_columns), result.settings.png
    os.makedirs(out_dir, exist_ok=True)
    sc = result.scenario
    ev = result.evaluation
    secs = [p.seconds for p in result.log if p.status == "complete"] or ([ev.seconds] if ev else [])
    fig = makespan_figure(result.log, greedy=result.greedy_makespan, single_arm=result.single_arm_makespan,
                          lower_bound=result.lower_bound, title=f"{sc.name}: {result.method}")
    late = result.deadline.passed()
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
    result.out_dir, result.csv_report = out_dir, csv_report
    summary = {
        "scenario": sc.name,
        "method": result.method,
        "seed": result.seed,
        "serial": result.settings.serial,
        "pose_options": result.settings.pose_options,
        "makespan": finite_or_none(result.makespan),
        "lower_bound": finite_or_none(result.lower_bound),
        "gap": finite_or_none(result.gap),
        "greedy_makespan": result.greedy_makespan,
        "single_arm_makespan": result.single_arm_makespan,
        "sequences_evaluated": result.evaluations if result.method == "descent" else 1,
        "mean_seconds_per_sequence": finite_or_none(statistics.fmean(secs)) if secs else None,
        "median_seconds_per_sequence": finite_or_none(statistics.median(secs)) if secs else None,
        "cache_hit_rate": result.cache_hit_rate,
        "verified": result.verified,
        "violations": [str(v) for v in result.report.violations] if result.report is not None else [],
        "csv": {"file": "trajectories.csv", "rate_hz": rate_hz, "columns": list(csv_columns),
                "verified": bool(csv_report is not None and csv_report.ok),
                "certified": bool(csv_report is not None and csv_report.certified),
                "violations": [str(v) for v in csv_report.violations] if csv_report is not None else [],
                "clearance": csv_report.clearance_table() if csv_report is not None else {}},
        "clearance": {"setting_m": result.clearance_m,
                      "certified": result.certified,
                      "plan": result.report.clearance_table() if result.report is not None else {}},
        "sequence": [{"task": problem_names[t], "robot": sc.scene.arms[r].name} for t, r in ev.sequence] if ev else [],
        "scene": scene_description(sc.scene),
        "seconds": result.seconds,
        "stopped_early": bool(result.stopped),
        "interrupted": result.stopped if result.stopped.startswith("SIG") else None,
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
    result.files, result.summary = files, summary
    return files


def _complete_makespan(ev: Evaluation | None) -> float | None:
    return finite_or_none(ev.makespan) if ev is not None and ev.ok else None
