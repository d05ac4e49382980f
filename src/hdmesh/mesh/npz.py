"""The ``hierarchy.npz`` file: its layout constants and the helpers of :meth:`Hierarchy.save` and
:func:`load` (stable zip bytes, the JSON document, the index contract checked on reading).  The layout is
specified in ``docs/formats.md``.
"""

from __future__ import annotations

import json
import zipfile

import numpy as np

from hdmesh.errors import (
    InputError,
    ReadError,
)
from hdmesh.io.jsonsafe import json_default, loads_bounded
from hdmesh.kernel.quantization import frame_problem

NPZ_FORMAT = "hdmesh-hierarchy"


NPZ_VERSION = 1


#: the npz's JSON document (params, meta, level info) is refused beyond this size
MAX_JSON_BYTES = 64 * 2**20


def _dumps_doc(h) -> str:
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


def _check_loaded(h, path: str) -> None:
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
