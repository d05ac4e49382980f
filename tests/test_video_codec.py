"""Motion codec: decoded per-frame meshes equal the encoder's, bit for bit; partial and damaged payloads."""

from __future__ import annotations

import os

import meshio
import numpy as np
import pytest

from hdmesh.errors import StreamCorruptError, StreamError, StreamTruncatedError
from hdmesh.video.motion_codec import decode_motion, encode_motion, write_decoded_frames
from hdmesh.video.tracking import QUARTER, new_nodes_per_level
from tests._video_util import kernel_hierarchy


def _random_motion(h, n_frames, seed):
    rng = np.random.default_rng(seed)
    q = np.zeros((n_frames, len(h.points), 2), dtype=np.int64)
    q[0] = QUARTER * h.points
    glob = rng.integers(-6, 7, size=2)
    for t in range(1, n_frames):
        q[t] = q[t - 1] + glob + rng.integers(-3, 4, size=q[0].shape) * (rng.random(q[0].shape) < 0.4)
    return q


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_exact(seed):
    h = kernel_hierarchy(120, 96, step=12, levels=3, seed=seed)
    q = _random_motion(h, 6, seed)
    payload, bits = encode_motion(q, h, first_frame=7)
    ms = decode_motion(payload, h)
    assert np.array_equal(ms.qpositions, q)
    assert ms.first_frame == 7
    assert bits.shape == (5, 3) and np.all(bits > 0)
    assert np.allclose(ms.bits, bits)  # the decoder reproduces the bit counts
    # real size: the bits plus at most 40 flush bits and a 32-bit length per level chunk, plus the header
    assert len(payload) * 8 <= bits.sum() + h.n_levels * 72 + 19 * 8


def test_static_motion_is_cheap_and_coarse_levels_decode_alone():
    h = kernel_hierarchy(120, 96, step=12, levels=3)
    q = np.repeat((QUARTER * h.points)[None], 8, axis=0)
    q[1:] += np.array([5, -3])  # one translation at frame 1, then still
    payload, bits = encode_motion(q, h)
    n = len(h.points)
    assert bits[2:].sum() < 0.5 * 2 * n * 6  # far under one bit per vector component
    ms = decode_motion(payload, h, levels=1)
    base = h.levels[-1].node_ids
    assert np.array_equal(ms.qpositions[:, base], q[:, base])
    finer = np.setdiff1d(np.arange(n), base)
    assert np.all(ms.qpositions[1:, finer] == -1)
    assert np.all(np.isnan(ms.positions[1:, finer]))


def test_damaged_payloads_raise_stream_errors():
    h = kernel_hierarchy(96, 80, step=12, levels=2)
    q = _random_motion(h, 4, 3)
    payload, _ = encode_motion(q, h)
    with pytest.raises(StreamTruncatedError):
        decode_motion(payload[:10], h)
    with pytest.raises(StreamTruncatedError):
        decode_motion(payload[:-5], h)
    with pytest.raises(StreamCorruptError):
        decode_motion(b"XXXX" + payload[4:], h)
    other = kernel_hierarchy(96, 80, step=10, levels=2)
    with pytest.raises(StreamError, match="nodes"):
        decode_motion(payload, other)
    bad = np.array(q)
    bad[0, 0] += 1
    with pytest.raises(StreamError, match="frame 0"):
        encode_motion(bad, h)


def test_write_decoded_frames_keeps_topology(tmp_path):
    h = kernel_hierarchy(96, 80, step=12, levels=3)
    q = _random_motion(h, 3, 4)
    payload, bits = encode_motion(q, h)
    rows = write_decoded_frames(tmp_path, h, payload)
    assert [r["frame"] for r in rows] == [0, 1, 2]
    assert rows[1]["bits"] == {str(lv.level): pytest.approx(bits[0, k], abs=1e-3) for k, lv in enumerate(h.levels)}
    for t in range(3):
        for lv in h.levels:
            m = meshio.read(os.path.join(tmp_path, f"frame_{t:04d}_level_{lv.level:02d}.vtu"))
            # the level files' y-up frame: x = column, y = -row, triangles' last two corners swapped
            assert np.array_equal(m.cells_dict["triangle"], lv.local_simplices()[:, [0, 2, 1]])
            assert np.array_equal(m.point_data["node_id"], lv.node_ids)
            assert np.array_equal(m.points[:, :2], q[t][lv.node_ids] / 4.0 * [1, -1])
            assert m.field_data["frame"].tolist() == [t] and m.field_data["y_up"].tolist() == [1]


