"""The video pipeline: the 2D hierarchical mesh tracked through a sequence (the dynamic mesh).

The paper's introduction: a 2D mesh "is initially designed on the first video
object plane of a video object sequence, and subsequently tracked by motion
estimation techniques"; the hierarchy improves tracking and lets the motion be
sent progressively.  :func:`track` does all of it:

1. reads the sequence and masks (:mod:`hdmesh.io.video`) one frame at a time,
   as it goes: memory holds a few frames whatever the length (steps 3 and 4
   run frame by frame in one pass);
2. designs the hierarchy on the first frame (:func:`hdmesh.mesh2d`), optionally
   with *temporal saliency* (section 2.3: nodes with locally important motion
   activity are kept to coarser levels);
3. tracks every node coarse to fine with no fold-over, in quarter pixels
   (:mod:`hdmesh.video.tracking`, estimator in :mod:`hdmesh.video.motion`);
4. predicts each frame from the previous one through every level's mesh and
   measures PSNR beside two baselines (:mod:`hdmesh.video.warp`);
5. codes the node motion (:mod:`hdmesh.video.motion_codec`, the ``MOTN`` section).

Examples
--------
>>> yy, xx = np.mgrid[0:64, 0:80]
>>> frames = [128 + 60 * np.sin((xx - 0.75 * t) / 4.0) * np.cos((yy - 0.5 * t) / 5.0) for t in range(3)]
>>> tr = track(frames, nodes=60, levels=3)
>>> tr.positions.shape[0], tr.psnr.shape, bool(np.all(tr.psnr[:, 0] > tr.psnr_zero_motion + 10))
(3, (2, 3), True)
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import InputError, OptionError
from hdmesh.video import motion as _motion
from hdmesh.video import tracking as _tracking
from hdmesh.video import warp as _warp
from hdmesh.io.video import open_frames, open_masks, read_frames, read_masks

__all__ = ["Track", "track", "motion_activity", "read_frames", "read_masks"]


@dataclass(frozen=True)
class Track:
    """The result of :func:`track` (frozen; arrays read-only).

    Attributes
    ----------
    hierarchy : :class:`hdmesh.Hierarchy`
        Designed on the first frame; its topology holds in every frame.
    qpositions : ndarray of shape (T, N, 2), int64
        Node positions ``(x, y)`` per frame in quarter pixels (what is coded).
    positions : ndarray of shape (T, N, 2), float64
        The same in pixels (``qpositions / 4``); ``positions[0]`` = ``hierarchy.points``.
    frame_numbers : ndarray of shape (T,), int64
        The input frame number of each frame (``start + t``).
    psnr : ndarray of shape (T - 1, L), float64
        Row ``t - 1``: PSNR (dB) of frame t predicted through level k's mesh (column k).
    psnr_zero_motion, psnr_global_affine : ndarray of shape (T - 1,), float64
        The baselines: frame t-1 as it is; one least-squares affine motion of the object.
    psnr_block_matching, block_bits : ndarray of shape (T - 1,), float64 / int64, or None
        The video coders' baseline (:mod:`hdmesh.video.blockmatch`: 16x16 full search +-8, half-pel) in
        the same region, and the bits of the vectors of the blocks touching it (None for a Track made
        without it).
    fold_overs : ndarray of shape (T - 1,), int64
        Triangles the raw motion estimate folded (corrected, so none remain).
    corrected_nodes : ndarray of shape (T - 1,), int64
        Nodes whose displacement was damped to prevent a fold-over.
    bits : ndarray of shape (T - 1, L), float64, or None
        Coded motion bits per frame and level (None when not coded).
    payload : bytes or None
        The ``MOTN`` section (:func:`hdmesh.video.motion_codec.encode_motion`).
    activity : ndarray of shape (N,), float64, or None
        Per-node motion activity used by temporal saliency (pixels).
    params, info, timing : dict
        Options used; the input's description; seconds per stage.

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.video import track
    >>> video = np.stack([np.tile(np.arange(40.0) * 6, (32, 1))] * 2)
    >>> tr = track(video, nodes=30, levels=2)
    >>> tr.qpositions.dtype, tr.psnr.shape == (1, tr.hierarchy.n_levels)
    (dtype('int64'), True)
    """

    hierarchy: object
    qpositions: np.ndarray
    frame_numbers: np.ndarray
    psnr: np.ndarray
    psnr_zero_motion: np.ndarray
    psnr_global_affine: np.ndarray
    fold_overs: np.ndarray
    corrected_nodes: np.ndarray
    bits: np.ndarray | None = None
    payload: bytes | None = None
    activity: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    psnr_block_matching: np.ndarray | None = None
    block_bits: np.ndarray | None = None

    def __post_init__(self):
        for name in ("qpositions", "frame_numbers", "psnr", "psnr_zero_motion", "psnr_global_affine",
                     "fold_overs", "corrected_nodes", "bits", "activity", "psnr_block_matching", "block_bits"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, readonly(v))

    @property
    def positions(self) -> np.ndarray:
        p = self.qpositions.astype(np.float64) / _tracking.QUARTER
        p.setflags(write=False)
        return p

    @property
    def n_frames(self) -> int:
        return int(self.qpositions.shape[0])

    def level_points(self, t: int, k: int) -> np.ndarray:
        """Positions (n_k, 2) of level k's nodes at frame t, in ``level.node_ids`` order."""
        return self.positions[t][self.hierarchy.levels[k].node_ids]

    def rows(self) -> list[dict]:
        """One JSON-able row per predicted frame (``summary.json``'s ``frames``)."""
        labels = [str(lv.level) for lv in self.hierarchy.levels]
        out = []
        for i in range(self.n_frames - 1):
            row = {
                "frame": i + 1,
                "source_frame": int(self.frame_numbers[i + 1]),
                "psnr": {labels[k]: round(float(self.psnr[i, k]), 4) for k in range(len(labels))},
                "psnr_zero_motion": round(float(self.psnr_zero_motion[i]), 4),
                "psnr_global_affine": round(float(self.psnr_global_affine[i]), 4),
                "fold_overs": int(self.fold_overs[i]),
                "corrected_nodes": int(self.corrected_nodes[i]),
            }
            if self.bits is not None:
                row["bits"] = {labels[k]: round(float(self.bits[i, k]), 3) for k in range(len(labels))}
            if self.psnr_block_matching is not None:
                row["psnr_block_matching"] = round(float(self.psnr_block_matching[i]), 4)
                row["block_bits"] = int(self.block_bits[i])
            out.append(row)
        return out


