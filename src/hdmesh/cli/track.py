"""``hdmesh track``: the 2D hierarchical mesh of the first frame tracked through a video.

Writes into DIR (atomically: a failed run leaves nothing behind):

* ``summary.json``: input, options, ``levels`` (the hierarchy's table), and
  ``frames``: one row per predicted frame with ``frame``, ``psnr`` (per level),
  ``psnr_zero_motion``, ``psnr_global_affine``, ``psnr_block_matching`` (the
  16x16 half-pel block-matching baseline, :mod:`hdmesh.video.blockmatch`) and
  its ``block_bits``, ``bits`` (per level), ``fold_overs``, ``corrected_nodes``;
  ``totals`` (means and sums);
* ``hierarchy.npz``, ``levels.pvd`` and ``level_<k>.vtu`` (``level_00.vtu`` ...): the hierarchy of the
  first frame;
* with ``--frame-meshes`` only, ``meshes/frame_<t>_level_<k>.vtu`` (``frame_0003_level_02.vtu``, y up
  as the level files): every level at every frame, written from the *decoded* motion section, with
  ``meshes/frames.pvd`` and ``meshes/frames_level_<k>.pvd`` (ParaView time series); without it the
  stream is still decoded and checked against the tracker's meshes (``hdmesh decode DIR/track.hdm``
  writes the same files later);
* ``track.hdm``: the stream with its ``MOTN`` motion section (or ``motion.motn``
  alone when the stream codec is not installed);
* ``track.gif`` (the finest and the base mesh over the video; every k-th frame of one longer
  than 300 frames),
  ``psnr_frames.png`` (PSNR against frame), ``psnr_bits.png`` (PSNR against bits).

With ``--segment N``: the frames in segments of N, each re-meshed from its own first frame;
``DIR/segment_<k>/`` holds the files above (exactly the run of ``--start``/``--frames`` of that
segment alone), ``DIR/summary.json`` the segments and every frame in the input's numbering,
``DIR/track.hdm`` the segments' streams back to back (docs/video.md, docs/stream_motion.md).
"""

from __future__ import annotations

import argparse
import inspect
import os


EPILOG = """\
examples:
  hdmesh track akiyo.264 -o out/akiyo --frames 10 --nodes 200
  hdmesh track akiyo.264 -o out/akiyo --frame-meshes   also every frame's meshes (VTU, ParaView)
  hdmesh track foreman.yuv --size 176x144 -o out/foreman
  hdmesh track davis/images --masks davis/masks -o out/swan --levels 4
  hdmesh track frames/ --mask first_mask.png -o out/obj --temporal-saliency --json
  hdmesh track long.mp4 -o out/long --segment 100     independent segments of 100 frames

PSNR is luma inside the object (the per-frame masks, else the area of the tracked
finest mesh), frame t predicted from frame t-1 through each level's mesh,
beside no motion and one global affine motion. Motion is coded in 1/4 pixels.
"""


def register(sub) -> None:
    from hdmesh.cli.command import plain

    from hdmesh.cli.options import add_force

    p = sub.add_parser("track", help="track a 2D hierarchical mesh through a video",
                       description=plain(__doc__), epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="INPUT", help="video file (MP4, .264, Y4M, ...), folder of frames, or .yuv")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (replaced whole)")
    add_force(p)
    p.add_argument("--size", metavar="WxH", help="frame size of a raw I420 .yuv input")
    p.add_argument("--frames", type=int, metavar="N", help="use N frames (default: all)")
    p.add_argument("--start", type=int, default=0, metavar="S", help="first frame to use (default 0)")
    p.add_argument("--segment", type=int, metavar="N",
                   help="track in independent segments of N frames, each re-meshed from its own first frame: "
                        "DIR/segment_<k>/ each as --start/--frames of it alone, DIR/summary.json combined, "
                        "DIR/track.hdm the segments' streams back to back")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--mask", metavar="M", help="object mask of the first frame (nonzero = object)")
    g.add_argument("--masks", metavar="DIR", help="folder of masks, one per input frame (sorted by name)")
    p.add_argument("--levels", type=int, metavar="L", help="hierarchy levels (default: mesh2d's)")
    p.add_argument("--nodes", type=int, metavar="N", help="target node count of the finest mesh")
    p.add_argument("--temporal-saliency", action="store_true",
                   help="keep nodes with locally important motion to coarser levels (section 2.3)")
    p.add_argument("--estimator", default="lk", choices=["lk", "ilk", "tvl1", "block"],
                   help="motion estimator (default lk: pyramidal Lucas-Kanade at the nodes)")
    # not argparse choices: a bad value is then the library's one-line OptionError (exit 2), not a usage dump
    p.add_argument("--motion", default="coarse-to-fine", metavar="{coarse-to-fine,single}",
                   help="node motion estimation: each finer level predicted by the coarser one and refined "
                        "(default coarse-to-fine), or every node on its own (single)")
    p.add_argument("--reference", default="previous", choices=["previous", "first"],
                   help="predict frame t from frame t-1 (default) or from the first frame")
    p.add_argument("--frame-meshes", action="store_true",
                   help="also write every level's mesh at every frame (DIR/meshes/frame_<t>_level_<k>.vtu, "
                        "frames.pvd and frames_level_<k>.pvd for ParaView), from the decoded motion")
    p.add_argument("--no-gif", action="store_true", help="skip the animated GIF")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout instead of the table")
    p.add_argument("--progress", action="store_true", help="show progress on stderr even when not a TTY")
    p.set_defaults(func=run)


