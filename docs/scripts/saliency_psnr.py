"""C_n's two terms on two scales, measured by the levels' PSNR (docs/results2d.md, "Saliency scales").

Run from the repository root with ../shared beside it: ``.venv/bin/python docs/scripts/saliency_psnr.py``
(or set ``HDMESH_SHARED_DATA``).  For the first frame of each sequence in ../shared/data/2d, with 250 and
1000 nodes: the hierarchy with ``saliency='unit'`` and ``'object'``, and each level's PSNR of the
piecewise-linear approximation (:func:`hdmesh.image2d.approximation.level_psnr`).
"""

from __future__ import annotations

import os
import pathlib

import numpy as np

from hdmesh.image2d.approximation import level_psnr
from hdmesh.image2d.hierarchy import mesh2d
from hdmesh.io.images import read_image, read_mask

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data")) / "2d"
CASES = [("blackswan", "davis_blackswan/images/00000.jpg", "davis_blackswan/masks/00000.png"),
         ("car-shadow", "davis_car-shadow/images/00000.jpg", "davis_car-shadow/masks/00000.png"),
         ("akiyo", "akiyo_cif/akiyo_cif_f000.png", None),
         ("foreman", "foreman_qcif/foreman_qcif_f000.png", None)]


def main() -> None:
    print("| frame | nodes | levels (unit / object) | mean PSNR unit | mean PSNR object | per level, unit | per level, object |")
    print("|---|---|---|---|---|---|---|")
    for name, img, msk in CASES:
        luma = read_image(DATA / img)
        mask = None if msk is None else read_mask(DATA / msk, luma.shape)
        for nodes in (250, 1000):
            res = {}
            for scaling in ("unit", "object"):
                h = mesh2d(luma, mask=mask, nodes=nodes, saliency=scaling)
                res[scaling] = (h.n_levels, level_psnr(h, luma, mask))
            (nu, pu), (no, po) = res["unit"], res["object"]
            fmt = (lambda ps: " ".join(f"{v:.1f}" for v in ps))
            print(f"| {name} | {nodes} | {nu} / {no} | {np.mean(pu):.2f} | {np.mean(po):.2f} | {fmt(pu)} | {fmt(po)} |")


if __name__ == "__main__":
    main()
