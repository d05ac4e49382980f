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


def _mask_of(info):
    """The keep flags of a level's ``mask`` alpha description (a bool ndarray or 0/1 list), or None."""
    alpha = info.get("alpha") if isinstance(info, dict) else None
    if isinstance(alpha, dict) and alpha.get("mode") == "mask" and "keep" in alpha:
        return np.asarray(alpha["keep"]).astype(bool).ravel()
    return None


def _doc_info(k, info):
    """``info`` for the JSON document: a mask's flags leave it for the array ``level_<k>_alpha_keep``
    (packed bits), the description keeps ``"keep_bits": count``."""
    flags = _mask_of(info)
    if flags is None:
        return info
    alpha = {key: v for key, v in info["alpha"].items() if key != "keep"}
    alpha["keep_bits"] = int(len(flags))
    return dict(info, alpha=alpha)


def mask_arrays(h) -> dict:
    """The packed keep flags of every mask level (``np.packbits``, big-endian bit order)."""
    out = {}
    for k, lv in enumerate(h.levels):
        flags = _mask_of(lv.info)
        if flags is not None:
            out[f"level_{k}_alpha_keep"] = np.packbits(flags)
    return out


def restore_mask(info, z, k: int, path: str):
    """``info`` with a mask's flags read back from ``level_<k>_alpha_keep`` (a bool ndarray)."""
    alpha = info.get("alpha")
    if not (isinstance(alpha, dict) and alpha.get("mode") == "mask" and "keep_bits" in alpha):
        return info
    n = alpha["keep_bits"]
    name = f"level_{k}_alpha_keep"
    if not isinstance(n, int) or isinstance(n, bool) or n < 0 or name + ".npy" not in z.zip.namelist():
        raise ReadError(f"{path}: level {k}: its mask needs the array {name} and an integer 'keep_bits'")
    packed = z[name]
    if packed.dtype != np.uint8 or packed.ndim != 1 or len(packed) != (n + 7) // 8:
        raise ReadError(f"{path}: level {k}: {name} must be {(n + 7) // 8} bytes (uint8) for {n} flags")
    restored = {key: v for key, v in alpha.items() if key != "keep_bits"}
    restored["keep"] = np.unpackbits(packed, count=n).astype(bool)
    return dict(info, alpha=restored)


def _dumps_doc(h) -> str:
    doc = {"params": h.params, "meta": h.meta,
           "levels": [{"level": lv.level, "info": _doc_info(k, lv.info)} for k, lv in enumerate(h.levels)]}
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
