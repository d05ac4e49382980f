"""NIfTI volumes (hdmesh[nifti], nibabel): voxels in the (Z, Y, X) convention, nodes mapped to world
coordinates by the header's affine, damaged and unsupported files refused in one line."""

import gzip
import warnings

import numpy as np
import pytest

nibabel = pytest.importorskip("nibabel", reason="NIfTI input needs the optional extra hdmesh[nifti] (nibabel)")

from hdmesh.cli import main  # noqa: E402
from hdmesh.errors import ReadError  # noqa: E402
from hdmesh.io.samples import bumpy_torus_volume  # noqa: E402
from hdmesh.tetra3d import mesh3d  # noqa: E402
from hdmesh.io.models import read_input, read_nifti  # noqa: E402
from hdmesh.tetra3d.volume import volume_nodes  # noqa: E402

AFFINE = np.array([[0.5, 0, 0, -10.0], [0, 0.8, 0, 4.0], [0, 0, 2.5, 30.0], [0, 0, 0, 1]])


def _write(path, zyx, affine=AFFINE):
    with warnings.catch_warnings():  # nibabel warns while storing a singular affine (a test below)
        warnings.simplefilter("ignore", RuntimeWarning)
        nibabel.save(nibabel.Nifti1Image(np.transpose(zyx, (2, 1, 0)), affine), str(path))
    return path


@pytest.fixture(scope="module")
def vol():
    return bumpy_torus_volume(size=32)


@pytest.mark.parametrize("name", ["v.nii", "v.nii.gz"])
def test_voxels_and_affine_round_trip(tmp_path, vol, name):
    p = _write(tmp_path / name, vol)
    got, affine = read_nifti(p)
    np.testing.assert_array_equal(got, vol)          # (Z, Y, X), x = the file's first axis
    np.testing.assert_allclose(affine, AFFINE, rtol=1e-6)  # the header stores float32
    kind, data = read_input(p)
    assert kind == "volume" and np.array_equal(data, vol)


def test_nodes_lie_in_world_coordinates(tmp_path, vol):
    p = _write(tmp_path / "v.nii.gz", vol)
    affine = read_nifti(p)[1]
    h = mesh3d(p, levels=2, volume_target=400, quality=False)
    vox, _ = volume_nodes(vol, target=400, lattice=True)   # the solid's nodes: lattice included
    world = vox @ affine[:3, :3].T + affine[:3, 3]
    got = h.frame.to_world(h.points)
    # the same nodes (quantized: within half a grid step per axis), in world millimetres
    # (matched by nearest neighbour: the solid's surface nodes sit off the voxel grid, so sorting the two
    # sets by coordinates can order near-equal rows differently)
    from scipy.spatial import cKDTree

    step = h.frame.scale
    assert len(world) == len(got)
    d, j = cKDTree(got).query(world)
    assert len(np.unique(j)) == len(world)
    assert np.abs(world - got[j]).max() <= 0.5 * step + 1e-9
    assert h.meta["source"]["volume"]["affine"] == affine.tolist()
    # 2.5 mm slices against 0.5 mm columns: the torus spans ~2.7x fewer voxels along z than along x, so
    # in mm z is ~1.9-2x longer (the solid's surface nodes, moved toward the iso crossing, widen x a little)
    assert np.ptp(got[:, 2]) > 1.8 * np.ptp(got[:, 0])


def test_a_single_volume_4d_file_is_accepted_and_a_series_refused(tmp_path, vol):
    p = tmp_path / "one.nii"
    nibabel.save(nibabel.Nifti1Image(np.transpose(vol, (2, 1, 0))[..., None], AFFINE), str(p))
    assert np.array_equal(read_nifti(p)[0], vol)
    q = tmp_path / "series.nii"
    nibabel.save(nibabel.Nifti1Image(np.stack([np.transpose(vol, (2, 1, 0))] * 2, axis=-1), AFFINE), str(q))
    with pytest.raises(ReadError, match="one 3-D volume"):
        read_nifti(q)


def test_damaged_files_and_singular_affines(tmp_path, vol, monkeypatch):
    bad = tmp_path / "bad.nii.gz"
    bad.write_bytes(gzip.compress(b"not a nifti header" * 20))
    with pytest.raises(ReadError, match="not a readable NIfTI"):
        read_nifti(bad)
    # nibabel will not write a singular affine; a file from elsewhere may hold one
    p = _write(tmp_path / "v.nii", vol)
    real_load = nibabel.load

    class Flat:
        def __init__(self, img):
            self.dataobj, self.affine = img.dataobj, np.diag([1.0, 1.0, 0.0, 1.0])

    monkeypatch.setattr(nibabel, "load", lambda path: Flat(real_load(path)))
    with pytest.raises(ReadError, match="affine is not invertible"):
        read_nifti(p)


def test_cli(tmp_path, capsys, vol):
    p = _write(tmp_path / "v.nii.gz", vol)
    out = tmp_path / "o"
    assert main(["mesh3d", str(p), "-o", str(out), "--nodes", "300", "--levels", "2", "--no-pictures"]) == 0
    assert (out / "summary.json").exists() and (out / "level_01.vtu").exists()
    bad = tmp_path / "bad.nii"
    bad.write_bytes(b"\0" * 400)
    rc = main(["mesh3d", str(bad), "-o", str(tmp_path / "o2"), "--no-pictures"])
    err = capsys.readouterr().err
    assert rc == 1 and "not a readable NIfTI" in err and err.count("\n") == 1 and not (tmp_path / "o2").exists()
