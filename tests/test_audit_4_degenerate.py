"""Audit of issue 4 ("all coplanar" is a clear error): degenerate inputs that quantization hides.

Collinear world points (a line x:y:z = 1:2:3) are coplanar, but rounding them to the 16-bit grid
moves them off the line by up to half a step, so the exact kernel sees genuine (sliver) 3-D
extent: with global alpha the command fails with a misleading "alpha='global' keeps no
tetrahedron ... use --alpha global / local", and with ``--alpha 0`` it writes a "mesh" of
zero-quality slivers.  The coplanarity check should allow for the quantization step (points
within about one step of a plane).  tetra3d is another engineer's: xfail, reported.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.cli import main


@pytest.mark.parametrize("alpha", ["global", "0"])
def test_collinear_points_are_reported_as_degenerate(tmp_path, capsys, alpha):
    t = np.arange(10.0)
    src = tmp_path / "line.xyz"
    np.savetxt(src, np.column_stack([t, 2 * t, 3 * t]))
    out = tmp_path / "o"
    rc = main(["mesh3d", str(src), "-o", str(out), "--no-pictures", "--alpha", alpha])
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert "coplanar" in err or "collinear" in err, err


def test_points_flat_below_the_quantization_step_are_coplanar(tmp_path, capsys):
    rng = np.random.default_rng(1)
    p = rng.random((50, 3))
    p[:, 2] *= 1e-9
    src = tmp_path / "flat.xyz"
    np.savetxt(src, p)
    rc = main(["mesh3d", str(src), "-o", str(tmp_path / "o"), "--no-pictures"])
    err = capsys.readouterr().err
    assert rc == 1 and "coplanar" in err and err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_too_few_distinct_points_after_quantization(tmp_path, capsys):
    src = tmp_path / "m.xyz"
    np.savetxt(src, np.array([[0, 0, 0], [1e-9, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 1e-9]]))
    rc = main(["mesh3d", str(src), "-o", str(tmp_path / "o"), "--no-pictures"])
    err = capsys.readouterr().err
    assert rc == 1 and "only 3 distinct points after quantization" in err and not (tmp_path / "o").exists()


def test_tilted_plane_rounded_off_its_plane_is_reported_as_coplanar(tmp_path, capsys):
    # random points on x + 2y + 3z = 1: rounding to the 20-bit grid lifts them off the plane by < 1 step
    rng = np.random.default_rng(7)
    xy = rng.random((200, 2))
    p = np.column_stack([xy, (1 - xy[:, 0] - 2 * xy[:, 1]) / 3])
    src = tmp_path / "plane.xyz"
    np.savetxt(src, p)
    rc = main(["mesh3d", str(src), "-o", str(tmp_path / "o"), "--no-pictures"])
    err = capsys.readouterr().err
    assert rc == 1 and "coplanar" in err and err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_a_thin_slab_well_above_the_step_is_meshed():
    # 1e-4 of the extent is ~100 grid steps at 20 bits: thin, but real 3-D extent
    from hdmesh.tetra3d.hierarchy import _check_not_flat_within_step
    from hdmesh.kernel.quantization import quantize

    rng = np.random.default_rng(3)
    p = rng.random((300, 3))
    p[:, 2] *= 1e-4
    _check_not_flat_within_step(np.asarray(quantize(p, 20).points), 20)   # no error
    p[:, 2] *= 1e-3                                                        # ~0.1 step: flat
    with pytest.raises(Exception, match="coplanar at the 20-bit"):
        _check_not_flat_within_step(np.asarray(quantize(p, 20).points), 20)
