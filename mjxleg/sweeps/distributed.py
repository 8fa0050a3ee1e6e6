"""Sweeps on a ``dask.distributed`` cluster: each chunk of variants is one task.

``mjxleg.sweep(..., client=client)`` sends chunks here.  A worker runs
:func:`mjxleg.sweeps.chunks.run_chunk`, the same function an in-process sweep runs, so the results do not
depend on where a chunk ran.  ``rollout.compiled_rollout`` is cached per process and Scenario,
so each worker process traces and compiles the rollout once and reuses it for every chunk it
gets.  Each task carries the client's cache folder (``None`` when its caches are off) and turns the
same caches on in the worker (:func:`mjxleg.enable_caches`), so a restarted worker skips the trace
and the XLA compile.  The workers return their rows to the client, which writes the chunk files:
workers need no shared file system, only mjxleg installed in the same versions.

Typical use::

    from mjxleg.sweeps import distributed
    with distributed.client_for(workers=2) as client:          # a LocalCluster, one thread per worker
        df = mjxleg.sweep(sc, grid, out_dir="out/s", client=client)
    with distributed.client_for(scheduler="tcp://host:8786") as client:   # a running cluster
        ...
"""

from __future__ import annotations

import contextlib
import itertools
from typing import Iterator, Mapping

import numpy as np

from mjxleg.errors import ParamError


def chunk_task(scenario, columns: Mapping[str, np.ndarray], base, chunk_size: int, start: int,
               cache_dir: str | None = None):
    """The dask task of one chunk: :func:`mjxleg.sweeps.chunks.run_chunk` in the worker process, with the
    client's persistent caches (``cache_dir``) turned on there first."""
    import jax

    from mjxleg.rollout import tracecache
    from mjxleg.sweeps import chunks

    if cache_dir and jax.config.jax_compilation_cache_dir != cache_dir:
        tracecache.enable_caches(cache_dir)
    return chunks.run_chunk(scenario, columns, base, chunk_size, start)


def map_chunks(client, scenario, cols: Mapping[str, np.ndarray], base, chunk_size: int, todo,
               window: int | None = None) -> Iterator:
    """Run ``todo`` chunks ``(ci, lo, hi)`` on the cluster; yield ``(ci, rows, histories)`` as they finish.

    At most ``window`` chunks are in flight at once (default: twice the cluster's threads, at
    least 4), so a sweep of millions of variants keeps the scheduler and the client small.  A
    task that raises re-raises here; the chunks already yielded are kept by the caller.
    """
    import jax
    from distributed import as_completed

    cache_dir = jax.config.jax_compilation_cache_dir or None

    if window is None:
        try:
            threads = sum(client.nthreads().values())
        except Exception:  # a scheduler without workers yet
            threads = 0
        window = max(4, 2 * threads)
    items = iter(todo)
    pending: dict = {}

    def submit(item):
        ci, lo, hi = item
        fut = client.submit(chunk_task, scenario, {k: v[lo:hi] for k, v in cols.items()}, base, chunk_size, lo,
                            cache_dir, pure=False, key=f"mjxleg-chunk-{ci:05d}-{_token()}")
        pending[fut] = ci
        return fut

    ac = as_completed([submit(it) for it in itertools.islice(items, window)])
    try:
        for fut in ac:
            ci = pending.pop(fut)
            df, hist = fut.result()
            fut.release()
            nxt = next(items, None)
            if nxt is not None:
                ac.add(submit(nxt))
            yield ci, df, hist
    finally:
        if pending:
            client.cancel(list(pending))


def _token() -> str:
    import uuid

    return uuid.uuid4().hex[:8]


@contextlib.contextmanager
def client_for(workers: int | None = None, scheduler: str | None = None, **cluster_kw):
    """A dask ``Client``: on a new ``LocalCluster`` of ``workers`` processes, or on ``scheduler``.

    Args:
      workers: start a ``LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)``.
      scheduler: the address of a running scheduler, e.g. ``"tcp://host:8786"``.
      **cluster_kw: passed to ``LocalCluster``.

    Yields:
      The client, or ``None`` when neither is given (run in this process).  The cluster it
      started is closed on exit.

    Raises:
      ParamError: both given, or ``workers < 1``.
    """
    if workers is not None and scheduler is not None:
        raise ParamError("give either workers (a local cluster) or scheduler (a running one), not both")
    if workers is None and scheduler is None:
        yield None
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParamError(f"workers must be an integer >= 1, got {workers!r}")
    kw = dict(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    kw.update(cluster_kw)
    with LocalCluster(**kw) as cluster, Client(cluster) as client:
        yield client


def _program_counts() -> dict:
    from mjxleg.rollout import tracecache

    return dict(tracecache.STATS)


def worker_program_counts(client) -> dict:
    """Programs each worker traced or loaded from the trace cache (address -> ``tracecache.STATS``)."""
    return client.run(_program_counts)
