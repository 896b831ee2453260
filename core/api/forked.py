"""Work on a finished plan done in a forked process while this one goes on: after the
search the machine's other cores are idle. The plan graph builds while trajectories.csv is
written and verified (bin-2: 1.2-1.8 s each), and the chosen plan is verified while it is
smoothed (the smoothed plan is kept only if the plan it came from passes too)."""
from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class Forked(Generic[T]):
    """`fn(*args)` under way in a forked child from construction; `result` waits for it and
    returns its value or raises what it raised. Where no process can be forked, or the child
    dies or its answer does not pickle, `result` calls `fn(*args)` here (the same answer: the
    work depends on its arguments only)."""

    def __init__(self, fn: Callable[..., T], *args):
        self._fn, self._args = fn, args
        self._proc = self._recv = None
        try:
            ctx = mp.get_context("fork")
            self._recv, send = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_run_and_send, args=(send, fn, args))
            self._proc.start()
            send.close()
        except (OSError, ValueError):  # no fork here: `result` does the work
            self._proc = self._recv = None

    def result(self) -> T:
        got = None
        if self._recv is not None:
            try:
                got = self._recv.recv()
            except (EOFError, OSError):  # the child died
                got = None
            finally:
                self.cancel()
        if got is None:
            return self._fn(*self._args)
        kind, value = got
        if kind == "raised":
            raise value
        return value

    def cancel(self) -> None:
        """End the child if it is still running (the caller failed), and let it go."""
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.terminate()
            self._proc.join()
            self._recv.close()
            self._proc = self._recv = None


def _run_and_send(send, fn, args) -> None:
    try:
        try:
            out = ("value", fn(*args))
        except Exception as exc:  # noqa: BLE001 - re-raised in the parent
            out = ("raised", exc)
        send.send(out)
    except Exception:  # noqa: BLE001 - an answer that does not pickle: the parent does the work
        pass
    finally:
        send.close()
