"""Reading a video (or a folder / list of frames) and its object masks, as luma.

:func:`read_frames` returns ``(frames, info)``: ``frames`` an ndarray of shape
(T, H, W), float32 luma 0..255, ``info`` a JSON-able dict (source, kind, size,
first frame number).  Accepted sources:

* an ndarray (T, H, W) (grey) or (T, H, W, 3|4) (RGB[A]), or a list (any
  sequence: read item by item) of 2D / RGB arrays or of image paths;
* a folder of images (PNG, JPEG, BMP, TIFF, PGM/PPM; sorted by name);
* raw I420 ``.yuv`` with ``size=(W, H)`` (the file must hold whole frames);
* anything PyAV opens (MP4, MKV, AVI, H.264/HEVC elementary streams ``.264``
  ``.h264``, Y4M, ...).  PyAV is optional: ``pip install hdmesh[video]``.

Luma: YUV sources give their Y plane unchanged; RGB images give BT.601
``0.299 R + 0.587 G + 0.114 B``.  ``frames`` and ``start`` pick frames
``start .. start + frames - 1``.  At least two frames are needed.

:func:`read_masks` reads one mask (for the first frame) or a folder of masks
(one per frame, sorted by name, the same ``start`` applied): nonzero = object.

:func:`open_frames` and :func:`open_masks` read the same frames and masks one
at a time (a folder one file at a time, a .yuv one frame at a time, a video
through PyAV's decoder as an iterator), so that :func:`hdmesh.track` holds a
few frames in memory whatever the length of the sequence.
Every problem is a one-line :class:`hdmesh.ReadError` / :class:`hdmesh.InputError`.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import InputError, InvalidShapeError, OptionError, ReadError

__all__ = ["read_frames", "read_masks", "open_frames", "open_masks", "FrameSequence", "MaskSequence", "parse_size",
           "IMAGE_EXTENSIONS"]

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".pnm", ".gif", ".webp")


def parse_size(text) -> tuple[int, int]:
    """``"352x288"`` -> ``(352, 288)`` (width, height).

    >>> parse_size("352x288")
    (352, 288)
    """
    if isinstance(text, (tuple, list)):
        w, h = text
    else:
        parts = str(text).lower().split("x")
        if len(parts) != 2:
            raise OptionError(f"size must be WxH (e.g. 352x288), got {text!r}")
        try:
            w, h = int(parts[0]), int(parts[1])
        except ValueError:
            raise OptionError(f"size must be WxH (e.g. 352x288), got {text!r}") from None
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        raise OptionError(f"size must be positive and even for I420 (WxH), got {w}x{h}")
    return int(w), int(h)


def _luma(a, name) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == bool:
        a = a.astype(np.uint8) * 255
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[..., :3].astype(np.float64)
        a = 0.299 * a[..., 0] + 0.587 * a[..., 1] + 0.114 * a[..., 2]
    elif a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim != 2:
        raise InvalidShapeError(f"{name}: a frame must be a 2D grey or RGB image, got shape {np.shape(a)}")
    a = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: frame contains NaN or infinity")
    return a


def _read_image(path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                a = np.asarray(im, dtype=np.float64)
                return a * (255.0 / 65535.0) if a.max(initial=0) > 255 else a
            if im.mode not in ("L", "RGB"):
                im = im.convert("RGB")
            return np.asarray(im)
    except FileNotFoundError:
        raise ReadError(f"{path}: no such file") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise ReadError(f"{path}: not a readable image ({exc})") from None


def _list_images(folder) -> list[str]:
    names = sorted(n for n in os.listdir(folder) if n.lower().endswith(IMAGE_EXTENSIONS) and not n.startswith("."))
    return [os.path.join(folder, n) for n in names]


def _select(n_total, start, frames, what):
    start = int(start)
    if start < 0:
        raise OptionError(f"start must be >= 0, got {start}")
    if frames is not None and int(frames) < 1:
        raise OptionError(f"frames must be >= 1, got {frames}")
    if start >= n_total:
        raise InputError(f"{what}: start {start} is past its last frame ({n_total} frames)")
    stop = n_total if frames is None else min(n_total, start + int(frames))
    return start, stop


def _yuv_frames(path, size, start, frames):
    """``(count, make_iter)`` of a raw I420 file: the Y plane of each frame, read one frame at a time."""
    if size is None:
        raise OptionError(f"{path}: raw .yuv needs its frame size (size=(W, H), --size WxH)")
    w, h = parse_size(size)
    fsize = w * h * 3 // 2
    nbytes = os.path.getsize(path)
    if nbytes == 0:
        raise ReadError(f"{path}: empty file")
    if nbytes % fsize:
        raise InputError(f"{path}: {nbytes} bytes is not a whole number of {w}x{h} I420 frames "
                         f"({fsize} bytes each); check --size")
    s, e = _select(nbytes // fsize, start, frames, path)

    def frames_():
        for t in range(s, e):
            y = np.fromfile(path, dtype=np.uint8, count=w * h, offset=t * fsize)
            yield y.reshape(h, w).astype(np.float32)

    return e - s, frames_


def _av_luma(frame) -> np.ndarray:
    if frame.format.name in ("yuv420p", "yuvj420p", "yuv422p", "yuv444p", "gray"):
        y = frame.to_ndarray()[: frame.height] if frame.format.name != "gray" else frame.to_ndarray()
        if frame.format.name in ("yuv422p", "yuv444p"):
            y = frame.reformat(format="gray").to_ndarray()
    else:
        y = frame.reformat(format="gray").to_ndarray()
    return np.asarray(y, dtype=np.float32)


def _av_frames(path, start, frames):
    """``make_iter`` of anything PyAV opens: PyAV's decoder as an iterator, one frame in memory at a time."""
    try:
        import av
    except ImportError:
        raise ReadError(f"{path}: reading video files needs PyAV: pip install hdmesh[video]") from None
    start = int(start)
    if start < 0:
        raise OptionError(f"start must be >= 0, got {start}")
    if frames is not None and int(frames) < 1:
        raise OptionError(f"frames must be >= 1, got {frames}")
    errors = (av.error.FFmpegError, OSError, ValueError)

    def frames_():
        try:
            container = av.open(path)
        except errors as exc:
            raise ReadError(f"{path}: not a readable video ({exc})") from None
        n = 0
        try:
            if not container.streams.video:
                raise ReadError(f"{path}: no video stream")
            decoder = container.decode(video=0)
            i = 0
            while frames is None or n < int(frames):
                try:
                    frame = next(decoder, None)
                    if frame is None:
                        break
                    i += 1
                    if i <= start:
                        continue
                    y = _av_luma(frame)
                except errors as exc:
                    raise ReadError(f"{path}: not a readable video ({exc})") from None
                n += 1
                yield y
        finally:
            container.close()
        if not n:
            raise ReadError(f"{path}: no frames could be decoded" + (f" from frame {start} on" if start else ""))

    return frames_