def _stream(h, payload, folder):
    """Write track.hdm with the MOTN section if the stream codec takes extra sections, else motion.motn."""
    from hdmesh.video.motion_codec import TAG

    try:
        from hdmesh import codec
        encode = codec.encode
        ok = "extra_sections" in inspect.signature(encode).parameters
    except (ImportError, AttributeError):
        ok = False
    if ok:
        data = encode(h, extra_sections=[(TAG, payload)])
        name = "track.hdm"
    else:
        data = payload
        name = "motion.motn"
    path = os.path.join(folder, name)
    with open(path, "wb") as fh:
        fh.write(data)
    note = (None if ok else "hdmesh.codec with extra_sections is not available: the MOTN payload is written "
            "alone (motion.motn, docs/stream_motion.md)")
    return name, len(data), note


#: the animated GIF shows at most this many frames (every k-th of a longer sequence): Pillow holds a
#: GIF's frames until it writes the file, so this bounds the memory of a long video's preview
GIF_MAX_FRAMES = 300


#: the GIF's one palette: ``GIF_GREYS`` evenly spaced greys, then the finest mesh's yellow and the base's red
GIF_GREYS = 126
GIF_FINE, GIF_BASE = (255, 210, 0), (255, 40, 40)


def _gif(path, frames, tr, every=None):
    """The preview GIF: ``frames`` an iterable of the sequence's frames, read one at a time.

    Every frame is drawn straight into one fixed palette (126 greys, yellow, red): the luma rounded to
    the nearest grey, the meshes' edges in palette colours.  Until issue 16 each frame was drawn in RGB
    and quantized to 128 colours of its own by median cut: 60 % of the GIF's time and visually the
    same (the edges are the same pixels; greys at most 1 of 255 apart).
    """
    import numpy as np

    from PIL import Image, ImageDraw

    h = tr.hierarchy
    if every is None:
        every = -(-tr.n_frames // GIF_MAX_FRAMES)
    positions = tr.positions
    palette = [round(i * 255 / (GIF_GREYS - 1)) for i in range(GIF_GREYS) for _ in range(3)]
    palette += [*GIF_FINE, *GIF_BASE]
    pics = []
    # the edges once, as Python ints, and each frame's positions as Python floats: indexing numpy rows
    # per edge was most of the GIF's time
    styles = []
    for lv, colour, width in ((h.levels[0], GIF_GREYS, 1), (h.levels[-1], GIF_GREYS + 1, 2)):
        edges = np.concatenate([lv.simplices[:, [0, 1]], lv.simplices[:, [1, 2]], lv.simplices[:, [2, 0]]])
        styles.append((np.unique(np.sort(edges, axis=1), axis=0).tolist(), colour, width))
    for t, frame in enumerate(frames):
        if t % every or t >= tr.n_frames:
            continue
        grey = np.rint(np.clip(np.asarray(frame, dtype=np.float64), 0, 255) * ((GIF_GREYS - 1) / 255.0))
        im = Image.fromarray(grey.astype(np.uint8), mode="P")
        im.putpalette(palette)
        line = ImageDraw.Draw(im).line
        pos = [tuple(p) for p in positions[t].tolist()]
        for edges, colour, width in styles:
            for a, b in edges:
                line([pos[a], pos[b]], fill=colour, width=width)
        pics.append(im)
    pics[0].save(path, save_all=True, append_images=pics[1:], duration=200, loop=0, optimize=False)


def _save(fig, ax, path) -> None:
    """Grid, legend, tight layout; a PNG without a timestamp (the same run gives the same bytes)."""
    import matplotlib.pyplot as plt

    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def _plots(folder, tr):
    import numpy as np

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from hdmesh.viz.palette import level_colour_hex

    h = tr.hierarchy
    x = np.arange(1, tr.n_frames)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for k, lv in enumerate(h.levels):  # the level colours of every hdmesh picture
        ax.plot(x, tr.psnr[:, k], marker="o", color=level_colour_hex(lv.level),
                label=f"level {lv.level} ({lv.n_nodes} nodes)")
    ax.plot(x, tr.psnr_global_affine, "k--", label="global affine")
    ax.plot(x, tr.psnr_zero_motion, "k:", label="zero motion")
    ax.plot(x, tr.psnr_block_matching, "r-.", label="block matching 16x16, half-pel")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # frames are whole numbers
    ax.set_title("prediction of each frame by the tracked mesh, per level, against three baselines", fontsize=9)
    ax.set_xlabel("frame")
    ax.set_ylabel("prediction PSNR inside the object (dB)")
    _save(fig, ax, os.path.join(folder, "psnr_frames.png"))
    if tr.bits is None:
        return
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    # decoding level k needs the chunks of levels L-1 .. k: cumulative bits
    cum = np.cumsum(tr.bits[:, ::-1], axis=1)[:, ::-1]
    for k, lv in enumerate(h.levels):
        ax.scatter(cum[:, k], tr.psnr[:, k], s=12, alpha=0.35, color=level_colour_hex(lv.level))
    mb, mp = cum.mean(axis=0), tr.psnr.mean(axis=0)
    ax.plot(mb, mp, "k-o", label="mean over frames (base at left)")
    for k, lv in enumerate(h.levels):
        ax.annotate(f"level {lv.level}", (mb[k], mp[k]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_title("prediction PSNR against motion bits; dots: one per frame and level", fontsize=9)
    ax.set_xlabel("motion bits per frame (levels L-1 .. k)")
    ax.set_ylabel("prediction PSNR (dB)")
    _save(fig, ax, os.path.join(folder, "psnr_bits.png"))


def summary_doc(tr, args_doc) -> dict:
    import numpy as np

    h = tr.hierarchy
    labels = [str(lv.level) for lv in h.levels]
    totals = {
        "mean_psnr": {labels[k]: round(float(np.mean(tr.psnr[:, k])), 4) for k in range(h.n_levels)},
        "mean_psnr_zero_motion": round(float(np.mean(tr.psnr_zero_motion)), 4),
        "mean_psnr_global_affine": round(float(np.mean(tr.psnr_global_affine)), 4),
        "mean_psnr_block_matching": round(float(np.mean(tr.psnr_block_matching)), 4),
        "block_bits": int(tr.block_bits.sum()),
        "fold_overs": int(tr.fold_overs.sum()),
        "corrected_nodes": int(tr.corrected_nodes.sum()),
    }
    if tr.bits is not None:
        totals["bits"] = {labels[k]: round(float(tr.bits[:, k].sum()), 3) for k in range(h.n_levels)}
        totals["payload_bytes"] = len(tr.payload)
    return {"command": "track", "input": tr.info, "options": args_doc, "params": tr.params,
            "levels": h.level_table(), "frames": tr.rows(), "totals": totals}


def _track(args, start, frames, prog):
    from hdmesh.video import track

    return track(args.input, mask=args.mask, masks=args.masks, frames=frames, start=start,
                 size=args.size, levels=args.levels, nodes=args.nodes, temporal_saliency=args.temporal_saliency,
                 estimator=args.estimator, reference=args.reference, motion=args.motion, progress=prog)


def _args_doc(args, start, frames) -> dict:
    return {"input": args.input, "size": args.size, "frames": frames, "start": start,
            "mask": args.mask, "masks": args.masks, "levels": args.levels, "nodes": args.nodes,
            "temporal_saliency": args.temporal_saliency, "estimator": args.estimator,
            "reference": args.reference, "motion": args.motion}


def _write(folder, tr, doc, args, start, frames) -> None:
    """Everything of one tracked run into ``folder`` (a fresh temporary folder)."""
    import numpy as np

    from hdmesh.errors import HdmeshError
    from hdmesh.io.outputs import write_json, write_level_files
    from hdmesh.io.video import open_frames
    from hdmesh.video.motion_codec import decode_motion, write_decoded_frames

    h = tr.hierarchy
    write_level_files(folder, h)
    h.save(os.path.join(folder, "hierarchy.npz"))
    if args.frame_meshes:
        # one VTU per frame and level is most of a long run's output and time (issue 16): on request only
        meshes = os.path.join(folder, "meshes")
        os.makedirs(meshes)
        write_decoded_frames(meshes, h, tr.payload)
    decoded = decode_motion(tr.payload, h).qpositions
    if not np.array_equal(decoded, tr.qpositions):
        raise HdmeshError("internal: decoded motion differs from the tracker's (please report)")
    name, size, note = _stream(h, tr.payload, folder)
    doc["stream"] = {"file": name, "bytes": size, "motion_payload_bytes": len(tr.payload),
                     "decoded_frames": int(decoded.shape[0])}
    if note:
        doc["stream"]["note"] = note
    if not args.no_gif:
        frames_in = open_frames(args.input, size=args.size, frames=frames, start=start)
        _gif(os.path.join(folder, "track.gif"), frames_in, tr)
    _plots(folder, tr)
    write_json(os.path.join(folder, "summary.json"), doc)


def run(args) -> int:
    from hdmesh.io.outputs import atomic_output_dir, json_text

    from hdmesh.cli.progress import Phases, mode

    prog = Phases("hdmesh track", unit="frames", mode=mode(args))
    if args.segment is not None:
        return _run_segments(args, prog)
    tr = _track(args, args.start, args.frames, prog)
    doc = summary_doc(tr, _args_doc(args, args.start, args.frames))
    with atomic_output_dir(args.output, protect=(args.input, args.mask, args.masks), force=args.force) as tmp:
        _write(tmp, tr, doc, args, args.start, args.frames)
    if args.json:
        print(json_text(doc))
        return 0
    h = tr.hierarchy
    head = ("frame " + " ".join(f"L{lv.level:<2d} dB  " for lv in h.levels)
            + " zero dB  affine dB  block dB  bits  block bits  folds")
    print(head)
    for r in doc["frames"]:
        cells = " ".join(f"{r['psnr'][str(lv.level)]:8.2f}" for lv in h.levels)
        bits = sum(r.get("bits", {}).values())
        print(f"{r['frame']:5d} {cells} {r['psnr_zero_motion']:8.2f} {r['psnr_global_affine']:9.2f} "
              f"{r['psnr_block_matching']:9.2f} {bits:5.0f} {r['block_bits']:11d} {r['fold_overs']:6d}")
    t = tr.timing
    fps = (tr.n_frames - 1) / t["track"] if t.get("track") else float("nan")
    print(f"{len(h.points)} nodes, {h.n_levels} levels, {tr.n_frames} frames; tracking {fps:.1f} frames/s; "
          f"-> {args.output}")  # as given (the demo runs inside its temporary folder)
    if doc["stream"].get("note"):
        print("note: " + doc["stream"]["note"])
    return 0


def _run_segments(args, prog) -> int:
    """``--segment N``: every segment tracked as ``--start S --frames n`` alone, into DIR/segment_<k>/."""
    from hdmesh.io.manifest import write_manifest
    from hdmesh.io.outputs import atomic_output_dir, json_text
    from hdmesh.video.segments import SEGMENT_FOLDER, check_segment, combine_segments, count_frames, segment_ranges

    check_segment(args.segment)
    count = count_frames(args.input, size=args.size, frames=args.frames, start=args.start)
    ranges = segment_ranges(count, args.segment, start=args.start)
    with atomic_output_dir(args.output, protect=(args.input, args.mask, args.masks), force=args.force) as tmp:
        for k, (s, n) in enumerate(ranges):
            tr = _track(args, s, n, prog)
            sub = os.path.join(tmp, SEGMENT_FOLDER.format(k=k))
            os.makedirs(sub)
            _write(sub, tr, summary_doc(tr, _args_doc(args, s, n)), args, s, n)
            write_manifest(sub)  # what atomic_output_dir gives the folder of a one-segment run
        doc = combine_segments(tmp, len(ranges), segment_length=args.segment)
    if args.json:
        print(json_text(doc))
        return 0
    print("segment  frames       nodes  levels  mean dB (finest)  bits")
    for sg in doc["segments"]:
        t = sg["totals"]
        fine = t["mean_psnr"][min(t["mean_psnr"], key=int)]
        print(f"{sg['segment']:7d}  {sg['first_frame']:5d}-{sg['first_frame'] + sg['frames'] - 1:<5d} "
              f"{sg['nodes'] or 0:5d}  {sg['levels']:6d}  {fine:16.2f}  {sum(t.get('bits', {}).values()):6.0f}")
    print(f"{len(ranges)} segments of up to {args.segment} frames, {doc['totals']['frames']} frames; "
          f"-> {args.output}")  # as given (the demo runs inside its temporary folder)
    return 0
