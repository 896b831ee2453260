"""`python -m core`: the command-line entry. Errors print one line and exit non-zero."""
from __future__ import annotations

import argparse
import sys

from .errors import CoreError


def _cmd_scenarios(args) -> int:
    from . import scenario as S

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
    from . import scenario as S
    from .reachability import analyse, format_table

    sc = S.load(args.scenario)
    print(f"scenario {sc.name}: {len(sc.scene.arms)} robots, {len(sc.tasks)} tasks ({sc.source})")
    result = analyse(sc, seed=args.seed)
    print(format_table(sc, result))
    status = 0
    unreachable = result.unreachable_tasks(len(sc.tasks))
    for t in unreachable:
        why = "; ".join(f"{sc.scene.arms[a].name}: {result.reasons[(t, a)]}" for a in range(len(sc.scene.arms)))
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
        print(f"ok: every task reachable ({reach} of {len(sc.tasks) * len(sc.scene.arms)} task-robot pairs); rest poses clear")
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m core", description="Multi-arm task allocation and space-time planning.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(func=_cmd_scenarios)
    p = sub.add_parser("check", help="load a scenario, solve IK for every task on every robot, check rest poses")
    p.add_argument("scenario", help="a built-in scenario name or the path of a scenario file")
    p.add_argument("--seed", type=int, default=0, help="seed of the IK restarts")
    p.add_argument("-v", "--verbose", action="store_true", help="also print why each unreachable pair is unreachable")
    p.set_defaults(func=_cmd_check)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
