"""One compiled job over the chunks of an index range, in threads.

The kernels that use this release the GIL (``@njit(nogil=True)``), so Python threads run their chunks on
all cores at once.  Threads rather than numba's ``parallel=True``: a ``prange`` thread team measured a loss
on this shared 2-core machine under load (its start and its waits cost more than a small layer's work),
while a pool of idle Python threads costs a few tens of microseconds a call.  Every caller's chunks write
disjoint parts of its output (or return their own), so the result is the same for any number of threads;
``NUMBA_NUM_THREADS=1`` (numba's own setting, read through :func:`numba.get_num_threads`) runs everything
serially.
"""

from __future__ import annotations

import os

import numpy as np

_POOL = {"pid": None, "pool": None, "workers": 0}


def workers_for(n: int, min_chunk: int) -> int:
    """How many chunks ``n`` items make: one per numba thread, each at least ``min_chunk`` items."""
    import numba

    return max(1, min(numba.get_num_threads(), int(n) // max(1, int(min_chunk))))


def chunk_bounds(n: int, parts: int) -> np.ndarray:
    """``parts + 1`` ascending bounds splitting ``range(n)`` into near-equal chunks."""
    return np.linspace(0, int(n), int(parts) + 1).astype(np.int64)


def _pool(workers: int):
    # one pool a process: a fork's child must not reuse its parent's pool, whose threads it does not have
    # (submitted work would wait forever), so the pool is remade where the process id changed
    from concurrent.futures import ThreadPoolExecutor

    if _POOL["pid"] != os.getpid() or _POOL["workers"] < workers:
        _POOL.update(pid=os.getpid(), pool=ThreadPoolExecutor(workers, thread_name_prefix="hdmesh"), workers=workers)
    return _POOL["pool"]


def map_ranges(job, n: int, min_chunk: int) -> list:
    """``[job(lo, hi) for each chunk]`` of ``range(n)``, chunks in order; in threads where ``n`` makes
    more than one chunk of at least ``min_chunk`` items (:func:`workers_for`), else one call."""
    parts = workers_for(n, min_chunk)
    if parts == 1:
        return [job(0, int(n))]
    b = chunk_bounds(n, parts)
    return run_all([(job, int(b[k]), int(b[k + 1])) for k in range(parts)])


def run_all(calls) -> list:
    """Each ``(fn, *args)`` of ``calls`` called, in threads (the first in this thread), results in order."""
    if len(calls) == 1:
        fn, *args = calls[0]
        return [fn(*args)]
    pool = _pool(len(calls) - 1)
    futures = [pool.submit(fn, *args) for fn, *args in calls[1:]]
    fn, *args = calls[0]
    first = fn(*args)
    return [first] + [f.result() for f in futures]
