"""Audit of ``hdmesh.load`` (issues 3-5: ``hierarchy.npz`` "loadable by hdmesh.load").

A damaged ``hierarchy.npz`` used to load silently into a hierarchy that broke the index contract
(node ids beyond the points, loop lengths that do not add up, a frame origin of the wrong
dimension), and ``hdmesh encode`` then streamed it; a damaged zip leaked its file handle (a
ResourceWarning).  ``load`` now checks the contract and raises ReadError naming the fault.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hdmesh
from hdmesh.cli import main
from hdmesh.errors import ReadError

from ._codec_synth import synthetic_2d
from ._files import hierarchy_arrays, save_changed_npz


@pytest.fixture(scope="module")
def arrays(tmp_path_factory):
    d = tmp_path_factory.mktemp("load")
    synthetic_2d(8, size=30, n_interior=30, n_levels=3).save(d / "hierarchy.npz")
    return hierarchy_arrays(d / "hierarchy.npz")


def test_good_file_loads(arrays, tmp_path):
    h = hdmesh.load(save_changed_npz(tmp_path, arrays))
    assert h.n_levels == 3


CASES = {
    "points cut": (lambda a: {"points": a["points"][:-1]}, r"level 0: node_ids must be sorted, unique and within"),
    "unsorted ids": (lambda a: {"level_1_node_ids": a["level_1_node_ids"][::-1].copy()}, "level 1: node_ids must be"),
    "foreign simplex id": (None, "level 2: simplices must be 3 node ids of the level"),
    "loop ids cut": (lambda a: {"level_0_loop_ids": a["level_0_loop_ids"][:-1]}, "loop lengths .* do not add up"),
    "origin 1-D": (lambda a: {"frame_origin": np.zeros(1)}, "frame origin must be 2 finite numbers"),
    "scale 0": (lambda a: {"frame_scale": np.array(0.0)}, "frame scale must be a positive finite number"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_damaged_file_is_a_read_error_naming_the_fault(arrays, tmp_path, case):
    change, match = CASES[case]
    if change is None:  # a coarse level's triangle naming a node that the level does not hold
        coarse = set(arrays["level_2_node_ids"].tolist())
        foreign = next(i for i in arrays["level_0_node_ids"].tolist() if i not in coarse)
        s = arrays["level_2_simplices"].copy()
        s[0, 0] = foreign
        changed = {"level_2_simplices": s}
    else:
        changed = change(arrays)
    with pytest.raises(ReadError, match=match):
        hdmesh.load(save_changed_npz(tmp_path, arrays, **changed))


def test_cli_encode_refuses_a_damaged_file(arrays, tmp_path, capsys):
    p = save_changed_npz(tmp_path, arrays, level_0_loop_ids=arrays["level_0_loop_ids"][:-1])
    rc = main(["encode", str(p), "-o", str(tmp_path / "x.hdm")])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("hdmesh: error: ") and "do not add up" in err and err.count("\n") == 1
    assert not (tmp_path / "x.hdm").exists()


def test_damaged_zip_leaks_no_file_handle(tmp_path):
    p = tmp_path / "junk.npz"
    p.write_bytes(b"PK\x03\x04garbage")
    import gc

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ReadError, match="not a readable hierarchy file"):
            hdmesh.load(p)
        gc.collect()
