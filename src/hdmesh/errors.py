"""One exception tree for hdmesh (shapely style).

Every error that hdmesh raises on bad input derives from :class:`HdmeshError`,
and from :class:`ValueError` where the problem is a bad value, so callers can
catch either.  Messages name the argument and say what is wrong, on one line;
the CLI prints them as ``hdmesh: error: <message>`` and exits with status 2 for an
:class:`OptionError` (the command line itself is wrong) and 1 for every other error (the data, or
the place to write, is wrong; :class:`OutputRefusedError` is one of these).
"""

from __future__ import annotations

__all__ = [
    "HdmeshError",
    "InputError",
    "InvalidShapeError",
    "NonFiniteError",
    "NonIntegerError",
    "DuplicatePointsError",
    "DegenerateInputError",
    "CoordinateRangeError",
    "SegmentError",
    "SparseCloudError",
    "ReadError",
    "MissingDependencyError",
    "WriteError",
    "StreamError",
    "StreamTruncatedError",
    "StreamCorruptError",
    "StreamSourceError",
    "StreamLimitError",
    "OptionError",
    "OutputRefusedError",
    "ManifestError",
]


class HdmeshError(Exception):
    """Root of every error hdmesh raises on purpose.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.load("no/such/hierarchy.npz")
    ... except hdmesh.HdmeshError as exc:   # every error hdmesh raises on purpose
    ...     print(type(exc).__name__)
    ReadError
    """


class InputError(HdmeshError, ValueError):
    """An argument has a bad value.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.quantize([[0.0, 0.0], [1.0, 2.0]], bits=0)
    ... except ValueError as exc:         # an InputError is a ValueError too
    ...     print(isinstance(exc, hdmesh.InputError), exc)
    True bits must be between 1 and 62, got 0
    """


class InvalidShapeError(InputError):
    """An array has the wrong shape or dtype.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.quantize([1.0, 2.0, 3.0], bits=8)
    ... except hdmesh.InvalidShapeError as exc:
    ...     print("refused:", type(exc).__name__)
    refused: InvalidShapeError
    """


class NonFiniteError(InputError):
    """Coordinates contain NaN or infinity.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.quantize([[0.0, 0.0], [float("nan"), 1.0]], bits=8)
    ... except hdmesh.NonFiniteError as exc:
    ...     print("refused:", type(exc).__name__)
    refused: NonFiniteError
    """


class NonIntegerError(InputError):
    """Integer coordinates were required but a value is not an integer.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.delaunay2d([[0, 0], [1, 0], [0.5, 1]])
    ... except hdmesh.NonIntegerError as exc:   # the kernel takes integer coordinates (see quantize)
    ...     print("refused:", type(exc).__name__)
    refused: NonIntegerError
    """


class DuplicatePointsError(InputError):
    """Two or more input rows are the same point.

    ``pairs`` holds ``(first_row, duplicate_row)`` for the duplicates found.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.delaunay2d([[0, 0], [4, 0], [0, 4], [4, 0]])
    ... except hdmesh.DuplicatePointsError as exc:
    ...     print(exc.pairs)
    [(1, 3)]
    """

    def __init__(self, message: str, pairs=None):
        super().__init__(message)
        self.pairs = pairs


class DegenerateInputError(InputError):
    """Too few points, or all points collinear (2D) / coplanar (3D).

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.delaunay2d([[0, 0], [1, 1], [2, 2], [3, 3]])
    ... except hdmesh.DegenerateInputError as exc:
    ...     print("refused:", type(exc).__name__)
    refused: DegenerateInputError
    """


class CoordinateRangeError(InputError):
    """Coordinates span more than the range in which the predicates are exact.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.delaunay2d([[0, 0], [2**62, 0], [0, 1]])
    ... except hdmesh.CoordinateRangeError as exc:
    ...     print("refused:", type(exc).__name__)
    refused: CoordinateRangeError
    """


