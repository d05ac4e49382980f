"""One progress display (issue 13, item 5): a tqdm bar with an ETA on a terminal, nothing but the final
lines where stderr is not a terminal, whole lines (no carriage return) in a log with --progress / -v,
nothing with -q."""

from __future__ import annotations

import io
import os
import fcntl
import pty
import select
import struct
import subprocess
import sys
import termios
import time

import numpy as np
import pytest
from PIL import Image

from hdmesh.cli import progress as P
from tests._cli import run_cli
from tests._images import texture

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    d = tmp_path_factory.mktemp("progress_in")
    Image.fromarray(texture(48, 56, seed=3)).save(d / "img.png")
    m = np.zeros((48, 56), np.uint8)
    m[4:44, 5:51] = 255
    Image.fromarray(m).save(d / "mask.png")
    return d


def _mesh2d(frame, out, *extra):
    return ["mesh2d", frame / "img.png", "--mask", frame / "mask.png", "-o", out, "--nodes", "80", "--no-png",
            *extra]


class _Args:
    def __init__(self, **kw):
        self.quiet = kw.get("quiet", False)
        self.verbose = kw.get("verbose", False)
        self.progress = kw.get("progress", False)


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_mode_follows_the_terminal_and_the_flags():
    log = io.StringIO()
    assert P.mode(_Args(), log) is None
    assert P.mode(_Args(progress=True), log) == "lines"
    assert P.mode(_Args(verbose=True), log) == "lines"
    assert P.mode(_Args(), _Tty()) == "bar"
    assert P.mode(_Args(quiet=True), _Tty()) is None
    assert P.mode(_Args(quiet=True, progress=True), log) is None


