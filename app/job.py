"""A search running in a background thread, for the app to poll and stop.

The app holds no planning logic: this only runs `core.solve` with the sidebar's
`SolveSettings`, keeps its anytime log as it comes, and turns failures into a readable
message instead of a traceback.
"""
from __future__ import annotations

import tempfile
import threading
import time
from dataclasses import dataclass, field, replace

from core import SolveResult, SolveSettings, solve
from core.io.scenario import Scenario
from core.model.budget import Stop
from core.model.errors import CoreError
from core.search.descent import Progress


@dataclass
class Job:
    scenario: Scenario
    settings: SolveSettings
    """As the sidebar set them; the files go to a fresh temporary directory."""
    log: list[Progress] = field(default_factory=list)
    result: SolveResult | None = None
    error: str = ""
    started: float = field(default_factory=time.time)
    _stop: Stop = field(default_factory=Stop)
    _thread: threading.Thread | None = None

    @property
    def method(self) -> str:
        return self.settings.method

    @property
    def time_limit_s(self) -> float:
        return self.settings.time_limit_s

    def start(self) -> Job:
        self._thread = threading.Thread(target=self._run, name="search", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        settings = replace(self.settings, out_dir=tempfile.mkdtemp(prefix="result-"), png=False)
        try:
            self.result = solve(self.scenario, settings, stop=self._stop, callback=self.log.append)
        except CoreError as exc:
            self.error = str(exc)
        except Exception as exc:  # the page shows a message, never a traceback
            self.error = f"the search failed unexpectedly: {type(exc).__name__}: {exc}"

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        """End the search after the evaluation under way; the best plan so far is kept."""
        self._stop.set("stopped")

    def wait(self, timeout_s: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout_s)
