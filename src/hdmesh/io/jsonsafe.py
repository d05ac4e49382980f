"""JSON that is never trusted on the way in and never invalid on the way out.

* :func:`loads_bounded`: ``json.loads`` with a size and a nesting bound, and (``strict``) without
  the non-standard constants ``NaN``, ``Infinity`` and ``-Infinity`` or numbers that overflow to
  infinity (``1e999``).  ``json.loads`` recurses once per nesting level, so a deep document
  (``[[[[...]]]]``) raises ``RecursionError`` inside it: that, like every other fault, becomes one
  :class:`ValueError` whose message says what is wrong; callers re-raise it as their own error
  (:class:`hdmesh.errors.StreamError`, :class:`hdmesh.errors.ReadError`).
* :func:`finite_or_null`: a copy of a document with every non-finite float replaced by ``None``
  (JSON ``null``), for reports (``summary.json``) that must stay valid JSON whatever a measure gave.
* :func:`check_strict`: the first non-finite float or over-deep container of a document to be
  written as strict JSON (the stream's metadata), named by its key path, or None.
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["MAX_DEPTH", "loads_bounded", "finite_or_null", "check_strict", "json_default"]

#: containers nested deeper than this are refused (hdmesh's own documents nest 5 deep at most)
MAX_DEPTH = 64


def _reject_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _finite_float(text):
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"number {text[:20]} overflows to infinity")
    return v


def loads_bounded(text, *, max_bytes: int | None = None, max_depth: int = MAX_DEPTH, strict: bool = True):
    """Parse ``text`` (str or bytes) as JSON within the bounds; ``ValueError`` on any fault.

    >>> loads_bounded('{"a": [1, 2.5]}')
    {'a': [1, 2.5]}
    >>> loads_bounded('[' * 100000 + ']' * 100000)
    Traceback (most recent call last):
    ValueError: nested deeper than 64 levels
    >>> loads_bounded('{"a": NaN}')
    Traceback (most recent call last):
    ValueError: NaN is not a JSON number
    """
    if max_bytes is not None and len(text) > max_bytes:
        raise ValueError(f"{len(text)} bytes, more than the {max_bytes} allowed")
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError("not UTF-8 text") from None
    hooks = {"parse_constant": _reject_constant, "parse_float": _finite_float} if strict else {}
    try:
        doc = json.loads(text, **hooks)
    except RecursionError:
        raise ValueError(f"nested deeper than {max_depth} levels") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON ({exc.msg} at character {exc.pos})") from None
    _check_depth(doc, max_depth)
    return doc


def _check_depth(doc, max_depth: int) -> None:
    """Iterative (a recursive walk would meet the recursion limit this guards against)."""
    stack = [(doc, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            items = v.values()
        elif isinstance(v, list):
            items = v
        else:
            continue
        if d > max_depth:
            raise ValueError(f"nested deeper than {max_depth} levels")
        stack.extend((c, d + 1) for c in items if isinstance(c, (dict, list)))


def json_default(o):
    """``default=`` of ``json.dump`` for numpy scalars and arrays."""
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _walk(doc, path, depth, visit, limit):
    """Depth-first over containers, ``visit(value, path)`` on each leaf; refuses > ``limit`` levels
    (a guarded recursion: the limit is far below Python's)."""
    if depth > limit and isinstance(doc, (dict, list, tuple, np.ndarray)):
        raise ValueError(f"{_short(path) or 'the document'}: nested deeper than {limit} levels")
    if isinstance(doc, dict):
        return {k: _walk(v, f"{path}.{k}" if path else str(k), depth + 1, visit, limit) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [_walk(v, f"{path}[{i}]", depth + 1, visit, limit) for i, v in enumerate(doc)]
    if isinstance(doc, np.ndarray):
        return _walk(doc.tolist(), path, depth, visit, limit)
    return visit(doc, path)


def _short(path: str) -> str:
    return path if len(path) <= 80 else path[:38] + "..." + path[-38:]


def finite_or_null(doc):
    """``doc`` with NaN and infinities as ``None`` (tuples and arrays become lists, as JSON writes them).

    >>> finite_or_null({"psnr": [30.5, float("nan")], "fps": float("inf")})
    {'psnr': [30.5, None], 'fps': None}
    """
    def leaf(v, path):
        if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            return None
        return v

    # a report wraps documents read within MAX_DEPTH (a stream's params) a level or two deeper
    return _walk(doc, "", 1, leaf, 2 * MAX_DEPTH)


def check_strict(doc) -> str | None:
    """Why ``doc`` cannot be written as strict JSON (a non-finite number, too deep), or None.

    >>> check_strict({"params": {"dmax": [1.0, float("nan")]}})
    'params.dmax[1] is nan (JSON has no NaN or infinity)'
    """
    bad = []

    def leaf(v, path):
        if not bad and isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            bad.append(f"{_short(path) or 'the document'} is {float(v)} (JSON has no NaN or infinity)")
        return v

    try:
        _walk(doc, "", 1, leaf, MAX_DEPTH)
    except ValueError as exc:
        return str(exc)
    return bad[0] if bad else None
