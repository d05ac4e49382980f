"""Reliability: metadata is never trusted on the way in and never invalid on the way out.

Found by crafting streams and npz files: a deeply nested JSON document in a stream's metadata
(``[[[[...]]]]``, a few hundred bytes once compressed) ended ``hdmesh decode`` and ``hdmesh info``
in a RecursionError traceback, and the same in a ``hierarchy.npz`` ended ``hdmesh encode`` so;
``NaN`` / ``Infinity`` in params were written into the stream (not JSON) and from there into
``summary.json`` (which strict JSON readers refuse); a frame origin and scale that are finite but
huge decoded into infinite world coordinates (a RuntimeWarning, then ``inf`` in the VTU files); an
encoder could write metadata larger than decoders inflate (a stream it could not read back).
"""

from __future__ import annotations

import json
import math
import zlib

import numpy as np
import pytest

import hdmesh
import hdmesh.codec.encoder
import hdmesh.codec.format
from hdmesh.errors import InputError, ReadError, StreamCorruptError
from hdmesh.io.jsonsafe import MAX_DEPTH, loads_bounded
from hdmesh.io.outputs import json_text, write_json
from hdmesh.mesh import Hierarchy, Level

from ._codec_synth import synthetic_2d, synthetic_3d
from ._cli import DATA, assert_one_line_error, run_cli

DEEP = 100_000  # far beyond Python's recursion limit


def _deep_list(depth: int) -> str:
    return "[" * depth + "]" * depth


def _with_raw_metadata(monkeypatch, h, text: bytes, **kw) -> bytes:
    """A valid stream (every CRC right) whose header metadata is ``zlib(text)``, as a forger writes it."""
    monkeypatch.setattr(hdmesh.codec.format, "pack_metadata", lambda meta: zlib.compress(text, 9))
    data = hdmesh.encode(h, **kw)
    monkeypatch.undo()
    return data


def _one_line(rc, err, *want):
    assert_one_line_error(rc, err, *want, code=DATA)  # a bad stream or npz
    assert "RecursionError" not in err


@pytest.fixture()
def h2():
    return synthetic_2d(2, size=24, n_interior=12, n_levels=2)


# ----------------------------------------------------------------------------------------- streams
@pytest.mark.parametrize("text, match", [
    (_deep_list(DEEP).encode(), "nested deeper than"),
    (_deep_list(MAX_DEPTH + 1).encode(), "nested deeper than"),  # within Python's limit, beyond ours
    (b'{"params": ' + _deep_list(DEEP).encode() + b"}", "nested deeper than"),
    (b'{"params": {"x": NaN}}', "NaN is not a JSON number"),
    (b'{"params": {"x": -Infinity}}', "-Infinity is not a JSON number"),
    (b'{"params": {"x": 1e999}}', "overflows to infinity"),
    (b'{"params": {"x": 1', "not JSON"),
    (b"\xff\xfe", "not UTF-8"),
])
def test_forged_stream_metadata_is_one_stream_error(monkeypatch, capsys, tmp_path, h2, text, match):
    data = _with_raw_metadata(monkeypatch, h2, text)
    with pytest.raises(StreamCorruptError, match=match):
        hdmesh.decode(data)
    f = tmp_path / "forged.hdm"
    f.write_bytes(data)
    for argv in (["decode", f, "-o", tmp_path / "out"], ["info", f], ["info", f, "--json"]):
        rc, _, err = run_cli(capsys, *argv)
        _one_line(rc, err, "metadata", match)
    assert not (tmp_path / "out").exists()


def test_metadata_at_the_depth_limit_still_decodes(monkeypatch, h2):
    doc = {"params": {"x": json.loads(_deep_list(MAX_DEPTH - 2))}}  # MAX_DEPTH containers in all
    data = _with_raw_metadata(monkeypatch, h2, json.dumps(doc).encode())
    assert hdmesh.decode(data).params == doc["params"]


def test_huge_finite_frame_in_a_stream_is_refused_before_writing(monkeypatch, capsys, tmp_path):
    h = synthetic_3d(1, n=40, n_levels=2)
    huge = Hierarchy(h.kind, h.points, h.levels, type(h.frame)(np.array([1e308, 0.0, 0.0]), 1e308), h.params, h.meta)
    with pytest.raises(InputError, match="infinite world coordinates"):
        hdmesh.encode(huge, rebuild="test-alpha3d")
    # a forger's encoder that does not check
    monkeypatch.setattr(hdmesh.codec.encoder, "frame_problem", lambda *a: None)
    data = hdmesh.encode(huge, rebuild="test-alpha3d")
    monkeypatch.undo()
    with pytest.raises(StreamCorruptError, match="infinite world coordinates"):
        hdmesh.decode(data)
    f = tmp_path / "huge.hdm"
    f.write_bytes(data)
    rc, _, err = run_cli(capsys, "decode", f, "-o", tmp_path / "out")  # no RuntimeWarning (warnings are errors)
    _one_line(rc, err, "infinite world coordinates")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------- npz files
