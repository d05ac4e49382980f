"""Reading frames and masks: formats, bit depths, raw I420, and every bad input."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from hdmesh.errors import InputError, ReadError
from hdmesh.io.images import parse_size, read_image, read_mask, read_yuv_frame, to_luma


@pytest.fixture
def grey():
    return (np.arange(12 * 10).reshape(12, 10) * 2 % 256).astype(np.uint8)


def test_png_grey_rgb_rgba_16bit_tiff_agree(tmp_path, grey):
    Image.fromarray(grey).save(tmp_path / "g.png")
    Image.fromarray(np.dstack([grey] * 3)).save(tmp_path / "rgb.png")
    Image.fromarray(np.dstack([grey] * 3 + [np.full_like(grey, 9)])).save(tmp_path / "rgba.png")
    Image.fromarray(grey.astype(np.uint16) * 257).save(tmp_path / "g16.png")
    Image.fromarray(grey).save(tmp_path / "g.tif")
    Image.fromarray(grey.astype(np.uint16) * 257).save(tmp_path / "g16.tif")
    ref = grey.astype(np.float64)
    for name in ("g.png", "rgb.png", "rgba.png", "g16.png", "g.tif", "g16.tif"):
        out = read_image(tmp_path / name)
        assert out.dtype == np.float64 and out.shape == (12, 10)
        np.testing.assert_array_equal(out, ref, err_msg=name)


def test_jpeg_and_palette(tmp_path, grey):
    Image.fromarray(grey).save(tmp_path / "g.jpg", quality=95)
    assert np.abs(read_image(tmp_path / "g.jpg") - grey).max() < 12
    Image.fromarray(np.dstack([grey] * 3)).convert("P").save(tmp_path / "p.png")
    assert read_image(tmp_path / "p.png").shape == (12, 10)


def test_bt601_luma():
    px = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]], dtype=np.uint8)
    np.testing.assert_allclose(to_luma(px)[0], [0.299 * 255, 0.587 * 255, 0.114 * 255, 255.0])
    np.testing.assert_array_equal(to_luma(np.array([[0.0, 1.0], [0.5, 0.25]])), [[0, 255], [127.5, 63.75]])


def test_yuv_frame(tmp_path):
    w, h, n = 6, 4, 3
    frames = []
    for f in range(n):
        y = np.full((h, w), 10 * f + 1, np.uint8)
        y[0, 0] = 200
        frames.append(np.concatenate([y.ravel(), np.full(2 * 3 * 2, 128, np.uint8)]))
    p = tmp_path / "v.yuv"
    np.concatenate(frames).tofile(p)
    assert read_yuv_frame(p, w, h, 2)[1, 1] == 21
    out = read_image(p, size="6x4", frame=1)
    assert out[1, 1] == 11 and out[0, 0] == 200
    with pytest.raises(InputError, match="out of range"):
        read_image(p, size=(6, 4), frame=3)
    with pytest.raises(InputError, match="whole number"):
        read_image(p, size=(5, 4))
    with pytest.raises(InputError, match="needs --size"):
        read_image(p)


def test_parse_size():
    assert parse_size("352x288") == (352, 288)
    for bad in ("352", "axb", "0x10", "-3x4"):
        with pytest.raises(InputError):
            parse_size(bad)


def test_missing_unreadable_and_folder(tmp_path):
    with pytest.raises(ReadError, match="no such file"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "junk.png").write_bytes(b"this is not an image")
    with pytest.raises(ReadError, match="not a readable image"):
        read_image(tmp_path / "junk.png")
    with pytest.raises(ReadError, match="folder"):
        read_image(tmp_path)
    with pytest.raises(ReadError, match="no such file"):
        read_mask(tmp_path / "nope.png")


def test_masks(tmp_path, grey):
    m = np.zeros((12, 10), np.uint8); m[2:6, 3:8] = 255
    Image.fromarray(m).save(tmp_path / "m.png")
    np.testing.assert_array_equal(read_mask(tmp_path / "m.png", (12, 10)), m > 0)
    rgba = np.zeros((12, 10, 4), np.uint8); rgba[..., :3] = 50; rgba[2:6, 3:8, 3] = 255
    Image.fromarray(rgba).save(tmp_path / "a.png")
    np.testing.assert_array_equal(read_mask(tmp_path / "a.png"), m > 0)  # alpha is the mask
    with pytest.raises(InputError, match="differs from the image"):
        read_mask(tmp_path / "m.png", (12, 11))
    with pytest.raises(InputError, match="NaN"):
        read_mask(np.full((3, 3), np.nan))


def test_bad_arrays():
    with pytest.raises(InputError, match="at least 2x2"):
        read_image(np.zeros((1, 5), np.uint8))
    with pytest.raises(InputError, match="NaN"):
        to_luma(np.array([[0.0, np.nan], [0, 0]]))
    with pytest.raises(InputError, match="shape"):
        to_luma(np.zeros((2, 2, 5), np.uint8))
    with pytest.raises(InputError, match="0..65535"):
        to_luma(np.array([[-1, 0], [0, 0]]))
