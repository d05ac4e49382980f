"""Temporal saliency (section 2.3): keep nodes with locally important motion to coarser levels.

"One desires to retain nodes with locally important motion activity, as well
as nodes that are salient in terms of edgeness and cornerness."  The paper
gives no formula for the temporal part; here:

* **motion activity** ``a_n`` (:func:`hdmesh.video.motion_activity`): track
  the finest mesh alone (every node by its own estimate) over the first
  ``saliency_frames`` frames and average ``|d_n - mean of d_m over the mesh
  neighbours m of n|`` (pixels): large where a node moves differently from
  its neighbours (a motion boundary, a deforming part), zero for a rigid
  motion of any size;
* **cost** ``C'_n = C_n + weight * (a_n / a_90) * C_90``, with ``C_n`` the
  spatial saliency of eq. (1) (:func:`hdmesh.image2d.saliency.node_cost`,
  the cost :func:`hdmesh.mesh2d` uses) and ``a_90``, ``C_90`` the 90th
  percentiles over the nodes: a node whose activity is at the 90th percentile
  gains the cost of a node at the 90th percentile of spatial saliency, so
  both criteria weigh alike (``weight`` 1);
* the hierarchy is rebuilt from the same level-0 mesh with the same Dmax
  schedule and number of levels, by the 2D hierarchy's own step
  (:func:`hdmesh.image2d.hierarchy.simplify_levels`, the same function
  :func:`hdmesh.mesh2d` runs) with ``C'`` in place of ``C``.  Only the choice
  of removed interior nodes changes (and, through it, which boundary removals
  are valid).
"""

from __future__ import annotations

import numpy as np

from hdmesh.errors import InputError

__all__ = ["activity_cost", "rebuild_with_cost"]


def activity_cost(spatial_cost, activity, *, weight: float = 1.0) -> np.ndarray:
    """``C + weight * (a / a_90) * C_90`` (see the module docstring); per node, float64.

    >>> activity_cost(np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0])).round(2).tolist()
    [1.0, 2.0, 6.5]
    """
    c = np.asarray(spatial_cost, dtype=np.float64)
    a = np.asarray(activity, dtype=np.float64)
    a90 = float(np.percentile(a, 90)) if len(a) else 0.0
    if a90 <= 0.0:
        a90 = float(a.max(initial=0.0))
    if a90 <= 0.0:
        return c.copy()
    c90 = float(np.percentile(c, 90))
    return c + float(weight) * (a / a90) * c90


def rebuild_with_cost(h0, image, activity, *, weight: float = 1.0):
    """The hierarchy ``h0`` (from :func:`hdmesh.mesh2d` on ``image``) rebuilt with the activity added to C_n.

    Returns ``(hierarchy, cost)``: the new Hierarchy (``params["temporal_saliency"]``
    records the weight) and the per-node cost used.
    """
    from hdmesh.image2d.hierarchy import simplify_levels
    from hdmesh.io.images import read_image
    from hdmesh.image2d.saliency import node_cost
    from hdmesh.mesh import Hierarchy

    p = h0.params
    needed = ("spacing", "max_degree", "susan_t", "susan_geometric")
    if any(k not in p for k in needed):
        raise InputError("temporal saliency needs a hierarchy made by hdmesh.mesh2d (its params "
                         f"{', '.join(needed)})")
    luma = read_image(image)
    points = h0.points
    cmap = node_cost(luma, t=float(p["susan_t"]), geometric=float(p["susan_geometric"]))
    cost = activity_cost(cmap[points[:, 1], points[:, 0]], activity, weight=weight)
    schedule = [float(lv.info["dmax"]) for lv in h0.levels[1:]]
    out, _stopped = simplify_levels(points, h0.levels[0], cost, levels=h0.n_levels, dmax=schedule,
                                    max_degree=int(p["max_degree"]), spacing=float(p["spacing"]))
    params = dict(p)
    params["temporal_saliency"] = {"weight": float(weight)}
    return Hierarchy("2d", points, out, h0.frame, params, dict(h0.meta)), cost
