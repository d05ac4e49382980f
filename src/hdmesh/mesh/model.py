"""The classes of the data model: :class:`Frame`, :class:`Level`, :class:`Hierarchy`, :class:`LevelMesh`.

The index contract is written in :mod:`hdmesh.mesh` (the package docstring).
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import (
    HdmeshError,
    InvalidShapeError,
    NonFiniteError,
    NonIntegerError,
    OptionError,
    ReadError,
    WriteError,
)
from hdmesh.geometry.neighbors import simplex_neighbors
from hdmesh.io.interop import meshio_mesh, pyvista_grid
from hdmesh.io.outputs import same_json
from hdmesh.kernel.canonical import (
    as_canonical,
    canonical_loops,
    canonical_renumbering,
    canonical_simplices,
)
from hdmesh.kernel.validate import _as_integer_points
from hdmesh.mesh.levelfile import level_arrays
from hdmesh.mesh.npz import (
    NPZ_FORMAT,
    NPZ_VERSION,
    _check_loaded,
    _dumps_doc,
    mask_arrays,
    restore_mask,
    _read_doc,
    _write_npz_stable,
)

__all__ = ["Frame", "Level", "LevelMesh", "Hierarchy", "load", "canonical_simplices", "coarsest_levels"]


def _index_array(values, what: str, unit: str = "node ids") -> np.ndarray:
    """``values`` as an integer array: floats only where they are whole numbers (never truncated)."""
    a = np.asarray(values)
    if a.dtype.kind == "f" and a.size:
        if not np.isfinite(a).all():
            raise NonFiniteError(f"{what} must be finite integer {unit}, got a NaN or infinity")
        if not (a == np.floor(a)).all():
            bad = a[a != np.floor(a)].ravel()[0]
            raise NonIntegerError(f"{what} must be integer {unit}, got {float(bad)!r}")
    return a


@dataclass(frozen=True)
class Frame:
    """Map between the integer frame and world coordinates.

    ``world = origin + scale * integer``.  For 2D pixel meshes it is the
    identity (origin 0, scale 1).

    Examples
    --------
    >>> f = Frame(origin=[10.0, 20.0, 0.0], scale=0.5)
    >>> f.to_world([[0, 0, 0], [2, 4, 6]]).tolist()
    [[10.0, 20.0, 0.0], [11.0, 22.0, 3.0]]
    >>> Frame.identity(2).to_world([[3, 4]]).tolist()
    [[3.0, 4.0]]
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
        where = f"level {self.level}"
        object.__setattr__(self, "node_ids", readonly(_index_array(self.node_ids, f"{where}: node_ids"), np.int64))
        simplices = np.asarray(_index_array(self.simplices, f"{where}: simplices"), dtype=np.int64)
        if simplices.ndim != 2 or simplices.shape[1] not in (3, 4):
            raise InvalidShapeError(f"level {self.level}: simplices must be (m, 3) or (m, 4), got {simplices.shape}")
        object.__setattr__(self, "simplices", readonly(simplices))
        object.__setattr__(self, "is_boundary", readonly(self.is_boundary, bool))
        object.__setattr__(self, "loops", tuple(readonly(_index_array(lp, f"{where}: loops"), np.int64)
                                                for lp in self.loops))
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
        dim = 2 if self.kind == "2d" else 3
        pts = np.asarray(self.points)
        if pts.ndim != 2 or pts.shape[1] != dim:
            raise InvalidShapeError(f"points must have shape (N, {dim}) for kind {self.kind!r}, got {pts.shape}")
        if pts.dtype != np.int64:
            # never truncated: fractional, NaN or infinite coordinates are refused, naming the row
            pts = _as_integer_points(pts, dim, "points")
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

    def to_meshio(self, k: int = 0, *, y_up: bool = False):
        """Level ``levels[k]`` as a :class:`meshio.Mesh`: what ``level_<k>.vtu`` holds.

        The conventions of the level files (:mod:`hdmesh.mesh.levelfile`,
        :mod:`hdmesh.io.interop`): points float64 in world units with three
        columns (2D at ``z = 0``), one cell block ``"triangle"`` or
        ``"tetra"``, point data ``node_id`` (int64, the global id),
        ``is_boundary`` (uint8 0/1) and ``coarsest_level`` (int64: the number
        of the coarsest level holding the node), cell data ``radius_ratio``
        (2r/R, 3r/R) and ``min_angle`` (2D) or ``min_dihedral_angle`` (3D) in
        degrees.  ``mesh.info`` holds ``level``, ``kind`` and ``field_data``
        (the VTK field data the file holds: level, nodes, dmax, alpha in world
        units, ...); meshio's own ``field_data`` means gmsh physical groups
        (``[tag, dim]``), so it stays empty and the mesh writes to any format.

        Parameters
        ----------
        k : int
            Position in ``levels``: 0 the finest, -1 the base.
        y_up : bool, keyword-only
            2D only.  False (the default): image coordinates, ``x`` the column
            and ``y`` the row (as scipy and scikit-image index images, and as
            :meth:`mesh` gives them).  True: the frame of the VTU files,
            ``x = column, y = -row`` with each triangle's last two corners
            swapped (still counter-clockwise), so a viewer shows the image
            upright.

        Examples
        --------
        >>> import numpy as np
        >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [1, 2]])
        >>> l0 = Level(0, np.arange(5), [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0])
        >>> l1 = Level(1, np.arange(4), [[0, 1, 3], [0, 3, 2]], [1, 1, 1, 1])
        >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
        >>> m = h.to_meshio(0)
        >>> m.points.shape, m.cells[0].type, m.point_data["coarsest_level"].tolist(), m.info["level"]
        ((5, 3), 'triangle', [1, 1, 1, 1, 0], 0)
        >>> h.to_meshio(1, y_up=True).points[:, 1].tolist()
        [-0.0, -0.0, -4.0, -4.0]
        """
        points, simplices, pdata, cdata, fdata = level_arrays(self, self._index(k), y_up=y_up)
        return meshio_mesh(points, simplices, pdata, cell_data=cdata,
                           info={"level": int(fdata["level"][0]), "kind": self.kind, "field_data": fdata})

    def to_pyvista(self, k: int = 0, *, y_up: bool = False):
        """Level ``levels[k]`` as a :class:`pyvista.UnstructuredGrid` (needs ``pip install 'hdmesh[pyvista]'``).

        The points, cells, point and cell data of :meth:`to_meshio` (``y_up``
        as there), and ``info["field_data"]`` as the grid's field data (VTK
        keeps field data in its files).  Without pyvista it raises
        :class:`~hdmesh.errors.MissingDependencyError` (an ``ImportError``)
        that says how to install it.

        Examples
        --------
        >>> import numpy as np
        >>> lv = Level(0, np.arange(4), [[0, 1, 3], [0, 3, 2]], [True] * 4)
        >>> h = Hierarchy("2d", [[0, 0], [4, 0], [0, 4], [4, 4]], [lv], Frame.identity(2))
        >>> grid = h.to_pyvista(0)  # doctest: +SKIP
        >>> grid.n_points, grid.n_cells, grid.field_data["level"].tolist()  # doctest: +SKIP
        (4, 2, [0])
        """
        points, simplices, pdata, cdata, fdata = level_arrays(self, self._index(k), y_up=y_up)
        return pyvista_grid(points, simplices, pdata, field_data=fdata, cell_data=cdata)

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
        order, newid = canonical_renumbering(self.points, [lv.node_ids for lv in self.levels])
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
            "json": np.array(_dumps_doc(self)),
        }
        arrays.update(mask_arrays(self))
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
        try:
            _write_npz_stable(tmp, arrays)
            os.replace(tmp, path)
        except OSError as exc:
            if os.path.lexists(tmp):
                os.unlink(tmp)
            reason = exc.strerror or str(exc)
            raise WriteError(f"{path}: cannot write ({reason})", path, reason) from None


