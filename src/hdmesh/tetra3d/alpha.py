"""Alpha tetrahedralization: which Delaunay tetrahedra a level keeps (paper section 3.1).

A tetrahedron is kept when its circumradius ``R`` is at most its alpha.  In
the paper (and here) alpha is a **radius**, in the units of the points
(hdmesh stores it in the integer frame of :func:`hdmesh.quantize`; the CLI
reports world units).  Other libraries differ: VTK's ``vtkDelaunay3D`` and
Open3D also take a radius, CGAL's ``Alpha_shape_3`` a *squared* radius.

The alpha description (``level.info["alpha"]``, JSON-able) is all a decoder
needs besides the level's nodes; :func:`keep_mask` applies it:

``{"mode": "hull"}``
    alpha = 0 in the paper: no filtering, the convex hull.
``{"mode": "global", "value": a}``
    ``a`` = the mean edge length of the level's full (convex-hull) Delaunay
    tetrahedralization (:func:`global_alpha`), as the paper prescribes.
``{"mode": "fixed", "value": a}``
    a value the user gave (``--alpha VALUE``), the same on every level.
``{"mode": "local", "grid": g, "lo": [x, y, z], "extent": [ex, ey, ez], "values": [...], ...}``
    The integer bounding box ``lo .. lo + extent - 1`` of level 0 cut into
    ``g x g x g`` regions; a vertex with integer coordinates ``p`` lies in
    cell ``c_i = ((p_i - lo_i) * g) // extent_i`` (clamped to ``0..g-1``),
    region ``c_x + g * (c_y + g * c_z)``, whose alpha is ``values[region]``.
    A tetrahedron's alpha is the **largest** alpha of the regions of its four
    vertices: tetrahedra across a region boundary are judged by the more
    generous side, so the regions' meshes join without a crack (Fig. 3).
    Region assignment uses integers only, so it is the same on every machine.
``{"mode": "density", "lo": [x, y, z], "size": s, "splits": [...], "values": [...], ...}``
    The paper's local alpha: regions are the leaves of an octree over level 0's integer cube, refined
    where the level's nodes are dense (``splits``, preorder; :mod:`hdmesh.tetra3d.octree`), one alpha
    per leaf, chosen so that the mesh is one solid using every node and never exceeds the optimal
    single alpha (:mod:`hdmesh.tetra3d.density`).  A tetrahedron's alpha is the largest of its four
    vertices' leaves, as in ``local`` mode.  Also ``counts``, ``alpha_min``, ``alpha_max``,
    ``optimal`` and ``global`` (informative; the decoder reads ``lo``, ``size``, ``splits``, ``values``).
``{"mode": "mask", "keep": k}``
    The kept set decided by something the nodes do not carry (a surface's
    winding number, a volume's iso-surface): ``k`` is one flag per
    tetrahedron of the level's full Delaunay tetrahedralization, in the order
    of :func:`mask_order` (by the tetrahedra's vertex coordinates, so it does
    not depend on node numbering or on the order the kernel returns them).
    ``k`` is a bool ndarray (or a list of 0/1); the stream codes it in binary
    (format 1.2).

The test ``R <= alpha`` is exact: with ``b, c, d`` the integer edge vectors
of the tetrahedron from its first vertex, ``D = det[b, c, d]`` and
``n = |b|^2 (c x d) + |c|^2 (d x b) + |d|^2 (b x c)``, ``R^2 = |n|^2 / (4 D^2)``
and the test is ``q^2 |n|^2 <= 4 p^2 D^2`` for ``alpha = p / q`` (a float is
a dyadic rational).  It is first evaluated in float64 with a rigorous error
bound (each term's bound from the absolute-value "permanent"); where the two
sides' intervals overlap, it is re-evaluated with Python integers.  So the
answer is the exact one on any machine, and it costs numpy speed.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from hdmesh.errors import OptionError
from hdmesh.geometry.topology3d import unique_edges

__all__ = [
    "alpha_description_problem",
    "global_alpha",
    "region_grid",
    "vertex_regions",
    "local_alpha_values",
    "tet_alpha",
    "circumradius_within",
    "keep_mask",
    "describe_alpha",
    "alpha_values_world",
    "mask_order",
]

def global_alpha(points, simplices, *, edges=None) -> float:
    """Mean edge length of a tetrahedralization (the paper's optimal global alpha).

    >>> global_alpha([[0, 0, 0], [3, 0, 0], [0, 4, 0], [0, 0, 5]], [[0, 1, 2, 3]])  # doctest: +ELLIPSIS
    4.87...
    """
    from hdmesh.tetra3d.kernels import edge_length_sums

    p = np.ascontiguousarray(points, dtype=np.float64)
    e = unique_edges(simplices) if edges is None else np.ascontiguousarray(edges, dtype=np.int64)
    if len(e) == 0:
        return 0.0
    total, _, _ = edge_length_sums(p, e, np.zeros(1, np.int64), 0)
    return float(total / len(e))


def region_grid(points, g: int) -> dict:
    """The integer region grid over the bounding box of ``points`` (int coordinates)."""
    p = np.asarray(points, dtype=np.int64)
    lo = p.min(axis=0)
    ext = p.max(axis=0) - lo + 1
    return {"grid": int(g), "lo": [int(v) for v in lo], "extent": [int(v) for v in ext]}


def vertex_regions(points, desc: dict) -> np.ndarray:
    """Region id of each point (int64) in the grid of ``desc`` (keys ``grid``, ``lo``, ``extent``)."""
    p = np.asarray(points, dtype=np.int64)
    g = int(desc["grid"])
    lo = np.asarray(desc["lo"], dtype=np.int64)
    ext = np.asarray(desc["extent"], dtype=np.int64)
    cell = np.clip(((p - lo) * g) // ext, 0, g - 1)
    return cell[:, 0] + g * (cell[:, 1] + g * cell[:, 2])


def local_alpha_values(points, simplices, grid: dict, alpha_min: float, alpha_max: float, *, edges=None):
    """Per-region alpha from the local vertex density.

    The density of a region is measured by its vertices' neighbours: the mean
    length of the Delaunay edges at the region's vertices (each edge counted
    at both ends), i.e. the local spacing of the nodes; clamped to
    ``[alpha_min, alpha_max]``.  Returns ``(values, counts)``: (g^3,) float
    (``alpha_min`` where a region is empty) and the vertex count per region.
    """
    from hdmesh.tetra3d.kernels import edge_length_sums

    p = np.ascontiguousarray(points, dtype=np.float64)
    e = unique_edges(simplices) if edges is None else np.ascontiguousarray(edges, dtype=np.int64)
    g3 = int(grid["grid"]) ** 3
    reg = vertex_regions(points, grid)
    _, total, count = edge_length_sums(p, e, reg, g3)
    with np.errstate(divide="ignore", invalid="ignore"):
        spacing = np.where(count > 0, total / np.maximum(count, 1), alpha_min)
    values = np.clip(spacing, alpha_min, alpha_max)
    return values, np.bincount(reg, minlength=g3)


def tet_alpha(points, simplices, desc: dict):
    """Alpha of each tetrahedron under ``desc``: a float (inf for the hull), or (m,) float64 in ``local`` mode."""
    mode = desc.get("mode")
    if mode == "hull":
        return np.inf
    if mode in ("global", "fixed"):
        return float(desc["value"])
    if mode in ("local", "density"):
        s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
        vals = np.asarray(desc["values"], dtype=np.float64)
        if mode == "local":
            reg = vertex_regions(points, desc)
        else:
            from hdmesh.tetra3d.octree import density_regions

            reg = density_regions(points, desc)
        return vals[reg[s]].max(axis=1)
    raise OptionError(f"unknown alpha mode {mode!r} in the level's alpha description")


def _exact_within(b, c, d, alpha: float) -> bool:
    b = [int(v) for v in b]
    c = [int(v) for v in c]
    d = [int(v) for v in d]

    def cross(u, v):
        return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]

    cd, db, bc = cross(c, d), cross(d, b), cross(b, c)
    det = b[0] * cd[0] + b[1] * cd[1] + b[2] * cd[2]
    bb, cc, dd = (sum(x * x for x in v) for v in (b, c, d))
    num = [bb * cd[i] + cc * db[i] + dd * bc[i] for i in range(3)]
    if det == 0:
        return False
    fa = Fraction(alpha)
    p, q = fa.numerator, fa.denominator
    return q * q * sum(x * x for x in num) <= 4 * p * p * det * det


def circumradius_within(points, simplices, alpha) -> np.ndarray:
    """Exactly ``R <= alpha`` per tetrahedron, (m,) bool (see the module docstring).

    ``points`` must hold integers (int dtype, or floats holding integers below
    2**26 in magnitude differences); ``alpha`` a float or an (m,) array.

    >>> import numpy as np
    >>> pts = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]])   # R = sqrt(3)
    >>> circumradius_within(pts, [[0, 1, 2, 3]], 3 ** 0.5 + 1e-15).tolist(), circumradius_within(pts, [[0, 1, 2, 3]], 1.7).tolist()
    ([True], [False])
    """
    from hdmesh.tetra3d.kernels import alpha_status

    pi = np.ascontiguousarray(points, dtype=np.int64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    m = len(s)
    if m == 0:
        return np.zeros(0, bool)
    alpha = np.ascontiguousarray(np.broadcast_to(np.asarray(alpha, dtype=np.float64), (m,)))
    if int((pi.max(axis=0) - pi.min(axis=0)).max()) >= 2 ** 26:
        status = np.full(m, 2, np.int8)  # beyond the float filter's exact-product range: exact path only
    else:
        status = alpha_status(pi, s, alpha)
    status[np.isposinf(alpha)] = 1  # the hull: no bound
    keep = status == 1
    for t in np.flatnonzero(status == 2):
        a = pi[s[t, 0]]
        keep[t] = _exact_within(pi[s[t, 1]] - a, pi[s[t, 2]] - a, pi[s[t, 3]] - a, float(alpha[t]))
    return keep


def _real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _ints(v, n, lo, hi) -> bool:
    return (isinstance(v, list) and len(v) == n
            and all(isinstance(x, int) and not isinstance(x, bool) and lo <= x <= hi for x in v))


def mask_order(points, simplices) -> np.ndarray:
    """The order in which a ``mask`` description lists ``simplices``: ``order[j]`` is the row of the
    j-th tetrahedron.  Each tetrahedron is keyed by its four vertices' coordinates, sorted
    lexicographically (x, then y, then z), and the tetrahedra are sorted by those keys; the key
    depends on positions only, so every numbering of the same nodes gives the same order.

    >>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    >>> mask_order(p, np.array([[1, 2, 3, 4], [0, 1, 2, 3]])).tolist()
    [1, 0]
    """
    from hdmesh.kernel.canonical import lexicographic_order

    p = np.asarray(points, dtype=np.int64)
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    if _sorted_frame(p, s):
        # the builders' levels: points in lexicographic order (the rank is the id) and canonical rows (the
        # smallest id first, rows sorted), so only each vertex's run needs sorting: O(m), no lexsort
        from hdmesh.tetra3d.kernels import sorted_tets_order

        return sorted_tets_order(np.ascontiguousarray(s), len(p))
    rank = np.empty(len(p), np.int64)
    rank[lexicographic_order(p)] = np.arange(len(p))
    # a vertex's rank in the lexicographic order of the points is a position-only key
    key = np.sort(rank[s], axis=1)
    return np.lexsort((key[:, 3], key[:, 2], key[:, 1], key[:, 0]))


def _sorted_frame(p, s) -> bool:
    """Whether the rows of ``p`` are in strictly increasing lexicographic order and ``s`` is canonical
    (:mod:`hdmesh.kernel.canonical`), with ids below 2^21 (the O(m) order's key)."""
    from hdmesh.kernel.canonical import is_canonical_array

    if len(p) >= 1 << 21 or len(s) == 0:
        return False
    d = np.diff(p, axis=0)
    first = np.where(d[:, 0] != 0, d[:, 0], np.where(d[:, 1] != 0, d[:, 1], d[:, 2]))
    return bool((first > 0).all()) and is_canonical_array(np.ascontiguousarray(s))


def _mask_flags(keep):
    if isinstance(keep, np.ndarray):
        return keep if keep.dtype == bool and keep.ndim == 1 else None
    if isinstance(keep, list) and all(x in (0, 1) and not isinstance(x, float) for x in keep):
        return np.asarray(keep, dtype=bool)
    return None


def alpha_description_problem(desc) -> str | None:
    """What is wrong with a level's alpha description (read from a stream or a file), or None.

    >>> alpha_description_problem({"mode": "global", "value": 2.5}) is None
    True
    >>> alpha_description_problem({"mode": "local", "grid": 2})
    "alpha: a 'local' description needs 'lo' and 'extent' (3 integers each) and 'values' (grid**3 numbers)"
    """
    if not isinstance(desc, dict):
        return f"alpha must be an alpha description (an object), got {type(desc).__name__}"
    mode = desc.get("mode")
    if mode == "hull":
        return None
    if mode in ("global", "fixed"):
        if not _real(desc.get("value")) or desc["value"] < 0:
            return f"alpha: a {mode!r} description needs a finite 'value' >= 0, got {desc.get('value')!r}"
        return None
    if mode == "local":
        g = desc.get("grid")
        if not isinstance(g, int) or isinstance(g, bool) or not 1 <= g <= 256:
            return f"alpha: a 'local' description needs an integer 'grid' in 1..256, got {g!r}"
        values, counts = desc.get("values"), desc.get("counts")
        if (not _ints(desc.get("lo"), 3, -2**32, 2**32) or not _ints(desc.get("extent"), 3, 1, 2**32)
                or not isinstance(values, list) or len(values) != g**3
                or not all(_real(v) and v >= 0 for v in values)):
            return ("alpha: a 'local' description needs 'lo' and 'extent' (3 integers each) and 'values' "
                    "(grid**3 numbers)")
        if counts is not None and not _ints(counts, g**3, 0, 2**63 - 1):
            return "alpha: a 'local' description's 'counts' must be grid**3 integers >= 0"
        return None
    if mode == "density":
        from hdmesh.tetra3d.octree import density_description_problem

        return density_description_problem(desc)
    if mode == "mask":
        if _mask_flags(desc.get("keep")) is None:
            return "alpha: a 'mask' description needs 'keep', one 0/1 flag per tetrahedron"
        return None
    return f"unknown alpha mode {mode!r} in the level's alpha description"


def keep_mask(points, simplices, desc: dict) -> np.ndarray:
    """Which of ``simplices`` (Delaunay tets of integer ``points``) the alpha description keeps."""
    problem = alpha_description_problem(desc)
    if problem:
        raise OptionError(problem)
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    if desc.get("mode") == "hull":
        return np.ones(len(s), bool)
    if desc.get("mode") == "mask":
        flags = _mask_flags(desc["keep"])
        if len(flags) != len(s):
            raise OptionError(f"alpha: the level's mask has {len(flags)} flags for {len(s)} tetrahedra")
        out = np.empty(len(s), bool)
        out[mask_order(points, s)] = flags
        return out
    return circumradius_within(points, s, tet_alpha(points, s, desc))


def describe_alpha(points, simplices, alpha, *, grid: dict | None = None, alpha_min=None, alpha_max=None,
                   edges=None) -> dict:
    """Build a level's alpha description (integer-frame units) from the option value.

    ``alpha``: ``'global'``, ``'local'``, ``0`` (hull) or a positive float (fixed,
    integer-frame units).  For ``'local'``, ``grid`` (:func:`region_grid` of level 0) and the clamp
    ``alpha_min`` / ``alpha_max`` (integer-frame units; default 1x and 2x the
    level's global alpha) are used.  ``'density'`` descriptions are built by
    :func:`hdmesh.tetra3d.density.density_description` (which needs the face neighbours too).
    """
    if isinstance(alpha, str):
        if alpha == "global":
            return {"mode": "global", "value": global_alpha(points, simplices, edges=edges)}
        if alpha == "local":
            if grid is None:
                raise OptionError("alpha='local' needs a region grid")
            ga = global_alpha(points, simplices, edges=edges)
            lo = ga if alpha_min is None else float(alpha_min)
            hi = 2.0 * ga if alpha_max is None else float(alpha_max)
            if hi < lo:
                raise OptionError(f"alpha_max ({hi:g}) is below alpha_min ({lo:g})")
            values, counts = local_alpha_values(points, simplices, grid, lo, hi, edges=edges)
            return {"mode": "local", **grid, "values": [float(v) for v in values],
                    "counts": [int(c) for c in counts], "alpha_min": lo, "alpha_max": hi, "global": ga}
        raise OptionError(f"alpha must be 'global', 'local', 'density' or a number >= 0, got {alpha!r}")
    a = float(alpha)
    if not np.isfinite(a) or a < 0:
        raise OptionError(f"alpha must be 'global', 'local' or a finite number >= 0, got {alpha!r}")
    if a == 0:
        return {"mode": "hull"}
    return {"mode": "fixed", "value": a}


def alpha_values_world(desc: dict, scale: float):
    """The alpha of a description in world units: a float, ``None`` for the hull, or the list of the
    non-empty regions' values (region order) in ``local`` mode; ``None`` for a mask, which has no radius."""
    mode = desc.get("mode")
    if mode in ("hull", "mask"):
        return None
    if mode in ("local", "density"):
        counts = desc.get("counts") or [1] * len(desc["values"])
        return [float(v) * scale for v, c in zip(desc["values"], counts) if c > 0]
    return float(desc["value"]) * scale