def test_each_node_is_coded_once_per_frame():
    h = kernel_hierarchy(96, 80, step=12, levels=4)
    counts = [len(ids) for ids in new_nodes_per_level(h)]
    assert sum(counts) == len(h.points)


def test_motion_section_through_the_hdm_stream():
    """The .hdm decoder may number nodes otherwise: MOTN is ordered by frame-0 position, so it decodes."""
    codec = pytest.importorskip("hdmesh.codec")
    if not hasattr(codec, "decode_stream"):
        pytest.skip("hdmesh.codec.decode_stream not available")
    pytest.importorskip("hdmesh.image2d.hierarchy")
    from hdmesh import mesh2d
    from hdmesh.video.motion_codec import TAG
    from tests._video_util import textured

    yy, xx = np.mgrid[0:96, 0:120]
    h = mesh2d(np.rint(textured(120, 96, seed=5)).astype(np.uint8), mask=(xx - 60) ** 2 + (yy - 48) ** 2 < 40**2,
               nodes=80, levels=3)  # the stream's 2D levels are rebuilt from boundary loops
    q = _random_motion(h, 4, 6)
    payload, _ = encode_motion(q, h)
    data = codec.encode(h, extra_sections=[(TAG, payload)])
    ds = codec.decode_stream(data)
    h2 = ds.hierarchy
    ms = decode_motion(ds.sections[TAG], h2)
    where = {tuple(p): i for i, p in enumerate(h.points.tolist())}
    perm = np.array([where[tuple(p)] for p in h2.points.tolist()])
    assert np.array_equal(ms.qpositions, q[:, perm])


# MOTN version 1 golden payload: a hand-made 2-level hierarchy (a rectangle and its centre) and 3 frames of
# motion.  If this changes, the format changed: bump FORMAT_VERSION and docs/stream_motion.md, never silently.
GOLDEN_V1 = ("48444d560102040000000500000000000000020c000000005857aa1aed291c9e51fb0007000000004eb180200000")


def _golden_case():
    from hdmesh.mesh import Frame, Hierarchy, Level

    pts = np.array([[0, 0], [40, 0], [40, 30], [0, 30], [20, 15]])
    l0 = Level(0, [0, 1, 2, 3, 4], [[0, 1, 4], [1, 2, 4], [2, 3, 4], [0, 4, 3]], [True, True, True, True, False])
    l1 = Level(1, [0, 1, 2, 3], [[0, 1, 2], [0, 2, 3]], [True] * 4)
    h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    d = np.array([[[4, 0], [4, 0], [4, 1], [4, 1], [5, -2]],
                  [[4, 0], [4, 0], [4, 1], [4, 1], [3, 0]],
                  [[0, 0], [1, 0], [0, 0], [0, -1], [0, 0]]])
    q = np.zeros((4, 5, 2), dtype=np.int64)
    q[0] = QUARTER * pts
    for t in range(1, 4):
        q[t] = q[t - 1] + d[t - 1]
    return h, q


def test_golden_payload_v1():
    h, q = _golden_case()
    payload, _ = encode_motion(q, h)
    assert payload.hex() == GOLDEN_V1
    assert np.array_equal(decode_motion(bytes.fromhex(GOLDEN_V1), h).qpositions, q)



def test_negative_positions_round_trip():
    """A node tracked past the frame's top or left edge has a negative position; the decoder must not
    take it for the -1 of "level not decoded" (it did: 10 of 496 positions came back wrong here)."""
    from hdmesh.codec import decode, encode
    from tests._codec_synth import synthetic_2d

    h = decode(encode(synthetic_2d(5, size=32, n_interior=30, n_levels=3)))
    q = _random_motion(h, 4, 1)
    assert q.min() < 0
    payload, _ = encode_motion(q, h)
    assert np.array_equal(decode_motion(payload, h).qpositions, q)