def load(path) -> Hierarchy:
    """Load a hierarchy written by :meth:`Hierarchy.save` (``hierarchy.npz``).

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]])
    >>> loop = np.array([0, 2, 3, 1])
    >>> l0 = Level(0, np.arange(5), [[0, 2, 4], [0, 4, 1], [1, 4, 3], [2, 3, 4]], [1, 1, 1, 1, 0], [loop])
    >>> l1 = Level(1, np.arange(4), [[0, 2, 1], [1, 2, 3]], [1, 1, 1, 1], [loop])
    >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "hierarchy.npz")
    >>> h.save(path)
    >>> load(path) == h, load(os.path.dirname(path)) == h     # the file, or the result folder holding it
    (True, True)
    """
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
            doc = _read_doc(z, path)
            levels = []
            for k, lvdoc in enumerate(doc["levels"]):
                lens = _index_array(z[f"level_{k}_loop_lengths"], f"level {k}: loop lengths", "counts")
                ids = _index_array(z[f"level_{k}_loop_ids"], f"level {k}: loops")
                flags = z[f"level_{k}_is_boundary"]
                if flags.dtype != bool and not np.isin(flags, (0, 1)).all():
                    raise ReadError(f"{path}: level {k}: is_boundary must be 0 or 1 (true or false)")
                if int(np.sum(lens)) != len(ids) or (len(lens) and int(np.min(lens)) < 3):
                    raise ReadError(f"{path}: level {k}: loop lengths {lens.tolist()[:8]} do not add up to its "
                                    f"{len(ids)} loop ids (or a loop has fewer than 3 nodes)")
                loops = tuple(np.split(ids, np.cumsum(lens)[:-1])) if len(lens) else ()
                levels.append(Level(lvdoc["level"], z[f"level_{k}_node_ids"], z[f"level_{k}_simplices"],
                                    flags, loops, restore_mask(lvdoc["info"], z, k, path)))
            h = Hierarchy(str(z["kind"]), z["points"], levels,
                          Frame(z["frame_origin"], float(z["frame_scale"])), doc["params"], doc["meta"])
        _check_loaded(h, path)
        return h
    except FileNotFoundError:
        raise ReadError(f"{path}: no such file") from None
    except ReadError:
        raise
    except HdmeshError as exc:  # the data model's own checks (non-integer or non-finite points, shapes)
        raise ReadError(f"{path}: {exc}") from None
    except (KeyError, ValueError, TypeError, OSError, zipfile.BadZipFile) as exc:
        raise ReadError(f"{path}: not a readable hierarchy file ({exc})") from None


def coarsest_levels(hierarchy: Hierarchy) -> np.ndarray:
    """The coarsest level each node belongs to, (N,) int64: the paper's node *layers* (Figs. 1(a), 2(a)).

    Levels are nested (a node of level k is in every finer level), so a node of layer j is in levels
    0 .. j and leaves the hierarchy after level j; the base level's nodes have layer L - 1.

    Examples
    --------
    >>> import numpy as np
    >>> lv0 = Level(0, np.arange(4), np.zeros((0, 3), np.int64), np.zeros(4, bool))
    >>> lv1 = Level(1, np.array([1, 3]), np.zeros((0, 3), np.int64), np.zeros(2, bool))
    >>> h = Hierarchy("2d", np.array([[0, 0], [1, 0], [0, 1], [1, 1]]), (lv0, lv1), Frame.identity(2))
    >>> coarsest_levels(h)
    array([0, 1, 0, 1])
    """
    return hierarchy._coarsest_number.copy()