class FrameSequence:
    """The frames of a sequence, read one at a time (:func:`open_frames`).

    Iterating yields each frame as an ndarray of shape (H, W), float32 luma 0..255, reading it from
    the source only then (a folder one file at a time, a .yuv one frame at a time, a video through
    PyAV's decoder), so memory holds a frame or two, whatever the length; every iteration reads the
    source again.  The first two frames are read before the first is given out, so a sequence too
    short, too small or of mixed sizes fails before any work is done on it.

    Attributes
    ----------
    name, kind : str
        The source as given and its kind (``folder``, ``yuv-i420``, ``video``, ``array``, ``list``).
    first_frame : int
        The input frame number of the first frame (``start``).
    count : int or None
        The number of frames where known before reading (folders, .yuv, arrays), else None (a video:
        known after a full pass, as ``info["frames"]``).
    """

    def __init__(self, name, kind, first_frame, count, make_iter):
        self.name, self.kind, self.first_frame, self.count = name, kind, int(first_frame), count
        self._make_iter = make_iter
        self._shape = None
        self._n = count

    @property
    def shape(self):
        """(H, W) of the frames (known once iteration has started)."""
        return self._shape

    @property
    def info(self) -> dict:
        """The JSON-able description of :func:`read_frames` (``frames``: None until a full pass of a video)."""
        h, w = self._shape if self._shape is not None else (None, None)
        return {"source": str(self.name) if self.kind != "array" else "array", "kind": self.kind,
                "width": None if w is None else int(w), "height": None if h is None else int(h),
                "frames": None if self._n is None else int(self._n), "first_frame": self.first_frame}

    def _checked(self, a, i, shape):
        if a.shape != shape:
            raise InvalidShapeError(f"{self.name}: frames have different sizes: frame {self.first_frame} is "
                                    f"{shape[1]}x{shape[0]}, frame {self.first_frame + i} is "
                                    f"{a.shape[1]}x{a.shape[0]}")
        return a

    def __iter__(self):
        it = self._make_iter()
        try:
            head = [np.ascontiguousarray(a, dtype=np.float32) for a in _take(it, 2)]
            if len(head) < 2:
                raise InputError(f"{self.name}: tracking needs at least 2 frames, got {len(head)}")
            shape = head[0].shape
            self._checked(head[1], 1, shape)
            h, w = shape
            if h < 8 or w < 8:
                raise InvalidShapeError(f"{self.name}: frames of {w}x{h} are too small (at least 8x8)")
            self._shape = shape
            yield head[0]
            yield head[1]
            del head
            n = 2
            for a in it:
                yield self._checked(np.ascontiguousarray(a, dtype=np.float32), n, shape)
                n += 1
            self._n = n
        finally:
            close = getattr(it, "close", None)
            if close is not None:
                close()


