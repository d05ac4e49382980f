"""Solid meshes of the real models and volumes in ../shared/data/3d (issue 9, item 2), every level.

Tolerances (stated in docs/method3d.md): a surface's level volume within 2 % of its enclosed volume (the
Delaunay tets inside approximate the faces; measured <= 0.5 % on these models), a volume's within 10 % of
its voxel count (thin structures such as neghip's lose most: the trilinear iso-solid is thinner than the
voxels' cubes; measured 9 % on neghip, 1.3 % on the tooth).
"""

import numpy as np
import pytest

from hdmesh.tetra3d import mesh3d
from hdmesh.tetra3d.winding import winding_numbers
from tests._solids import check_levels

pytestmark = pytest.mark.shared_data


@pytest.mark.parametrize("name", ["meshes/mannequin_1267v.obj", "meshes/casting.off", "meshes/teapot.obj",
                                  "meshes/mannequin_6743v.off"])
def test_surface_solids(shared_data, name):
    from hdmesh.io.models import read_faces, read_points

    path = shared_data / "3d" / name
    h = mesh3d(path, levels=4, quality=False)
    o = h.meta["object"]
    check_levels(h, pieces=o["shells"], volume=o["volume"], rel_tol=0.02)
    assert o["interior_nodes"] > 0 and h.levels[-1].n_nodes < h.levels[0].n_nodes
    # every kept tetrahedron inside: the winding number of the (oriented) surface at its centroid
    v = read_points(path)
    q = np.rint((v - h.frame.origin) / h.frame.scale)
    f = read_faces(path, len(v))
    w0 = winding_numbers(q, f, h.points[h.levels[0].simplices].astype(float).mean(axis=1))
    assert (np.abs(w0) >= 0.5).all()


@pytest.mark.parametrize("name,tol", [("volumes/tooth_103x94x161_uint8.raw", 0.03),
                                      ("volumes/neghip_64x64x64_uint8.raw", 0.10)])
def test_volume_solids(shared_data, name, tol):
    from scipy import ndimage

    from hdmesh.io.models import read_volume

    path = shared_data / "3d" / name
    h = mesh3d(path, levels=4, quality=False, volume_target=1500)
    o = h.meta["object"]
    vol = read_volume(path)
    assert o["pieces"] == ndimage.label(vol > o["iso"])[1]
    assert o["voxels"] == int((vol > o["iso"]).sum())
    check_levels(h, pieces=o["pieces"], volume=o["volume"], rel_tol=tol)