def _design(image, mask, *, nodes, levels, mesh_options):
    try:
        from hdmesh.image2d.hierarchy import mesh2d
    except ImportError as exc:
        raise InputError(f"designing the first frame's mesh needs hdmesh.mesh2d, which is missing ({exc}); "
                         "pass hierarchy= instead") from None
    kw = dict(mesh_options or {})
    if nodes is not None:
        kw["nodes"] = int(nodes)
    if levels is not None:
        kw["levels"] = int(levels)
    img = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    return mesh2d(img, mask=mask, **kw)


def _check_hierarchy(h, shape):
    if getattr(h, "kind", None) != "2d":
        raise InputError("hierarchy must be a 2D hierarchy (kind '2d')")
    pts = h.points
    height, width = shape
    if len(pts) and (pts.min() < 0 or pts[:, 0].max() > width - 1 or pts[:, 1].max() > height - 1):
        raise InputError(f"hierarchy: node positions fall outside the {width}x{height} frames")
    for lv in h.levels:
        if len(lv.simplices) and np.any(_tracking.orientations(pts, lv.simplices) <= 0):
            raise InputError(f"hierarchy: level {lv.level} has triangles that are not counter-clockwise")


def _level_tris(h):
    out = []
    for k in range(h.n_levels):
        out.append(np.ascontiguousarray(np.concatenate([h.levels[j].simplices for j in range(k, h.n_levels)]),
                                        dtype=np.int64).reshape(-1, 3))
    return out


def _track_positions(h, seq, *, estimator, progress=None, phase="track", object_support=True):
    """Quarter-pixel positions (T, N, 2) and per-frame fold-over counts, motion only (``seq``: (T, H, W))."""
    out = _run(h, iter(seq), estimator=estimator, progress=progress, phase=phase, object_support=object_support,
               total=len(seq))
    return out["q"], out["folds"], out["corrected"]


