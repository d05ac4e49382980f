"""Helpers of tests that compare output folders byte for byte."""

from __future__ import annotations

import os


def folder_bytes(folder) -> dict:
    """``{relative path: file bytes}`` of every file below ``folder``."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = fh.read()
    return out


def hierarchy_arrays(path) -> dict:
    """The arrays of a saved ``hierarchy.npz``, to forge damaged copies from."""
    import numpy as np

    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def save_changed_npz(tmp_path, arrays, **changes):
    """``arrays`` with ``changes`` applied, saved as ``tmp_path / "h.npz"`` (its path)."""
    import numpy as np

    a = dict(arrays)
    a.update(changes)
    p = tmp_path / "h.npz"
    np.savez(p, **a)
    return p


#: one small run of each command that writes a result folder, on the inputs of :func:`user_folder`
FOLDER_COMMANDS = {
    "mesh2d": ["mesh2d", "img.png", "--nodes", "40", "--no-png"],
    "mesh3d": ["mesh3d", "pts.xyz", "--no-pictures"],
    "decode": ["decode", "s.hdm"],
    "track": ["track", "v.yuv", "--size", "32x24", "--nodes", "20", "--levels", "1", "--no-gif"],
}


def user_folder(path, seed: int):
    """Fill ``path`` like a user's working folder: inputs of every command (img.png, pts.xyz, s.hdm,
    h.npz, v.yuv) and an unrelated file (notes.txt)."""
    import numpy as np
    from PIL import Image

    from hdmesh import encode

    from ._codec_synth import synthetic_2d

    rng = np.random.default_rng(seed)
    Image.fromarray((rng.random((40, 48)) * 255).astype(np.uint8)).save(path / "img.png")
    np.savetxt(path / "pts.xyz", rng.random((40, 3)))
    h = synthetic_2d(3, size=30, n_interior=20, n_levels=2)
    (path / "s.hdm").write_bytes(encode(h))
    h.save(path / "h.npz")
    (path / "notes.txt").write_text("precious")
    fr = 32 * 24 * 3 // 2
    (path / "v.yuv").write_bytes(rng.integers(0, 256, 2 * fr, dtype=np.uint8).tobytes())
    return path
