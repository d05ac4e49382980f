"""Work is bounded by the input: stated decoding limits, counts checked against the bytes before any
allocation, layers that add no node reuse the coarser mesh, and a decoder under RLIMIT_AS ends in a
documented error, never a MemoryError or a crash (docs/stream.md 3.1)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hdmesh.codec import decode, decode_stream, encode
from hdmesh.codec.format import parse_stream
from hdmesh.codec.limits import mesh_work, repeated_levels
from hdmesh.errors import OptionError, StreamCorruptError, StreamError, StreamLimitError
from hdmesh.video.motion_codec import decode_motion, encode_motion

from ._codec_synth import synthetic_2d, synthetic_3d
from ._hostile import dense_base, empty_layers, huge_motion, rewrite

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def real2d():
    return encode(synthetic_2d(3, size=64, n_interior=300, n_levels=4))


@pytest.fixture(scope="module")
def real3d():
    return encode(synthetic_3d(4, n=120, size=30), rebuild="test-alpha3d")


def _built(ds):
    """Levels whose mesh the decoder computed (rebuild calls) and the nodes they hold."""
    counts = ds.header.counts
    built = [i for i, s in enumerate(ds.level_sources) if s != "reused"]
    return len(built), sum(int(counts[i]) for i in built)


def test_stated_limits(real2d):
    n = parse_stream(real2d).header.counts[-1]
    assert decode(real2d, max_nodes=n) is not None
    with pytest.raises(StreamLimitError, match=f"more than max_nodes={n - 1}") as exc:
        decode(real2d, max_nodes=n - 1)
    assert exc.value.limit == "max_nodes" and "\n" not in str(exc.value)
    assert decode(real2d, max_nodes=n - 1, levels=3) is not None  # only the decoded levels count
    with pytest.raises(StreamLimitError, match="max_levels=3"):
        decode(real2d, max_levels=3)
    assert decode(real2d, max_loops=1) is not None  # one loop
    with pytest.raises(StreamLimitError, match="max_mesh_nodes"):
        decode(real2d, max_mesh_nodes=100)
    for bad in (0, -1, 1.5, True, "9"):
        with pytest.raises(OptionError, match="max_nodes must be a positive integer"):
            decode(real2d, max_nodes=bad)


def test_loops_limit():
    s = encode(synthetic_2d(2, size=48, n_interior=40, n_levels=2, holes=True))
    assert decode(s, max_loops=2) is not None
    with pytest.raises(StreamLimitError, match="base layer has 2 loops, more than max_loops=1"):
        decode(s, max_loops=1)


@pytest.mark.parametrize("dim,n", [(3, 2**21), (2, 2**24)])
def test_dense_streams_refused_before_allocating(dim, n):
    # valid streams: n nodes in n / 64 bytes; decoding them would take gigabytes
    s = dense_base(dim, n)
    assert len(s) < n // 64 + 200
    with pytest.raises(StreamLimitError, match="max_nodes"):
        decode_stream(s)


def test_dense_small_stream_decodes():
    s = dense_base(3, 4096)
    h = decode(s)
    assert len(h.points) == 4096 and len(h.levels[0].simplices) > 0


def test_claims_beyond_the_bytes(real2d):
    ps = parse_stream(real2d)
    c = list(ps.header.counts)
    # more new nodes than the layer's bytes can hold, with every CRC right
    with pytest.raises(StreamError, match="can hold|cannot hold"):
        decode(rewrite(real2d, counts=tuple(c[:-1]) + (c[-1] + 64 * 10**6,)))


def test_empty_layers_reuse_the_mesh(real2d):
    """4,095 layers adding no node: one mesh built, the others shared (before: 4,096 rebuilds)."""
    ref = decode_stream(real2d)
    calls_ref, nodes_ref = _built(ref)
    bad = empty_layers(real2d)
    ds = decode_stream(bad)
    assert ds.levels_decoded == 4096
    calls, nodes = _built(ds)
    assert calls == 1 and nodes <= nodes_ref  # a fixed multiple (here 1x) of the real stream's work
    assert ds.level_sources.count("reused") == 4095
    lv = ds.hierarchy.levels
    assert all(x.simplices is lv[-1].simplices for x in lv)  # one mesh held once: memory O(n), not O(L n)
    assert lv[0] == lv[-1].__class__(lv[0].level, lv[-1].node_ids, lv[-1].simplices, lv[-1].is_boundary,
                                     lv[-1].loops, lv[-1].info)
    # info keys the rebuild does not read (cdt2d reads none) may differ: still the same mesh
    notes = dict(ds.header.meta, levels_info=[{"note": f"level {i}"} for i in range(4096)])
    assert decode_stream(rewrite(bad, meta=notes)).level_sources.count("reused") == 4095
    h = ds.header
    same = repeated_levels(h, h.meta.get("levels_info", [{}] * h.n_levels), h.n_levels)
    assert mesh_work(h, h.n_levels, same, [p[0] for p in parse_stream(bad).layers]) == h.counts[0]


def test_empty_layers_3d_and_differing_info(real3d):
    ds = decode_stream(empty_layers(real3d, 200))
    assert _built(ds)[0] == 1
    # the same layers with a different alpha each: each level must be built; the work bound refuses it
    ps = parse_stream(real3d)
    infos = [{"alpha": 10 + i} for i in range(4096)]
    bad = empty_layers(real3d)
    meta = dict(parse_stream(bad).header.meta, levels_info=infos)
    with pytest.raises(StreamLimitError, match="max_mesh_nodes"):
        decode_stream(rewrite(bad, meta=meta))
    assert ps.header.n_levels == 3


def test_empty_layers_in_a_mode_that_walks_the_coarse_level(real2d):
    ps = parse_stream(real2d)
    bad = empty_layers(real2d)
    layers = parse_stream(bad).layers
    walking = [layers[0]] + [bytes([0, 0])] * (len(layers) - 1)  # children mode: a pass over the coarse nodes
    with pytest.raises(StreamLimitError, match="max_mesh_nodes"):
        decode_stream(rewrite(bad, layers=walking))
    assert ps.header.n_levels == 4


@pytest.fixture(scope="module")
def track():
    h = decode(encode(synthetic_2d(5, size=32, n_interior=30, n_levels=3)))
    rng = np.random.default_rng(1)
    q = np.repeat((4 * h.points)[None], 4, axis=0) + rng.integers(-3, 4, size=(4, len(h.points), 2))
    q[0] = 4 * h.points
    payload, _ = encode_motion(q, h)
    return h, encode(h, extra_sections=[(b"MOTN", payload)])


def test_motion_frames_checked_before_allocating(track):
    h, s = track
    bad = huge_motion(s)  # 2**31 - 1 frames of every node in a few bytes: 2 GB of positions before
    assert len(bad) < 1000
    payload = decode_stream(bad).sections[b"MOTN"]
    with pytest.raises(StreamLimitError, match="max_frames"):
        decode_motion(payload, h)
    with pytest.raises(StreamLimitError, match="max_frame_nodes"):
        decode_motion(payload, h, max_frames=2**32)
    small = decode_stream(huge_motion(s, 60000)).sections[b"MOTN"]
    with pytest.raises(StreamCorruptError, match="cannot hold 60000 frames"):
        decode_motion(small, h)
    with pytest.raises(StreamCorruptError, match="no frame"):
        decode_motion(decode_stream(huge_motion(s, 0)).sections[b"MOTN"], h)


_CHILD = textwrap.dedent("""
    import resource, sys
    import numpy as np
    import hdmesh, hdmesh.codec, hdmesh.video.motion_codec  # imports (and numba) before the limit
    sys.path.insert(0, sys.argv.pop(1))
    import tests._codec_synth  # registers the test rebuild methods
    from hdmesh.codec import decode, decode_stream
    from hdmesh.video.motion_codec import decode_motion
    limit = int(sys.argv[1])
    paths = sys.argv[2:]
    for path in paths:  # compile the numba kernels before the limit (a fresh cache compiles them here)
        if path.rsplit("/", 1)[-1].startswith("warm"):
            decode_stream(open(path, "rb").read())
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    for path in paths:
        if path.rsplit("/", 1)[-1].startswith("warm"):
            continue
        data = open(path, "rb").read()
        try:
            ds = decode_stream(data)
            if b"MOTN" in ds.sections:
                decode_motion(ds.sections[b"MOTN"], ds.hierarchy)
            out = "ok"
        except hdmesh.StreamError as exc:
            out = type(exc).__name__
        except BaseException as exc:  # the test fails on these
            out = "BAD:" + type(exc).__name__
        print(path.rsplit("/", 1)[-1], out, flush=True)
