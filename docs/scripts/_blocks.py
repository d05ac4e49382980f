"""One marked block of a generated markdown file, replaced in place (the scripts that each regenerate
a table of docs/video_results.md share the file)."""

from __future__ import annotations

import pathlib
import sys


def write_block(path, text: str, begin: str, end: str) -> None:
    """Put ``text`` (which starts with ``begin`` and ends with ``end``) where the file's block is, or at
    its end."""
    path = pathlib.Path(path)
    old = path.read_text() if path.exists() else ""
    if begin in old and end in old:
        new = old[:old.index(begin)] + text + old[old.index(end) + len(end):]
    else:
        new = old.rstrip("\n") + "\n\n" + text + "\n"
    path.write_text(new)
    print(f"wrote {path}", file=sys.stderr)