def _run(h, frames, *, estimator, progress=None, phase="track", object_support=True, total=None, measure=False,
         per=None, reference="previous", motion="coarse-to-fine"):
    """Track ``h`` through ``frames`` (an iterator of (H, W) frames, frame 0 first), one frame at a time.

    Holds frame t-1 and t (and frame 0 for ``reference="first"``) and their pyramids, nothing more.
    With ``measure``: frame t is predicted through every level's mesh as soon as it is tracked
    (``per``: a per-frame mask sequence or None).  Returns a dict of ``q`` (T, N, 2) int64, ``folds``,
    ``corrected`` (T - 1,) int64, with ``measure`` also ``psnr`` (T - 1, L), ``zero``, ``glob``,
    ``block_psnr`` (T - 1,) float64 and ``block_bits`` (T - 1,) int64 (the block-matching baseline), and the
    seconds spent ``read``, ``track``, ``predict``.
    """
    clock = time.perf_counter
    t0 = clock()
    f0 = next(frames)
    spent = {"read": clock() - t0, "track": 0.0, "predict": 0.0}
    shape = f0.shape
    n = len(h.points)
    q0 = np.zeros((n, 2), dtype=np.int64)
    q0[...] = _tracking.QUARTER * h.points
    qs, folds, corrected, rows = [q0], [], [], []
    new_ids = _tracking.new_nodes_per_level(h)
    tris = _level_tris(h)
    dprev = np.zeros((n, 2), dtype=np.int64)
    fprev = h.points.astype(np.float64)
    t0 = clock()
    pyr_prev = _motion.Pyramid(f0)
    spent["track"] += clock() - t0
    prev = f0
    # the finest mesh's area at frame t: the PSNR region of frame t (without masks) is the support of
    # the step t -> t+1, computed once for both
    cov_prev = None
    t = 0
    while True:
        t0 = clock()
        cur = next(frames, None)
        spent["read"] += clock() - t0
        if cur is None:
            break
        t += 1
        t0 = clock()
        pyr_cur = _motion.Pyramid(cur, levels=pyr_prev.levels)
        if object_support and cov_prev is None:
            cov_prev = _warp.coverage(qs[-1] / _tracking.QUARTER, h.levels[0].simplices, shape)
        support = _motion.Support(cov_prev, pyr_prev) if object_support else None
        cov_prev = None
        disp, fprev, fo, co = _tracking.track_step(
            h, new_ids, tris, qs[-1], dprev, pyr_prev, pyr_cur, shape, estimator=estimator,
            support=support, fprev=fprev, motion=motion)
        qt = np.zeros((n, 2), dtype=np.int64)
        qt[...] = qs[-1] + disp
        qs.append(qt)
        folds.append(fo)
        corrected.append(co)
        dprev = disp
        pyr_prev = pyr_cur
        spent["track"] += clock() - t0
        if measure:
            t0 = clock()
            region = None
            if per is not None:
                if t >= len(per):
                    n_all = t + 1 + sum(1 for _ in frames)  # count the rest for the message
                    raise per.too_few(n_all)
                region = per[t]
            else:
                region = cov_prev = _warp.coverage(qt / _tracking.QUARTER, h.levels[0].simplices, shape)
            r = 0 if reference == "first" else t - 1
            rows.append(_predict(h, f0 if reference == "first" else prev, cur, qs[r], qt, region))
            spent["predict"] += clock() - t0
        prev = cur
        if progress is not None:
            progress(phase, t, None if total is None else total - 1)
    out = {"q": np.stack(qs), "folds": np.asarray(folds, dtype=np.int64).reshape(-1),
           "corrected": np.asarray(corrected, dtype=np.int64).reshape(-1), "shape": shape, **spent}
    if measure:
        out["psnr"] = np.array([r[0] for r in rows], dtype=np.float64).reshape(t, h.n_levels)
        out["zero"] = np.array([r[1] for r in rows], dtype=np.float64).reshape(t)
        out["glob"] = np.array([r[2] for r in rows], dtype=np.float64).reshape(t)
        out["block_psnr"] = np.array([r[3] for r in rows], dtype=np.float64).reshape(t)
        out["block_bits"] = np.array([r[4] for r in rows], dtype=np.int64).reshape(t)
    return out


