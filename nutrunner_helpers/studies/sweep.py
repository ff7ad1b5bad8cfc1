"""Many independent runs through any ``concurrent.futures.Executor``.

A sweep (the capability study's tightenings, the work shift's states of
charge) is a list of items and one function of an item.  :func:`map_runs`
runs it in this process, or through an executor: a process pool
(:func:`process_pool`), a thread pool, or a ``dask.distributed`` client's
``client.get_executor()``, unchanged.  The results come back in the order of
the items, whatever order the tasks finish in, so a sweep's numbers do not
depend on where it ran.

For other processes the function and each item must pickle: the workbook's
parameter objects do (:mod:`nutrunner_helpers.loading.parameters`).
"""
from __future__ import annotations

import multiprocessing
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterable

__all__ = ["Executor", "map_runs", "process_pool"]


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes, forked where the platform forks (fast to start), else its default.

    Parameters
    ----------
    workers : int
        Number of processes, at least 1.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        To be used as a context manager (``with process_pool(2) as pool:``).
    """
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork") if "fork" in methods else None
    return ProcessPoolExecutor(workers, mp_context=context)


def _call(fn: Callable, item: Any) -> Any:
    return fn(item)


def map_runs(fn: Callable[[Any], Any], items: Iterable, executor: Executor | None = None,
             progress: Callable[[int], None] | None = None) -> list:
    """``[fn(item) for item in items]``, in this process or one task per item through ``executor``.

    Parameters
    ----------
    fn : callable
        One run, ``fn(item)``; it must pickle when the executor's workers are other processes.
    items : iterable
        The inputs of the runs.
    executor : concurrent.futures.Executor, optional
        Where the runs go (default ``None``: this process, in order).  The
        caller owns it; it is not shut down here.
    progress : callable, optional
        ``progress(1)`` after each run done, in the order they finish.

    Returns
    -------
    list
        The results in the order of ``items``.

    Raises
    ------
    Exception
        The first run's exception (in the order the runs finish), as the executor re-raises it.
    """
    items = list(items)
    if executor is None:
        out = []
        for item in items:
            out.append(fn(item))
            if progress is not None:
                progress(1)
        return out
    results: list = [None] * len(items)
    futures = {executor.submit(_call, fn, item): k for k, item in enumerate(items)}
    try:
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            if progress is not None:
                progress(1)
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    return results
