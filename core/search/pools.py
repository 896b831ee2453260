"""Where a search's candidate sequences are evaluated in parallel: worker processes on this
machine or actors on a Ray cluster, behind one protocol. Either way every evaluation is the
same function of its sequence, so the results do not depend on the pool."""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
from multiprocessing.managers import SyncManager
from typing import Protocol

from core.search.sequence import CachedEvaluator, Evaluation, Problem


class Pool(Protocol):
    def map(self, items: list[tuple]) -> list[tuple[Evaluation, int, int]]:
        """`CachedEvaluator.evaluate(*item)` for every item, in order: (evaluation, cache
        hits, cache lookups)."""

    def close(self) -> None: ...


_WORKER: dict = {}


def _detach() -> None:
    """Out of the terminal's process group: Ctrl-C (SIGINT to the whole group) and a SIGTERM
    to the group reach only the main process, which stops the search and keeps its best; the
    pool still ends its workers (and the manager) when the search is done."""
    os.setpgrp()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the caller's handler, inherited by fork


def _init_worker(problem: Problem, paths_store=None) -> None:
    _detach()
    if paths_store is not None:
        problem.paths.share(paths_store)
    _WORKER["evaluator"] = CachedEvaluator(problem)


def _evaluate_in_worker(args):
    return _WORKER["evaluator"].evaluate(*args)


class ProcessPool:
    """Worker processes on this machine (forked, so the problem is not pickled). The workers
    share their static paths through a manager process (`StaticPaths.share`): each one
    planned by one worker only."""

    def __init__(self, problem: Problem, workers: int):
        ctx = mp.get_context("fork")
        self._manager = SyncManager(ctx=ctx)
        self._manager.start(initializer=_detach)
        store = self._manager.dict()
        self._pool = ctx.Pool(workers, initializer=_init_worker, initargs=(problem, store))

    def map(self, items):
        return self._pool.map(_evaluate_in_worker, items)

    def close(self) -> None:
        self._pool.terminate()
        self._manager.shutdown()


def make_pool(problem: Problem, *, workers: int, ray_address: str | None = None) -> Pool | None:
    """Ray actors when `ray_address` is given (`core.search.ray_pool`; `workers` 1 there
    means one per CPU of the cluster), else `workers` processes; None: evaluate in this
    process."""
    if ray_address is not None:
        from core.search.ray_pool import RayPool

        return RayPool(problem, address=ray_address, workers=workers if workers > 1 else None)
    return ProcessPool(problem, workers) if workers > 1 else None
