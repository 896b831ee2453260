"""Sequence evaluations on a Ray cluster, for when one machine's cores are not enough.

The problem goes to the cluster once (`ray.put`); each worker is an actor holding it and its
own prefix cache, so only sequences and evaluations travel; the static paths they plan go to
one store actor that all of them read (`StaticPaths.share`), so each is planned once. An
evaluation depends only on the problem, the sequence and the bound (every pair draws its
random stream from the seed and its prefix), so which actor evaluates what changes nothing:
the search gets the same results as serially, in the same order. Ray is an optional extra
(`requirements-cluster.txt`); it is imported only when asked for.
"""
from __future__ import annotations

import os
import socket

from core.model.errors import CoreError
from core.search.sequence import CachedEvaluator, Evaluation, Problem

LOCAL = "local"
"""`address` that starts a private Ray instance on this machine (and stops it afterwards)."""


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A HOST:PORT head that does not answer is an error at once (Ray itself would retry for
    minutes); 'auto' and other forms are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host.removeprefix("ray://") or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise CoreError(f"cannot reach the Ray cluster at '{address}': {exc} (is `ray start --head` running "
                        "there, and is that its port?)") from None


def connect(address: str | None = LOCAL, num_cpus: int | None = None) -> bool:
    """Join the Ray cluster at `address` (see `RayPool`), or start a private instance with
    `num_cpus` CPUs (None: this machine's) for `LOCAL`; True when this call started Ray (and
    its caller should shut it down). Errors name the address, at once."""
    try:
        import ray
    except ImportError:
        raise CoreError("--ray needs Ray: install it with `bash scripts/setup.sh cluster` "
                        "(requirements-cluster.txt)") from None
    if ray.is_initialized():
        return False
    local = address in (None, LOCAL)
    if not local:
        _check_reachable(address)
    try:
        if local:
            ray.init(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False, logging_level="ERROR",
                     log_to_driver=False)
        else:
            ray.init(address=address, logging_level="ERROR", log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise CoreError(f"cannot reach the Ray cluster at '{address}': {exc}") from None
    return True


class RayPool:
    """Evaluates batches of sequences on Ray actors, results in the order asked.

    Args:
        address: `LOCAL` (or None) starts a Ray instance here with `workers` CPUs; anything
            else is passed to `ray.init(address=...)`: 'auto' for the cluster this machine
            belongs to (started with `ray start --head`), or 'HOST:PORT' of its head.
        workers: actors to start; None: one per CPU the cluster offers.
    """

    def __init__(self, problem: Problem, *, address: str | None = LOCAL, workers: int | None = None):
        self._started = connect(address, workers)
        import ray

        self._ray = ray
        self._n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._ref = ray.put(problem)
        self._store = ray.remote(num_cpus=0)(_PathStore).remote()
        self._actors: list = []
        self._submitted = 0
        self.reset()

    @property
    def size(self) -> int:
        return len(self._actors)

    def map(self, items: list[tuple]) -> list[tuple[Evaluation, int, int]]:
        """(evaluation, cache hits, cache lookups) per (sequence, bound[, upto]), in order."""
        futures = [self._actors[k % len(self._actors)].evaluate.remote(*item) for k, item in enumerate(items)]
        return self._ray.get(futures)

    def submit(self, item: tuple) -> _Future:
        """On the actors in turn (each runs its calls in the order they came)."""
        self._submitted += 1
        return _Future(self._ray, self._actors[(self._submitted - 1) % len(self._actors)].evaluate.remote(*item))

    def reset(self) -> None:
        """New actors (the path store kept): what the old ones were running is dropped."""
        for a in self._actors:
            self._ray.kill(a)
        actor = self._ray.remote(num_cpus=1)(_SharingEvaluator)
        self._actors = [actor.remote(self._ref, self._store) for _ in range(self._n)]

    def close(self) -> None:
        for a in self._actors + [self._store]:
            self._ray.kill(a)
        self._actors = []
        if self._started:
            self._ray.shutdown()


class _Future:
    def __init__(self, ray, ref):
        self._ray, self._ref = ray, ref

    def get(self, timeout=None):
        try:
            return self._ray.get(self._ref, timeout=timeout)
        except self._ray.exceptions.GetTimeoutError:
            return None


class _PathStore:
    """The actors' shared static paths (a Ray actor): what `StaticPaths.share` reads and adds to."""

    def __init__(self):
        self._d: dict = {}

    def get(self, key):
        return self._d.get(key)

    def put(self, key, value) -> None:
        self._d[key] = value


class _StoreView:
    """`StaticPaths.share`'s mapping over a `_PathStore` actor: a lookup waits for its answer
    (a millisecond against the tenths of a second a path takes to plan), an addition does not."""

    def __init__(self, store):
        self._store = store

    def get(self, key):
        import ray

        return ray.get(self._store.get.remote(key))

    def __setitem__(self, key, value) -> None:
        self._store.put.remote(key, value)


class _SharingEvaluator(CachedEvaluator):
    """A worker actor: the problem, its own prefix cache, static paths shared with the others
    (each path depends only on its query, so sharing changes no plan)."""

    def __init__(self, problem: Problem, store):
        problem.paths.share(_StoreView(store))
        super().__init__(problem)
