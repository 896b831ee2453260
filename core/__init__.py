"""Multi-arm task allocation and space-time planning: the library behind the app and CLI.

The front door:

    from core import SolveSettings, load, solve
    result = solve(load("grid-2"), SolveSettings(time_limit_s=30, out_dir="result"))
    result.makespan, result.verified, result.files

Data flows one way: scenario file -> Scene + Tasks -> IK goals -> search -> planner -> Plan
-> verifier -> files. The layers below (`core.model`, `core.collision`, `core.motion`,
`core.planning`, `core.search`, `core.verify`, `core.io`) are importable on their own.
"""
from core.api import CSV_COLUMNS, METHODS, SolveResult, SolveSettings, solve, write
from core.io.scenario import Scenario, builtin_names, load
from core.model.budget import Deadline, Stop
from core.model.errors import CoreError
from core.model.plan import Plan
from core.verify.verifier import VerificationReport, verify

__all__ = [
    "CSV_COLUMNS", "METHODS", "CoreError", "Deadline", "Plan", "Scenario", "SolveResult", "SolveSettings", "Stop",
    "VerificationReport", "builtin_names", "load", "solve", "verify", "write",
]
