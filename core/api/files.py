"""The result directory `solve` writes: plan.json, trajectories.csv (checked by the verifier
as written), tasks.csv, summary.json, the animation and the search's progress."""
from __future__ import annotations

import json
import os
import statistics
import time

from core.api.forked import Forked
from core.api.settings import SolveResult
from core.execution.graph import build_schedule
from core.io.animation import animation_html
from core.io.export import (
    PngJob,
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
from core.io.ros2 import write_bag
from core.model.errors import CoreError
from core.model.schedule import Schedule
from core.verify.verifier import verify_csv


def start_png(out_dir: str, name: str, method: str, log, *, greedy: float | None, single_arm: float | None,
              lower_bound: float | None) -> PngJob:
    """Start rendering makespan.png for `write` (another process: `PngJob`), before the
    plan is final; the figure needs only the search's log, the baselines and the bound."""
    os.makedirs(out_dir, exist_ok=True)
    return PngJob(_figure(name, method, log, greedy, single_arm, lower_bound), os.path.join(out_dir, "makespan.png"))


def _figure(name, method, log, greedy, single_arm, lower_bound):
    return makespan_figure(log, greedy=greedy, single_arm=single_arm, lower_bound=lower_bound,
                           title=f"{name}: {method}")


def write(result: SolveResult, out_dir: str | None = None, png_job: PngJob | None = None) -> list[str]:
    """Write the result directory (`out_dir`, else `result.settings.out_dir`) at the
    settings' CSV rate and columns; returns the files written and records them, the CSV's
    verification and the summary on `result`. The trajectories CSV is checked by the
    independent verifier as written (`verify_csv`): `summary.json` says `verified` only if
    both the plan and the file pass.

    Args:
        png_job: makespan.png already under way (`start_png`); None: started here when
            the settings ask for it and the budget is not used up."""
    out_dir = out_dir if out_dir is not None else result.settings.out_dir
    if out_dir is None:
        raise CoreError("write: no output directory given, and the settings name none")
    rate_hz, csv_columns, png = result.settings.rate_hz, tuple(result.settings.csv_columns), result.settings.png
    os.makedirs(out_dir, exist_ok=True)
    sc = result.scenario
    ev = result.evaluation
    secs = [p.seconds for p in result.log if p.status == "complete"] or ([ev.seconds] if ev else [])
    fig = _figure(sc.name, result.method, result.log, result.greedy_makespan, result.single_arm_makespan,
                  result.lower_bound)
    late = result.deadline.passed() and png_job is None
    # the PNG renders in another process while the other files are written
    started = write_figure(fig, os.path.join(out_dir, "makespan.html"),
                           os.path.join(out_dir, "makespan.png") if png and not late and png_job is None else None)
    png_job = png_job or started
    notes = list(result.notes)
    if png and late:
        notes.append("makespan.png skipped: the time budget was used up (makespan.html has the same plot)")
    # the plan graph builds in another process while the CSV is written and verified here
    schedule_job = (Forked(_schedule, result.plan, result.clearance_m, sc.named_precedence())
                    if result.settings.schedule and result.verified else None)
    try:
        files = []
        csv_report = None
        schedule_info: dict = {}
        if result.plan is not None:
            with open(os.path.join(out_dir, "plan.json"), "w") as f:
                json.dump(plan_to_dict(result.plan), f)
            csv_path = os.path.join(out_dir, "trajectories.csv")
            write_trajectories_csv(csv_path, result.plan, rate_hz, csv_columns)
            csv_report = verify_csv(csv_path, result.plan, sc.tasks, clearance_m=result.clearance_m)
            if not csv_report.ok:
                notes.append(f"trajectories.csv failed verification: {csv_report.violations[0]}")
            write_tasks_csv(os.path.join(out_dir, "tasks.csv"), result.plan)
            files += ["plan.json", "trajectories.csv", "tasks.csv"]
            if result.settings.ros2:
                write_bag(os.path.join(out_dir, "ros2_bag"), result.plan, rate_hz)
                files.append("ros2_bag/ros2_bag.mcap")
            with open(os.path.join(out_dir, "animation.html"), "w", encoding="utf-8") as f:
                f.write(animation_html(result.plan, sc.tasks))
            files.append("animation.html")
            if schedule_job is not None:
                schedule_info = _write_schedule(result, out_dir, notes, schedule_job)
                if schedule_info.get("file"):
                    files.append("schedule.json")
        from_file = os.path.isfile(sc.source)
        if not from_file:  # built in memory (`from_dict` without a file): nothing to copy, say so
            notes.append(f"scenario.yaml not written: the scenario was not read from a file (source {sc.source!r})")
    finally:  # also when a file fails: the PNG's and the graph's processes are not left behind
        if schedule_job is not None:
            schedule_job.cancel()
        png_note = png_job.finish() if png_job is not None else ""
    if png_note:
        notes.append(png_note)
    problem_names = [(t.name) for t in sc.tasks]
    result.out_dir, result.csv_report = out_dir, csv_report
    summary = {
        "scenario": sc.name,
        "method": result.method,
        "seed": result.seed,
        "serial": result.settings.serial_for(len(sc.scene.arms)),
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
        "shortcutting": result.shortcutting,
        "schedule": schedule_info,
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


def _schedule(plan, clearance_m: float, precedence) -> tuple[Schedule | None, str, float]:
    """(the plan graph or None, why there is none ('' with a graph), seconds it took)."""
    clock = time.perf_counter()
    try:
        return build_schedule(plan, clearance_m, precedence), "", time.perf_counter() - clock
    except CoreError as exc:
        return None, str(exc), time.perf_counter() - clock


def _write_schedule(result: SolveResult, out_dir: str, notes: list[str], job: Forked) -> dict:
    """schedule.json, the plan graph of a verified plan (what `python -m core execute` runs),
    from `job` (`_schedule`); its figures for summary.json."""
    schedule, error, seconds = job.result()
    if schedule is None:
        notes.append(f"schedule.json not written: {error}")
        return {"error": error}
    schedule.write(os.path.join(out_dir, "schedule.json"))
    result.schedule = schedule
    return {"file": "schedule.json", "nodes": schedule.n_nodes, "edges": int(len(schedule.edges)),
            "clearance_m": schedule.clearance_m, "seconds": round(seconds, 3)}
