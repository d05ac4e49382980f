"""The one progress display of the command line: a tqdm bar with an ETA on a terminal, plain lines in a
log when asked for, nothing otherwise.

Every long command (``mesh2d`` and ``mesh3d`` levels, ``track`` frames, ``batch`` jobs, ``decode``
levels) draws its progress through :class:`Progress`; the library reports through callbacks and never
draws (STYLE rule 9).  Where it goes (:func:`mode`):

* ``"bar"``: standard error is a terminal and ``-q`` is not given.  A tqdm bar, rewritten in place
  (tqdm pads a shorter line, so no characters of a longer one are left over), shown only once the work
  has taken :data:`DELAY_S` (a quick command draws nothing) and cleared when it ends: what stays on
  the screen is the command's own report.
* ``"lines"``: ``--progress`` or ``-v`` with standard error not a terminal (a log file, a pipe).  One
  whole line at most every :data:`LINE_INTERVAL_S` and one at the end, never a carriage return.
* ``None``: ``-q``, or standard error not a terminal and nothing asked for.  Nothing is written.

Lines written while a bar is shown (the compile notice) go through :func:`write`, which lifts the bar
first so the two never mix on one line.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "Phases", "mode", "write", "close_all", "DELAY_S", "LINE_INTERVAL_S"]

#: a bar appears only after this much work (seconds): a command done sooner draws nothing
DELAY_S = 0.5
#: the shortest time between two lines in "lines" mode (seconds): a log gets a line per step of a short
#: run and about one line every few seconds of a long one
LINE_INTERVAL_S = 5.0

# the bar's text: the ETA is tqdm's "remaining", after the "<"
_BAR = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} {unit} [{elapsed}<{remaining}]{postfix}"
_BAR_OPEN = "{desc}: {n_fmt} {unit} [{elapsed}, {rate_fmt}]{postfix}"  # total not known: no ETA
_LINE = "{desc}: {n_fmt}/{total_fmt} {unit}, {elapsed} elapsed, ETA {remaining}{postfix}"
_LINE_OPEN = "{desc}: {n_fmt} {unit}, {elapsed} elapsed{postfix}"

_ACTIVE: list = []  # the displays open now (write() lifts their bars, close_all() ends them)


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _size(stream):
    """None where the terminal tells its size (the bar follows it), else a fixed ``(columns, lines)``
    ($COLUMNS / $LINES or 80 x 24): tqdm draws nothing on a terminal that says it is 0 x 0."""
    import os
    import shutil

    try:
        if os.get_terminal_size(stream.fileno()).columns > 0:
            return None
    except (AttributeError, ValueError, OSError):
        pass
    return tuple(shutil.get_terminal_size())


def mode(args, stream=None) -> str | None:
    """``"bar"``, ``"lines"`` or ``None`` for the command line ``args`` (see the module docstring)."""
    if getattr(args, "quiet", False):
        return None
    if _isatty(sys.stderr if stream is None else stream):
        return "bar"
    if getattr(args, "progress", False) or getattr(args, "verbose", False):
        return "lines"
    return None


def write(line: str, stream=None) -> None:
    """Print ``line`` on standard error without breaking a bar that is shown."""
    stream = sys.stderr if stream is None else stream
    if any(p._bar is not None for p in _ACTIVE):
        from tqdm import tqdm

        tqdm.write(line, file=stream)
    else:
        print(line, file=stream, flush=True)


def close_all() -> None:
    """End every open display (the command line calls it when a command ends, by an error too, so that
    no bar is left under the error line)."""
    for p in list(_ACTIVE):
        p.close()


class Progress:
    """One display of ``done`` out of ``total`` ``unit`` (``total`` None: not known, no ETA).

    ``Progress(desc, total=..., unit=..., mode=mode(args))``; :meth:`update` after each step (with
    ``note``: a short text shown after the counts), :meth:`close` at the end (also as a context
    manager).  With ``mode`` None every method does nothing.
    """

    def __init__(self, desc: str, *, total: int | None = None, unit: str = "steps", mode: str | None = None,
                 stream=None):
        self.desc, self.total, self.unit, self.mode = desc, total, unit, mode
        self.stream = sys.stderr if stream is None else stream
        self.n = 0
        self.note = ""
        self.t0 = time.monotonic()
        self._last_line = None  # monotonic time of the last line ("lines")
        self._line_n = None     # the count that line showed
        self._bar = None
        if mode == "bar":
            from tqdm import tqdm

            size = _size(self.stream)
            self._bar = tqdm(total=total, desc=desc, unit=unit, file=self.stream, leave=False, delay=DELAY_S,
                             dynamic_ncols=size is None, ncols=size and size[0], nrows=size and size[1],
                             bar_format=_BAR if total is not None else _BAR_OPEN)
        if mode is not None:
            _ACTIVE.append(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def set_total(self, total: int | None) -> None:
        """The total once it is known (or changed)."""
        self.total = total
        if self._bar is not None:
            self._bar.total = total
            self._bar.bar_format = _BAR if total is not None else _BAR_OPEN  # drawn at the next update

    def update(self, n: int = 1, *, note: str | None = None) -> None:
        """``n`` more steps done; ``note`` replaces the text after the counts."""
        self.n += n
        if note is not None:
            self.note = note
        if self._bar is not None:
            if note is not None:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(n)
        elif self.mode == "lines":
            now = time.monotonic()
            if self._last_line is None or now - self._last_line >= LINE_INTERVAL_S:
                self._line(now)

    def close(self) -> None:
        """End the display: a bar is cleared, a log gets its last line."""
        if self in _ACTIVE:
            _ACTIVE.remove(self)
        if self._bar is not None:
            bar, self._bar = self._bar, None
            bar.close()
        elif self.mode == "lines" and self.n and self._line_n != self.n:
            self._line(time.monotonic())
        self.mode = None

    def _line(self, now: float) -> None:
        from tqdm import tqdm

        total = self.total
        fmt = _LINE if total is not None else _LINE_OPEN
        text = tqdm.format_meter(self.n if total is None else min(self.n, total), total, now - self.t0,
                                 prefix=self.desc, unit=self.unit, bar_format=fmt,
                                 postfix=self.note or None)
        print(text.replace("\r", ""), file=self.stream, flush=True)
        self._last_line, self._line_n = now, self.n


class Phases:
    """A library callback ``progress(phase, done, total)`` (hdmesh.track, hdmesh.codec.decode_stream) drawn
    as one :class:`Progress` per phase: ``"hdmesh COMMAND: PHASE"``, ``total`` None where not known.

    A phase ends when ``done`` reaches ``total``; the same phase starting again (``done`` going back:
    the next segment of ``track --segment``) opens a new display.
    """

    def __init__(self, desc: str, *, unit: str = "steps", mode: str | None = None, units=None):
        self.desc, self.unit, self.mode, self.units = desc, unit, mode, dict(units or {})
        self.bar, self.phase = None, None

    def __call__(self, phase, done, total) -> None:
        if self.mode is None:
            return
        if phase != self.phase or self.bar is None or done < self.bar.n:
            self.close()
            self.phase = phase
            self.bar = Progress(f"{self.desc}: {phase}", total=total, unit=self.units.get(phase, self.unit),
                                mode=self.mode)
        if total is not None and self.bar.total != total:
            self.bar.set_total(total)
        self.bar.update(done - self.bar.n)
        if total is not None and done >= total:
            self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self.bar, self.phase = None, None
