"""The stream on real hierarchies built by hdmesh.mesh2d / hdmesh.mesh3d from ../shared/data."""

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, decode_stream, encode, read_info
from hdmesh.mesh import canonical_simplices

from .test_codec_roundtrip import assert_same_hierarchy


def _check(h):
    data = encode(h, verify=True)
    assert_same_hierarchy(decode(data), canonical_hierarchy(h))
    assert encode(decode(data)) == data
    lean = encode(h, metadata=False)
    g = decode(lean)
    c = canonical_hierarchy(h)
    for a, b in zip(g.levels, c.levels):
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))
        assert np.array_equal(a.is_boundary, b.is_boundary)
    # truncated in the middle: the complete layers decode to the coarsest levels exactly
    rows = read_info(data)["layers"][::-1]  # base first
    cut = read_info(data)["header_bytes"] + rows[0]["layer_bytes"] + rows[1]["layer_bytes"] + 5
    ds = decode_stream(data[:cut], partial=True)
    k = ds.levels_decoded
    assert k == 2 and not ds.complete
    for a, b in zip(ds.hierarchy.levels, c.levels[c.n_levels - k:]):
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))
    span = c.points.max(0) - c.points.min(0)
    raw_bits = sum(int(s).bit_length() for s in span)
    info = read_info(lean)
    assert info["bits_per_node"] < raw_bits
    return info


@pytest.mark.shared_data
def test_real_2d(shared_data):
    from hdmesh.image2d.hierarchy import mesh2d

    d = shared_data / "2d" / "davis_car-shadow"
    h = mesh2d(d / "images" / "00000.jpg", mask=d / "masks" / "00000.png", nodes=400)
    assert h.n_levels >= 3
    _check(h)


@pytest.mark.shared_data
def test_real_3d(shared_data):
    tetra3d = pytest.importorskip("hdmesh.tetra3d")
    h = tetra3d.mesh3d(shared_data / "3d" / "point_clouds" / "dragon-3000.off")
    assert h.n_levels >= 2
    _check(h)
