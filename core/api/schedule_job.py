"""The plan graph of a finished plan built in a forked process, while the result's other
files are written and trajectories.csv is verified in this one: after the search the
machine's other cores are idle, and the graph costs about what the CSV's verification does
(bin-2: 1.2-1.8 s each), so the files are done in the time of the longer of the two."""
from __future__ import annotations

import multiprocessing as mp
import time

from core.execution.graph import build_schedule
from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.schedule import Schedule


class ScheduleJob:
    """`build_schedule(plan, clearance_m, precedence)` under way in a child process from
    construction; `result` waits for it. Where no process can be forked, or the child dies,
    the graph is built in this process instead (the same graph: it depends on the plan only)."""

    def __init__(self, plan: Plan, clearance_m: float, precedence: tuple[tuple[str, str], ...] = ()):
        self._args = (plan, clearance_m, precedence)
        self._proc = self._recv = None
        try:
            ctx = mp.get_context("fork")
            self._recv, send = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_build_and_send, args=(send, *self._args))
            self._proc.start()
            send.close()
        except (OSError, ValueError):  # no fork here: `result` builds it
            self._proc = self._recv = None

    def result(self) -> tuple[Schedule | None, str, float]:
        """(the graph or None, why there is none ('' with a graph), seconds it took to build)."""
        got = None
        if self._recv is not None:
            try:
                got = self._recv.recv()
            except (EOFError, OSError):  # the child died: build it here
                got = None
            finally:
                self.cancel()
        if got is None:
            got = _build(*self._args)
        return got

    def cancel(self) -> None:
        """End the child if it is still running (a failed write), and let it go."""
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.terminate()
            self._proc.join()
            self._recv.close()
            self._proc = self._recv = None


def _build(plan, clearance_m, precedence) -> tuple[Schedule | None, str, float]:
    clock = time.perf_counter()
    try:
        return build_schedule(plan, clearance_m, precedence), "", time.perf_counter() - clock
    except CoreError as exc:
        return None, str(exc), time.perf_counter() - clock


def _build_and_send(send, plan, clearance_m, precedence) -> None:
    try:
        send.send(_build(plan, clearance_m, precedence))
    finally:
        send.close()
