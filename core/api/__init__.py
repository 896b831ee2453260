"""The product's front door: `solve(scenario, SolveSettings(...)) -> SolveResult`, and `write`
for the files of a result (`solve` writes them itself when the settings name a directory)."""
from core.api.files import write
from core.api.run import solve
from core.api.settings import CSV_COLUMNS, METHODS, SolveResult, SolveSettings

__all__ = ["CSV_COLUMNS", "METHODS", "SolveResult", "SolveSettings", "solve", "write"]