def _take(it, k):
    out = []
    for a in it:
        out.append(a)
        if len(out) == k:
            break
    return out


def open_frames(source, *, size=None, frames=None, start: int = 0) -> FrameSequence:
    """The frames of a sequence, to be read one at a time (see the module docstring).

    The source is checked now (it exists, a folder holds images, ``start`` is inside it); the
    frames are read as the :class:`FrameSequence` is iterated.

    >>> seq = open_frames(np.zeros((3, 8, 10), np.uint8), start=1)
    >>> [f.shape for f in seq], seq.count, seq.info["first_frame"]
    ([(8, 10), (8, 10)], 2, 1)
    """
    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source)
        if not os.path.exists(path):
            raise ReadError(f"{path}: no such file or folder")
        if os.path.isdir(path):
            paths = _list_images(path)
            if not paths:
                raise ReadError(f"{path}: folder holds no images ({', '.join(IMAGE_EXTENSIONS[:4])}, ...)")
            s, e = _select(len(paths), start, frames, path)
            chosen = paths[s:e]
            return FrameSequence(path, "folder", start, len(chosen),
                                 lambda: (_luma(_read_image(p), p) for p in chosen))
        if path.lower().endswith(".yuv"):
            count, make = _yuv_frames(path, size, start, frames)
            return FrameSequence(path, "yuv-i420", start, count, make)
        if path.lower().endswith(IMAGE_EXTENSIONS):
            raise InputError(f"{path}: a single image is not a sequence (give a folder, a list or a video)")
        if os.path.getsize(path) == 0:
            raise ReadError(f"{path}: empty file")
        return FrameSequence(path, "video", start, None, _av_frames(path, start, frames))
    # a sequence (ndarray, list, or any object with len and indexing) is read item by item; another
    # iterable is listed first
    seq = source if hasattr(source, "__len__") and hasattr(source, "__getitem__") else list(source)
    if isinstance(seq, np.ndarray) and seq.ndim in (2,):
        raise InputError("frames: a single 2D image is not a sequence")
    if len(seq) == 0:
        raise InputError("frames: the sequence is empty")
    s, e = _select(len(seq), start, frames, "frames")
    listed = isinstance(seq, (list, tuple, np.ndarray))  # its items exist already: look at them now
    kind = "list" if listed and any(isinstance(seq[i], (str, os.PathLike)) for i in range(s, e)) else "array"

    def frames_():
        for i in range(s, e):
            it = seq[i]
            if isinstance(it, (str, os.PathLike)):
                out.kind = "list"
                yield _luma(_read_image(os.fspath(it)), os.fspath(it))
            else:
                yield _luma(it, f"frame {i}")

    out = FrameSequence("frames", kind, start, e - s, frames_)
    return out


def read_frames(source, *, size=None, frames=None, start: int = 0):
    """Read a sequence as luma frames (see the module docstring), all at once.

    Returns ``(frames, info)``: ndarray of shape (T, H, W), float32, and a dict.
    :func:`open_frames` reads the same frames one at a time.

    Examples
    --------
    >>> f, info = read_frames(np.zeros((3, 8, 10), np.uint8), frames=2, start=1)
    >>> f.shape, info["first_frame"]
    ((2, 8, 10), 1)
    """
    seq = open_frames(source, size=size, frames=frames, start=start)
    arr = np.ascontiguousarray(np.stack(list(seq)), dtype=np.float32)
    return arr, seq.info