def motion_activity(hierarchy, seq, *, estimator="lk", model: str = "affine") -> np.ndarray:
    """Per-node motion activity (N,) float64 over ``seq``, in pixels per frame.

    The mean over frames of ``|d_n - d_hat_n|``, where ``d_n`` is the node's
    displacement and ``d_hat_n`` what its mesh neighbours predict for it:
    ``model="affine"`` the least-squares affine motion of the neighbours
    evaluated at the node (zero for any affine motion of the whole object),
    ``model="mean"`` their mean displacement.  Measured on the finest level
    (level 0) tracked alone, so every node moves by its own estimate, not by a
    coarser mesh's prediction.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import ndimage
    >>> from hdmesh.image2d.hierarchy import mesh2d
    >>> rng = np.random.default_rng(1)
    >>> tex = ndimage.gaussian_filter(rng.random((40, 48)), 2) * 255 / 0.6
    >>> h = mesh2d(tex.astype(np.uint8), nodes=40, levels=2)
    >>> act = motion_activity(h, np.stack([tex, tex, tex]))      # nothing moves
    >>> act.shape == (len(h.points),), float(act.max()) < 0.5
    (True, True)
    """
    from hdmesh.mesh import Hierarchy

    if model not in ("affine", "mean"):
        raise OptionError(f"model must be 'affine' or 'mean', got {model!r}")
    lv0 = hierarchy.levels[0]
    single = Hierarchy("2d", hierarchy.points, (lv0,), hierarchy.frame, hierarchy.params, hierarchy.meta)
    q, _, _ = _track_positions(single, seq, estimator=estimator)
    n = len(hierarchy.points)
    s = lv0.simplices
    edges = np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    nbrs = [[] for _ in range(n)]
    for a, b in edges.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    act = np.zeros(n)
    for t in range(1, len(seq)):
        d = (q[t] - q[t - 1]) / _tracking.QUARTER
        pos = q[t - 1] / _tracking.QUARTER
        for i in range(n):
            nb = nbrs[i]
            if not nb:
                continue
            if model == "affine" and len(nb) >= 3:
                design = np.column_stack([pos[nb] - pos[i], np.ones(len(nb))])
                if np.linalg.matrix_rank(design) == 3:
                    sol, *_ = np.linalg.lstsq(design, d[nb], rcond=None)
                    act[i] += float(np.linalg.norm(d[i] - sol[2]))
                    continue
            act[i] += float(np.linalg.norm(d[i] - d[nb].mean(axis=0)))
    return act / max(len(seq) - 1, 1)


