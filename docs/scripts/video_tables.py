"""Regenerate the PSNR tables and plots of docs/video.md.

    .venv/bin/python docs/scripts/video_tables.py [--data ../shared/data] [--out docs]

For each sequence of ../shared/data/2d (Akiyo CIF .264, Foreman QCIF .yuv,
DAVIS blackswan and car-shadow with their masks): the hierarchy of
hdmesh.mesh2d on the first frame (200 nodes, 4 levels), tracked through the
frames, with and without temporal saliency.  Writes ``docs/video_results.md``
(tables), ``docs/img/video_<name>_psnr.png`` (PSNR against frame per level,
with the two baselines) and ``docs/img/video_<name>_rate.png`` (mean PSNR against motion bits: the
levels as a curve, block matching and zero motion as points); the tables of docs/scripts/video_hierarchy.py
(coarse-to-fine against single level) and docs/scripts/video_blocks.py
(variable block sizes) in that file are kept.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]

SEQUENCES = [
    ("akiyo", "Akiyo CIF 352x288 (H.264 stream, frames 0-9, no mask: whole frame)",
     dict(path="2d/akiyo_cif/akiyo_cif.264", frames=10)),
    ("foreman", "Foreman QCIF 176x144 (raw I420, 3 frames, no mask: whole frame)",
     dict(path="2d/foreman_qcif/foreman_qcif_3f_176x144_i420.yuv", size="176x144")),
    ("blackswan", "DAVIS blackswan 854x480 (10 frames, ground-truth masks)",
     dict(path="2d/davis_blackswan/images", masks="2d/davis_blackswan/masks")),
    ("car-shadow", "DAVIS car-shadow 854x480 (10 frames, ground-truth masks)",
     dict(path="2d/davis_car-shadow/images", masks="2d/davis_car-shadow/masks")),
]


def run(data, spec, *, temporal_saliency):
    from hdmesh.video import track

    kw = {}
    if "masks" in spec:
        kw["masks"] = str(data / spec["masks"])
    if "size" in spec:
        kw["size"] = spec["size"]
    if "frames" in spec:
        kw["frames"] = spec["frames"]
    return track(str(data / spec["path"]), nodes=200, levels=4, temporal_saliency=temporal_saliency, **kw)


def _axes(size):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=size)


def _save(fig, ax, path):
    import matplotlib.pyplot as plt

    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def plot(tr, title, path):
    x = np.arange(1, tr.n_frames)
    fig, ax = _axes((6.0, 3.6))
    for k, lv in enumerate(tr.hierarchy.levels):
        ax.plot(x, tr.psnr[:, k], marker="o", ms=3, label=f"level {lv.level} ({lv.n_nodes} nodes)")
    ax.plot(x, tr.psnr_global_affine, "k--", label="global affine")
    ax.plot(x, tr.psnr_zero_motion, "k:", label="zero motion")
    ax.plot(x, tr.psnr_block_matching, "r-.", label="block matching 16x16 half-pel")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("frame")
    ax.set_ylabel("PSNR inside the object (dB)")
    _save(fig, ax, path)


def rate_plot(tr, title, path):
    """PSNR against motion bits: the mesh's levels as one curve (each level's mean PSNR at the bits of
    every chunk it needs, base to finest), the block matcher as a point (its vectors' bits)."""
    cum = np.cumsum(tr.bits[:, ::-1], axis=1)[:, ::-1].mean(axis=0)  # level k needs levels L-1 .. k
    psnr = tr.psnr.mean(axis=0)
    fig, ax = _axes((5.0, 3.4))
    ax.plot(cum[::-1], psnr[::-1], "o-", label="mesh, base .. finest level")
    for k, lv in enumerate(tr.hierarchy.levels):
        ax.annotate(f"L{lv.level}", (cum[k], psnr[k]), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.plot([tr.block_bits.mean()], [tr.psnr_block_matching.mean()], "rs", label="block matching 16x16 half-pel")
    ax.plot([0], [tr.psnr_zero_motion.mean()], "k^", label="zero motion")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel("motion bits per frame")
    ax.set_ylabel("mean PSNR inside the object (dB)")
    _save(fig, ax, path)


def table(tr):
    h = tr.hierarchy
    head = "| frame | " + " | ".join(f"level {lv.level} ({lv.n_nodes} n.)" for lv in h.levels) + \
        " | zero motion | global affine | block matching | bits L3..L0 | block bits | fold-overs |"
    sep = "|" + "---:|" * (h.n_levels + 7)
    rows = [head, sep]
    for i in range(tr.n_frames - 1):
        bits = " / ".join(f"{b:.0f}" for b in tr.bits[i, ::-1])
        rows.append(f"| {i + 1} | " + " | ".join(f"{v:.2f}" for v in tr.psnr[i]) +
                    f" | {tr.psnr_zero_motion[i]:.2f} | {tr.psnr_global_affine[i]:.2f} | "
                    f"{tr.psnr_block_matching[i]:.2f} | {bits} | {tr.block_bits[i]} | {tr.fold_overs[i]} |")
    rows.append("| **mean** | " + " | ".join(f"**{v:.2f}**" for v in tr.psnr.mean(axis=0)) +
                f" | **{tr.psnr_zero_motion.mean():.2f}** | **{tr.psnr_global_affine.mean():.2f}** | "
                f"**{tr.psnr_block_matching.mean():.2f}** | "
                + " / ".join(f"{b:.0f}" for b in tr.bits.mean(axis=0)[::-1])
                + f" | {tr.block_bits.mean():.0f} | {tr.fold_overs.sum()} |")
    return "\n".join(rows)


def script_args(doc, argv, *, printable=False):
    """The options of the video scripts: --data, --out (and --print: the table only, nothing written)."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    ap.add_argument("--out", default=str(ROOT / "docs"))
    if printable:
        ap.add_argument("--print", action="store_true", help="print the table, write nothing")
    return ap.parse_args(argv)


def available(data):
    """The rows of SEQUENCES whose input is under ``data``; a line on stderr for each one that is not."""
    for name, title, spec in SEQUENCES:
        if (data / spec["path"]).exists():
            yield name, title, spec
        else:
            print(f"skip {name}: {data / spec['path']} not found", file=sys.stderr)


def main(argv=None) -> int:
    args = script_args(__doc__, argv)
    data = pathlib.Path(args.data)
    out = pathlib.Path(args.out)
    (out / "img").mkdir(parents=True, exist_ok=True)
    md = ["<!-- generated by docs/scripts/video_tables.py; do not edit by hand -->", "",
          "Each sequence: hdmesh.mesh2d on frame 0 with `nodes=200, levels=4`, tracked with the defaults "
          "(pyramidal LK, coarse to fine, quarter-pixel positions), frame t predicted from frame t-1. "
          "PSNR in dB of the luma inside the object; bits = coded motion per frame for levels 3 (base) .. 0.", ""]
    ts_rows = ["| sequence | level | PSNR without | PSNR with temporal saliency | difference |",
               "|---|---:|---:|---:|---:|"]
    bm_rows = ["| sequence | mesh level 0: PSNR / bits per frame | mesh base level: PSNR / bits | "
               "block matching: PSNR / bits | mesh level 0 - block matching |",
               "|---|---:|---:|---:|---:|"]
    for name, title, spec in available(data):
        t0 = time.perf_counter()
        tr = run(data, spec, temporal_saliency=False)
        dt = time.perf_counter() - t0
        plot(tr, title, out / "img" / f"video_{name}_psnr.png")
        rate_plot(tr, title, out / "img" / f"video_{name}_rate.png")
        md += [f"### {title}", "", f"![PSNR per frame](img/video_{name}_psnr.png)",
               f"![PSNR against motion bits, per level](img/video_{name}_rate.png)", "", table(tr), "",
               f"Tracking: {tr.n_frames - 1} steps in {tr.timing['track']:.2f} s; whole run {dt:.1f} s; "
               f"motion payload {len(tr.payload)} bytes.", ""]
        cum = np.cumsum(tr.bits[:, ::-1], axis=1)[:, ::-1]  # level k needs the chunks of levels L-1 .. k
        bm_rows.append(f"| {name} | {tr.psnr[:, 0].mean():.2f} / {cum[:, 0].mean():.0f} | "
                       f"{tr.psnr[:, -1].mean():.2f} / {cum[:, -1].mean():.0f} | "
                       f"{tr.psnr_block_matching.mean():.2f} / {tr.block_bits.mean():.0f} | "
                       f"{tr.psnr[:, 0].mean() - tr.psnr_block_matching.mean():+.2f} dB |")
        trs = run(data, spec, temporal_saliency=True)
        for k in range(1, tr.hierarchy.n_levels):
            a, b = tr.psnr[:, k].mean(), trs.psnr[:, k].mean()
            ts_rows.append(f"| {name} | {k} | {a:.2f} | {b:.2f} | {b - a:+.2f} |")
        print(f"{name}: done in {dt:.1f} s", file=sys.stderr)
    md += ["### Mesh prediction against block matching", "",
           "The video coders' baseline (hdmesh.video.blockmatch: 16x16 blocks, full search +-8, half-pel "
           "refinement, vectors coded by median prediction and signed Exp-Golomb) predicting the same frames, "
           "measured in the same region; its bits count the vectors of the blocks touching that region. "
           "The mesh's bits for a level are those of all the chunks it needs (levels L-1 .. k).", "",
           *bm_rows, ""]
    md += ["### Temporal saliency: mean PSNR of the coarser levels", "",
           "Same runs with `temporal_saliency=True` (motion activity over frames 0-4 added to C_n, weight 1).", "",
           *ts_rows, ""]
    path = out / "video_results.md"
    text = "\n".join(md)
    old = path.read_text() if path.exists() else ""
    for script in ("video_hierarchy.py", "video_blocks.py"):  # their tables: kept as they are
        begin, end = f"<!-- begin {script} -->", f"<!-- end {script} -->"
        if begin in old and end in old:
            text = text.rstrip("\n") + "\n\n" + old[old.index(begin):old.index(end) + len(end)] + "\n"
    path.write_text(text)
    print(f"wrote {out / 'video_results.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
