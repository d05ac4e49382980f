"""Reliability: every input the encoder reads is validated (``hdmesh.load``, ``hdmesh.encode``).

Found by feeding ``hdmesh encode`` edited ``hierarchy.npz`` files: fractional point coordinates
were silently truncated to integers (a different mesh streamed without a word), NaN or infinite
coordinates gave a RuntimeWarning and garbage, a JSON document of the wrong shape a TypeError
traceback; ``hdmesh.encode(h, extra_sections=[(b"MOTN", "text")])`` a TypeError from deep inside
the container writer, and a hand-made hierarchy with a NaN frame origin was encoded into a
stream that no decoder accepts.  Now each is one error naming the fault.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import hdmesh
from hdmesh.cli import main
from hdmesh.errors import InputError, InvalidShapeError, NonFiniteError, NonIntegerError, ReadError
from hdmesh.mesh import Frame, Hierarchy, Level

from ._codec_synth import synthetic_2d, synthetic_3d
from ._files import hierarchy_arrays, save_changed_npz


@pytest.fixture(scope="module")
def arrays(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    synthetic_2d(6, size=30, n_interior=30, n_levels=3).save(d / "hierarchy.npz")
    return hierarchy_arrays(d / "hierarchy.npz")


def _float_points(arrays, row=3, value=None, frac=0.5):
    p = arrays["points"].astype(np.float64)
    p[row, 0] = p[row, 0] + frac if value is None else value
    return p


def _nan_at_first(s):
    s = s.astype(np.float64)
    s[0, 0] = np.nan
    return s


def _doc(arrays, **changes):
    doc = json.loads(str(arrays["json"]))
    doc.update(changes)
    return np.array(json.dumps(doc))


CASES = {
    "fractional point": (lambda a: {"points": _float_points(a)}, "row 3 has non-integer coordinates"),
    "NaN point": (lambda a: {"points": _float_points(a, value=np.nan)}, "row 3 is not finite"),
    "infinite point": (lambda a: {"points": _float_points(a, value=-np.inf)}, "row 3 is not finite"),
    "point beyond int64": (lambda a: {"points": _float_points(a, value=1e300)}, "beyond the int64 range"),
    "string points": (lambda a: {"points": a["points"].astype(str)}, "integer or float array"),
    "fractional node id": (lambda a: {"level_1_node_ids": a["level_1_node_ids"] + 0.25},
                           "level 1: node_ids must be integer node ids"),
    "NaN simplex": (lambda a: {"level_0_simplices": _nan_at_first(a["level_0_simplices"])},
                    "simplices must be finite"),
    "fractional loop id": (lambda a: {"level_0_loop_ids": a["level_0_loop_ids"] + 0.5},
                           "level 0: loops must be integer node ids"),
    "fractional loop length": (lambda a: {"level_0_loop_lengths": a["level_0_loop_lengths"] - 0.5},
                               "loop lengths must be integer"),
    "boundary flag 2": (lambda a: {"level_0_is_boundary": a["level_0_is_boundary"].astype(np.int64) * 2},
                        "is_boundary must be 0 or 1"),
    "NaN origin": (lambda a: {"frame_origin": np.array([np.nan, 0.0])}, "frame origin must be 2 finite"),
    "infinite scale": (lambda a: {"frame_scale": np.array(np.inf)}, "frame scale must be a positive finite"),
    "negative scale": (lambda a: {"frame_scale": np.array(-2.0)}, "frame scale must be a positive finite"),
    "huge finite frame": (lambda a: {"frame_origin": np.array([1e308, 0.0]), "frame_scale": np.array(1e307)},
                          "infinite world coordinates"),
    "json not an object": (lambda a: {"json": np.array("[1, 2]")}, "must be an object with a 'levels' list"),
    "params a list": (lambda a: {"json": _doc(a, params=[1])}, "'params' must be an object"),
    "level entry a number": (lambda a: {"json": _doc(a, levels=[0, 1, 2])}, "its JSON entry must hold"),
    "level number a string": (lambda a: {"json": _doc(a, levels=[{"level": "0", "info": {}}] * 3)},
                              "integer 'level'"),
    "json not json": (lambda a: {"json": np.array("{'params': }")}, "JSON document is unreadable"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_hierarchy_file_is_one_read_error(arrays, tmp_path, case):
    change, match = CASES[case]
    with pytest.raises(ReadError, match=match):
        hdmesh.load(save_changed_npz(tmp_path, arrays, **change(arrays)))


@pytest.mark.parametrize("case", ["fractional point", "NaN point", "huge finite frame", "level entry a number"])
def test_cli_encode_refuses_it_in_one_line(arrays, tmp_path, capsys, case):
    change, match = CASES[case]
    p = save_changed_npz(tmp_path, arrays, **change(arrays))
    rc = main(["encode", str(p), "-o", str(tmp_path / "x.hdm")])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("hdmesh: error: ") and err.count("\n") == 1, err  # a bad file: data
    assert "Traceback" not in err and match.split(" must")[0] in err
    assert not (tmp_path / "x.hdm").exists()


def test_whole_float_coordinates_still_load(arrays, tmp_path):
    h = hdmesh.load(save_changed_npz(tmp_path, arrays, points=arrays["points"].astype(np.float64)))
    assert h.points.dtype == np.int64 and np.array_equal(h.points, arrays["points"])
    assert hdmesh.encode(h) == hdmesh.encode(hdmesh.load(save_changed_npz(tmp_path, arrays)))


def test_hierarchy_and_level_never_truncate():
    pts = np.array([[0, 0], [4, 0], [0, 4.5]])
    with pytest.raises(NonIntegerError, match="row 2"):
        Hierarchy("2d", pts, [], Frame.identity(2))
    with pytest.raises(NonFiniteError):
        Hierarchy("2d", np.array([[0, 0], [np.nan, 1]]), [], Frame.identity(2))
    with pytest.raises(InvalidShapeError):
        Hierarchy("2d", np.array([["a", "b"]]), [], Frame.identity(2))
    with pytest.raises(NonIntegerError, match="node_ids"):
        Level(0, [0, 1.5, 2], [[0, 1, 2]], [1, 1, 1])
    with pytest.raises(NonIntegerError, match="simplices"):
        Level(0, [0, 1, 2], [[0, 1, 2.5]], [1, 1, 1])
    lv = Level(0, np.array([0.0, 1.0, 2.0]), np.array([[0.0, 1.0, 2.0]]), [1, 1, 1])  # whole floats: fine
    assert lv.node_ids.dtype == np.int64 and lv.simplices.tolist() == [[0, 1, 2]]


@pytest.mark.parametrize("origin, scale, match", [
    ([np.nan, 0.0, 0.0], 0.125, "frame origin must be finite"),
    ([0.0, 0.0, 0.0], np.inf, "frame scale must be a positive finite"),
    ([0.0, 0.0, 0.0], 0.0, "frame scale must be a positive finite"),
    ([0.0, 0.0, 0.0], -1.0, "frame scale must be a positive finite"),
    ([0.0, -1.7e308, 0.0], 1e307, "infinite world coordinates"),
    ([0.0, 0.0], 1.0, "frame origin must be 3 numbers"),
])
def test_encode_checks_the_frame(origin, scale, match):
    h = synthetic_3d(2, n=40, n_levels=2)
    bad = Hierarchy(h.kind, h.points, h.levels, Frame(np.array(origin), scale), h.params, h.meta)
    with pytest.raises(InputError, match=match):
        hdmesh.encode(bad, rebuild="test-alpha3d")


@pytest.mark.parametrize("sections, match", [
    ([(b"MOTN", "motion as text")], r"extra_sections\[0\]: the payload of section b'MOTN' must be bytes, got str"),
    ([(b"MOTN", None)], "must be bytes, got NoneType"),
    ([(b"MOTN", b"x"), (b"XTRA", [1, 2])], r"extra_sections\[1\]: the payload of section b'XTRA'"),
    ([("MOTN", b"x")], r"extra_sections\[0\]: section tag must be 4 printable ASCII bytes"),
    ([(b"HEND", b"x")], "reserved"),
    ([(b"MOTN", b"x"), (b"MOTN", b"y")], "given twice"),
    ([b"MOTN"], r"extra_sections\[0\] must be a \(tag, payload\) pair"),
    (42, "must be a sequence of"),
])
def test_extra_sections_are_checked_naming_the_section(sections, match):
    h = synthetic_2d(1, size=20, n_interior=10, n_levels=2)
    with pytest.raises(InputError, match=match):
        hdmesh.encode(h, extra_sections=sections)


def test_bytes_like_section_payloads_are_the_same_stream():
    h = synthetic_2d(1, size=20, n_interior=10, n_levels=2)
    want = hdmesh.encode(h, extra_sections=[(b"MOTN", b"abc")])
    assert hdmesh.encode(h, extra_sections=[(b"MOTN", bytearray(b"abc"))]) == want
    assert hdmesh.encode(h, extra_sections=[(b"MOTN", memoryview(b"abc"))]) == want
