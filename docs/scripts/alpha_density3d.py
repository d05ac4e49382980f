"""Regenerate the "Density alpha" section of docs/results3d.md (beside the paper's Table 5 and Fig. 3).

    .venv/bin/python docs/scripts/alpha_density3d.py            # rewrites that section in place
    .venv/bin/python docs/scripts/alpha_density3d.py --quick    # cat and bunny-500 only, printed, not written

For each model, used as a point cloud (its vertices; faces are not read), the hierarchy is built with
``alpha="density"`` (the paper's local alpha, :mod:`hdmesh.tetra3d.density`) and ``remove=0.1``; then,
on each level's own nodes, the same Delaunay tetrahedralization is filtered three ways: the global alpha
(mean Delaunay edge length, the paper's), the optimal single alpha (CGAL's ``find_optimal_alpha(1)``,
:func:`hdmesh.tetra3d.optimal.optimal_alpha`) and the density alpha of the level.  Per level: pieces
(face-connected components), isolated nodes (in no kept tetrahedron) and volume (world units cubed).
A Table-5-like table lists the density alpha of every non-empty region per level for the cat.
Only the section between the markers is replaced; the rest of results3d.md is left as it is.
"""

from __future__ import annotations

import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data")) / "3d"
BEGIN = "<!-- BEGIN density alpha: docs/scripts/alpha_density3d.py -->"
END = "<!-- END density alpha -->"

MODELS = [("cat", "point_clouds/cat.off"), ("bunny-500", "point_clouds/bunny-500.off"),
          ("bunny-1000", "point_clouds/bunny-1000.off"), ("dragon-3000", "point_clouds/dragon-3000.off"),
          ("manhead-2000", "point_clouds/manhead-2000.off"), ("mannequin", "meshes/mannequin_1267v.obj"),
          ("casting", "meshes/casting.off")]
QUICK = MODELS[:2]
LEVELS = 4
REMOVE = 0.1


def _volume(pts, tets):
    a = pts[tets[:, 0]]
    return float(np.abs(np.einsum("ij,ij->i", pts[tets[:, 1]] - a,
                                  np.cross(pts[tets[:, 2]] - a, pts[tets[:, 3]] - a))).sum()) / 6


def _measure(path):
    from hdmesh.kernel.canonical import lexicographic_order
    from hdmesh.tetra3d import mesh3d
    from hdmesh.tetra3d.alpha import circumradius_within, global_alpha, keep_mask
    from hdmesh.tetra3d.hierarchy import _delaunay3d_with_neighbors
    from hdmesh.tetra3d.optimal import solid_check

    t0 = time.perf_counter()
    h = mesh3d(path, alpha="density", levels=LEVELS, remove=REMOVE, quality=False)
    seconds = time.perf_counter() - t0
    s = h.frame.scale
    rows = []
    for lv in h.levels:
        pts = h.points[lv.node_ids]
        pts = pts[lexicographic_order(pts)]
        tets, nb = _delaunay3d_with_neighbors(pts)
        w = pts.astype(np.float64) * s
        desc = lv.info["alpha"]
        row = {"level": lv.level, "nodes": lv.n_nodes, "regions": int(sum(c > 0 for c in desc["counts"])),
               "removed": None if lv.level == 0 else lv.info["removed_boundary"] + lv.info["removed_interior"]}
        for name, keep, a in (("global", None, global_alpha(pts, tets)), ("optimal", None, desc["optimal"]),
                              ("density", keep_mask(pts, tets, desc), None)):
            if keep is None:
                keep = circumradius_within(pts, tets, a)
            comps, iso = solid_check(tets, nb, keep, len(pts))
            row[name] = {"alpha": None if a is None else a * s, "pieces": int(comps), "isolated": int(iso),
                         "volume": _volume(w, tets[keep])}
        vals = [v * s for v, c in zip(desc["values"], desc["counts"]) if c > 0]
        row["density"]["alpha"] = (min(vals), max(vals))
        row["values"] = vals
        rows.append(row)
    return rows, seconds, h.meta.get("stopped")


