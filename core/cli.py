"""`python -m core`: the command-line entry. Errors print one line and exit non-zero."""
from __future__ import annotations

import argparse
import os
import signal
import sys

from core.model.errors import CoreError


def _cmd_scenarios(args) -> int:
    from core.io import scenario as S

    rows = []
    for name in S.builtin_names():
        sc = S.load(name)
        kinds = sorted({type(t).__name__ for t in sc.tasks})
        rows.append((name, len(sc.scene.arms), len(sc.tasks), "/".join(kinds), sc.description))
    print(f"{'scenario':<12} {'robots':>6} {'tasks':>5}  {'kind':<10} description")
    for name, r, t, k, d in rows:
        print(f"{name:<12} {r:>6} {t:>5}  {k:<10} {d}")
    return 0


def _cmd_check(args) -> int:
    from core.io import scenario as S
    from core.planning.reachability import analyse, format_table

    sc = S.load(args.scenario)
    print(f"scenario {sc.name}: {len(sc.scene.arms)} robots, {len(sc.tasks)} tasks ({sc.source})")
    clearance = sc.clearance(None if args.clearance is None else args.clearance / 1000.0)
    print(f"clearance {clearance * 1000:g} mm")
    result = analyse(sc, seed=args.seed, clearance_m=clearance)
    print(format_table(sc, result))
    status = 0
    unreachable = result.unreachable_tasks(len(sc.tasks))
    for t in unreachable:
        why = result.why(t, [a.name for a in sc.scene.arms])
        print(f"error: task '{sc.tasks[t].name}' is reachable by no robot ({why})")
        status = 1
    if args.verbose:
        for (t, a), why in sorted(result.reasons.items()):
            print(f"  {sc.tasks[t].name} / {sc.scene.arms[a].name}: {why}")
    for c in result.rest_conflicts:
        print(f"error: {c}")
        status = 1
    if status == 0:
        reach = len(result.goals)
        print(
            f"ok: every task reachable ({reach} of {len(sc.tasks) * len(sc.scene.arms)} task-robot pairs); "
            "rest poses clear"
        )
    return status


