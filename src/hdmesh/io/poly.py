"""Reading Triangle's ``.poly`` files (a planar straight-line graph) as Triangle writes and reads them.

The format (Shewchuk's Triangle, https://www.cs.cmu.edu/~quake/triangle.poly.html)::

    <# vertices> <dimension = 2> <# attributes> <# boundary markers (0 or 1)>
    <vertex #> <x> <y> [attributes] [boundary marker]          (one line per vertex)
    <# segments> <# boundary markers (0 or 1)>
    <segment #> <endpoint> <endpoint> [boundary marker]        (one line per segment)
    <# holes>
    <hole #> <x> <y>                                           (one line per hole)
    [<# regions>                                               (optional section)
    <region #> <x> <y> <attribute> [maximum area]]             (one line per region)

What is accepted, and why:

* ``#`` starts a comment anywhere on a line; blank lines are skipped (as Triangle does).
* Header fields after the first may be left out (Triangle's defaults: dimension 2, no attributes,
  no markers; no segment markers).  Numbers are Python floats (``0.418893E+02``, ``-.5``).
* Numbering starts at 0 or 1, set by the first vertex's number; vertices must then be numbered
  consecutively, and segment end points name those numbers.  Segment, hole and region numbers
  are read and not checked (Triangle ignores them too).
* A vertex count of 0 means the vertices are in the ``.node`` file of the same base name
  (``face.poly`` -> ``face.node``), read with the same rules.
* Vertex and segment lines must hold exactly the fields the header announces (a mismatch would
  shift markers into coordinates); a region line holds 4 or 5 fields (Triangle copies the
  attribute into a missing area; here a missing area is NaN).

Every problem is one :class:`hdmesh.errors.ReadError` naming the file and the line
(``box.poly:12: ...``); a file that ends early says which section it was reading.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import ReadError

__all__ = ["Poly", "PolyMesh", "read_poly", "triangulate_poly"]


@dataclass(frozen=True)
class Poly:
    """A planar straight-line graph read from a ``.poly`` file (arrays read-only).

    Attributes
    ----------
    vertices : ndarray of shape (n, 2), float64
    vertex_attributes : ndarray of shape (n, a), float64
    vertex_markers : ndarray of shape (n,), int64, or None when the file has none
    segments : ndarray of shape (k, 2), int64
        Rows of ``vertices`` (0-based, whatever the file's numbering).
    segment_markers : ndarray of shape (k,), int64, or None
    holes : ndarray of shape (h, 2), float64
    regions : ndarray of shape (r, 3), float64
        ``(x, y, attribute)`` rows, as :func:`hdmesh.constrained_delaunay2d` takes them.
    region_areas : ndarray of shape (r,), float64
        The maximum-area column (NaN where the line has none); hdmesh does not refine, so it is
        read and not used.
    first_number : int
        0 or 1: the numbering of the file.
    node_file : str or None
        The ``.node`` file the vertices came from (vertex count 0), else None.
    source : str or None
        The ``.poly`` file read (errors of :meth:`triangulate` name it).
    """

    vertices: np.ndarray
    vertex_attributes: np.ndarray
    vertex_markers: np.ndarray | None
    segments: np.ndarray
    segment_markers: np.ndarray | None
    holes: np.ndarray
    regions: np.ndarray
    region_areas: np.ndarray
    first_number: int
    node_file: str | None = None
    source: str | None = None

    def triangulate(self, *, convex_hull: bool = False) -> PolyMesh:
        """The constrained Delaunay mesh of the PSLG by Triangle's ``-p`` rule (``-pA`` with regions).

        Integer vertices whose extent is below ``2**26`` go to the kernel as they are; other
        vertices are quantized onto a ``2**26`` grid (:func:`hdmesh.quantize`), and the hole and
        region points mapped by the same affine map (not rounded), so a PSLG whose features are
        much larger than ``extent / 2**26`` keeps its topology.  The mesh's vertices are the
        file's own coordinates.  ``convex_hull`` is Triangle's ``-c``.
        """
        return triangulate_poly(self, convex_hull=convex_hull)


@dataclass(frozen=True)
class PolyMesh:
    """A triangulated PSLG.

    Attributes
    ----------
    points : ndarray of shape (n, 2), float64
        The file's vertices (every row, used or not).
    simplices : ndarray of shape (m, 3), int64
        Counter-clockwise triangles (rows of ``points``).
    attributes : ndarray of shape (m,), float64, or None
        The region attribute of each triangle (0.0 outside every region), None without regions.
    scale : float
        1.0 when the integer vertices were used as they are, else the quantization step.
    """

    points: np.ndarray
    simplices: np.ndarray
    attributes: np.ndarray | None
    scale: float


def triangulate_poly(poly: Poly, *, convex_hull: bool = False) -> PolyMesh:
    """:meth:`Poly.triangulate` as a function."""
    from hdmesh.errors import DuplicatePointsError, HdmeshError
    from hdmesh.kernel import constrained_delaunay2d, quantize
    from hdmesh.kernel.predicates2d import MAX_EXTENT_BITS

    xy = np.asarray(poly.vertices, np.float64)
    integral = bool((xy == np.round(xy)).all()) and bool((np.abs(xy) < 2.0**52).all())
    if integral and float((xy.max(axis=0) - xy.min(axis=0)).max()) < 2**MAX_EXTENT_BITS:
        pts, origin, scale = xy.astype(np.int64), np.zeros(2), 1.0
    else:
        q = quantize(xy, MAX_EXTENT_BITS)
        if q.n_merged:
            raise DuplicatePointsError(f"{q.n_merged} vertices are closer than the grid step {q.scale:.3g} of a "
                                       f"2**{MAX_EXTENT_BITS} grid (or repeat)")
        pts, origin, scale = q.points, q.origin, q.scale
    holes = (np.asarray(poly.holes) - origin) / scale
    regions = np.asarray(poly.regions, np.float64).copy()
    regions[:, :2] = (regions[:, :2] - origin) / scale
    try:
        out = constrained_delaunay2d(pts, poly.segments, holes=holes, regions=regions if len(regions) else None,
                                     convex_hull=convex_hull, rule="pslg")
    except HdmeshError as exc:
        raise _in_file_terms(exc, poly) from None
    tri, attr = out if len(regions) else (out, None)
    return PolyMesh(readonly(xy), readonly(tri), None if attr is None else readonly(attr), float(scale))


class _Lines:
    """The data lines of a file: (line number, fields), comments and blank lines dropped."""

    def __init__(self, path: str):
        self.name = os.path.basename(path)
        try:
            with open(path, "rb") as f:
                raw = f.read()
        except FileNotFoundError:
            raise ReadError(f"{path}: no such file") from None
        except OSError as exc:
            raise ReadError(f"{path}: cannot read it ({exc.strerror or exc})") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ReadError(f"{path}: not a text file (not UTF-8 / ASCII)") from None
        self.items = []
        for k, line in enumerate(text.splitlines(), start=1):
            fields = line.split("#", 1)[0].split()
            if fields:
                self.items.append((k, fields))
        self.pos = 0
        self.last = len(text.splitlines())

    def next(self, what: str):
        if self.pos >= len(self.items):
            raise ReadError(f"{self.name}:{self.last}: the file ends before {what}")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def at_end(self) -> bool:
        return self.pos >= len(self.items)

    def error(self, line: int, message: str) -> ReadError:
        return ReadError(f"{self.name}:{line}: {message}")

    def int_field(self, line: int, token: str, what: str) -> int:
        try:
            return int(token)
        except ValueError:
            try:
                v = float(token)
            except ValueError:
                v = math.nan
            if v.is_integer():
                return int(v)
            raise self.error(line, f"{what} must be an integer, got {token!r}") from None

    def float_field(self, line: int, token: str, what: str) -> float:
        try:
            v = float(token)
        except ValueError:
            raise self.error(line, f"{what} must be a number, got {token!r}") from None
        if not math.isfinite(v):
            raise self.error(line, f"{what} is not finite ({token!r})")
        return v

    def count(self, line: int, token: str, what: str) -> int:
        v = self.int_field(line, token, what)
        if v < 0:
            raise self.error(line, f"{what} must be >= 0, got {v}")
        return v


def _read_vertices(lines: _Lines, header_line: int, header: list, *, allow_zero: bool):
    """The vertex section after its header ``header`` (already split): (xy, attrs, markers, first)."""
    n = lines.count(header_line, header[0], "the vertex count")
    dim = lines.int_field(header_line, header[1], "the dimension") if len(header) > 1 else 2
    if dim != 2:
        raise lines.error(header_line, f"the dimension must be 2, got {dim}")
    nattr = lines.count(header_line, header[2], "the attribute count") if len(header) > 2 else 0
    nmark = lines.count(header_line, header[3], "the boundary-marker count") if len(header) > 3 else 0
    if nmark > 1:
        raise lines.error(header_line, f"the boundary-marker count must be 0 or 1, got {nmark}")
    if n == 0 and allow_zero:
        return None
    if n == 0:
        raise lines.error(header_line, "the vertex count is 0: no vertices")
    xy = np.empty((n, 2), np.float64)
    attrs = np.empty((n, nattr), np.float64)
    marks = np.empty(n, np.int64) if nmark else None
    width = 3 + nattr + nmark
    first = 0
    for i in range(n):
        line, f = lines.next(f"vertex {i + 1} of {n}")
        if len(f) != width:
            raise lines.error(line, f"a vertex line needs {width} fields (number, x, y, {nattr} attribute(s), "
                                    f"{nmark} marker(s)) as the header says, got {len(f)}")
        num = lines.int_field(line, f[0], "the vertex number")
        if i == 0:
            if num not in (0, 1):
                raise lines.error(line, f"the first vertex must be numbered 0 or 1, got {num}")
            first = num
        elif num != first + i:
            raise lines.error(line, f"vertex numbers must be consecutive: expected {first + i}, got {num}")
        xy[i, 0] = lines.float_field(line, f[1], f"vertex {num}'s x")
        xy[i, 1] = lines.float_field(line, f[2], f"vertex {num}'s y")
        for k in range(nattr):
            attrs[i, k] = lines.float_field(line, f[3 + k], f"vertex {num}'s attribute {k + 1}")
        if nmark:
            marks[i] = lines.int_field(line, f[3 + nattr], f"vertex {num}'s boundary marker")
    return xy, attrs, marks, first


def _read_node_file(path: str, poly_name: str):
    if not os.path.exists(path):
        raise ReadError(f"{poly_name}: the vertex count is 0, so the vertices are in {os.path.basename(path)}, "
                        f"which does not exist")
    lines = _Lines(path)
    line, header = lines.next("the vertex header")
    return _read_vertices(lines, line, header, allow_zero=False)


def read_poly(path) -> Poly:
    """Read a Triangle ``.poly`` file (and its ``.node`` file when the vertex count is 0).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Poly
        Vertices, attributes and markers, 0-based segments with markers, holes and regions.

    Raises
    ------
    ReadError
        A missing or unreadable file, or a malformed one: the message names the file and line.

    Examples
    --------
    >>> import os, tempfile
    >>> text = "4 2 0 0\\n1 0 0\\n2 4 0\\n3 4 4\\n4 0 4\\n4 0\\n1 1 2\\n2 2 3\\n3 3 4\\n4 4 1\\n0\\n"
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "square.poly")
    ...     with open(p, "w") as f:
    ...         _ = f.write(text)
    ...     poly = read_poly(p)
    >>> poly.segments.tolist(), poly.first_number
    ([[0, 1], [1, 2], [2, 3], [3, 0]], 1)
    """
    path = os.fspath(path)
    lines = _Lines(path)
    line, header = lines.next("the vertex header")
    got = _read_vertices(lines, line, header, allow_zero=True)
    node_file = None
    if got is None:
        node_file = os.path.splitext(path)[0] + ".node"
        got = _read_node_file(node_file, lines.name)
    xy, attrs, vmarks, first = got
    n = len(xy)

    line, f = lines.next("the segment header")
    k = lines.count(line, f[0], "the segment count")
    smark = lines.count(line, f[1], "the segment-marker count") if len(f) > 1 else 0
    if smark > 1:
        raise lines.error(line, f"the segment-marker count must be 0 or 1, got {smark}")
    segs = np.empty((k, 2), np.int64)
    smarks = np.empty(k, np.int64) if smark else None
    for i in range(k):
        line, f = lines.next(f"segment {i + 1} of {k}")
        if len(f) != 3 + smark:
            raise lines.error(line, f"a segment line needs {3 + smark} fields (number, two end points"
                                    f"{', marker' if smark else ''}), got {len(f)}")
        for j in (0, 1):
            v = lines.int_field(line, f[1 + j], "a segment end point")
            if not first <= v < first + n:
                raise lines.error(line, f"segment {f[0]} names vertex {v}, but the vertices are numbered "
                                        f"{first}..{first + n - 1}")
            segs[i, j] = v - first
        if smark:
            smarks[i] = lines.int_field(line, f[3], "a segment's boundary marker")

    line, f = lines.next("the hole count")
    h = lines.count(line, f[0], "the hole count")
    holes = np.empty((h, 2), np.float64)
    for i in range(h):
        line, f = lines.next(f"hole {i + 1} of {h}")
        if len(f) != 3:
            raise lines.error(line, f"a hole line needs 3 fields (number, x, y), got {len(f)}")
        holes[i] = [lines.float_field(line, f[1], "a hole's x"), lines.float_field(line, f[2], "a hole's y")]

    regions = np.empty((0, 3), np.float64)
    areas = np.empty(0, np.float64)
    if not lines.at_end():
        line, f = lines.next("the region count")
        r = lines.count(line, f[0], "the region count")
        regions = np.empty((r, 3), np.float64)
        areas = np.full(r, np.nan)
        for i in range(r):
            line, f = lines.next(f"region {i + 1} of {r}")
            if len(f) not in (4, 5):
                raise lines.error(line, f"a region line needs 4 or 5 fields (number, x, y, attribute[, maximum "
                                        f"area]), got {len(f)}")
            regions[i] = [lines.float_field(line, f[1], "a region's x"), lines.float_field(line, f[2], "a region's y"),
                          lines.float_field(line, f[3], "a region's attribute")]
            if len(f) == 5:
                areas[i] = lines.float_field(line, f[4], "a region's maximum area")
    if not lines.at_end():
        line, f = lines.next("")
        raise lines.error(line, f"unexpected data after the last section: {' '.join(f)[:40]!r}")
    return Poly(readonly(xy), readonly(attrs), None if vmarks is None else readonly(vmarks), readonly(segs),
                None if smarks is None else readonly(smarks), readonly(holes), readonly(regions), readonly(areas),
                first, node_file, path)


def _in_file_terms(exc, poly: Poly):
    """The kernel's error, naming the file; its ``point`` / ``segments row`` numbers are 0-based rows, so
    with a 1-based file say so (the kernel's message cannot know the file's numbering)."""
    name = os.path.basename(poly.source) if poly.source else "the .poly file"
    note = ""
    if poly.first_number == 1 and any(w in str(exc) for w in ("point", "row")):
        note = " (0-based rows: the file's vertex and segment numbers are one more)"
    try:
        return type(exc)(f"{name}: {exc}{note}")
    except TypeError:  # an exception class with other constructor arguments
        return exc
