"""Mapping picklable work items over any :class:`concurrent.futures.Executor`,
resuming from a journal (:mod:`underact.studies.journal`), with a progress
bar: the plumbing of the robustness battery, the sweeps and the tuner.

The executor is this process (:class:`SerialExecutor`), a local process pool
(:func:`local_executor`) or a cluster's, e.g.
``dask.distributed.Client(...).get_executor()``.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager

from .._progress import progress_bar
from ..exceptions import InputError
from .journal import Journal

__all__ = ["SerialExecutor", "local_executor", "executor_scope", "executor_from", "map_items"]


class SerialExecutor(Executor):
    """Runs each task in this process as it is submitted (the default for few tasks)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as err:  # KeyboardInterrupt propagates instead
            future.set_exception(err)
        return future


def local_executor(workers: int | None = None, preload: Sequence[str] = ()) -> ProcessPoolExecutor:
    """A process pool on this machine (default: one worker per core).

    Workers fork from a server that imported the modules ``preload`` once
    (no fork of a process with live threads, no import per worker).
    """
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(preload))
    return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=context)


@contextmanager
def executor_scope(executor: Executor | None, tasks: int, preload: Sequence[str] = ()) -> Iterator[Executor]:
    """``executor`` itself, or for None a local one sized to ``tasks``
    (serial below four tasks, where starting processes costs more than it
    saves), its workers preloading the modules ``preload``, shut down on exit."""
    if executor is not None:
        yield executor
        return
    workers = min(os.cpu_count() or 1, tasks)
    if tasks < 4 or workers < 2:
        yield SerialExecutor()
        return
    with _owned_pool(workers, preload) as pool:
        yield pool


@contextmanager
def _owned_pool(workers: int, preload: Sequence[str] = ()) -> Iterator[ProcessPoolExecutor]:
    pool = local_executor(workers, preload)
    try:
        yield pool
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


@contextmanager
def executor_from(workers: int | None = None, scheduler: str | None = None,
                  preload: Sequence[str] = ()) -> Iterator[Executor | None]:
    """The executor a command line asks for: a Dask cluster's at ``scheduler``
    (an address such as ``tcp://host:8786``; needs ``distributed``), a local
    pool of ``workers`` processes, or None (the default choice)."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise InputError("a Dask scheduler needs the distributed package "
                             "(pip install 'dask[distributed]')") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, ValueError, TimeoutError) as err:  # a bad address is a ValueError
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
        with client:
            yield client.get_executor()
    elif workers is not None:
        if workers < 1:
            raise InputError(f"--workers must be at least 1, got {workers}")
        with _owned_pool(workers, preload) as pool:
            yield pool
    else:
        yield None


def map_items(function: Callable, items: Sequence, executor: Executor | None = None,
              journal: Journal | None = None, progress: bool | None = None, desc: str = "items",
              preload: Sequence[str] = ()) -> list:
    """``function(item)`` for every item, in item order, through ``executor``.

    Each item has a distinct ``key``. Items already in ``journal`` are not
    run again; each finished one is written to it at once, so an
    interruption (Ctrl-C) loses only the items still running. ``progress``
    (default: when stderr is a terminal) shows a tqdm bar.
    ``executor=None`` picks a local one (:func:`executor_scope`), whose
    workers preload the modules ``preload``.
    """
    keys = [item.key for item in items]
    if len(set(keys)) != len(keys):
        raise InputError("work items need distinct keys")
    done = dict(journal.done) if journal is not None else {}
    todo = [i for i, key in enumerate(keys) if key not in done]
    with executor_scope(executor, len(todo), preload) as pool, progress_bar(len(items), len(items) - len(todo),
                                                                    progress, desc) as bar:
        for i, result in _completed(pool, function, items, todo):
            done[keys[i]] = result
            if journal is not None:
                journal.record(keys[i], result)
            bar.update(1)
    return [done[key] for key in keys]


def _completed(pool: Executor, function: Callable, items: Sequence, todo: list[int]):
    """(index, result) as tasks finish, with a bounded number in flight so
    results reach the journal early; pending tasks are cancelled on any error."""
    window = _window(pool, len(todo))
    queue = iter(todo)
    running: dict[Future, int] = {}
    try:
        while True:
            for i in queue:
                running[pool.submit(function, items[i])] = i
                if len(running) >= window:
                    break
            if not running:
                return
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                yield running.pop(future), future.result()
    finally:
        for future in running:
            future.cancel()


def _window(pool: Executor, tasks: int) -> int:
    if isinstance(pool, SerialExecutor):
        return 1
    workers = getattr(pool, "_max_workers", None)
    # a cluster's executor schedules everything itself
    return 2 * workers if isinstance(workers, int) else max(tasks, 1)