class SegmentError(InputError):
    """Constraint segments cross, repeat, or do not close into loops.

    Examples
    --------
    >>> import hdmesh
    >>> square = [[0, 0], [4, 0], [4, 4], [0, 4]]
    >>> try:
    ...     hdmesh.constrained_delaunay2d(square, [[0, 2], [1, 3]])   # the two diagonals cross
    ... except hdmesh.SegmentError as exc:
    ...     print("refused:", type(exc).__name__)
    refused: SegmentError
    """


class SparseCloudError(InputError):
    """A point cloud so sparse that no alpha within [alpha_min, alpha_max] makes it one solid using every
    point; ``needed`` is the alpha it would need (the optimal single alpha, in the message's units).

    Examples
    --------
    >>> err = SparseCloudError("points: no alpha up to alpha_max makes one solid", needed=2.5)
    >>> err.needed, isinstance(err, InputError)
    (2.5, True)
    """

    def __init__(self, message: str, needed=None):
        super().__init__(message)
        self.needed = needed


class OptionError(InputError):
    """Options contradict each other or are out of range.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.quantize([[0.0, 0.0], [1.0, 1.0]], bits=99)
    ... except hdmesh.OptionError as exc:   # the command line exits 2 (a usage error) for these
    ...     print(exc)
    bits must be between 1 and 62, got 99
    """


class OutputRefusedError(OptionError):
    """``-o`` names a place that exists and that hdmesh will not replace: an input, a folder holding
    one, the current folder, a folder instead of a file (or the reverse), a dangling link, or files
    hdmesh did not write (without ``force``).

    The options are well formed; the file system refuses them, so the CLI exits 1 (a data error), not
    2.  An :class:`OptionError` too, so code that caught OptionError for these still does.

    Examples
    --------
    >>> import os, tempfile
    >>> from hdmesh.io.outputs import checked_output_file
    >>> folder = tempfile.mkdtemp()
    >>> try:
    ...     checked_output_file(folder)          # -o names a folder where a file goes
    ... except OutputRefusedError as exc:
    ...     print(isinstance(exc, OptionError), "is a folder" in str(exc))
    True True
    """


class ManifestError(InputError):
    """A batch manifest is malformed: a bad record, an unknown command, a missing input, a bad option.

    The message names the manifest and the line (``jobs.jsonl:3: ...``).

    Examples
    --------
    >>> import os, tempfile
    >>> from hdmesh.batch import read_manifest
    >>> jobs = os.path.join(tempfile.mkdtemp(), "jobs.jsonl")
    >>> with open(jobs, "w") as fh:
    ...     _ = fh.write('{"command": "mesh9d", "input": "a.png"}\\n')
    >>> try:
    ...     read_manifest([jobs])
    ... except ManifestError as exc:
    ...     print(str(exc).split(": ")[0].endswith("jobs.jsonl:1"))
    True
    """


class ReadError(HdmeshError, OSError):
    """A file is missing, unreadable, or of an unknown format.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.read("no/such/result")
    ... except hdmesh.ReadError as exc:   # an OSError too
    ...     print(isinstance(exc, OSError))
    True
    """


class MissingDependencyError(HdmeshError, ImportError):
    """An optional package that a function needs is not installed; the message says how to install it.

    Examples
    --------
    >>> err = MissingDependencyError("reading NIfTI needs nibabel: pip install 'hdmesh[nifti]'")
    >>> isinstance(err, ImportError), isinstance(err, HdmeshError)
    (True, True)
    """


