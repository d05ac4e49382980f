"""Which vertices one 3D simplification step removes (paper section 3.1; the 2D rules of sections 2.2-2.3).

1. **Boundary vertices**, the 3D form of the sequential chord test: a boundary vertex is removable when
   its distance to the average plane of its boundary neighbours (:func:`boundary_distances`) is below
   ``Dmax`` (world units; the distances are scaled from the integer frame by the frame's scale before
   the comparison).  Removable ones are taken smallest distance first (ties by position), each taken
   one marking its neighbours.
2. **Interior vertices** by IP (eq. 4), smallest first (ties by position), each marking its neighbours.

``fraction`` (the paper's "a certain percentage", ``--remove``) caps the step at
:func:`removal_target` ``= floor(fraction * n + 1/2)`` of the level's ``n`` nodes: the boundary pass
takes at most that many, the interior pass the rest, so a step removes exactly that many unless the
independence rule runs out of candidates first (then fewer: every candidate is marked).  In 2D the
boundary pass is not capped (the chord walk is sequential); in 3D the boundary candidates are a list
like the interior ones, and capping both is what makes the count exact.  Without ``fraction`` (the
default) every independent candidate goes, as before.
"""

from __future__ import annotations

import math

import numpy as np

from hdmesh.errors import OptionError
from hdmesh.geometry.topology3d import boundary_faces

__all__ = ["boundary_distances", "greedy_independent_3d", "dmax_schedule", "removal_target", "remove_schedule",
           "choose_removed", "DEFAULT_DMAX_FRACTION", "DEFAULT_DMAX_GROWTH"]

#: default Dmax of level 1, as a fraction of the mean boundary edge length of level 0
DEFAULT_DMAX_FRACTION = 0.1
DEFAULT_DMAX_GROWTH = 1.5


def greedy_independent_3d(order, indptr, indices, marked, limit: int = -1):
    """Take vertices in ``order`` unless marked; each taken one marks itself and its neighbours;
    at most ``limit`` (-1: no limit)."""
    from hdmesh.geometry.independent import greedy_independent

    eligible = np.ones(len(marked), dtype=np.bool_)
    return greedy_independent(np.ascontiguousarray(order, np.int64), eligible, indptr, indices, marked, int(limit))


def boundary_distances(points, kept, n: int, *, neighbors=None) -> np.ndarray:
    """Distance of each boundary vertex to the average plane of its boundary neighbours.

    (n,) float64 in the units of ``points``; ``inf`` for non-boundary vertices
    and where the plane is undefined (zero normal).
    """
    p = np.asarray(points, dtype=np.float64)
    f = boundary_faces(kept, neighbors=neighbors)
    dist = np.full(n, np.inf)
    if len(f) == 0:
        return dist
    from hdmesh.tetra3d.kernels import boundary_plane_sums

    # area-weighted normal sums and the boundary neighbours' count and coordinate sums, per vertex
    normal, cnt, cen = boundary_plane_sums(np.ascontiguousarray(p), np.ascontiguousarray(f, dtype=np.int64), n)
    has = cnt > 0
    cen[has] /= cnt[has, None]
    norm = np.linalg.norm(normal, axis=1)
    ok = has & (norm > 0)
    dist[ok] = np.abs(((p[ok] - cen[ok]) * normal[ok]).sum(1)) / norm[ok]
    return dist


def dmax_schedule(dmax, growth, levels, base_length):
    """Dmax of levels 1 .. levels-1 (world units): ``dmax * growth**(j-1)``, a list, or by default
    ``DEFAULT_DMAX_FRACTION * base_length`` growing by ``growth``."""
    if dmax is None:
        d1 = DEFAULT_DMAX_FRACTION * base_length
        return [d1 * growth ** (j - 1) for j in range(1, levels)]
    if np.ndim(dmax) == 0:
        d1 = float(dmax)
        if not np.isfinite(d1) or d1 < 0:
            raise OptionError(f"dmax must be a finite number >= 0, got {dmax!r}")
        return [d1 * growth ** (j - 1) for j in range(1, levels)]
    vals = [float(v) for v in dmax]
    if any(not np.isfinite(v) or v < 0 for v in vals):
        raise OptionError(f"dmax values must be finite and >= 0, got {dmax!r}")
    if len(vals) < levels - 1:
        vals = vals + [vals[-1]] * (levels - 1 - len(vals)) if vals else [0.0] * (levels - 1)
    return vals[: levels - 1]


def removal_target(n_nodes: int, fraction: float) -> int:
    """Nodes a step removes from a level of ``n_nodes`` under ``--remove fraction`` (half-way cases
    rounded up, as in 2D: ``floor(fraction * n + 1/2)``).

    >>> removal_target(366, 0.1), removal_target(5, 0.5)
    (37, 3)
    """
    return int(math.floor(fraction * n_nodes + 0.5))


def remove_schedule(remove, levels: int):
    """The fraction of each step 1 .. levels-1 (a list, the last value repeated), or None (no cap).

    ``remove``: None, a number or a sequence of numbers, each in (0, 1) exclusive."""
    if remove is None:
        return None
    vals = [remove] if np.ndim(remove) == 0 else list(remove)
    try:
        vals = [float(v) for v in vals]
    except (TypeError, ValueError):
        raise OptionError(f"remove must be a fraction in (0, 1) or a list of them, got {remove!r}") from None
    if not vals or any(not (0.0 < v < 1.0) for v in vals):
        raise OptionError(f"remove fractions must be in (0, 1) (exclusive), got {remove!r}")
    return [vals[min(j, len(vals) - 1)] for j in range(max(0, levels - 1))]


def choose_removed(cur, is_b, isolated, dmax_k: float, scale: float, indptr, indices, importance_values,
                   fraction=None):
    """``(removed boundary, removed interior)`` local ids of one step from level ``cur`` (a
    ``hierarchy._LevelMesh``): the module docstring's rules, ``dmax_k`` in world units."""
    n = len(cur.ids)
    marked = np.zeros(n, bool)
    target = -1 if fraction is None else removal_target(n, fraction)
    dist = boundary_distances(cur.pts, cur.kept, n, neighbors=cur.nb) * scale  # integer frame -> world
    cand = np.flatnonzero(is_b & ~isolated & (dist < dmax_k))
    cand = cand[np.lexsort((cur.ids[cand], dist[cand]))]
    rem_b = greedy_independent_3d(cand, indptr, indices, marked, target)
    ip = importance_values
    inner = np.flatnonzero(~is_b & ~marked)
    inner = inner[np.lexsort((cur.ids[inner], ip[inner]))]
    rem_i = greedy_independent_3d(inner, indptr, indices, marked, -1 if target < 0 else target - len(rem_b))
    return rem_b, rem_i
