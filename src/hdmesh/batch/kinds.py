"""What a file is to a batch, by its name alone: the extensions of each job kind, masks, ignored names.

Shared by the manifest of local folders and globs (:mod:`hdmesh.batch.manifest`) and of folders and
globs on fsspec URLs (:mod:`hdmesh.batch.urlsource`), so both follow one rule (``docs/batch.md``).
"""

from __future__ import annotations

import os
import posixpath

from hdmesh.io.models import POINT_FORMATS, VOLUME_FORMATS
from hdmesh.io.video import IMAGE_EXTENSIONS

__all__ = ["IMAGE_EXTENSIONS", "VIDEO_EXTENSIONS", "MODEL_EXTENSIONS", "MANIFEST_EXTENSIONS", "LOG_NAME",
           "STREAM_SUFFIX", "MASK_SUFFIXES", "stem", "is_mask", "ignored", "kind_of"]

MANIFEST_EXTENSIONS = (".csv", ".jsonl", ".ndjson", ".json")
VIDEO_EXTENSIONS = (".mp4", ".m4v", ".mkv", ".avi", ".mov", ".webm", ".264", ".h264", ".265", ".h265", ".hevc",
                    ".y4m", ".mpg", ".mpeg", ".ts")
MODEL_EXTENSIONS = tuple(dict.fromkeys(POINT_FORMATS + VOLUME_FORMATS))
#: the batch's own log under ROOT, never a job's name
LOG_NAME = "batch.jsonl"
STREAM_SUFFIX = ".hdm"
MASK_SUFFIXES = ("_mask", "-mask", ".mask")
_IGNORED_PREFIXES = ("readme", "license", "licence", "copying")


def stem(path) -> str:
    """The name without its kind's extension (``f000`` of ``f000.png``, ``ct`` of ``ct.nii.gz``)."""
    name = os.path.basename(os.path.normpath(path)) if "://" not in str(path) else \
        posixpath.basename(str(path).rstrip("/"))
    low = name.lower()
    for ext in (".nii.gz",) + MODEL_EXTENSIONS + IMAGE_EXTENSIONS + VIDEO_EXTENSIONS + (STREAM_SUFFIX, ".yuv"):
        if low.endswith(ext) and len(name) > len(ext):
            return name[: -len(ext)]
    return os.path.splitext(name)[0] or name


def is_mask(path) -> bool:
    """An image named ``*_mask.*`` (``-mask``, ``.mask``) or in a ``masks/`` folder is a mask, never a job."""
    parent = posixpath.basename(posixpath.dirname(str(path))) if "://" in str(path) else \
        os.path.basename(os.path.dirname(path))
    return stem(path).lower().endswith(MASK_SUFFIXES) or parent == "masks"


def ignored(name: str) -> bool:
    low = name.lower()
    return name.startswith(".") or low.startswith(_IGNORED_PREFIXES) or low == LOG_NAME


def kind_of(name: str):
    """The command a file of this name is a job of (``mesh2d``, ``track``, ``mesh3d``), or None."""
    low = name.lower()
    if low.endswith(IMAGE_EXTENSIONS):
        return "mesh2d"
    if low.endswith(VIDEO_EXTENSIONS):
        return "track"
    if low.endswith(MODEL_EXTENSIONS):
        return "mesh3d"
    return None