class WriteError(HdmeshError, OSError):
    """A result cannot be written (no space left, no permission, ...).

    Raised after the temporary file or folder has been removed: nothing half-written is left and an
    existing result is as it was.  ``path`` is the file that failed (or None), ``reason`` the
    operating system's words.

    Examples
    --------
    >>> import os, tempfile
    >>> from hdmesh.io.outputs import write_file_atomic
    >>> blocker = os.path.join(tempfile.mkdtemp(), "a-file")
    >>> open(blocker, "w").close()
    >>> try:
    ...     write_file_atomic(os.path.join(blocker, "x.hdm"), b"data")   # a parent that is a file
    ... except WriteError as exc:
    ...     print("nothing was written" in str(exc) or "cannot write" in str(exc))
    True
    """

    def __init__(self, message: str, path=None, reason=None):
        super().__init__(message)
        self.path = path
        self.reason = reason


class StreamError(HdmeshError, ValueError):
    """An .hdm stream is malformed.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.decode(b"not a stream at all")
    ... except hdmesh.StreamError as exc:
    ...     print(type(exc).__name__ in ("StreamError", "StreamTruncatedError"))
    True
    """


class StreamTruncatedError(StreamError):
    """The stream ends before a layer is complete.

    ``levels`` holds what could be decoded from the complete layers (or None).

    Examples
    --------
    >>> import numpy as np
    >>> import hdmesh
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])
    >>> lv = Level(0, np.arange(4), [[0, 1, 2], [1, 3, 2]], [True] * 4, [np.array([0, 1, 3, 2])])
    >>> data = hdmesh.encode(Hierarchy("2d", pts, [lv], Frame.identity(2)))
    >>> try:
    ...     hdmesh.decode(data[:-10])
    ... except hdmesh.StreamTruncatedError as exc:
    ...     print("truncated" in str(exc))
    True
    """

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


class StreamCorruptError(StreamError):
    """A checksum does not match: the stream was damaged.

    Examples
    --------
    >>> import numpy as np
    >>> import hdmesh
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])
    >>> lv = Level(0, np.arange(4), [[0, 1, 2], [1, 3, 2]], [True] * 4, [np.array([0, 1, 3, 2])])
    >>> data = bytearray(hdmesh.encode(Hierarchy("2d", pts, [lv], Frame.identity(2))))
    >>> data[len(data) // 2] ^= 0x10     # one bit flipped
    >>> try:
    ...     hdmesh.decode(bytes(data))
    ... except hdmesh.StreamCorruptError as exc:
    ...     print("damaged" in str(exc))
    True
    """


class StreamSourceError(StreamError, ReadError):
    """``data`` given to a stream reader is neither bytes, a readable path nor a binary file object.

    Both a :class:`StreamError` (the argument is bad) and a :class:`ReadError` (an ``OSError``: a path
    names no readable file), as :class:`io.UnsupportedOperation` is both ``OSError`` and ``ValueError``.

    Examples
    --------
    >>> import hdmesh
    >>> try:
    ...     hdmesh.decode(12345)
    ... except hdmesh.StreamSourceError as exc:
    ...     print(isinstance(exc, hdmesh.StreamError), isinstance(exc, OSError))
    True True
    """


class StreamLimitError(StreamError):
    """The stream asks for more than a stated decoding limit (``max_nodes``, ``max_levels``,
    ``max_loops``, ``max_frames``, ``max_mesh_nodes``; docs/stream.md 3.1) or than the memory there is.

    The stream may be valid: decode it with a larger limit (the message names the option), fewer
    ``levels``, or on a machine with more memory.  ``limit`` names the option (None: memory).

    Examples
    --------
    >>> import numpy as np
    >>> import hdmesh
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])
    >>> lv = Level(0, np.arange(4), [[0, 1, 2], [1, 3, 2]], [True] * 4, [np.array([0, 1, 3, 2])])
    >>> data = hdmesh.encode(Hierarchy("2d", pts, [lv], Frame.identity(2)))
    >>> try:
    ...     hdmesh.decode(data, max_nodes=3)
    ... except hdmesh.StreamLimitError as exc:
    ...     print(exc.limit)
    max_nodes
    """

    def __init__(self, message: str, limit=None):
        super().__init__(message)
        self.limit = limit
