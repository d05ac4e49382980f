"""What :func:`hdmesh.mesh3d` meshes: the nodes of its input and, for a surface or a volume, the solid.

Three kinds of input (issue 9, item 1):

* **points** (XYZ / CSV / .npy points, an OFF without faces, or any model with ``solid=False``): the
  nodes are the points, the kept tetrahedra the alpha complex (:mod:`hdmesh.tetra3d.alpha`).
* **surface** (OFF / PLY / OBJ / STL with triangles): the nodes are the vertices plus interior lattice
  nodes (:mod:`hdmesh.tetra3d.interior`), the kept tetrahedra those inside the faces' solid
  (:mod:`hdmesh.tetra3d.solid`).
* **volume** (raw / .npy 3-D / NIfTI): the nodes of :func:`hdmesh.tetra3d.volume.volume_nodes` plus
  interior lattice nodes, the kept tetrahedra those inside the iso-solid.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import DegenerateInputError, InputError

__all__ = ["read_object", "solid_for", "SOLID_MODES"]

SOLID_MODES = ("auto", True, False)


def read_object(points_or_path, shape, dtype, volume_target, iso, solid):
    """``(points (n, 3) world, source dict, prep)``; ``prep`` is None (points: alpha) or what
    :func:`solid_for` needs after quantization: ``("surface", faces)`` or ``("volume", volume, iso,
    affine)``."""
    source = {}
    affine = None
    faces = None
    if isinstance(points_or_path, (str, os.PathLike)):
        from hdmesh.io.models import is_nifti, one_read, read_faces, read_input, read_nifti

        if is_nifti(points_or_path):
            kind, (data, affine) = "volume", read_nifti(points_or_path)
        else:
            with one_read(points_or_path):
                kind, data = read_input(points_or_path, shape=shape, dtype=dtype)
                if kind == "points" and solid is not False:
                    faces = read_faces(points_or_path, len(data))
        source["input"] = os.path.basename(os.fspath(points_or_path))
    else:
        data = np.asarray(points_or_path)
        kind = "volume" if data.ndim == 3 else "points"
    prep = None
    if kind == "volume":
        from hdmesh.tetra3d.volume import volume_nodes

        vol = data
        data, vinfo = volume_nodes(vol, target=volume_target, iso=iso, lattice=solid is not False)
        if affine is not None:
            # voxel (x, y, z) -> the scanner's world coordinates (NIfTI affine; anisotropic voxels)
            data = data @ affine[:3, :3].T + affine[:3, 3]
            vinfo["affine"] = affine.tolist()
        source["volume"] = vinfo
        if solid is not False:
            prep = ("volume", vol, vinfo["iso"], np.eye(4) if affine is None else affine)
    elif faces is not None and len(faces):
        kind = "surface"
        prep = ("surface", faces)
        source["faces"] = int(len(faces))
    elif solid is True:
        raise InputError(f"{source.get('input', 'points')}: solid=True needs a surface with faces, and the "
                         "input has 0 faces (a point cloud: leave out --solid for its alpha complex)")
    source["kind"] = kind
    return data, source, prep


def solid_for(prep, q_input, origin, scale):
    """``(solid, interior nodes (k, 3) int64)`` for the quantized input rows ``q_input`` (integer frame)."""
    from hdmesh.tetra3d.solid import surface_solid, volume_solid

    if prep[0] == "surface":
        from hdmesh.tetra3d.interior import interior_nodes, lattice_spacing, surface_samples

        faces = prep[1]
        solid = surface_solid(q_input, faces, scale)
        if len(solid.faces) == 0:
            raise DegenerateInputError("faces: every face collapses to a line or a point after quantization")
        v, f = solid.vertices, solid.faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        edge = float(np.median(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)))
        vol_int = abs(solid.figures["volume"]) / scale ** 3
        s = lattice_spacing(vol_int, len(np.unique(f)), edge)
        lo, hi = v.min(axis=0), v.max(axis=0)
        from hdmesh.tetra3d.solid import surface_sides

        lat = interior_nodes(surface_sides(solid).inside_points, lo, hi, s, surface_samples(v, f, s / 2))
        solid.figures.update(interior_spacing=float(s * scale), interior_nodes=int(len(lat)))
        return solid, np.rint(lat).astype(np.int64)
    _, vol, iso, affine = prep
    # integer frame -> world (origin + scale q) -> voxel (the inverse of the voxel-to-world affine)
    to_world = np.eye(4)
    to_world[:3, :3] *= scale
    to_world[:3, 3] = origin
    to_voxel = np.linalg.inv(affine) @ to_world
    solid = volume_solid(vol, iso, to_voxel, abs(float(np.linalg.det(affine[:3, :3]))))
    return solid, np.zeros((0, 3), np.int64)
