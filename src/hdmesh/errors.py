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
    """Root of every error hdmesh raises on purpose."""


class InputError(HdmeshError, ValueError):
    """An argument has a bad value."""


class InvalidShapeError(InputError):
    """An array has the wrong shape or dtype."""


class NonFiniteError(InputError):
    """Coordinates contain NaN or infinity."""


class NonIntegerError(InputError):
    """Integer coordinates were required but a value is not an integer."""


class DuplicatePointsError(InputError):
    """Two or more input rows are the same point.

    ``pairs`` holds ``(first_row, duplicate_row)`` for the duplicates found.
    """

    def __init__(self, message: str, pairs=None):
        super().__init__(message)
        self.pairs = pairs


class DegenerateInputError(InputError):
    """Too few points, or all points collinear (2D) / coplanar (3D)."""


class CoordinateRangeError(InputError):
    """Coordinates span more than the range in which the predicates are exact."""


class SegmentError(InputError):
    """Constraint segments cross, repeat, or do not close into loops."""


class OptionError(InputError):
    """Options contradict each other or are out of range."""


class OutputRefusedError(OptionError):
    """``-o`` names a place that exists and that hdmesh will not replace: an input, a folder holding
    one, the current folder, a folder instead of a file (or the reverse), a dangling link, or files
    hdmesh did not write (without ``force``).

    The options are well formed; the file system refuses them, so the CLI exits 1 (a data error), not
    2.  An :class:`OptionError` too, so code that caught OptionError for these still does.
    """


class ManifestError(InputError):
    """A batch manifest is malformed: a bad record, an unknown command, a missing input, a bad option.

    The message names the manifest and the line (``jobs.jsonl:3: ...``).
    """


class ReadError(HdmeshError, OSError):
    """A file is missing, unreadable, or of an unknown format."""


class MissingDependencyError(HdmeshError, ImportError):
    """An optional package that a function needs is not installed; the message says how to install it."""


class WriteError(HdmeshError, OSError):
    """A result cannot be written (no space left, no permission, ...).

    Raised after the temporary file or folder has been removed: nothing half-written is left and an
    existing result is as it was.  ``path`` is the file that failed (or None), ``reason`` the
    operating system's words.
    """

    def __init__(self, message: str, path=None, reason=None):
        super().__init__(message)
        self.path = path
        self.reason = reason


class StreamError(HdmeshError, ValueError):
    """An .hdm stream is malformed."""


class StreamTruncatedError(StreamError):
    """The stream ends before a layer is complete.

    ``levels`` holds what could be decoded from the complete layers (or None).
    """

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


class StreamCorruptError(StreamError):
    """A checksum does not match: the stream was damaged."""


class StreamSourceError(StreamError, ReadError):
    """``data`` given to a stream reader is neither bytes, a readable path nor a binary file object.

    Both a :class:`StreamError` (the argument is bad) and a :class:`ReadError` (an ``OSError``: a path
    names no readable file), as :class:`io.UnsupportedOperation` is both ``OSError`` and ``ValueError``.
    """


class StreamLimitError(StreamError):
    """The stream asks for more than a stated decoding limit (``max_nodes``, ``max_levels``,
    ``max_loops``, ``max_frames``, ``max_mesh_nodes``; docs/stream.md 3.1) or than the memory there is.

    The stream may be valid: decode it with a larger limit (the message names the option), fewer
    ``levels``, or on a machine with more memory.  ``limit`` names the option (None: memory).
    """

    def __init__(self, message: str, limit=None):
        super().__init__(message)
        self.limit = limit