def _mask_array(m, shape, name) -> np.ndarray:
    if isinstance(m, (str, os.PathLike)):
        m = _read_image(os.fspath(m))
    a = np.asarray(m)
    if a.ndim == 3:
        a = a[..., :3].max(axis=2) if a.shape[2] >= 3 else a[..., 0]
    if a.ndim != 2:
        raise InvalidShapeError(f"{name}: a mask must be a 2D image, got shape {np.shape(a)}")
    if a.shape != tuple(shape):
        raise InvalidShapeError(f"{name}: mask is {a.shape[1]}x{a.shape[0]}, the frames are {shape[1]}x{shape[0]}")
    out = a != 0
    if not out.any():
        raise InputError(f"{name}: mask is empty (no object pixel)")
    return out


class MaskSequence:
    """One object mask per frame, each read (and checked) when asked for: ``masks[t]``, ndarray (H, W) bool.

    ``t`` counts from the first frame used (input frame ``start``).  Built by :func:`open_masks`.
    """

    def __init__(self, items, name, shape, start):
        self._items, self.name, self.shape, self.start = items, name, tuple(shape), int(start)

    def __len__(self) -> int:
        return max(0, len(self._items) - self.start)

    def __getitem__(self, t: int) -> np.ndarray:
        if not 0 <= t < len(self):
            raise IndexError(t)
        m = self._items[self.start + t]
        where = os.fspath(m) if isinstance(m, (str, os.PathLike)) else f"{self.name}[{self.start + t}]"
        return _mask_array(m, self.shape, where)

    def too_few(self, n_frames: int) -> InputError:
        """The error for ``n_frames`` frames and too few masks."""
        return InputError(f"{self.name}: {len(self._items)} masks, but frames {self.start}..{self.start + n_frames - 1} "
                          f"need {self.start + n_frames}")


def open_masks(*, mask=None, masks=None, shape, start: int = 0, n_frames=None):
    """The object mask(s), per-frame ones read lazily: returns ``(mask0, per_frame)``.

    ``mask0`` : ndarray (H, W) bool or None (no mask: the whole frame); ``per_frame`` : a
    :class:`MaskSequence` or None.  ``n_frames``, where known, is checked against the masks now.
    """
    if mask is not None and masks is not None:
        raise OptionError("give either mask (first frame) or masks (one per frame), not both")
    if mask is not None:
        name = os.fspath(mask) if isinstance(mask, (str, os.PathLike)) else "mask"
        return _mask_array(mask, shape, name), None
    if masks is None:
        return None, None
    if isinstance(masks, (str, os.PathLike)):
        folder = os.fspath(masks)
        if not os.path.isdir(folder):
            raise ReadError(f"{folder}: masks must be a folder of images, one per frame")
        items, name = _list_images(folder), folder
    else:
        items, name = list(masks), "masks"
    per = MaskSequence(items, name, shape, start)
    if n_frames is not None and len(per) < n_frames:
        raise per.too_few(n_frames)
    if len(per) == 0:
        raise per.too_few(1 if n_frames is None else n_frames)
    return per[0], per


def read_masks(*, mask=None, masks=None, shape, n_frames: int, start: int = 0):
    """Read the object mask(s): returns ``(mask0, per_frame)``, all at once.

    ``mask0`` : ndarray (H, W) bool or None (no mask: the whole frame);
    ``per_frame`` : ndarray (T, H, W) bool or None.  ``masks`` is a folder (or
    a list / array) of one mask per input frame; ``start`` skips the same
    masks as the frames.  :func:`open_masks` reads them one at a time.

    Examples
    --------
    >>> m = np.zeros((8, 10), bool); m[2:6, 3:8] = True
    >>> mask0, per = read_masks(masks=np.stack([m, m, m]), shape=(8, 10), n_frames=2, start=1)
    >>> int(mask0.sum()), per.shape
    (20, (2, 8, 10))
    """
    mask0, per = open_masks(mask=mask, masks=masks, shape=shape, start=start, n_frames=n_frames)
    if per is None:
        return mask0, None
    out = np.stack([per[t] for t in range(n_frames)])
    return out[0], out