class _Progress:
    """The search's progress on stderr: a tqdm bar over the time budget in a terminal; piped
    into a log, one plain line per new best makespan and at most one every `every_s` seconds
    otherwise (a bar's carriage returns would make a few enormous lines there)."""

    def __init__(self, budget_s: float, *, stream=None, every_s: float = 30.0):
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = every_s
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.best = float("inf")
        self.last_line = -float("inf")
        self.bar = None
        if self.tty:
            from tqdm import tqdm

            self.bar = tqdm(total=round(budget_s, 1), unit="s", file=self.stream, leave=True, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s {postfix}")

    def __call__(self, p) -> None:
        best = f"{p.best:.2f} s" if p.best < float("inf") else "-"
        status = f"{p.evaluation} sequences, best {best}, cache {p.cache_hit_rate:.0%}, pruned {p.pruned}"
        if self.bar is not None:
            self.bar.n = min(round(p.wall_s, 1), self.bar.total)
            self.bar.set_postfix_str(status, refresh=True)
            return
        improved = p.best < self.best
        self.best = min(self.best, p.best)
        if improved or p.wall_s - self.last_line >= self.every_s:
            self.last_line = p.wall_s
            print(f"{p.wall_s:7.1f} s: {status}", file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


INTERRUPTED_EXIT = {"SIGINT": 130, "SIGTERM": 143}
"""Exit status of a solve stopped by a signal (128 + its number), after writing its files."""


class _StopOnSignal:
    """While solving, Ctrl-C (SIGINT) and SIGTERM set the run's `Stop`, as the app's Stop
    button does: the evaluation under way finishes, the best plan so far is verified and
    written. A second signal aborts at once."""

    def __init__(self):
        from core.model.budget import Stop

        self.stop = Stop()
        self._old = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)

    def _handle(self, signum, frame):
        if self.stop.is_set():
            raise KeyboardInterrupt
        self.stop.set(signal.Signals(signum).name)
        print(f"\n{self.stop.reason}: stopping after the evaluation under way; the best plan so far will be written "
              "(again to abort now)", file=sys.stderr, flush=True)


def _cmd_solve(args) -> int:
    from core import SolveSettings, solve
    from core.io import scenario as S

    sc = S.load(args.scenario)
    settings = SolveSettings(
        method=args.method, time_limit_s=args.time_limit, seed=args.seed, max_evaluations=args.max_evaluations,
        workers=args.workers, ray_address=args.ray, baselines=not args.no_baselines, smooth=not args.no_smooth,
        shortcut=not args.no_shortcut,
        serial=False if args.free_order else True if args.serial else None, pose_options=args.pose_options,
        clearance_m=None if args.clearance is None else args.clearance / 1000.0, out_dir=args.out,
        rate_hz=args.rate, csv_columns=tuple(args.csv_columns), png=not args.no_png,
        schedule=not args.no_schedule, ros2=not args.no_ros2)
    print(f"scenario {sc.name}: {len(sc.scene.arms)} robots, {len(sc.tasks)} tasks; method {args.method}, "
          f"time limit {args.time_limit:g} s, seed {args.seed}, workers {args.workers}", flush=True)
    bar = _Progress(args.time_limit) if args.method == "descent" and not args.quiet else None
    with _StopOnSignal() as guard:
        try:
            result = solve(sc, settings, stop=guard.stop, callback=bar)
        finally:
            if bar is not None:
                bar.close()
    fmt = (lambda ms: f"{ms:.2f} s" if ms is not None else "n/a")
    gap = f", {result.gap:.2f}x the bound" if result.gap < float("inf") else ""
    print(
        f"makespan {result.makespan:.2f} s (lower bound {result.lower_bound:.2f} s{gap}; "
        f"greedy {fmt(result.greedy_makespan)}; "
        f"single arm {fmt(result.single_arm_makespan)}); {result.evaluations} sequences in {result.seconds:.1f} s"
    )
    for line in (result.smoothing, result.shortcutting):
        if line:
            print(line)
    for n in result.summary["notes"]:
        print(f"note: {n}")
    if result.verified:
        how = (f", certified collision-free and {result.clearance_m * 1000:g} mm clear over continuous time"
               if result.certified else "")
        print(f"verified: plan.json and trajectories.csv ({args.rate:g} Hz){how}")
        for line in _clearance_lines(result.summary["clearance"]["plan"]):
            print(f"  {line}")
    else:
        print("NOT verified: " + result.why_not_verified())
    print(f"wrote {', '.join(result.files)} to {args.out}")
    if result.stopped in INTERRUPTED_EXIT:
        print(f"interrupted by {result.stopped}: the files hold the best plan found before it")
        return INTERRUPTED_EXIT[result.stopped]
    return 0 if result.verified else 1


def _clearance_lines(table: dict) -> list[str]:
    """'arm-arm: 7.1 mm (left:link7 / right:tool at 1.704 s)' per pair class that came near."""
    out = []
    for cls, r in table.items():
        if cls == "self" or r.get("min_m") is None:
            continue
        out.append(f"{cls}: {r['min_m'] * 1000:.1f} mm ({r['pair'][0]} / {r['pair'][1]} at {r['time_s']:.3f} s)")
    return out


def _cmd_verify(args) -> int:
    from core.io.export import read_result
    from core.verify.verifier import verify, verify_csv

    sc, plan, summary = read_result(args.dir)
    print(f"{args.dir}: scenario {sc.name}, makespan {plan.makespan:.3f} s (summary says {summary.get('makespan')})")
    if args.clearance is not None:
        clearance = args.clearance / 1000.0
    else:
        clearance = float((summary.get("clearance") or {}).get("setting_m", 0.0))
    print(f"clearance {clearance * 1000:g} mm" + (" (as planned)" if args.clearance is None else ""))
    failed = []
    rep = verify(plan, sc.tasks, resolution_s=args.resolution, clearance_m=clearance)
    print("plan.json: " + rep.summary(limit=50))
    if not rep.ok:
        failed.append("plan.json")
    csv_path = os.path.join(args.dir, "trajectories.csv")
    if os.path.isfile(csv_path):
        try:
            crep = verify_csv(csv_path, plan, sc.tasks, resolution_s=args.resolution, clearance_m=clearance)
            print("trajectories.csv: " + crep.summary(limit=50))
            if not crep.ok:
                failed.append("trajectories.csv")
        except CoreError as exc:
            print(f"trajectories.csv: cannot be checked: {exc}")
            failed.append("trajectories.csv")
    else:
        print("trajectories.csv: missing")
        failed.append("trajectories.csv")
    schedule_path = os.path.join(args.dir, "schedule.json")
    if os.path.isfile(schedule_path):
        from core.model.schedule import Schedule
        from core.verify.schedule import check_schedule

        try:
            schedule = Schedule.read(schedule_path)
            bad = check_schedule(plan, schedule)
        except CoreError as exc:
            schedule, bad = None, [str(exc)]
        if bad:
            print(f"schedule.json: {len(bad)} violation(s):" + "".join(f"\n  {v}" for v in bad[:20]))
            failed.append("schedule.json")
        else:
            print(f"schedule.json: every pair of segments that could meet is ordered ({len(schedule.edges)} edges, "
                  f"{schedule.n_nodes} nodes): any execution honouring it keeps {schedule.clearance_m * 1000:g} mm")
    print(("verified and certified" if rep.certified else "verified") if not failed
          else f"NOT verified: {', '.join(failed)}")
    return 0 if not failed else 1


def _cmd_execute(args) -> int:
    from core.execution.simulate import run_many
    from core.io.export import read_result
    from core.model.schedule import Schedule

    sc, plan, _ = read_result(args.dir)
    path = os.path.join(args.dir, "schedule.json")
    schedule = Schedule.read(path) if os.path.isfile(path) else None
    modes = ("graph", "clock") if args.mode == "both" else (args.mode,)
    if schedule is None and "graph" in modes:
        if args.mode == "graph":
            raise CoreError(f"{path} is missing: solve writes it (unless --no-schedule)")
        modes = ("clock",)
        print(f"note: no {path}: by the clock only")
    summary = run_many(plan, sc.tasks, schedule, modes, runs=args.runs, seed=args.seed, max_delay_s=args.max_delay,
                       min_speed=args.min_speed, max_pause_s=args.max_pause, out_csv=os.path.join(args.dir,
                                                                                                 "execution.csv"))
    print(f"{args.dir}: {sc.name}, planned makespan {plan.makespan:.2f} s; {args.runs} runs per mode, seed "
          f"{args.seed}: delays 0-{args.max_delay:g} s, speed x{args.min_speed:g}-1, a pause of up to "
          f"{args.max_pause:g} s per arm")
    for mode in summary:
        print(mode.line())
    print("wrote execution.csv")
    return 0


def _cmd_draw(args) -> int:
    import yaml

    from core.io import authoring
    from core.io import scenario as S
    from core.io.stroke_sources import DEFAULT_FONT, strokes_from

    with open(S.resolve(args.on)) as f:
        data = yaml.safe_load(f)
    centre = tuple(args.centre) if args.centre else tuple(float(c) for c in authoring.table_box(data)[0])
    kind, source = (("text", args.text) if args.text is not None else ("svg", args.svg) if args.svg is not None
                    else ("centre" if args.centre_lines else "outline", args.picture))
    lines = strokes_from(kind, source, width_m=args.width, centre=centre, font=args.font or DEFAULT_FONT)
    if not args.keep_tasks:
        data["tasks"] = []
        data.pop("objects", None)
        data.pop("precedence", None)
    data = authoring.with_strokes(data, authoring.stroke_lines(data) + lines)
    if args.speed is not None:  # the short form has no options: every stroke written out in full
        data["tasks"] = data.get("tasks", []) + [
            {"type": "stroke", "name": f"stroke-{k}", "points": pts, "draw_speed": args.speed}
            for k, pts in enumerate(data.pop("strokes"))]
    if args.split is not None:
        data["split_strokes_m"] = args.split if args.split == "auto" else float(args.split)
    data["name"] = args.name or os.path.splitext(os.path.basename(args.out))[0]
    sc = S.from_dict(data)  # what is written loads
    with open(args.out, "w") as f:
        f.write(authoring.to_yaml(data))
    total = sum(t.length_m for t in sc.tasks if t.kind == "stroke")
    print(f"wrote {args.out}: {sum(t.kind == 'stroke' for t in sc.tasks)} strokes ({total:.2f} m of line) "
          f"for the {len(sc.scene.arms)} arms of {args.on}; next: python -m core solve {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m core", description="Multi-arm task allocation and space-time planning."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(func=_cmd_scenarios)
    p = sub.add_parser("check", help="load a scenario, solve IK for every task on every robot, check rest poses")
    p.add_argument("scenario", help="a built-in scenario name or the path of a scenario file")
    p.add_argument("--seed", type=int, default=0, help="seed of the IK restarts")
    p.add_argument("-v", "--verbose", action="store_true", help="also print why each unreachable pair is unreachable")
    p.add_argument("--clearance", type=float, default=None, metavar="MM",
                   help="the clearance goals and rest poses must keep [mm] (default: the scenario's, else 5)")
    p.set_defaults(func=_cmd_check)
    p = sub.add_parser("solve", help="find a low-makespan plan and write it to a directory")
    p.add_argument("scenario", help="a built-in scenario name or the path of a scenario file")
    p.add_argument("--method", choices=["descent", "greedy", "single-arm"], default="descent")
    p.add_argument("--time-limit", type=float, default=60.0,
                   help="the descent's whole wall-clock budget [s]: baselines, search, smoothing, verification "
                        "and files (what does not fit is skipped and said)")
    p.add_argument("--max-evaluations", type=int, default=None, help="evaluation budget (reproducible)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="processes evaluating sequences in parallel")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="evaluate sequences on Ray: alone, a local instance; 'auto' or HOST:PORT, an existing "
                        "cluster (`ray start --head`); --workers then counts actors (default: one per CPU)")
    p.add_argument("--out", default="result", help="output directory (default: ./result)")
    p.add_argument("--no-baselines", action="store_true", help="skip the greedy and single-arm baselines")
    p.add_argument("--no-smooth", action="store_true", help="keep the planned trajectories as they are (no smoothing)")
    p.add_argument("--no-shortcut", action="store_true",
                   help="keep the plan's motions and timing (no graph shortcutting after the search)")
    order = p.add_mutually_exclusive_group()
    order.add_argument("--free-order", action="store_true",
                       help="a pair of a sequence waits only for its arm's previous task and the scenario's "
                            "precedence, not for the pairs before it (the order then only says who is planned first); "
                            "the default with three arms or more")
    order.add_argument("--serial", action="store_true",
                       help="a pair finishes no earlier than the pairs before it (the paper's rule); the default "
                            "with one or two arms")
    p.add_argument("--pose-options", type=int, default=1, metavar="N",
                   help="goals kept per task and arm (other IK branches, other grasps; default 1): a pair the other "
                        "arms hold up is also planned to the others and the soonest kept")
    p.add_argument("--clearance", type=float, default=None, metavar="MM",
                   help="how far every arm keeps from the other arms, the obstacles and the objects, the tasks' own "
                        "contacts aside [mm] (default: the scenario's clearance_mm, else 5)")
    p.add_argument("--rate", type=float, default=100.0, help="rows per second of trajectories.csv (default 100; "
                   "a Panda's joint position interface takes 1000)")
    p.add_argument("--csv-columns", nargs="+", default=["position"], choices=["position", "velocity", "acceleration"],
                   help="what trajectories.csv holds per joint (default: position)")
    p.add_argument("--no-png", action="store_true", help="write makespan.html only")
    p.add_argument("--no-schedule", action="store_true", help="skip schedule.json (the plan graph)")
    p.add_argument("--no-ros2", action="store_true", help="skip ros2_bag/ (the plan as ROS 2 messages, MCAP)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_solve)
    p = sub.add_parser("draw", help="write a scenario whose tasks are strokes: text in a single-line font, an SVG's "
                                    "paths or a picture's lines, on the arms and table of a scenario")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--text", help="the text to write (a Hershey font)")
    what.add_argument("--svg", metavar="FILE", help="an SVG file whose paths and shapes to draw")
    what.add_argument("--picture", metavar="FILE", help="a picture whose dark shapes to draw (outlines)")
    p.add_argument("--centre-lines", action="store_true", help="with --picture: the shapes' centre lines instead")
    p.add_argument("--on", default="grid-2", help="the scenario whose arms and table to use (default grid-2)")
    p.add_argument("--keep-tasks", action="store_true", help="keep that scenario's dots (default: strokes only)")
    p.add_argument("--width", type=float, default=0.4, help="width of the drawing on the table [m] (default 0.4)")
    p.add_argument("--centre", type=float, nargs=2, metavar=("X", "Y"), help="its centre [m] (default: the table's)")
    p.add_argument("--font", default=None, help="Hershey font of --text (default futural)")
    p.add_argument("--speed", type=float, default=None, help="drawing speed [m/s] (default 0.1)")
    p.add_argument("--split", default=None, metavar="M|auto",
                   help="cut strokes longer than M metres into pieces any arm can draw ('auto': longer than the "
                        "drawing's length over twice the number of arms)")
    p.add_argument("--name", default=None, help="the scenario's name (default: the file's)")
    p.add_argument("--out", required=True, help="the scenario file to write (.yaml)")
    p.set_defaults(func=_cmd_draw)
    p = sub.add_parser("verify", help="re-run the independent verifier on a directory written by solve")
    p.add_argument("dir")
    p.add_argument("--resolution", type=float, default=0.005, help="time step of the check [s]")
    p.add_argument("--clearance", type=float, default=None, metavar="MM",
                   help="check for this clearance [mm] (default: the one the plan was made for)")
    p.set_defaults(func=_cmd_verify)
    p = sub.add_parser("execute", help="replay a result with each arm late, slower and paused: honouring the plan "
                                       "graph (schedule.json) and by the clock alone, every run checked")
    p.add_argument("dir")
    p.add_argument("--runs", type=int, default=20, help="perturbed runs per mode (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mode", choices=["graph", "clock", "both"], default="both")
    p.add_argument("--max-delay", type=float, default=1.0, help="start delays are uniform in 0..this [s]")
    p.add_argument("--min-speed", type=float, default=0.6, help="speed scales are uniform in this..1")
    p.add_argument("--max-pause", type=float, default=1.0, help="one pause per arm of up to this [s]")
    p.set_defaults(func=_cmd_execute)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\naborted: nothing more was written", file=sys.stderr)
        return INTERRUPTED_EXIT["SIGINT"]


if __name__ == "__main__":
    sys.exit(main())
