"""The data model: :class:`Level` and :class:`Hierarchy`.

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

Derived arrays (``level.points``, ``level.segments``) are computed on demand.
Arrays stored on these frozen objects are made read-only.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import (HdmeshError, InputError, InvalidShapeError, NonFiniteError, NonIntegerError, ReadError,
                           WriteError)
from hdmesh.io.jsonsafe import json_default, loads_bounded
from hdmesh.kernel.canonical import canonical_simplices
from hdmesh.kernel.quantization import frame_problem
from hdmesh.kernel.validate import _as_integer_points

__all__ = ["Frame", "Level", "Hierarchy", "load", "canonical_simplices"]

NPZ_FORMAT = "hdmesh-hierarchy"
NPZ_VERSION = 1
#: the npz's JSON document (params, meta, level info) is refused beyond this size
MAX_JSON_BYTES = 64 * 2**20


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


@dataclass(frozen=True)
class Level:
    """One level of a hierarchy (see the module docstring for the contract)."""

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


@dataclass(frozen=True)
class Hierarchy:
    """A fine-to-coarse hierarchy of Delaunay meshes over one node set.

    Use :meth:`save` / :func:`load` for the ``hierarchy.npz`` layout, and
    :func:`hdmesh.encode` for the compact progressive stream.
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

    # ------------------------------------------------------------------ npz
    def save(self, path) -> None:
        """Write the ``hierarchy.npz`` layout (see docs/formats.md), atomically."""
        arrays = {
            "format": np.array(NPZ_FORMAT),
            "version": np.array(NPZ_VERSION),
            "kind": np.array(self.kind),
            "points": self.points,
            "frame_origin": self.frame.origin,
            "frame_scale": np.array(self.frame.scale),
            "json": np.array(_dumps_doc(self)),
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
        try:
            _write_npz_stable(tmp, arrays)
            os.replace(tmp, path)
        except OSError as exc:
            if os.path.lexists(tmp):
                os.unlink(tmp)
            reason = exc.strerror or str(exc)
            raise WriteError(f"{path}: cannot write ({reason})", path, reason) from None


def _dumps_doc(h: "Hierarchy") -> str:
    doc = {"params": h.params, "meta": h.meta, "levels": [{"level": lv.level, "info": lv.info} for lv in h.levels]}
    try:
        return json.dumps(doc, sort_keys=True, default=json_default)
    except (TypeError, ValueError, RecursionError) as exc:
        what = "nested too deep" if isinstance(exc, RecursionError) else str(exc)
        raise InputError(f"hierarchy params, meta and level info must be JSON-able ({what})") from None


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
    if n:
        problem = frame_problem(h.frame.origin, h.frame.scale, h.points.min(axis=0), h.points.max(axis=0))
        if problem:
            raise ReadError(f"{path}: {problem}")


def _read_doc(z, path: str) -> dict:
    """The npz's JSON document, parsed within bounds and checked for the shape ``save`` writes."""
    if z.zip.getinfo("json.npy").file_size > 4 * MAX_JSON_BYTES:  # 4 bytes a character (numpy's U)
        raise ReadError(f"{path}: its JSON document is larger than {MAX_JSON_BYTES} bytes")
    try:
        # not strict: save writes NaN where a hierarchy's info holds one (Python's json reads it back)
        doc = loads_bounded(str(z["json"]), strict=False)
    except ValueError as exc:
        raise ReadError(f"{path}: its JSON document is unreadable ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("levels"), list):
        raise ReadError(f"{path}: its JSON document must be an object with a 'levels' list")
    for key in ("params", "meta"):
        if not isinstance(doc.get(key), dict):
            raise ReadError(f"{path}: its JSON document's {key!r} must be an object")
    for k, lvdoc in enumerate(doc["levels"]):
        if (not isinstance(lvdoc, dict) or not isinstance(lvdoc.get("info"), dict)
                or not isinstance(lvdoc.get("level"), int) or isinstance(lvdoc.get("level"), bool)
                or lvdoc["level"] < 0):
            raise ReadError(f"{path}: level {k}: its JSON entry must hold an integer 'level' >= 0 and an 'info' "
                            "object")
    return doc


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
                                    flags, loops, lvdoc["info"]))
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
