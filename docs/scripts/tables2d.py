"""Regenerate the 2D tables and pictures of docs/results2d.md.

    .venv/bin/python docs/scripts/tables2d.py [--data ../shared/data] [--out docs/img]

Two sequences of ../shared/data/2d, set beside the paper's Tables 1-2:

* DAVIS ``blackswan`` frame 0 with its ground-truth mask: a video object plane
  of an animal, the closest thing here to the paper's Bream (which is not
  available); 165 level-0 nodes and 5 levels as in Table 1.
* Akiyo (CIF) frame 0, the whole frame as the object (no Akiyo mask exists
  here); 210 level-0 nodes and 4 levels as in Table 2.

Each is run twice: with the automatic Dmax schedule and with the paper's Dmax
values (``--dmax``).  Prints the markdown tables and writes
``results2d_<name>_<auto|paper>.png`` (the levels.png of each run).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]

PAPER = {
    "blackswan": {"dmax": [0.8997, 1.6246, 1.8342, 2.0613], "rb": [8, 10, 6, 0], "ri": [18, 14, 11, 7],
                  "nodes": 165, "levels": 5, "paper": "Bream (Table 1)"},
    "akiyo": {"dmax": [0.4662, 1.3083, 3.3609], "rb": [4, 6, 6], "ri": [32, 23, 19],
              "nodes": 210, "levels": 4, "paper": "Akiyo (Table 2)"},
}


def _inputs(data: pathlib.Path, name: str):
    if name == "blackswan":
        d = data / "2d" / "davis_blackswan"
        return d / "images" / "00000.jpg", d / "masks" / "00000.png"
    return data / "2d" / "akiyo_cif" / "akiyo_cif_f000.png", None


def table(name, runs):
    p = PAPER[name]
    lines = [f"| level | paper Dmax | paper rem. boundary | paper rem. interior | auto Dmax | rem. boundary | "
             f"rem. interior | with paper Dmax: rem. boundary | rem. interior |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    auto, fixed = runs["auto"].level_table(), runs["paper"].level_table()
    for k in range(1, p["levels"]):
        a = auto[k] if k < len(auto) else None
        f = fixed[k] if k < len(fixed) else None
        lines.append(
            f"| {k} | {p['dmax'][k - 1]:.4f} | {p['rb'][k - 1]} | {p['ri'][k - 1]} | "
            + (f"{a['dmax']:.4f} | {a['removed_boundary']} | {a['removed_interior']} | " if a else "- | - | - | ")
            + (f"{f['removed_boundary']} | {f['removed_interior']} |" if f else "- | - |"))
    lv = runs["auto"].levels
    lines.append("")
    lines.append("nodes per level (auto): " + ", ".join(f"{x.n_nodes} ({x.n_boundary} boundary)" for x in lv))
    lv = runs["paper"].levels
    lines.append("nodes per level (paper Dmax): " + ", ".join(f"{x.n_nodes} ({x.n_boundary} boundary)" for x in lv))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=pathlib.Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "img")
    args = ap.parse_args(argv)
    from hdmesh.image2d.hierarchy import mesh2d
    from hdmesh.io.images import read_image
    from hdmesh.viz.levels2d import levels_png

    if not (args.data / "2d").is_dir():
        print(f"no data at {args.data}/2d", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for name in ("blackswan", "akiyo"):
        image, mask = _inputs(args.data, name)
        p = PAPER[name]
        runs = {}
        for mode in ("auto", "paper"):
            t = time.perf_counter()
            runs[mode] = mesh2d(image, mask=mask, nodes=p["nodes"], levels=p["levels"],
                                dmax=None if mode == "auto" else p["dmax"])
            dt = time.perf_counter() - t
            levels_png(runs[mode], read_image(image), args.out / f"results2d_{name}_{mode}.png", panel_width=420)
            print(f"<!-- {name} {mode}: {dt:.2f} s, params {runs[mode].params} -->")
        print(f"\n### {name} vs the paper's {p['paper']}\n")
        print(table(name, runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
