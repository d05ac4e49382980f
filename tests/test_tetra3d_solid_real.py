"""Solid meshes of the real models and volumes in ../shared/data/3d (issue 9, item 2), every level.

Tolerances (stated in docs/method3d.md): a surface's level volume within 2 % of its enclosed volume (the
Delaunay tets inside approximate the faces; measured <= 0.5 % on these models), a volume's within 3 % of
its voxel count for the tooth, 15 % for neghip: its thin structures lose most, the trilinear iso-solid being thinner
than the voxels' cubes (measured at 1500 nodes: 13 % on neghip, 1.3 % on the tooth).
"""

import numpy as np
import pytest

from hdmesh.tetra3d import mesh3d
from hdmesh.tetra3d.solid import surface_solid
from hdmesh.tetra3d.winding import exact_winding_numbers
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
    # every kept tetrahedron inside: the exact winding number of the oriented surface at its centroid.  (Not
    # a fast one on the file's faces: the slivers Delaunay puts on a flat region of the surface have their
    # centroid on it, where w jumps between 0 and 1 and a Barnes-Hut error decides)
    v = read_points(path)
    q = np.rint((v - h.frame.origin) / h.frame.scale).astype(np.int64)
    solid = surface_solid(q, read_faces(path, len(v)), h.frame.scale)
    for lv in (h.levels[0], h.levels[-1]):
        w = exact_winding_numbers(solid.vertices, solid.faces, h.points[lv.simplices].astype(float).mean(axis=1))
        out = np.flatnonzero(w < 0.5 - 1e-9)
        if len(out):
            # only where the centroid lies on the surface (a sliver flat on a planar region, within a grid
            # step of it), where w jumps and the fast backend's far-field error may fall either side
            import igl

            cen = h.points[lv.simplices[out]].astype(float).mean(axis=1)
            d2 = igl.point_mesh_squared_distance(cen, solid.vertices, solid.faces)[0]
            assert (np.sqrt(d2) < 1.0).all(), (w[out], np.sqrt(d2))
            assert len(out) <= 1e-3 * len(w)


@pytest.mark.parametrize("name,tol", [("volumes/tooth_103x94x161_uint8.raw", 0.03),
                                      ("volumes/neghip_64x64x64_uint8.raw", 0.15)])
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


@pytest.mark.parametrize("name", ["meshes/casting.off", "meshes/mannequin_1267v.obj"])
def test_kept_tetrahedra_are_the_exact_inside_ones(shared_data, name):
    # every level keeps exactly the tetrahedra of its nodes' Delaunay tetrahedralization whose centroid the
    # exact winding number puts inside (then the object's largest pieces).  The casting's flat faces put
    # centroids where libigl's fast winding number is off by 1 (it gave 0 at two of them, the exact sum 1):
    # the walk of hdmesh.tetra3d.sides decides those exactly
    from hdmesh.io.models import read_faces, read_points
    from hdmesh.kernel import delaunay3d
    from hdmesh.mesh import canonical_simplices
    from hdmesh.tetra3d.pruning import largest_pieces

    path = shared_data / "3d" / name
    h = mesh3d(path, levels=4, quality=False)
    v = read_points(path)
    q = np.rint((v - h.frame.origin) / h.frame.scale).astype(np.int64)
    solid = surface_solid(q, read_faces(path, len(v)), h.frame.scale)
    for lv in (h.levels[0], h.levels[-1]):  # the finest (where the fast value erred) and the coarsest
        full = lv.node_ids[np.asarray(delaunay3d(h.points[lv.node_ids]), np.int64)]
        w = exact_winding_numbers(solid.vertices, solid.faces, h.points[full].astype(float).mean(axis=1))
        assert (np.abs(w - 0.5) > 1e-6).all()  # no float tie on these models
        keep = largest_pieces(h.points, full, w >= 0.5, h.meta["object"]["shells"])
        assert np.array_equal(canonical_simplices(full[keep]), lv.simplices), lv.level
