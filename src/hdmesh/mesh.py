"""The data model: :class:`Level`, :class:`Hierarchy` and the one-level view :class:`LevelMesh`.

Index contract
--------------
A hierarchy holds the nodes of its finest level once, and every level refers
to them by *global node id* (a row of ``points``); a node keeps its id in every
level it belongs to.

``hierarchy.points`` : ndarray of shape (N, d), int64
    Every node of level 0 in the integer frame the kernel works in (2D: pixel
    column ``x`` and row ``y``; 3D: the quantized frame of
    :func:`hdmesh.quantize`).  ``d`` is 2 or 3.
``hierarchy.frame`` : :class:`Frame`
    ``world = frame.origin + frame.scale * points`` (the identity for pixels).
``hierarchy.levels[k]`` : :class:`Level`, ``k = 0`` (finest) .. ``L - 1`` (base)
    as in the paper: level 0 is the original mesh M_0, level L-1 the base.
``level.node_ids`` : ndarray of shape (n_k,), int64
    Sorted ascending; ``levels[k + 1].node_ids`` is a subset of
    ``levels[k].node_ids``.
``level.simplices`` : ndarray of shape (m_k, d + 1), int64
    Global node ids (index ``hierarchy.points`` with them directly).
    Triangles are counter-clockwise (``det[b - a, c - a] > 0``), tetrahedra
    positively oriented (``det[b - a, c - a, d - a] > 0``).  Rows are sorted
    (lexicographically, after rotating each row so that its smallest id comes
    first in 2D, or sorting ids in 3D with orientation restored), so equal
    meshes are equal arrays.
``level.is_boundary`` : ndarray of shape (n_k,), bool
    Aligned with ``node_ids``.
``level.loops`` : tuple of ndarray of int64 (2D only, else empty)
    The constraint loops (object contours) of the level, each the global ids
    of its boundary nodes in contour order; consecutive ids (and last-first)
    are constraint segments.
``level.info`` : dict
    JSON-able per-level facts: ``dmax``, ``removed_boundary``,
    ``removed_interior`` (k >= 1), ``alpha`` (3D), quality measures ...
    Whatever a decoder needs to rebuild the simplices (3D: ``alpha``) lives
    here and is carried by the stream.

``level.segments`` (the loops as (k, 2) pairs) is derived on demand.  Arrays
stored on these frozen objects are made read-only.

One level as a standalone mesh (scipy's names)
----------------------------------------------
``hierarchy.mesh(k)`` returns a :class:`LevelMesh` of ``levels[k]`` (``k`` is a
position in ``levels``, negative counting from the base; it is the level
number unless the hierarchy is a :meth:`Hierarchy.coarsest` slice), whose
arrays index each other the way :class:`scipy.spatial.Delaunay`'s do:

``mesh.points`` : ndarray of shape (n_k, d), float64
    The level's nodes in world units (``frame.to_world``), row ``i`` being node
    ``node_ids[i]``.
``mesh.simplices`` : ndarray of shape (m_k, d + 1), int64
    Rows of ``mesh.points`` (``points[simplices[i, j]]``), in the order and
    orientation of ``level.simplices``.
``mesh.neighbors`` : ndarray of shape (m_k, d + 1), int64, computed on first use
    ``neighbors[i, j]`` is the simplex across the face opposite vertex ``j``
    of simplex ``i``, -1 on the boundary (cached, read-only).
``mesh.node_ids``, ``mesh.is_boundary`` : ndarray of shape (n_k,)
    The level's global ids and flags, aligned with ``mesh.points``.
``mesh.coarsest_level`` : ndarray of shape (n_k,), int64
    For each node the number of the coarsest level that holds it.

:meth:`Hierarchy.to_meshio` and :meth:`Hierarchy.to_pyvista` build on it.

Equality
--------
``h1 == h2`` holds when the two hold the same hierarchy whatever their node
numbering: the same kind, frame, ``params`` and ``meta``, the same point set, and
level by level the same number, node set, boundary flags, simplices (as sets
of points), loops and ``info`` (documents compared as canonical JSON, so a
tuple equals a list and NaN equals NaN).  It compares the
:meth:`Hierarchy.canonical` forms; ``hash`` uses only counts, so it agrees
with ``==``.  ``Level == Level`` is the same test in the levels' own ids.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import InvalidShapeError, OptionError, ReadError
from hdmesh.geometry.neighbors import simplex_neighbors
from hdmesh.io.interop import meshio_mesh, pyvista_grid
from hdmesh.io.outputs import same_json
from hdmesh.kernel.canonical import as_canonical, canonical_loops, canonical_node_order, canonical_simplices

__all__ = ["Frame", "Level", "LevelMesh", "Hierarchy", "load", "canonical_simplices", "coarsest_levels"]

NPZ_FORMAT = "hdmesh-hierarchy"
NPZ_VERSION = 1


@dataclass(frozen=True)
class Frame:
    """Map between the integer frame and world coordinates.

    ``world = origin + scale * integer``.  For 2D pixel meshes it is the
    identity (origin 0, scale 1).
    """

    origin: np.ndarray
    scale: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "origin", readonly(self.origin, np.float64))
        object.__setattr__(self, "scale", float(self.scale))

    @classmethod
    def identity(cls, dim: int) -> "Frame":
        return cls(np.zeros(dim), 1.0)

    def to_world(self, points: np.ndarray) -> np.ndarray:
        return self.origin + self.scale * np.asarray(points, dtype=np.float64)

    def __eq__(self, other):
        if not isinstance(other, Frame):
            return NotImplemented
        return self.scale == other.scale and np.array_equal(self.origin, other.origin)

    def __hash__(self):
        return hash((self.scale, tuple(self.origin.tolist())))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a, b)


@dataclass(frozen=True, eq=False, repr=False)
class LevelMesh:
    """One level of a hierarchy as a standalone mesh, in scipy.spatial's names.

    Made by :meth:`Hierarchy.mesh`; the arrays are those of the module
    docstring ("One level as a standalone mesh").  ``neighbors`` is computed on
    first use and cached.  Compared and hashed by identity (it is a view; compare
    hierarchies or levels instead).

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])
    >>> lv = Level(0, np.arange(4), [[0, 1, 3], [0, 3, 2]], [True] * 4)
    >>> m = Hierarchy("2d", pts, [lv], Frame(np.array([10.0, 0.0]), 0.5)).mesh(0)
    >>> m
    LevelMesh(level=0, points=(4, 2), simplices=(2, 3))
    >>> m.points[m.simplices[1]].tolist()
    [[10.0, 0.0], [12.0, 2.0], [10.0, 2.0]]
    >>> m.neighbors.tolist()
    [[-1, 1, -1], [-1, -1, 0]]
    """

    level: int
    points: np.ndarray
    simplices: np.ndarray
    node_ids: np.ndarray
    is_boundary: np.ndarray
    coarsest_level: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "points", readonly(self.points, np.float64))
        object.__setattr__(self, "simplices", readonly(self.simplices, np.int64))
        object.__setattr__(self, "node_ids", readonly(self.node_ids, np.int64))
        object.__setattr__(self, "is_boundary", readonly(self.is_boundary, bool))
        object.__setattr__(self, "coarsest_level", readonly(self.coarsest_level, np.int64))

    @cached_property
    def neighbors(self) -> np.ndarray:
        """(m, d + 1) int64: ``neighbors[i, j]`` is across the face opposite vertex ``j``, -1 on the boundary."""
        nb = simplex_neighbors(self.simplices)
        nb.setflags(write=False)
        return nb

    def __repr__(self):
        return f"LevelMesh(level={self.level}, points={self.points.shape}, simplices={self.simplices.shape})"


@dataclass(frozen=True, eq=False, repr=False)
class Level:
    """One level of a hierarchy (see the module docstring for the contract).

    Examples
    --------
    >>> lv = Level(1, [0, 1, 2, 3], [[0, 1, 3], [0, 3, 2]], [True, True, True, True])
    >>> lv
    Level(level=1, nodes=4, boundary=4, triangles=2)
    >>> lv == Level(1, [0, 1, 2, 3], [[3, 2, 0], [1, 3, 0]], [True] * 4)  # the same triangles
    True
    """

    level: int
    node_ids: np.ndarray
    simplices: np.ndarray
    is_boundary: np.ndarray
    loops: tuple = ()
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "node_ids", readonly(self.node_ids, np.int64))
        simplices = np.asarray(self.simplices, dtype=np.int64)
        if simplices.ndim != 2 or simplices.shape[1] not in (3, 4):
            raise InvalidShapeError(f"level {self.level}: simplices must be (m, 3) or (m, 4), got {simplices.shape}")
        object.__setattr__(self, "simplices", readonly(simplices))
        object.__setattr__(self, "is_boundary", readonly(self.is_boundary, bool))
        object.__setattr__(self, "loops", tuple(readonly(lp, np.int64) for lp in self.loops))
        if self.is_boundary.shape != self.node_ids.shape:
            raise InvalidShapeError(f"level {self.level}: is_boundary must align with node_ids")

    @property
    def n_nodes(self) -> int:
        return int(len(self.node_ids))

    @property
    def n_boundary(self) -> int:
        return int(np.count_nonzero(self.is_boundary))

    @property
    def segments(self) -> np.ndarray:
        """The constraint segments of ``loops`` as a (k, 2) array of global ids."""
        if not self.loops:
            return np.zeros((0, 2), dtype=np.int64)
        return np.concatenate([np.stack([lp, np.roll(lp, -1)], axis=1) for lp in self.loops])

    def local_simplices(self) -> np.ndarray:
        """``simplices`` as indices into ``node_ids`` (for meshio / plotting)."""
        return np.searchsorted(self.node_ids, self.simplices)

    def __repr__(self):
        cells = "triangles" if self.simplices.shape[1] == 3 else "tetrahedra"
        return (f"Level(level={self.level}, nodes={self.n_nodes}, boundary={self.n_boundary}, "
                f"{cells}={len(self.simplices)})")

    def __eq__(self, other):
        if self is other:
            return True
        if not isinstance(other, Level):
            return NotImplemented
        return (self.level == other.level and _same(self.node_ids, other.node_ids)
                and _same(self.is_boundary, other.is_boundary) and self.simplices.shape == other.simplices.shape
                and np.array_equal(as_canonical(self.simplices), as_canonical(other.simplices))
                and len(self.loops) == len(other.loops)
                and all(_same(a, b) for a, b in zip(canonical_loops(self.loops), canonical_loops(other.loops)))
                and same_json(self.info, other.info))

    def __hash__(self):
        # counts only: equal levels have equal counts, and ``info`` (a dict) may change
        return hash((self.level, self.n_nodes, self.simplices.shape))


@dataclass(frozen=True, eq=False, repr=False)
class Hierarchy:
    """A fine-to-coarse hierarchy of Delaunay meshes over one node set.

    Use :meth:`save` / :func:`load` for the ``hierarchy.npz`` layout,
    :func:`hdmesh.encode` for the compact progressive stream, :meth:`mesh`,
    :meth:`to_meshio` and :meth:`to_pyvista` for one level as a standalone mesh.

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [1, 2]])
    >>> l0 = Level(0, np.arange(5), [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0])
    >>> l1 = Level(1, np.arange(4), [[0, 1, 3], [0, 3, 2]], [1, 1, 1, 1])
    >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    >>> h
    Hierarchy(kind='2d', levels=2, nodes=[5, 4])
    >>> renumbered = h.canonical()       # the same hierarchy, node ids as a decoder gives them
    >>> renumbered.points[:, 0].tolist(), renumbered == h, hash(renumbered) == hash(h)
    ([0, 0, 4, 4, 1], True, True)
    """

    kind: str  # "2d" or "3d"
    points: np.ndarray
    levels: tuple
    frame: Frame
    params: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in ("2d", "3d"):
            raise InvalidShapeError(f"kind must be '2d' or '3d', got {self.kind!r}")
        pts = np.asarray(self.points, dtype=np.int64)
        dim = 2 if self.kind == "2d" else 3
        if pts.ndim != 2 or pts.shape[1] != dim:
            raise InvalidShapeError(f"points must have shape (N, {dim}) for kind {self.kind!r}, got {pts.shape}")
        object.__setattr__(self, "points", readonly(pts))
        object.__setattr__(self, "levels", tuple(self.levels))

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    @property
    def n_levels(self) -> int:
        return len(self.levels)

    def world_points(self, level: int | None = None) -> np.ndarray:
        """World coordinates of all nodes, or of the nodes of one level."""
        pts = self.points if level is None else self.points[self.levels[level].node_ids]
        return self.frame.to_world(pts)

    def coarsest(self, k: int) -> "Hierarchy":
        """The hierarchy made of the coarsest ``k`` levels only."""
        k = max(1, min(int(k), self.n_levels))
        return Hierarchy(self.kind, self.points, self.levels[self.n_levels - k:], self.frame, self.params, self.meta)

    def level_table(self) -> list[dict]:
        """One JSON-able row per level, as in the paper's tables."""
        rows = []
        for lv in self.levels:
            row = {
                "level": lv.level,
                "nodes": lv.n_nodes,
                "boundary_nodes": lv.n_boundary,
                ("triangles" if self.kind == "2d" else "tetrahedra"): int(len(lv.simplices)),
            }
            row.update(lv.info)
            rows.append(row)
        return rows

    # ------------------------------------------------------- one level alone
    @cached_property
    def _coarsest_number(self) -> np.ndarray:
        """(N,) int64: the number of the coarsest level holding each node (-1: none)."""
        out = np.full(len(self.points), -1, dtype=np.int64)
        for lv in self.levels:
            out[lv.node_ids] = lv.level
        return out

    def _index(self, k) -> int:
        n = self.n_levels
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not -n <= k < n:
            raise OptionError(f"k must be a level position in -{n}..{n - 1} (0 the finest), got {k!r}")
        return int(k) % n

    def mesh(self, k: int = 0) -> LevelMesh:
        """Level ``levels[k]`` as a :class:`LevelMesh` (points, local simplices, neighbors).

        Parameters
        ----------
        k : int
            Position in ``levels``: 0 the finest, -1 the base.

        Returns
        -------
        LevelMesh
            Made once per level and kept, so ``neighbors`` is computed once.

        Examples
        --------
        >>> import numpy as np
        >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [1, 2]])
        >>> l0 = Level(0, np.arange(5), [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0])
        >>> l1 = Level(1, [0, 1, 3, 4], [[0, 1, 4], [1, 3, 4]], [1, 1, 1, 1])
        >>> m = Hierarchy("2d", pts, [l0, l1], Frame.identity(2)).mesh(-1)
        >>> m.node_ids.tolist(), m.simplices.tolist(), m.neighbors.tolist()
        ([0, 1, 3, 4], [[0, 1, 3], [1, 2, 3]], [[1, -1, -1], [-1, 0, -1]])
        >>> m.coarsest_level.tolist()
        [1, 1, 1, 1]
        """
        k = self._index(k)
        views = self.__dict__.setdefault("_meshes", {})
        if k not in views:
            lv = self.levels[k]
            views[k] = LevelMesh(lv.level, self.world_points(k), lv.local_simplices(), lv.node_ids,
                                 lv.is_boundary, self._coarsest_number[lv.node_ids])
        return views[k]

    def to_meshio(self, k: int = 0):
        """Level ``levels[k]`` as a :class:`meshio.Mesh`.

        The conventions of ``level_<k>.vtu`` (:mod:`hdmesh.io.interop`): points
        float64 in world units with three columns (2D at ``z = 0``), one cell
        block ``"triangle"`` or ``"tetra"``, point data ``node_id`` (int64, the
        global id), ``is_boundary`` (uint8 0/1) and ``coarsest_level`` (int64:
        the number of the coarsest level holding the node).  The level number
        is in ``mesh.info["level"]``: meshio's ``field_data`` means gmsh
        physical groups (``[tag, dim]``) and its VTU writer does not store it.

        Parameters
        ----------
        k : int
            Position in ``levels``: 0 the finest, -1 the base.

        Examples
        --------
        >>> import numpy as np
        >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [1, 2]])
        >>> l0 = Level(0, np.arange(5), [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0])
        >>> l1 = Level(1, np.arange(4), [[0, 1, 3], [0, 3, 2]], [1, 1, 1, 1])
        >>> m = Hierarchy("2d", pts, [l0, l1], Frame.identity(2)).to_meshio(0)
        >>> m.points.shape, m.cells[0].type, m.point_data["coarsest_level"].tolist(), m.info["level"]
        ((5, 3), 'triangle', [1, 1, 1, 1, 0], 0)
        """
        m = self.mesh(k)
        return meshio_mesh(m.points, m.simplices, {"node_id": m.node_ids, "is_boundary": m.is_boundary,
                                                   "coarsest_level": m.coarsest_level},
                           info={"level": m.level, "kind": self.kind})

    def to_pyvista(self, k: int = 0):
        """Level ``levels[k]`` as a :class:`pyvista.UnstructuredGrid` (needs ``pip install 'hdmesh[pyvista]'``).

        The points, cells and point data of :meth:`to_meshio`, and the level
        number as field data ``level`` (VTK keeps field data in its files).
        Without pyvista it raises :class:`~hdmesh.errors.MissingDependencyError`
        (an ``ImportError``) that says how to install it.

        Examples
        --------
        >>> import numpy as np
        >>> lv = Level(0, np.arange(4), [[0, 1, 3], [0, 3, 2]], [True] * 4)
        >>> h = Hierarchy("2d", [[0, 0], [4, 0], [0, 4], [4, 4]], [lv], Frame.identity(2))
        >>> grid = h.to_pyvista(0)  # doctest: +SKIP
        >>> grid.n_points, grid.n_cells, grid.field_data["level"].tolist()  # doctest: +SKIP
        (4, 2, [0])
        """
        m = self.mesh(k)
        return pyvista_grid(m.points, m.simplices, {"node_id": m.node_ids, "is_boundary": m.is_boundary,
                                                    "coarsest_level": m.coarsest_level},
                            field_data={"level": np.array([m.level], dtype=np.int64)})

    # ------------------------------------------------------------- equality
    def canonical(self) -> "Hierarchy":
        """The same hierarchy with canonical node ids (the numbering :func:`hdmesh.decode` gives).

        Node ids: nodes of the base level first, then those first present in
        each finer level, each group in lexicographic order of position (nodes
        of no level last).  Simplices (canonical row order), ``is_boundary`` and
        loops (each rotated to start at its smallest id, sorted by it) follow;
        levels, info, params and meta are unchanged.  Computed once and kept.
        """
        cached = self.__dict__.get("_canonical")
        if cached is not None:
            return cached
        order = canonical_node_order(self.points, [lv.node_ids for lv in self.levels])
        newid = np.empty(len(order), dtype=np.int64)
        newid[order] = np.arange(len(order))
        levels = []
        for lv in self.levels:
            ids = newid[lv.node_ids]
            srt = np.argsort(ids)
            loops = canonical_loops([newid[lp] for lp in lv.loops])
            simp = canonical_simplices(newid[lv.simplices]) if len(lv.simplices) else lv.simplices
            levels.append(Level(lv.level, ids[srt], simp, lv.is_boundary[srt], tuple(loops), lv.info))
        out = Hierarchy(self.kind, self.points[order], levels, self.frame, self.params, self.meta)
        out.__dict__["_canonical"] = out
        self.__dict__["_canonical"] = out
        return out

    def __eq__(self, other):
        if self is other:
            return True
        if not isinstance(other, Hierarchy):
            return NotImplemented
        if (self.kind != other.kind or self.points.shape != other.points.shape or self.frame != other.frame
                or [lv.n_nodes for lv in self.levels] != [lv.n_nodes for lv in other.levels]
                or not same_json(self.params, other.params) or not same_json(self.meta, other.meta)):
            return False
        try:
            a, b = self.canonical(), other.canonical()
        except (IndexError, ValueError):  # ids outside ``points``: not a hierarchy two can share
            return False
        return np.array_equal(a.points, b.points) and all(x == y for x, y in zip(a.levels, b.levels))

    def __hash__(self):
        # numbering-free counts only, so equal hierarchies hash alike (and params/meta/info may change)
        return hash((self.kind, len(self.points), tuple(hash(lv) for lv in self.levels)))

    def __repr__(self):
        return f"Hierarchy(kind={self.kind!r}, levels={self.n_levels}, nodes={[lv.n_nodes for lv in self.levels]})"

    # ------------------------------------------------------------------ npz
    def save(self, path) -> None:
        """Write the ``hierarchy.npz`` layout (see ``docs/formats.md``), atomically."""
        arrays = {
            "format": np.array(NPZ_FORMAT),
            "version": np.array(NPZ_VERSION),
            "kind": np.array(self.kind),
            "points": self.points,
            "frame_origin": self.frame.origin,
            "frame_scale": np.array(self.frame.scale),
            "json": np.array(json.dumps({
                "params": self.params,
                "meta": self.meta,
                "levels": [{"level": lv.level, "info": lv.info} for lv in self.levels],
            }, sort_keys=True)),
        }
        for k, lv in enumerate(self.levels):
            arrays[f"level_{k}_node_ids"] = lv.node_ids
            arrays[f"level_{k}_simplices"] = lv.simplices
            arrays[f"level_{k}_is_boundary"] = lv.is_boundary
            lens = np.array([len(lp) for lp in lv.loops], dtype=np.int64)
            arrays[f"level_{k}_loop_lengths"] = lens
            arrays[f"level_{k}_loop_ids"] = (np.concatenate(lv.loops) if lv.loops
                                             else np.zeros(0, dtype=np.int64))
        path = os.fspath(path)
        tmp = path + ".tmp"
        _write_npz_stable(tmp, arrays)
        os.replace(tmp, path)


