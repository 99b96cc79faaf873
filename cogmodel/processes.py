"""Independent pieces of work spread over processes (the analysis's fits, the report's figures).

The predictions have joblib (its processes import cogmodel afresh, which a minute-long problem
amortises). The analysis's pieces take a fraction of a second each, and a fresh process would
spend about 2 s importing statsmodels, scipy and matplotlib first, a fifth of a warm
``cogmodel reproduce``: on Linux the processes are therefore forked, and start with the imports
and the inputs already in memory; elsewhere they are spawned (the inputs pickled once per
process). A piece computes the same in any process, so results do not depend on the count.
:func:`cached_or_computed` puts a disk cache in front: only the pieces it lacks are computed.
"""

from __future__ import annotations

import gc
import multiprocessing
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

import joblib
from tqdm.auto import tqdm

from cogmodel.cache import Cache

K = TypeVar("K")
W = TypeVar("W")
R = TypeVar("R")

#: What the worker processes of :func:`in_processes` share: the function and its first argument.
_SHARED: tuple[Callable[[Any, Any], Any], Any] | None = None


def _start(fn: Callable[[Any, Any], Any], shared: Any) -> None:
    global _SHARED
    _SHARED = (fn, shared)
    # what a forked process inherited is not garbage: the collector need not visit it (nor copy
    # the pages it would touch)
    gc.freeze()


def _run(item: Any) -> tuple[Any, Any]:
    fn, shared = _SHARED
    return item, fn(shared, item)


def in_processes(
    fn: Callable[[Any, K], R], shared: Any, items: Sequence[K], n_jobs: int
) -> Iterator[tuple[K, R]]:
    """``(item, fn(shared, item))`` for each item, in the order they finish, in up to ``n_jobs``
    processes (-1: one per core) that start on the call, so the caller can do other work before
    reading the results; with one process (or a single item) each is computed here, in order, as
    it is read. ``fn`` must be a module-level function (a spawned process imports it by name);
    the items go to the processes in the order given, so put the longest first."""
    workers = min(joblib.effective_n_jobs(n_jobs), len(items))
    if workers <= 1:
        return ((item, fn(shared, item)) for item in items)
    context = multiprocessing.get_context("fork" if sys.platform == "linux" else None)
    pool = ProcessPoolExecutor(workers, context, _start, (fn, shared))
    return _finished(pool, [pool.submit(_run, item) for item in items])


def _finished(pool: ProcessPoolExecutor, futures: list[Future]) -> Iterator[tuple[Any, Any]]:
    try:
        for done in as_completed(futures):
            yield done.result()
    finally:  # after an error (or when the caller stops reading) the rest is not computed
        pool.shutdown(cancel_futures=True)


def cached_or_computed(
    fn: Callable[[Any, W], R],
    shared: Any,
    work: Mapping[K, W],
    *,
    cache: Cache | None = None,
    cache_keys: Mapping[K, str] | None = None,
    size: Callable[[K], float] | None = None,
    n_jobs: int = 1,
    desc: str = "",
    progress: bool = False,
) -> dict[K, R]:
    """``fn(shared, work[k])`` for every key of ``work``, in its order: taken from ``cache``
    where it holds the entry ``cache_keys[k]`` (keys without one are always computed), the rest
    computed in up to ``n_jobs`` processes (:func:`in_processes`), the largest ``size`` first
    (fewer idle processes at the end), each stored here as it arrives."""
    cached = cache_keys if cache is not None and cache.enabled and cache_keys else {}
    results: dict[K, R] = {}
    for key, cache_key in cached.items():
        found, value = cache.lookup(cache_key)
        if found:
            results[key] = value
    todo = [k for k in work if k not in results]
    if size is not None:
        todo.sort(key=lambda k: -size(k))
    pieces = (fn, shared, [work[k] for k in todo])
    done = in_processes(_piece, pieces, range(len(todo)), n_jobs)
    for i, value in tqdm(done, total=len(todo), desc=desc, disable=not progress):
        results[todo[i]] = value
        if todo[i] in cached:
            cache.store(cached[todo[i]], value)
    return {k: results[k] for k in work}


def _piece(pieces: tuple[Callable[[Any, Any], Any], Any, Sequence[Any]], i: int) -> Any:
    fn, shared, work = pieces
    return fn(shared, work[i])
