"""A search running in a background thread, for the app to poll and stop.

The app holds no planning logic: this only runs `core.solve.solve`, keeps its anytime log as
it comes, and turns failures into a readable message instead of a traceback.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from core.io.scenario import Scenario
from core.model.errors import CoreError
from core.search.descent import Progress, Search
from core.solve import SolveResult, solve


@dataclass
class Job:
    scenario: Scenario
    method: str
    time_limit_s: float
    seed: int
    workers: int = 1
    serial: bool = True
    """The paper's rule: each pair finishes no earlier than the one before (`Problem.serial`)."""
    pose_options: int = 1
    """Goals kept per task and arm (`Problem.pose_options`)."""
    clearance_m: float | None = None
    """How far the arms keep from everything (None: the scenario's, else the default)."""
    log: list[Progress] = field(default_factory=list)
    result: SolveResult | None = None
    error: str = ""
    started: float = field(default_factory=time.time)
    _search: Search | None = None
    _thread: threading.Thread | None = None
    _stop: bool = False

    def start(self) -> Job:
        self._thread = threading.Thread(target=self._run, name="search", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        def hook(search: Search) -> None:
            self._search = search
            if self._stop:
                search.stop()

        try:
            self.result = solve(self.scenario, method=self.method, time_limit_s=self.time_limit_s, seed=self.seed,
                                workers=self.workers, callback=self.log.append, search_hook=hook,
                                serial=self.serial, pose_options=self.pose_options, clearance_m=self.clearance_m)
        except CoreError as exc:
            self.error = str(exc)
        except Exception as exc:  # the page shows a message, never a traceback
            self.error = f"the search failed unexpectedly: {type(exc).__name__}: {exc}"

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        """End the search after the evaluation under way; the best plan so far is kept."""
        self._stop = True
        if self._search is not None:
            self._search.stop()

    def wait(self, timeout_s: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout_s)