""")


def test_hostile_streams_under_rlimit_as(tmp_path, real2d, real3d, track):
    """Under a 1.5 GiB address-space limit (the imports take about 0.9 GiB of address space here, most
    of it numba/LLVM's), each hostile stream ends in success or a documented StreamError."""
    files = {"warm2d.hdm": real2d, "warm3d.hdm": real3d, "empty2d.hdm": empty_layers(real2d), "empty3d.hdm": empty_layers(real3d),
             "dense3d.hdm": dense_base(3, 2**21), "dense2d.hdm": dense_base(2, 2**24),
             "motion.hdm": huge_motion(track[1]),
             "claims.hdm": rewrite(real2d, counts=parse_stream(real2d).header.counts[:-1] + (2**31,))}
    paths = []
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
        paths.append(str(tmp_path / name))
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", _CHILD, ROOT, str(3 * 2**29)] + paths, capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    got = dict(line.split() for line in r.stdout.splitlines())
    assert got == {"empty2d.hdm": "ok", "empty3d.hdm": "ok", "dense3d.hdm": "StreamLimitError",
                   "dense2d.hdm": "StreamLimitError", "motion.hdm": "StreamLimitError",
                   "claims.hdm": "StreamError"}, r.stdout


def test_cli_limits(tmp_path, capsys, real2d, track):
    from ._cli import DATA, USAGE, assert_one_line_error, run_cli

    hdm = tmp_path / "a.hdm"
    hdm.write_bytes(real2d)
    rc, _, err = run_cli(capsys, "decode", hdm, "-o", tmp_path / "d", "--max-nodes", "10")
    assert_one_line_error(rc, err, "more than max_nodes=10", code=DATA)  # the stream is over the limit
    rc, _, err = run_cli(capsys, "decode", hdm, "-o", tmp_path / "d", "--max-levels", "2")
    assert_one_line_error(rc, err, "max_levels=2", code=DATA)
    rc, _, err = run_cli(capsys, "decode", hdm, "-o", tmp_path / "d", "--max-nodes", "0")
    assert_one_line_error(rc, err, "--max-nodes must be >= 1", code=USAGE)  # the option itself
    mot = tmp_path / "m.hdm"
    mot.write_bytes(track[1])
    rc, _, err = run_cli(capsys, "decode", mot, "-o", tmp_path / "m", "--max-frames", "2")
    assert_one_line_error(rc, err, "4 frames, more than max_frames=2", code=DATA)
    assert not (tmp_path / "m").exists()
    rc, _, err = run_cli(capsys, "decode", mot, "-o", tmp_path / "m2")
    assert rc == 0, err


def test_a_deep_legitimate_hierarchy_decodes_under_the_default_limits():
    """mesh2d with a small --remove fraction makes many levels (up to its 64): their node counts summed stay
    below the default mesh-work cap, so the default limits never refuse what hdmesh itself writes."""
    import numpy as np

    import hdmesh

    yy, xx = np.mgrid[0:70, 0:90]
    img = (128 + 60 * np.sin(xx / 6.0) * np.cos(yy / 5.0)).astype(np.uint8)
    h = hdmesh.mesh2d(img, nodes=300, remove=0.02)
    sizes = [lv.n_nodes for lv in h.levels]
    assert len(sizes) > 30 and sum(sizes) > 16 * sizes[0]  # deeper than the earlier 16x default allowed
    assert hdmesh.decode(hdmesh.encode(h)) == h
