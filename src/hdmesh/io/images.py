"""Reading frames and object masks.

``read_image`` returns the *luma* of a frame as float64 on the 0..255 scale,
shape (H, W); every later stage works on it.  Supported: PNG, JPEG, TIFF and
anything else Pillow opens (8- or 16-bit, grey, grey+alpha, RGB, RGBA,
palette), one frame of a raw I420 (YUV 4:2:0 planar, 8-bit) ``.yuv`` file,
and numpy arrays.

Conventions (fixed, so results never change silently):

* uint8 is taken as is; uint16 (and Pillow's 16/32-bit integer modes with
  values <= 65535) is divided by 257 (65535 -> 255); bool -> 0/255; floats are
  intensities in [0, 1] and are multiplied by 255.
* colour -> luma with the ITU-R BT.601 weights ``0.299 R + 0.587 G + 0.114 B``;
  an alpha channel is ignored for the luma (use it as ``--mask`` if it is the
  object's alpha).
* masks: nonzero = object.  Grey masks use their value, RGB masks any channel,
  masks with an alpha channel (LA, RGBA) their alpha.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import InputError, OptionError, ReadError

__all__ = ["read_image", "read_mask", "read_yuv_frame", "to_luma", "parse_size"]



def parse_size(text) -> tuple[int, int]:
    """Parse ``"WxH"`` into ``(width, height)``.

    >>> parse_size("352x288")
    (352, 288)
    """
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise OptionError(f"size must be WIDTHxHEIGHT (e.g. 352x288), got {text!r}") from None
    if w <= 0 or h <= 0:
        raise OptionError(f"size must be positive, got {text!r}")
    return w, h


def _scale_values(a: np.ndarray, what: str) -> np.ndarray:
    """Map an integer/bool/float array onto the 0..255 float scale (see module docstring)."""
    if a.dtype == bool:
        return a.astype(np.float64) * 255.0
    if a.dtype == np.uint8:
        return a.astype(np.float64)
    if np.issubdtype(a.dtype, np.integer):
        if a.size and (a.min() < 0 or a.max() > 65535):
            raise InputError(f"{what}: integer values must lie in 0..65535, got {a.min()}..{a.max()}")
        return a.astype(np.float64) / 257.0
    if np.issubdtype(a.dtype, np.floating):
        if a.size and not np.all(np.isfinite(a)):
            raise InputError(f"{what}: contains NaN or infinite values")
        return a.astype(np.float64) * 255.0
    raise InputError(f"{what}: unsupported dtype {a.dtype}")


def to_luma(image, *, what: str = "image") -> np.ndarray:
    """Luma of an image array, float64 on the 0..255 scale, shape (H, W).

    ``image`` : array of shape (H, W), (H, W, 2) grey+alpha, (H, W, 3) RGB or
    (H, W, 4) RGBA; dtype uint8, uint16, bool or float in [0, 1].

    Examples
    --------
    >>> to_luma(np.array([[[255, 0, 0], [0, 0, 255]]], dtype=np.uint8)).round(3)
    array([[76.245, 29.07 ]])
    """
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] in (2, 3, 4):
        if a.shape[2] == 2:
            luma = _scale_values(a[..., 0], what)
        else:
            c = _scale_values(a[..., :3], what)
            # integer weights / 1000: grey pixels (R = G = B) keep their exact value
            luma = (299.0 * c[..., 0] + 587.0 * c[..., 1] + 114.0 * c[..., 2]) / 1000.0
    elif a.ndim == 2:
        luma = _scale_values(a, what)
    else:
        raise InputError(f"{what}: expected shape (H, W) or (H, W, 2|3|4), got {a.shape}")
    return np.ascontiguousarray(luma, dtype=np.float64)


def _at_least_2x2(luma, what):
    if luma.shape[0] < 2 or luma.shape[1] < 2:
        raise InputError(f"{what}: must be at least 2x2 pixels, got {luma.shape[1]}x{luma.shape[0]}")
    return luma


def _open_pil(path, what):
    from PIL import Image, UnidentifiedImageError

    path = os.fspath(path)
    if not os.path.exists(path):
        raise ReadError(f"{what} {path}: no such file")
    if os.path.isdir(path):
        raise ReadError(f"{what} {path}: is a folder, not an image")
    try:
        img = Image.open(path)
        img.load()
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise ReadError(f"{what} {path}: not a readable image ({exc.__class__.__name__}: {exc})") from None
    return img


def _pil_to_array(img) -> np.ndarray:
    mode = img.mode
    if mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif mode in ("CMYK", "YCbCr", "LAB", "HSV"):
        img = img.convert("RGB")
    elif mode == "PA":
        img = img.convert("RGBA")
    a = np.asarray(img)
    if img.mode in ("I", "I;16", "I;16B", "I;16L", "I;16N"):
        a = a.astype(np.int64)
    if img.mode == "F":
        # float TIFFs: assume the 0..255 scale when values exceed 1 (there is no other hint)
        a = a.astype(np.float64)
        if a.size and np.nanmax(a) > 1.0:
            a = a / 255.0
    return a


def read_yuv_frame(path, width: int, height: int, frame: int = 0) -> np.ndarray:
    """The luma (Y) plane of frame ``frame`` of a raw 8-bit I420 file, uint8 (height, width).

    A frame is ``W*H + 2*ceil(W/2)*ceil(H/2)`` bytes: Y, then U, then V.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "v.yuv")
    >>> w, h = 4, 2
    >>> frames = [np.full(w * h, t, np.uint8).tobytes() + bytes(2 * (w // 2) * (h // 2)) for t in (10, 20)]
    >>> with open(path, "wb") as fh:
    ...     _ = fh.write(b"".join(frames))
    >>> read_yuv_frame(path, w, h, frame=1).tolist()
    [[20, 20, 20, 20], [20, 20, 20, 20]]
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ReadError(f"image {path}: no such file")
    if width < 2 or height < 2:
        raise OptionError(f"--size must be at least 2x2, got {width}x{height}")
    if frame < 0:
        raise OptionError(f"--frame must be >= 0, got {frame}")
    fsize = width * height + 2 * ((width + 1) // 2) * ((height + 1) // 2)
    nbytes = os.path.getsize(path)
    n_frames = nbytes // fsize
    if nbytes % fsize:
        raise InputError(f"image {path}: {nbytes} bytes is not a whole number of {width}x{height} I420 frames "
                         f"({fsize} bytes each); check --size")
    if frame >= n_frames:
        raise InputError(f"--frame {frame} is out of range: {path} holds {n_frames} frame(s) of {width}x{height}")
    try:
        with open(path, "rb") as fh:
            fh.seek(frame * fsize)
            buf = fh.read(width * height)
    except OSError as exc:
        raise ReadError(f"image {path}: cannot read ({exc})") from None
    return np.frombuffer(buf, dtype=np.uint8).reshape(height, width).copy()


def read_image(src, *, size=None, frame: int | None = None) -> np.ndarray:
    """Luma of a frame (float64, 0..255 scale, shape (H, W)).

    ``src`` is an array (see :func:`to_luma`) or a path.  A path ending in
    ``.yuv`` (or any path when ``size`` is given) is read as raw I420 with
    ``size = (width, height)`` (or ``"WxH"``) and frame index ``frame``
    (default 0); other paths are opened with Pillow (first frame of a
    multi-frame file).

    Examples
    --------
    >>> import os, tempfile
    >>> from PIL import Image
    >>> path = os.path.join(tempfile.mkdtemp(), "f.png")
    >>> Image.fromarray(np.full((4, 6), 200, np.uint8)).save(path)
    >>> luma = read_image(path)
    >>> luma.shape, luma.dtype, float(luma[0, 0])
    ((4, 6), dtype('float64'), 200.0)
    """
    if not isinstance(src, (str, os.PathLike)):
        if size is not None or frame is not None:
            raise InputError("size/frame apply to raw .yuv files only, not to arrays")
        return _at_least_2x2(to_luma(src), "image")
    path = os.fspath(src)
    is_yuv = path.lower().endswith(".yuv") or size is not None
    if is_yuv:
        if size is None:
            raise OptionError(f"image {path}: a raw .yuv file needs --size WxH (and --frame N)")
        w, h = parse_size(size) if isinstance(size, str) else (int(size[0]), int(size[1]))
        return to_luma(read_yuv_frame(path, w, h, 0 if frame is None else int(frame)), what=path)
    if frame not in (None, 0):
        raise InputError(f"--frame applies to raw .yuv input only (image {path})")
    return _at_least_2x2(to_luma(_pil_to_array(_open_pil(path, "image")), what=f"image {path}"), f"image {path}")


def read_mask(src, shape=None) -> np.ndarray:
    """Object mask as a bool array (H, W): nonzero = object (see module docstring).

    ``shape`` (H, W), when given, must match (the frame's shape).

    Examples
    --------
    >>> m = read_mask(np.array([[0, 255], [7, 0]], np.uint8))
    >>> m.tolist()
    [[False, True], [True, False]]
    """
    if isinstance(src, (str, os.PathLike)):
        what = f"mask {os.fspath(src)}"
        img = _open_pil(src, "mask")
        has_alpha = img.mode in ("LA", "RGBA", "PA") or (img.mode == "P" and "transparency" in img.info)
        a = _pil_to_array(img)
    else:
        what = "mask"
        a = np.asarray(src)
        has_alpha = a.ndim == 3 and a.shape[2] in (2, 4)
    if a.ndim == 3 and a.shape[2] in (2, 3, 4):
        m = a[..., -1] != 0 if has_alpha else np.any(a[..., :3] != 0, axis=2)
    elif a.ndim == 2:
        if np.issubdtype(a.dtype, np.floating) and not np.all(np.isfinite(a)):
            raise InputError(f"{what}: contains NaN or infinite values")
        m = a != 0
    else:
        raise InputError(f"{what}: expected shape (H, W) or (H, W, 2|3|4), got {a.shape}")
    if shape is not None and tuple(m.shape) != tuple(shape[:2]):
        raise InputError(f"{what}: size {m.shape[1]}x{m.shape[0]} differs from the image's "
                         f"{shape[1]}x{shape[0]}")
    return np.ascontiguousarray(m)
