"""CPU backend: chunks of grasps over a process pool ('spawn'), or in-process for ``workers=1``."""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing as mp
import os
import sys
from collections.abc import Callable

import numpy as np

from . import _cpu_worker

Progress = Callable[[int, int], None]


def _call(task):
    fn, job, batch, kwargs = task
    return getattr(_cpu_worker, fn)(job, batch, **kwargs)


_POOL: list = []  # [(workers, pool)]: kept between calls, so a loop of evaluations starts processes once


@contextlib.contextmanager
def _main_hidden():
    """Workers need nothing from ``__main__``: hide its file so 'spawn' does not re-run a script that
    lacks an ``if __name__ == "__main__"`` guard."""
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    if main is not None:
        main.__dict__.pop("__file__", None)
        main.__spec__ = None
    try:
        yield
    finally:
        if main is not None:
            main.__dict__.update(saved)


def _pool(workers: int):
    if _POOL and _POOL[0][0] == workers:
        return _POOL[0][1]
    shutdown_pool()
    with _main_hidden():
        pool = mp.get_context("spawn").Pool(workers)
    _POOL.append((workers, pool))
    return pool


@atexit.register
def shutdown_pool() -> None:
    """Stop the worker processes (they are also stopped at exit)."""
    while _POOL:
        _, pool = _POOL.pop()
        pool.terminate()
        pool.join()


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_tasks(tasks: list[tuple[str, object, object, dict]], *, workers: int | None = None, chunk_size: int | None = None,
              progress: Progress | None = None) -> list[dict[str, np.ndarray]]:
    """Run ``(function, job, batch, kwargs)`` tasks of :mod:`_cpu_worker`, split into chunks of grasps.

    Returns:
        One dict of arrays per task, rows in the batch's order.
    """
    workers = default_workers() if workers is None else max(1, int(workers))
    total = sum(len(b) for _, _, b, _ in tasks)
    if chunk_size is None:
        chunk_size = max(1, min(64, -(-total // (4 * workers)))) if total else 1
    chunks, owner = [], []
    for t, (fn, job, batch, kw) in enumerate(tasks):
        for s in range(0, len(batch), chunk_size):
            chunks.append((fn, job, batch.take(np.arange(s, min(s + chunk_size, len(batch)))), kw))
            owner.append(t)
    done, parts = 0, [[] for _ in tasks]
    if progress:
        progress(0, total)

    def collect(k, res):
        nonlocal done
        parts[owner[k]].append(res)
        done += len(chunks[k][2])
        if progress:
            progress(done, total)

    if workers == 1 or len(chunks) <= 1:
        for k, c in enumerate(chunks):
            collect(k, _call(c))
    else:
        try:
            for k, res in enumerate(_pool(workers).imap(_call, chunks)):
                collect(k, res)
        except BaseException:
            shutdown_pool()  # a failed or interrupted run leaves no busy workers behind
            raise
    out = []
    for t, (_, _, batch, _) in enumerate(tasks):
        if parts[t]:
            out.append({k: np.concatenate([p[k] for p in parts[t]]) for k in parts[t][0]})
        else:
            out.append(None)
    return out
