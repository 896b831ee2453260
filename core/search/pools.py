"""Where a search's candidate sequences are evaluated in parallel: worker processes on this
machine or actors on a Ray cluster, behind one protocol. Either way every evaluation is the
same function of its sequence, so the results do not depend on the pool."""
from __future__ import annotations

import multiprocessing as mp
import multiprocessing.pool
import os
import signal
from multiprocessing.managers import SyncManager
from typing import Protocol

from core.search.sequence import CachedEvaluator, Evaluation, PrefixTable, Problem


class Pending(Protocol):
    def get(self, timeout: float | None = None) -> tuple[Evaluation, int, int] | None:
        """The submitted item's result once it is back, waiting at most `timeout` seconds
        (None: as long as it takes); None if it is not back by then."""


class Pool(Protocol):
    def map(self, items: list[tuple]) -> list[tuple[Evaluation, int, int]]:
        """`CachedEvaluator.evaluate(*item)` for every item, in order: (evaluation, cache
        hits, cache lookups)."""

    def submit(self, item: tuple) -> Pending:
        """Start `CachedEvaluator.evaluate(*item)` on the next free worker and return at
        once (items run in the order submitted, before any later `map`)."""

    def reset(self) -> None:
        """Drop whatever the workers are doing: new workers, the shared static paths kept."""

    def close(self) -> None: ...


_WORKER: dict = {}

SHARED_PREFIXES = 1000
"""Prefixes the workers share, at most (the least recently used dropped): a bin-2 prefix's
plan weighs up to about 0.3 MB."""


class _Manager(SyncManager):
    pass


_Manager.register("PrefixTable", PrefixTable)


def _detach() -> None:
    """Out of the terminal's process group: Ctrl-C (SIGINT to the whole group) and a SIGTERM
    to the group reach only the main process, which stops the search and keeps its best; the
    pool still ends its workers (and the manager) when the search is done."""
    os.setpgrp()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the caller's handler, inherited by fork


def _init_worker(problem: Problem, paths_store=None, prefixes=None) -> None:
    _detach()
    if paths_store is not None:
        problem.paths.share(paths_store)
    _WORKER["evaluator"] = CachedEvaluator(problem)
    if prefixes is not None:
        _WORKER["evaluator"].cache.share(prefixes)


def _evaluate_in_worker(args):
    return _WORKER["evaluator"].evaluate(*args)


class ProcessPool:
    """Worker processes on this machine (forked, so the problem is not pickled). The workers
    share their static paths through a manager process (`StaticPaths.share`): each one
    planned by one worker only; and the plans of their costly prefixes (`PrefixCache.share`):
    a neighbour goes to whichever worker is free, not to the one that planned its prefix."""

    def __init__(self, problem: Problem, workers: int):
        self._ctx = mp.get_context("fork")
        self._manager = _Manager(ctx=self._ctx)
        self._manager.start(initializer=_detach)
        self._workers, self._problem = workers, problem
        self._paths, self._prefixes = self._manager.dict(), self._manager.PrefixTable(SHARED_PREFIXES)
        problem.paths.share(self._paths)  # this process's paths (the estimate table's) go there too
        self._pool = self._start()

    def _start(self):
        return self._ctx.Pool(self._workers, initializer=_init_worker,
                              initargs=(self._problem, self._paths, self._prefixes))

    def map(self, items):
        return self._pool.map(_evaluate_in_worker, items, chunksize=1)

    def submit(self, item) -> Pending:
        return _Async(self._pool.apply_async(_evaluate_in_worker, (item,)))

    def reset(self) -> None:
        self._pool.terminate()
        self._pool = self._start()

    def close(self) -> None:
        self._pool.terminate()
        self._problem.paths.share(None)  # the store goes with the manager
        self._manager.shutdown()


class _Async:
    def __init__(self, res: mp.pool.AsyncResult):
        self._res = res

    def get(self, timeout=None):
        try:
            return self._res.get(timeout)
        except mp.TimeoutError:
            return None


def make_pool(problem: Problem, *, workers: int, ray_address: str | None = None) -> Pool | None:
    """Ray actors when `ray_address` is given (`core.search.ray_pool`; `workers` 1 there
    means one per CPU of the cluster), else `workers` processes; None: evaluate in this
    process."""
    if ray_address is not None:
        from core.search.ray_pool import RayPool

        return RayPool(problem, address=ray_address, workers=workers if workers > 1 else None)
    return ProcessPool(problem, workers) if workers > 1 else None
