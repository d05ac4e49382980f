"""Why the Volume Test falls with coarser levels on the solid meshes (docs/results3d.md, issue 9).

    .venv/bin/python docs/scripts/volume_test_why.py [--data ../shared/data]

Per level of ``mesh3d(model, levels=4)``: the mean 3r/R of all tetrahedra, of those whose four nodes are
boundary nodes (slivers lying along the surface), and of the others (the interior), and the share of the
first kind.  Prints a markdown table.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODELS = ["meshes/mannequin_6743v.off", "meshes/casting.off", "meshes/cow.obj"]


def main(argv=None) -> int:
    from hdmesh.geometry.measures3d import radius_ratio
    from hdmesh.tetra3d import mesh3d

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    data = pathlib.Path(ap.parse_args(argv).data) / "3d"
    print("| model | level | nodes | Volume Test (all) | tets with 4 boundary nodes: share, mean 3r/R | "
          "the other tets: mean 3r/R |")
    print("|---|---:|---:|---:|---:|---:|")
    for rel in MODELS:
        h = mesh3d(data / rel, levels=4)
        pts = np.ascontiguousarray(h.frame.to_world(h.points.astype(np.float64)))
        for lv in h.levels:
            s = np.ascontiguousarray(lv.simplices)
            rr = radius_ratio(pts, s)
            surf = lv.is_boundary[np.searchsorted(lv.node_ids, s)].all(axis=1)
            print(f"| {rel.split('/')[-1]} | {lv.level} | {lv.n_nodes} | {rr.mean():.3f} | "
                  f"{100 * surf.mean():.0f}%, {rr[surf].mean():.3f} | {rr[~surf].mean():.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