def _g(v):
    return f"{v:.4g}"


def _section(results) -> list[str]:
    md = [BEGIN, "", "## Density alpha: the paper's local alpha (one solid, every node used)", "",
          "Regenerate: `.venv/bin/python docs/scripts/alpha_density3d.py` (rewrites this section only).  Each model "
          f"is a point cloud (its vertices), hierarchy `alpha=\"density\", levels={LEVELS}, remove={REMOVE}`; on each "
          "level's nodes the same Delaunay is filtered by the global alpha (mean edge length), the optimal single "
          "alpha (CGAL's `find_optimal_alpha(1)`: the smallest alpha giving one solid using every point) and the "
          "level's density alpha.  pieces = face-connected components, iso = nodes in no kept tetrahedron, "
          "vol = volume (world units cubed); alpha in world units.", ""]
    for name, (rows, seconds, stopped) in results.items():
        md += [f"### {name}" + (f" (stopped: {stopped})" if stopped else ""), "",
               "| level | V | removed | global alpha | pieces | iso | vol | optimal alpha | vol | "
               "density regions | alpha min..max | pieces | iso | vol | vol / optimal |",
               "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
        for r in rows:
            g, o, d = r["global"], r["optimal"], r["density"]
            md.append(f"| {r['level']} | {r['nodes']} | {r['removed'] if r['removed'] is not None else '-'} | "
                      f"{_g(g['alpha'])} | {g['pieces']} | {g['isolated']} | {_g(g['volume'])} | {_g(o['alpha'])} | "
                      f"{_g(o['volume'])} | {r['regions']} | {_g(d['alpha'][0])}..{_g(d['alpha'][1])} | "
                      f"{d['pieces']} | {d['isolated']} | {_g(d['volume'])} | {d['volume'] / o['volume']:.3f} |")
        md += ["", f"Hierarchy time (density alpha, {len(rows)} levels): {seconds:.2f} s.", ""]
    ratios = [r["density"]["volume"] / r["optimal"]["volume"] for rows, _, _ in results.values() for r in rows]
    solid = all((r["density"]["pieces"], r["density"]["isolated"]) == (1, 0) for rows, _, _ in results.values()
                for r in rows)
    split = sum((r["global"]["pieces"], r["global"]["isolated"]) != (1, 0) for rows, _, _ in results.values()
                for r in rows)
    md += ["**Reading.**  Density alpha gives " + ("one piece with no isolated node on every level of every model"
           if solid else "NOT one solid everywhere (see the rows above)")
           + f"; its volume is {min(ratios):.3f}-{max(ratios):.3f} of the optimal single alpha's (never more: "
           "every region's alpha is at most that level's optimal alpha).  Global alpha leaves "
           f"{split} of the {len(ratios)} levels in pieces or with isolated nodes (the gaps of the paper's Fig. 3).  "
           "Where the optimal alpha is below the global one (casting: a CAD model sampled evenly), the upper "
           "bound `a*` binds and density alpha stays close to it.", ""]
    if "cat" in results:
        rows = results["cat"][0]
        md += ["### Table 5 beside ours: density alpha per region, cat (world units)", "",
               "The paper's Table 5 lists 8 values at C0 and 5-6 at coarser levels (model units).  Ours: one value "
               "per non-empty octree leaf (preorder), per level.", "",
               "| level | regions | values |", "|---:|---:|---|"]
        for r in rows:
            md.append(f"| C{r['level']} | {len(r['values'])} | {', '.join(f'{v:.1f}' for v in r['values'])} |")
        md.append("")
    md.append(END)
    return md


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    results = {name: _measure(DATA / rel) for name, rel in (QUICK if quick else MODELS)}
    md = _section(results)
    if quick:
        print("\n".join(md))
        return 0
    doc = ROOT / "docs" / "results3d.md"
    text = doc.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + "\n".join(md) + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + "\n".join(md) + "\n"
    tmp = doc.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
