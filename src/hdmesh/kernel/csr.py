"""Compressed sparse rows built by counting: the one prefix-sum step every table builder shares."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def counts_to_offsets(cnt):
    """Turn per-row counts ``cnt[1 .. n]`` (``cnt[0] == 0``) into CSR offsets in place.

    Returns a copy of the row starts ``cnt[:n]``, the write cursor of the filling pass.
    """
    for v in range(cnt.shape[0] - 1):
        cnt[v + 1] += cnt[v]
    return cnt[:-1].copy()
