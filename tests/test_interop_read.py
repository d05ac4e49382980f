"""hdmesh.read(path) for every hdmesh output, and decode / read_info taking bytes, a path or a file."""

from __future__ import annotations

import io
import pathlib

import numpy as np
import pytest

import hdmesh
from hdmesh.codec import decode_stream, read_info
from hdmesh.errors import InputError, ReadError, StreamError, StreamSourceError, StreamTruncatedError
from hdmesh.io.outputs import write_hierarchy_files
from tests._codec_synth import synthetic_2d, synthetic_3d

GOLDEN = pathlib.Path(__file__).parent / "golden"


@pytest.fixture(scope="module")
def h():
    return synthetic_3d(4)


@pytest.fixture(scope="module")
def stream(h):
    return hdmesh.encode(h, rebuild="test-alpha3d")


@pytest.fixture()
def files(h, stream, tmp_path):
    folder = tmp_path / "result"
    folder.mkdir()
    write_hierarchy_files(folder, h, {"levels": h.level_table()})
    hdm = tmp_path / "model.hdm"
    hdm.write_bytes(stream)
    return folder, hdm


def test_read_is_exported():
    assert "read" in hdmesh.__all__ and hdmesh.read is hdmesh.codec.read
    assert "LevelMesh" in hdmesh.__all__ and "MissingDependencyError" in hdmesh.__all__


def test_read_every_output(h, files):
    folder, hdm = files
    for path in (folder, str(folder), folder / "hierarchy.npz", str(folder / "hierarchy.npz")):
        got = hdmesh.read(path)
        assert got == h and np.array_equal(got.points, h.points)  # npz: the numbering as saved
    got = hdmesh.read(hdm)
    assert got == h and got == hdmesh.decode(hdm.read_bytes())


def test_read_tells_files_by_content_not_name(h, files, tmp_path):
    folder, hdm = files
    (tmp_path / "renamed.bin").write_bytes(hdm.read_bytes())
    (tmp_path / "npz.hdm").write_bytes((folder / "hierarchy.npz").read_bytes())
    assert hdmesh.read(tmp_path / "renamed.bin") == h and hdmesh.read(tmp_path / "npz.hdm") == h


def test_read_refuses_other_paths_in_one_line(tmp_path, files):
    folder, hdm = files
    (tmp_path / "empty").mkdir()
    (tmp_path / "a.vtu").write_text("<VTKFile/>")
    (tmp_path / "nothing").write_bytes(b"")
    cases = {tmp_path / "missing.hdm": "no such file", tmp_path / "empty": "a folder without hierarchy.npz",
             tmp_path / "a.vtu": "not an hdmesh file", tmp_path / "nothing": "not an hdmesh file",
             folder / "level_00.vtu": "not an hdmesh file"}
    for path, why in cases.items():
        with pytest.raises(ReadError, match=why) as info:
            hdmesh.read(path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)
    with pytest.raises(InputError, match="path must be a str or os.PathLike"):
        hdmesh.read(hdm.read_bytes())


def test_read_reports_a_damaged_stream(files, tmp_path):
    _, hdm = files
    cut = tmp_path / "cut.hdm"
    cut.write_bytes(hdm.read_bytes()[:-20])
    with pytest.raises(StreamTruncatedError, match="cut.hdm: ") as info:
        hdmesh.read(cut)
    assert info.value.partial is not None
    bad = bytearray(hdm.read_bytes())
    bad[40] ^= 0xFF
    (tmp_path / "flipped.hdm").write_bytes(bytes(bad))
    with pytest.raises(StreamError, match="flipped.hdm: "):
        hdmesh.read(tmp_path / "flipped.hdm")
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ReadError, match="not a readable hierarchy file"):
        hdmesh.read(tmp_path / "bad.npz")


def _sources(stream, path):
    return {"bytes": stream, "bytearray": bytearray(stream), "memoryview": memoryview(stream),
            "str": str(path), "PathLike": path, "BytesIO": io.BytesIO(stream), "file": open(path, "rb")}


def test_decode_takes_bytes_a_path_or_a_file(h, stream, files):
    _, hdm = files
    want = hdmesh.decode(stream)
    for name, src in _sources(stream, hdm).items():
        try:
            assert hdmesh.decode(src) == want == h, name
        finally:
            if hasattr(src, "close"):
                src.close()
    with open(hdm, "rb") as fh:
        assert decode_stream(fh, levels=1).levels_decoded == 1


def test_read_info_takes_bytes_a_path_or_a_file(stream, files):
    _, hdm = files
    want = read_info(stream)
    for name, src in _sources(stream, hdm).items():
        try:
            assert read_info(src) == want, name
        finally:
            if hasattr(src, "close"):
                src.close()


def test_decode_refuses_what_is_no_stream(tmp_path):
    for bad, why in ((123, "got int"), (None, "got NoneType"), (io.StringIO("text"), "not bytes"),
                     (tmp_path / "missing.hdm", "no such file"), (str(tmp_path), "must be bytes")):
        for func in (hdmesh.decode, read_info):
            with pytest.raises(StreamSourceError, match=why) as info:
                func(bad)
            assert isinstance(info.value, StreamError) and isinstance(info.value, ReadError)
            assert isinstance(info.value, OSError) and isinstance(info.value, ValueError)


def test_golden_streams_decode_from_their_paths():
    paths = sorted(GOLDEN.glob("*.hdm"))
    assert paths
    for p in paths:
        assert hdmesh.decode(p) == hdmesh.decode(p.read_bytes()) == hdmesh.read(p)


def test_a_2d_result_folder(tmp_path):
    h = synthetic_2d(1)
    write_hierarchy_files(tmp_path, h, {})
    assert hdmesh.read(tmp_path) == h