@pytest.fixture(scope="module")
def arrays(tmp_path_factory):
    d = tmp_path_factory.mktemp("meta")
    synthetic_2d(5, size=24, n_interior=12, n_levels=2).save(d / "hierarchy.npz")
    with np.load(d / "hierarchy.npz") as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("doc", [_deep_list(DEEP), '{"params": ' + _deep_list(DEEP) + ', "meta": {}, "levels": []}',
                                 '{"params": ' + _deep_list(MAX_DEPTH + 5) + ', "meta": {}, "levels": []}'])
def test_deep_json_in_an_npz_is_one_read_error(arrays, tmp_path, capsys, doc):
    p = tmp_path / "h.npz"
    np.savez(p, **{**arrays, "json": np.array(doc)})
    with pytest.raises(ReadError, match="nested deeper than"):
        hdmesh.load(p)
    rc, _, err = run_cli(capsys, "encode", p, "-o", tmp_path / "x.hdm")
    _one_line(rc, err, "nested deeper than")
    assert not (tmp_path / "x.hdm").exists()


# ------------------------------------------------------------------------------------ the encoder
def _with(h, params=None, info=None):
    levels = list(h.levels)
    if info is not None:
        lv = levels[0]
        levels[0] = Level(lv.level, lv.node_ids, lv.simplices, lv.is_boundary, lv.loops, {**lv.info, **info})
    return Hierarchy(h.kind, h.points, levels, h.frame, params if params is not None else h.params, h.meta)


@pytest.mark.parametrize("params, info, match", [
    ({"dmax": [1.0, float("nan")]}, None, r"params.dmax\[1\] is nan"),
    ({"psnr": float("inf")}, None, "params.psnr is inf"),
    (None, {"ratio": float("-inf")}, r"levels_info\[1\].ratio is -inf"),
    ({"deep": json.loads(_deep_list(MAX_DEPTH + 3))}, None, "nested deeper than"),
])
def test_encode_never_writes_invalid_metadata(h2, params, info, match):
    bad = _with(h2, params, info)
    with pytest.raises(InputError, match=match) as exc:
        hdmesh.encode(bad)
    assert "--no-metadata" in str(exc.value)
    if info is None:  # params are left out without metadata: the stream is fine
        assert hdmesh.decode(hdmesh.encode(bad, metadata=False)).n_levels == 2


def test_encode_of_a_hugely_deep_library_document_is_not_a_recursion_error(h2):
    deep = []
    inner = deep
    for _ in range(DEEP):
        inner.append([])
        inner = inner[0]
    with pytest.raises(InputError, match="nested deeper than"):
        hdmesh.encode(_with(h2, {"deep": deep}))


def test_encode_refuses_metadata_a_decoder_would_not_inflate(h2):
    zeros = {"zeros": [0] * 2_000_000}  # 4 MB of JSON that compresses 1000:1
    with pytest.raises(InputError, match="more than a decoder inflates"):
        hdmesh.encode(_with(h2, zeros))


def test_cli_encode_of_nan_params_names_no_metadata(h2, tmp_path, capsys):
    _with(h2, {"dmax": float("nan")}).save(tmp_path / "h.npz")  # the npz keeps what Python's json reads
    assert math.isnan(hdmesh.load(tmp_path / "h.npz").params["dmax"])
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "a.hdm", "--metadata", "full")
    _one_line(rc, err, "params.dmax is nan", "--no-metadata")
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "a.hdm")  # lean: no params
    assert rc == 0, err
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "a.hdm", "--no-metadata")
    assert rc == 0, err


# ------------------------------------------------------------------------------------ summary.json
def test_summary_json_is_always_valid_json(tmp_path):
    doc = {"psnr": [30.25, float("nan")], "fps": float("inf"), "n": np.int64(3), "x": np.float32(0.5),
           "flag": np.bool_(True), "arr": np.array([1.0, np.nan])}
    write_json(tmp_path / "summary.json", doc)
    text = (tmp_path / "summary.json").read_text()
    assert loads_bounded(text) == {"psnr": [30.25, None], "fps": None, "n": 3, "x": 0.5, "flag": True,
                                   "arr": [1.0, None]}
    assert json_text(doc) + "\n" == text
    # finite documents are written exactly as before
    plain = {"b": [1, 2.5, "x"], "a": {"c": None, "d": True}}
    assert json_text(plain) == json.dumps(plain, indent=2, sort_keys=True)


def test_decode_summary_holds_no_nan_from_a_stream(monkeypatch, tmp_path, capsys, h2):
    """A stream can no longer carry NaN to summary.json: the decoder refuses it (see above), and an
    honest stream's summary parses as strict JSON."""
    f = tmp_path / "s.hdm"
    f.write_bytes(hdmesh.encode(h2))
    rc, out, err = run_cli(capsys, "decode", f, "-o", tmp_path / "d", "--json")
    assert rc == 0, err
    assert loads_bounded(out) == loads_bounded((tmp_path / "d" / "summary.json").read_text())