def test_lines_mode_writes_whole_lines_with_an_eta(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(P, "LINE_INTERVAL_S", 0.0)  # a line per step
    with P.Progress("hdmesh x", total=3, unit="levels", mode="lines", stream=log) as bar:
        for k in range(3):
            bar.update(1, note=f"level {k}: {100 - 10 * k} nodes")
    text = log.getvalue()
    assert "\r" not in text and text.count("\n") == 3, text
    lines = text.splitlines()
    assert lines[0].startswith("hdmesh x: 1/3 levels, ") and "ETA " in lines[0] and lines[0].endswith("level 0: 100 nodes")
    assert lines[-1].startswith("hdmesh x: 3/3 levels, ") and lines[-1].endswith("level 2: 80 nodes"), lines


def test_lines_mode_is_throttled_but_ends_with_the_last_count(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(P, "LINE_INTERVAL_S", 3600.0)
    bar = P.Progress("hdmesh y", total=500, unit="frames", mode="lines", stream=log)
    for _ in range(500):
        bar.update(1)
    bar.close()
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("hdmesh y: 1/500 frames") and lines[1].startswith(
        "hdmesh y: 500/500 frames"), lines


def test_off_writes_nothing():
    log = io.StringIO()
    with P.Progress("hdmesh z", total=3, mode=None, stream=log) as bar:
        bar.update(3, note="x")
    P.write("a line", stream=log)
    assert log.getvalue() == "a line\n"


def test_not_a_terminal_gets_only_the_final_lines(frame, tmp_path, capsys):
    rc, out, err = run_cli(capsys, *_mesh2d(frame, tmp_path / "o", "--levels", "3"))
    assert rc == 0 and err == "" and out.startswith(str(frame / "img.png")), err
    rc, out, err = run_cli(capsys, "-q", *_mesh2d(frame, tmp_path / "o", "--levels", "3"))
    assert rc == 0 and out == "" and err == ""


def test_progress_flag_in_a_log_has_no_carriage_return(frame, tmp_path, capsys):
    rc, _, err = run_cli(capsys, *_mesh2d(frame, tmp_path / "o", "--levels", "3", "--progress"))
    assert rc == 0 and "\r" not in err
    assert err.splitlines()[-1].startswith("hdmesh mesh2d: 3/3 levels"), err
    rc, _, err = run_cli(capsys, "-v", *_mesh2d(frame, tmp_path / "o2"))  # automatic schedule: nodes removed
    assert rc == 0 and "\r" not in err and " nodes removed, " in err and "ETA" in err, err
    assert err.splitlines()[-1].startswith("hdmesh mesh2d: done in "), err


def test_a_bar_is_cleared_when_an_error_ends_the_command(capsys):
    tty = _Tty()
    bar = P.Progress("hdmesh e", total=4, mode="bar", stream=tty)
    bar.update(1)
    P.close_all()
    assert not P._ACTIVE and bar._bar is None


_SLOW_BAR = r"""
import sys, time
from hdmesh.cli import progress as P
P.DELAY_S = 0.0
bar = P.Progress("hdmesh demo-bar", total=6, unit="levels", mode=P.mode(type("A", (), {})(), sys.stderr))
for k in range(6):
    time.sleep(0.15)
    bar.update(1, note=f"level {k}: {1000 - 100 * k} nodes" + ("ss" if k == 0 else ""))
bar.close()
print("final line", file=sys.stderr)
"""


def _run_in_pty(argv, timeout=240):
    """``argv`` with its stderr (and stdout) on a pseudo-terminal; returns (exit status, what it drew)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    chunks, end = [], time.monotonic() + timeout
    try:
        while time.monotonic() < end:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    data = os.read(master, 4096)
                except OSError:  # the child closed the terminal
                    break
                if not data:
                    break
                chunks.append(data)
            elif proc.poll() is not None:
                break
        rc = proc.wait(timeout=30)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
    return rc, b"".join(chunks).decode("utf-8", "replace")


def _screen_lines(drawn: str) -> list:
    """What a terminal shows at the end: each line as its last carriage return left it, bars cleared."""
    shown = []
    for line in drawn.replace("\r\n", "\n").split("\n"):
        cells = []
        for part in line.split("\r"):  # a carriage return goes back to column 0; text overwrites cells
            part = part.replace("\x1b[A", "")
            cells[: len(part)] = list(part)
        text = "".join(cells).rstrip()
        if text:
            shown.append(text)
    return shown


def test_a_terminal_gets_a_bar_with_an_eta_and_no_leftovers():
    rc, drawn = _run_in_pty([sys.executable, "-c", _SLOW_BAR])
    assert rc == 0, drawn
    assert "hdmesh demo-bar:" in drawn and "<00:0" in drawn, drawn  # tqdm's [elapsed<remaining]: the ETA
    assert "level 0: 1000 nodesss" in drawn
    # the longer first note is overwritten whole (tqdm pads), and the cleared bar leaves the final line only
    assert _screen_lines(drawn) == ["final line"], _screen_lines(drawn)


@pytest.mark.slow
def test_mesh2d_on_a_terminal_shows_the_bar(frame, tmp_path):
    code = ("import sys; from hdmesh.cli import progress as P; P.DELAY_S = 0.0; from hdmesh.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    rc, drawn = _run_in_pty([sys.executable, "-c", code, *map(str, _mesh2d(frame, tmp_path / "o", "--levels", "3"))])
    assert rc == 0, drawn
    assert "hdmesh mesh2d:" in drawn and "levels [" in drawn and "<" in drawn, drawn
    assert not any(ln.startswith("hdmesh mesh2d:") for ln in _screen_lines(drawn)), _screen_lines(drawn)


def test_phases_draw_one_display_a_phase(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(P, "LINE_INTERVAL_S", 3600.0)  # the first and the last line of each display only
    monkeypatch.setattr(P.sys, "stderr", log)
    ph = P.Phases("hdmesh t", unit="frames", mode="lines", units={"levels": "levels"})
    for done in range(4):
        ph("layers", done, 3)
    ph("levels", 0, 2)
    ph("levels", 2, 2)
    for done in (1, 2):  # the same phase again (a next segment) opens a new display
        ph("track", done, None)
    ph("track", 1, None)
    P.close_all()
    lines = log.getvalue().splitlines()
    assert [ln.split(",")[0] for ln in lines] == [
        "hdmesh t: layers: 0/3 frames", "hdmesh t: layers: 3/3 frames", "hdmesh t: levels: 0/2 levels",
        "hdmesh t: levels: 2/2 levels", "hdmesh t: track: 1 frames", "hdmesh t: track: 2 frames",
        "hdmesh t: track: 1 frames"], lines
    assert not P._ACTIVE


def test_decode_reports_layers_and_levels(tmp_path, capsys, monkeypatch):
    from tests._codec_synth import synthetic_2d

    import hdmesh

    monkeypatch.setattr(P, "LINE_INTERVAL_S", 0.0)
    (tmp_path / "a.hdm").write_bytes(hdmesh.encode(synthetic_2d(4, size=30, n_interior=30, n_levels=3)))
    rc, _, err = run_cli(capsys, "decode", tmp_path / "a.hdm", "-o", tmp_path / "d", "--progress")
    assert rc == 0 and "\r" not in err
    assert "hdmesh decode: layers: 3/3 layers" in err, err
    rc, _, err = run_cli(capsys, "decode", tmp_path / "a.hdm", "-o", tmp_path / "d")
    assert rc == 0 and err == ""


def test_encode_reports_layers(tmp_path, capsys, monkeypatch):
    from tests._codec_synth import synthetic_2d

    monkeypatch.setattr(P, "LINE_INTERVAL_S", 0.0)
    synthetic_2d(5, size=30, n_interior=30, n_levels=3).save(tmp_path / "h.npz")
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "a.hdm", "--progress")
    assert rc == 0 and "\r" not in err
    assert "hdmesh encode: layers: 3/3 layers" in err, err
    first = (tmp_path / "a.hdm").read_bytes()
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "b.hdm")
    assert rc == 0 and err == "" and (tmp_path / "b.hdm").read_bytes() == first


def test_quiet_and_verbose_after_the_command_too(tmp_path):
    """-q / -v work after the subcommand as before it; both at once is a usage error (exit 2)."""
    import subprocess
    import sys

    def run(*argv):
        return subprocess.run([sys.executable, "-m", "hdmesh", *argv], capture_output=True, text=True)

    after = run("info", "no-such.hdm", "-q")
    before = run("-q", "info", "no-such.hdm")
    assert after.returncode == before.returncode == 1 and after.stderr == before.stderr
    both = run("-q", "info", "no-such.hdm", "-v")
    assert both.returncode == 2 and "not allowed with" in both.stderr