def _write_npz_stable(path, arrays: dict) -> None:
    """``np.savez_compressed`` with fixed zip timestamps, so equal data give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in arrays:
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(arrays[name]), allow_pickle=False)


def _check_loaded(h: Hierarchy, path: str) -> None:
    """The index contract of the module docstring, checked on a loaded file (ReadError naming the fault)."""
    n = len(h.points)
    if h.frame.origin.shape != (h.dim,) or not np.isfinite(h.frame.origin).all():
        raise ReadError(f"{path}: frame origin must be {h.dim} finite numbers, got {h.frame.origin.tolist()}")
    if not (np.isfinite(h.frame.scale) and h.frame.scale > 0):
        raise ReadError(f"{path}: frame scale must be a positive finite number, got {h.frame.scale}")
    finer = None
    for lv in h.levels:
        ids = lv.node_ids
        if ids.ndim != 1 or (len(ids) and (ids[0] < 0 or ids[-1] >= n or np.any(np.diff(ids) <= 0))):
            raise ReadError(f"{path}: level {lv.level}: node_ids must be sorted, unique and within 0..{n - 1}")
        if lv.simplices.shape[1] != h.dim + 1 or not np.isin(lv.simplices, ids).all():
            raise ReadError(f"{path}: level {lv.level}: simplices must be {h.dim + 1} node ids of the level each")
        if lv.loops and not np.isin(np.concatenate(lv.loops), ids).all():
            raise ReadError(f"{path}: level {lv.level}: loops name nodes that are not in the level")
        if finer is not None and not np.isin(ids, finer).all():
            raise ReadError(f"{path}: level {lv.level}: its nodes must be a subset of the finer level's")
        finer = ids


def load(path) -> Hierarchy:
    """Load a hierarchy written by :meth:`Hierarchy.save` (``hierarchy.npz``)."""
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, "hierarchy.npz")
    try:
        # our own handle: np.load leaks its file on a damaged zip (a ResourceWarning)
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            if str(z["format"]) != NPZ_FORMAT:
                raise ReadError(f"{path}: not an hdmesh hierarchy file")
            if int(z["version"]) > NPZ_VERSION:
                raise ReadError(f"{path}: hierarchy file version {int(z['version'])} is newer than this hdmesh")
            doc = json.loads(str(z["json"]))
            levels = []
            for k, lvdoc in enumerate(doc["levels"]):
                lens = z[f"level_{k}_loop_lengths"]
                ids = z[f"level_{k}_loop_ids"]
                if int(np.sum(lens)) != len(ids) or (len(lens) and int(np.min(lens)) < 3):
                    raise ReadError(f"{path}: level {k}: loop lengths {lens.tolist()[:8]} do not add up to its "
                                    f"{len(ids)} loop ids (or a loop has fewer than 3 nodes)")
                loops = tuple(np.split(ids, np.cumsum(lens)[:-1])) if len(lens) else ()
                levels.append(Level(lvdoc["level"], z[f"level_{k}_node_ids"], z[f"level_{k}_simplices"],
                                    z[f"level_{k}_is_boundary"], loops, lvdoc["info"]))
            h = Hierarchy(str(z["kind"]), z["points"], levels,
                          Frame(z["frame_origin"], float(z["frame_scale"])), doc["params"], doc["meta"])
        _check_loaded(h, path)
        return h
    except FileNotFoundError:
        raise ReadError(f"{path}: no such file") from None
    except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
        if isinstance(exc, ReadError):
            raise
        raise ReadError(f"{path}: not a readable hierarchy file ({exc})") from None


def coarsest_levels(hierarchy: Hierarchy) -> np.ndarray:
    """The coarsest level each node belongs to, (N,) int64: the paper's node *layers* (Figs. 1(a), 2(a)).

    Levels are nested (a node of level k is in every finer level), so a node of layer j is in levels
    0 .. j and leaves the hierarchy after level j; the base level's nodes have layer L - 1.

    >>> import numpy as np
    >>> lv0 = Level(0, np.arange(4), np.zeros((0, 3), np.int64), np.zeros(4, bool))
    >>> lv1 = Level(1, np.array([1, 3]), np.zeros((0, 3), np.int64), np.zeros(2, bool))
    >>> h = Hierarchy("2d", np.array([[0, 0], [1, 0], [0, 1], [1, 1]]), (lv0, lv1), Frame.identity(2))
    >>> coarsest_levels(h)
    array([0, 1, 0, 1])
    """
    return hierarchy._coarsest_number.copy()