def track(frames_or_path, *, mask=None, masks=None, frames=None, start: int = 0, size=None, levels=None,
          nodes=None, hierarchy=None, temporal_saliency: bool = False, saliency_frames: int = 5,
          saliency_weight: float = 1.0, saliency_model: str = "affine",
          estimator: str = "lk", reference: str = "previous", code: bool = True, mesh_options=None,
          progress=None, motion: str = "coarse-to-fine") -> Track:
    """Design a 2D hierarchy on the first frame and track it through the sequence.

    Parameters
    ----------
    frames_or_path : path, ndarray of shape (T, H, W[, 3]) or list of frames
        See :func:`hdmesh.io.video.read_frames` (video file, folder, .yuv, arrays).
    mask : path or ndarray (H, W), optional
        Object mask of the first frame (nonzero = object); default: whole frame.
    masks : folder, list or ndarray (T_all, H, W), optional
        One mask per input frame: the first designs the mesh, each measures
        PSNR inside the object of its frame.  Without them PSNR is measured
        over the area of the finest mesh tracked to frame t.
    frames, start : int
        Use input frames ``start .. start + frames - 1``.
    size : (W, H) or "WxH"
        Frame size of a raw I420 .yuv input.
    levels, nodes : int, optional
        Passed to :func:`hdmesh.mesh2d` (number of levels, target node count).
    hierarchy : Hierarchy, optional
        Use this hierarchy (designed on the first frame) instead of designing one.
    temporal_saliency : bool
        Add the nodes' motion activity over the first ``saliency_frames`` frames
        to the saliency C_n when designing (:mod:`hdmesh.video.saliency`), with
        ``saliency_weight`` (1: activity and spatial saliency weigh alike).
    estimator : {"lk", "ilk", "tvl1", "block"}
        Motion estimator (:mod:`hdmesh.video.motion`); "lk" is the measured choice.
    reference : {"previous", "first"}
        Predict frame t from frame t-1 or from frame 0 (mesh at frame 0 -> frame t).
    motion : {"coarse-to-fine", "single"}
        How node motion is estimated (:func:`hdmesh.video.tracking.track_step`): each finer level predicted
        by the coarser level's motion and refined locally (default, chosen by measurement: docs/video.md),
        or every node on its own (the single-level reference).  The coded motion is the same format either way.
    code : bool
        Code the motion (``bits``, ``payload``).
    progress : callable(phase, done, total), optional
        Called after each frame (the CLI draws a progress bar with it); ``total`` is None for a
        video whose length is known only once it is read.

    Returns
    -------
    :class:`Track`

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import ndimage
    >>> rng = np.random.default_rng(0)
    >>> tex = ndimage.gaussian_filter(rng.random((48, 64)), 2) * 255 / 0.6
    >>> video = np.stack([ndimage.shift(tex, (0, t)) for t in range(3)])   # moves 1 pixel right a frame
    >>> tr = track(video, nodes=40, levels=2)
    >>> tr.n_frames, tr.positions.shape[1] == len(tr.hierarchy.points)
    (3, True)
    """
    if estimator not in _motion.ESTIMATORS:
        raise OptionError(f"estimator must be one of {', '.join(_motion.ESTIMATORS)}, got {estimator!r}")
    if motion not in _tracking.MOTIONS:
        raise OptionError(f"motion must be one of {', '.join(_tracking.MOTIONS)}, got {motion!r}")
    if reference not in ("previous", "first"):
        raise OptionError(f"reference must be 'previous' or 'first', got {reference!r}")
    if nodes is not None and int(nodes) < 3:
        raise OptionError(f"nodes must be >= 3, got {nodes}")
    if levels is not None and int(levels) < 1:
        raise OptionError(f"levels must be >= 1, got {levels}")
    if int(saliency_frames) < 2:
        raise OptionError(f"saliency_frames must be >= 2, got {saliency_frames}")
    timing = {}
    t0 = time.perf_counter()
    source = open_frames(frames_or_path, size=size, frames=frames, start=start)
    stream = iter(source)
    first = next(stream)
    shape = source.shape
    mask0, per = open_masks(mask=mask, masks=masks, shape=shape, start=int(start), n_frames=source.count)
    timing["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    activity = None
    head = [first]
    if hierarchy is None:
        h = _design(first, mask0, nodes=nodes, levels=levels, mesh_options=mesh_options)
        if temporal_saliency:
            from hdmesh.video.saliency import rebuild_with_cost

            head += list(itertools.islice(stream, int(saliency_frames) - 1))
            activity = motion_activity(h, np.stack(head), estimator=estimator, model=saliency_model)
            h, _ = rebuild_with_cost(h, np.clip(np.rint(first), 0, 255).astype(np.uint8), activity,
                                     weight=saliency_weight)
    else:
        h = hierarchy
        _check_hierarchy(h, shape)
        if temporal_saliency:
            raise OptionError("temporal_saliency redesigns the hierarchy: it cannot be combined with hierarchy=")
    timing["design"] = time.perf_counter() - t0

    frames_iter = itertools.chain(head, stream)
    del head, first
    run = _run(h, frames_iter, estimator=estimator, progress=progress, total=source.count, measure=True, per=per,
               reference=reference, motion=motion)
    q, folds, corrected = run["q"], run["folds"], run["corrected"]
    psnr, zero, glob = run["psnr"], run["zero"], run["glob"]
    timing["read"] += run["read"]
    timing["track"] = run["track"]
    timing["predict"] = run["predict"]
    info = source.info

    bits = payload = None
    if code:
        from hdmesh.video.motion_codec import encode_motion

        t0 = time.perf_counter()
        payload, bits = encode_motion(q, h, first_frame=int(start))
        timing["code"] = time.perf_counter() - t0
    params = {"estimator": estimator, "motion": motion, "reference": reference, "precision": "1/4 pixel",
              "temporal_saliency": bool(temporal_saliency), "nodes": nodes, "levels": levels,
              "saliency_frames": int(saliency_frames) if temporal_saliency else None,
              "saliency_weight": float(saliency_weight) if temporal_saliency else None,
              "psnr_region": "masks" if per is not None else "mesh"}
    return Track(h, q, np.arange(len(q), dtype=np.int64) + int(start), psnr, zero, glob, folds, corrected,
                 bits, payload, activity, params, info, timing, run["block_psnr"], run["block_bits"])


def _predict(h, ref, cur, q_ref, q_cur, region):
    """Frame ``cur`` predicted from ``ref`` through every level's mesh: (PSNR per level, zero motion, affine,
    block matching's PSNR, block matching's vector bits) (:mod:`hdmesh.video.blockmatch` for the last two).

    ``region``: the frame's object mask, or None: the area of the finest mesh at ``q_cur``.
    """
    from hdmesh.video.blockmatch import block_motion

    src = q_ref / _tracking.QUARTER
    dst = q_cur / _tracking.QUARTER
    lv0 = h.levels[0]
    if region is None:
        region = _warp.coverage(dst, lv0.simplices, cur.shape)
    psnr = []
    for lv in h.levels:
        pred, _ = _warp.warp_mesh(ref, src, dst, lv.simplices, extend=region)
        psnr.append(_warp.psnr(pred, cur, region))
    zero = _warp.psnr(ref, cur, region)
    ids = lv0.node_ids
    affine = _warp.fit_affine(src[ids], dst[ids])
    glob = _warp.psnr(_warp.warp_affine(ref, affine), cur, region)
    bm = block_motion(ref, cur, region=region)
    return psnr, zero, glob, _warp.psnr(bm.prediction, cur, region), bm.bits
