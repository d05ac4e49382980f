"""Reading a video (or a folder / list of frames) and its object masks, as luma.

:func:`read_frames` returns ``(frames, info)``: ``frames`` an ndarray of shape
(T, H, W), float32 luma 0..255, ``info`` a JSON-able dict (source, kind, size,
first frame number).  Accepted sources:

* an ndarray (T, H, W) (grey) or (T, H, W, 3|4) (RGB[A]), or a list of 2D /
  RGB arrays or of image paths;
* a folder of images (PNG, JPEG, BMP, TIFF, PGM/PPM; sorted by name);
* raw I420 ``.yuv`` with ``size=(W, H)`` (the file must hold whole frames);
* anything PyAV opens (MP4, MKV, AVI, H.264/HEVC elementary streams ``.264``
  ``.h264``, Y4M, ...).  PyAV is optional: ``pip install hdmesh[video]``.

Luma: YUV sources give their Y plane unchanged; RGB images give BT.601
``0.299 R + 0.587 G + 0.114 B``.  ``frames`` and ``start`` pick frames
``start .. start + frames - 1``.  At least two frames are needed.

:func:`read_masks` reads one mask (for the first frame) or a folder of masks
(one per frame, sorted by name, the same ``start`` applied): nonzero = object.
Every problem is a one-line :class:`hdmesh.ReadError` / :class:`hdmesh.InputError`.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import InputError, InvalidShapeError, OptionError, ReadError

__all__ = ["read_frames", "read_masks", "parse_size", "IMAGE_EXTENSIONS"]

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


def _read_yuv(path, size, start, frames):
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
    n_total = nbytes // fsize
    s, e = _select(n_total, start, frames, path)
    data = np.fromfile(path, dtype=np.uint8, count=(e - s) * fsize, offset=s * fsize)
    return data.reshape(e - s, fsize)[:, : w * h].reshape(e - s, h, w).astype(np.float32), "yuv-i420"


def _read_av(path, start, frames):
    try:
        import av
    except ImportError:
        raise ReadError(f"{path}: reading video files needs PyAV: pip install hdmesh[video]") from None
    start = int(start)
    if start < 0:
        raise OptionError(f"start must be >= 0, got {start}")
    if frames is not None and int(frames) < 1:
        raise OptionError(f"frames must be >= 1, got {frames}")
    out = []
    try:
        with av.open(path) as container:
            if not container.streams.video:
                raise ReadError(f"{path}: no video stream")
            for i, frame in enumerate(container.decode(video=0)):
                if i < start:
                    continue
                if frames is not None and len(out) >= int(frames):
                    break
                if frame.format.name in ("yuv420p", "yuvj420p", "yuv422p", "yuv444p", "gray"):
                    y = frame.to_ndarray()[: frame.height] if frame.format.name != "gray" else frame.to_ndarray()
                    if frame.format.name in ("yuv422p", "yuv444p"):
                        y = frame.reformat(format="gray").to_ndarray()
                else:
                    y = frame.reformat(format="gray").to_ndarray()
                out.append(np.asarray(y, dtype=np.float32))
    except ReadError:
        raise
    except (av.error.FFmpegError, OSError, ValueError) as exc:
        raise ReadError(f"{path}: not a readable video ({exc})") from None
    if not out:
        raise ReadError(f"{path}: no frames could be decoded" + (f" from frame {start} on" if start else ""))
    return out, "video"


def read_frames(source, *, size=None, frames=None, start: int = 0):
    """Read a sequence as luma frames (see the module docstring).

    Returns ``(frames, info)``: ndarray of shape (T, H, W), float32, and a dict.

    >>> f, info = read_frames(np.zeros((3, 8, 10), np.uint8), frames=2, start=1)
    >>> f.shape, info["first_frame"]
    ((2, 8, 10), 1)
    """
    kind = "array"
    name = "frames"
    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source)
        name = path
        if not os.path.exists(path):
            raise ReadError(f"{path}: no such file or folder")
        if os.path.isdir(path):
            paths = _list_images(path)
            if not paths:
                raise ReadError(f"{path}: folder holds no images ({', '.join(IMAGE_EXTENSIONS[:4])}, ...)")
            s, e = _select(len(paths), start, frames, path)
            items = [_luma(_read_image(p), p) for p in paths[s:e]]
            kind = "folder"
        elif path.lower().endswith(".yuv"):
            arr, kind = _read_yuv(path, size, start, frames)
            items = list(arr)
        elif path.lower().endswith(IMAGE_EXTENSIONS):
            raise InputError(f"{path}: a single image is not a sequence (give a folder, a list or a video)")
        else:
            if os.path.getsize(path) == 0:
                raise ReadError(f"{path}: empty file")
            items, kind = _read_av(path, start, frames)
        first = int(start)
    else:
        seq = list(source) if not isinstance(source, np.ndarray) else source
        if isinstance(seq, np.ndarray) and seq.ndim in (2,):
            raise InputError("frames: a single 2D image is not a sequence")
        if len(seq) == 0:
            raise InputError("frames: the sequence is empty")
        s, e = _select(len(seq), start, frames, "frames")
        items = []
        for i in range(s, e):
            it = seq[i]
            if isinstance(it, (str, os.PathLike)):
                items.append(_luma(_read_image(os.fspath(it)), os.fspath(it)))
                kind = "list"
            else:
                items.append(_luma(it, f"frame {i}"))
        first = int(start)
    shapes = {tuple(np.shape(a)) for a in items}
    if len(shapes) > 1:
        first_shape = np.shape(items[0])
        for i, a in enumerate(items):
            if np.shape(a) != first_shape:
                raise InvalidShapeError(f"{name}: frames have different sizes: frame {first} is "
                                        f"{first_shape[1]}x{first_shape[0]}, frame {first + i} is "
                                        f"{np.shape(a)[1]}x{np.shape(a)[0]}")
    if len(items) < 2:
        raise InputError(f"{name}: tracking needs at least 2 frames, got {len(items)}")
    arr = np.ascontiguousarray(np.stack(items), dtype=np.float32)
    h, w = arr.shape[1:]
    if h < 8 or w < 8:
        raise InvalidShapeError(f"{name}: frames of {w}x{h} are too small (at least 8x8)")
    info = {"source": str(name) if kind != "array" else "array", "kind": kind, "width": int(w), "height": int(h),
            "frames": int(len(arr)), "first_frame": first}
    return arr, info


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


def read_masks(*, mask=None, masks=None, shape, n_frames: int, start: int = 0):
    """Read the object mask(s): returns ``(mask0, per_frame)``.

    ``mask0`` : ndarray (H, W) bool or None (no mask: the whole frame);
    ``per_frame`` : ndarray (T, H, W) bool or None.  ``masks`` is a folder (or
    a list / array) of one mask per input frame; ``start`` skips the same
    masks as the frames.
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
        items = _list_images(folder)
        name = folder
    else:
        items = list(masks)
        name = "masks"
    if len(items) < start + n_frames:
        raise InputError(f"{name}: {len(items)} masks, but frames {start}..{start + n_frames - 1} need "
                         f"{start + n_frames}")
    sel = items[start:start + n_frames]
    per = np.stack([_mask_array(m, shape, f"{name}[{start + i}]" if not isinstance(m, (str, os.PathLike)) else
                                os.fspath(m)) for i, m in enumerate(sel)])
    return per[0], per
