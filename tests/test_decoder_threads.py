"""The decoder's threaded paths give the serial paths' results exactly: the chunk runner
(hdmesh.kernel.chunks), the radix order (hdmesh.kernel.sorting), the canonical fill of a level in threads
(hdmesh.kernel.incremental2d), and the triangle coder's slots and point search in chunks
(hdmesh.codec.coders.triangles).  Chunk sizes are set tiny here so that small inputs run in several
threads."""

import os
import subprocess
import sys

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, encode
from hdmesh.codec.coders import triangles as T
from hdmesh.kernel import incremental2d as I
from hdmesh.kernel.chunks import chunk_bounds, map_ranges, run_all, workers_for
from hdmesh.kernel.sorting import radix_order

from ._codec_synth import synthetic_2d, synthetic_grid_2d


def test_chunk_bounds_cover_the_range_in_order():
    for n in (0, 1, 7, 100):
        for parts in (1, 2, 3, 8):
            b = chunk_bounds(n, parts)
            assert b[0] == 0 and b[-1] == n and len(b) == parts + 1 and np.all(np.diff(b) >= 0)


def test_map_ranges_runs_every_chunk_once_in_order():
    seen = []
    out = map_ranges(lambda lo, hi: (seen.append((lo, hi)), (lo, hi))[1], 1000, 10)
    assert sorted(seen) == out  # every chunk's result, chunks in order
    assert out[0][0] == 0 and out[-1][1] == 1000
    assert all(a[1] == b[0] for a, b in zip(out, out[1:]))
    assert len(out) == workers_for(1000, 10)
    assert map_ranges(lambda lo, hi: (lo, hi), 5, 10) == [(0, 5)]  # too few items: one call


def test_run_all_results_in_order_and_errors_propagate():
    assert run_all([(lambda k: k * k, k) for k in range(5)]) == [0, 1, 4, 9, 16]

    def boom(_):
        raise ValueError("from a thread")

    with pytest.raises(ValueError, match="from a thread"):
        run_all([(lambda k: k, 0), (boom, 1)])


def test_the_pool_is_not_reused_across_a_fork():
    """A forked child must not hand work to its parent's pool threads (it would wait forever)."""
    code = ("import os, sys; from hdmesh.kernel.chunks import run_all; run_all([(abs, -1), (abs, -2)]); "
            "pid = os.fork()\n"
            "if pid == 0:\n    r = run_all([(abs, -3), (abs, -4)]); os._exit(0 if r == [3, 4] else 1)\n"
            "_, st = os.waitpid(pid, 0); sys.exit(os.waitstatus_to_exitcode(st))")
    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 50, 3000, 70000])
@pytest.mark.parametrize("top", [1, 2, 1 << 11, 1 << 24, 1 << 62])
def test_radix_order_is_the_stable_argsort(n, top):
    rng = np.random.default_rng(n + top % 97)
    keys = rng.integers(0, top, size=n).astype(np.int64)
    assert np.array_equal(radix_order(keys), np.argsort(keys, kind="stable"))


def _cut(points, loops):
    inc = I.IncrementalCDT(len(points))
    inc.add(points)
    seg = I.loop_segments(loops, inc.n)
    status, tv, par, m = I._cut_level(inc.xs, inc.ys, inc.tv, inc.tn, inc.ntri, inc.to_internal[seg], True)
    assert status == 0
    return inc, tv, par, m


def _point_sets():
    rng = np.random.default_rng(3)
    g = np.stack(np.meshgrid(np.arange(40), np.arange(30), indexing="ij"), -1).reshape(-1, 2)  # cocircular
    ring = np.unique(np.rint(np.column_stack([np.cos(np.linspace(0, 6.2, 300)), np.sin(np.linspace(0, 6.2, 300))])
                             * 5000 + 6000).astype(np.int64), axis=0)  # points on one circle
    rnd = np.unique(rng.integers(0, 1 << 14, size=(5000, 2)), axis=0)
    return [("grid", g), ("circle", ring), ("random", rnd)]


@pytest.mark.parametrize("name,pts", _point_sets())
@pytest.mark.parametrize("parts", [2, 3, 5])
def test_threaded_canonical_fill_equals_the_serial_fill(name, pts, parts):
    # a loop around everything: four corners one step outside the box (no point on its edges)
    lo, hi = pts.min(axis=0) - 1, pts.max(axis=0) + 1
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    pts = np.concatenate([pts, box]) - lo
    n = len(pts)
    inc, tv, par, m = _cut(pts, [np.arange(n - 4, n)])
    a = np.empty((m, 3), np.int64)
    b = np.empty((m, 3), np.int64)
    I._fill_canonical(tv, par, inc.ntri, inc.to_global, inc.n, a)
    I._fill_canonical_threads(tv, par, inc.ntri, inc.to_global, inc.n, b, parts)
    assert np.array_equal(a, b)
    assert np.all(a[:, 0] < a[:, 1]) and np.all(a[:, 0] < a[:, 2])  # smallest id first
    assert np.all(np.diff(a[:, 0]) >= 0)


@pytest.fixture(scope="module")
def streams():
    return [encode(h, metadata=False) for h in (synthetic_2d(np.random.default_rng(5)), synthetic_grid_2d())]


def test_triangle_layers_in_threads_decode_as_in_one_call(streams, monkeypatch):
    """Every triangle layer through the threaded path (slots and points in chunks of a few items), against
    the one-compiled-call path of small layers: the same levels, the encoder's meshes."""
    ref = [decode(d) for d in streams]
    monkeypatch.setattr(T, "PARALLEL_MIN_ITEMS", 0)
    monkeypatch.setattr(T, "POINT_CHUNK_MIN", 2)
    monkeypatch.setattr(I, "FILL_CHUNK_MIN", 4)
    from hdmesh.codec.coders import slots as S

    monkeypatch.setattr(S, "SLOT_CHUNK_MIN", 3)
    monkeypatch.setattr(S._tri_slots_par, "__defaults__", (3,))
    for d, r in zip(streams, ref):
        g = decode(d)
        assert g.n_levels == r.n_levels
        for a, b in zip(g.levels, r.levels):
            assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.node_ids, b.node_ids)
        assert np.array_equal(g.points, r.points)


def test_threaded_decode_equals_the_encoders_levels(streams, monkeypatch):
    monkeypatch.setattr(T, "PARALLEL_MIN_ITEMS", 0)
    monkeypatch.setattr(T, "POINT_CHUNK_MIN", 1)
    monkeypatch.setattr(I, "FILL_CHUNK_MIN", 1)
    h = synthetic_grid_2d()
    g = decode(encode(h, metadata=False))
    c = canonical_hierarchy(h)
    for a, b in zip(g.levels, c.levels):
        assert np.array_equal(a.simplices, b.simplices)


def _tetrahedralizations():
    from hdmesh.kernel.incremental3d import IncrementalDelaunay3D

    rng = np.random.default_rng(8)
    g = np.stack(np.meshgrid(*(np.arange(6),) * 3, indexing="ij"), -1).reshape(-1, 3)  # cospherical
    rnd = np.unique(rng.integers(0, 1 << 12, size=(3000, 3)), axis=0)
    out = []
    for name, p in (("grid", g), ("random", rnd)):
        inc = IncrementalDelaunay3D()
        half = len(p) // 2
        inc.add(p[:half])
        inc.add(p[half:])  # grown in two steps, as the decoder grows it: free slots among the rows
        out.append((name, inc))
    return out


@pytest.mark.parametrize("name,inc", _tetrahedralizations())
@pytest.mark.parametrize("parts", [2, 3, 7])
@pytest.mark.parametrize("want", [True, False])
def test_threaded_canonical_collection_equals_the_serial_one(name, inc, parts, want):
    from hdmesh.kernel.collect3d import collect_canonical_threads
    from hdmesh.kernel.incremental3d import INF
    from hdmesh.kernel.tetrahedralize import _collect_canonical_inf

    tv, tn, _, ntet = inc.state[:4]
    a = _collect_canonical_inf(tv[:ntet], tn[:ntet], inc.n, INF, want)
    b = collect_canonical_threads(tv[:ntet], tn[:ntet], inc.n, INF, want, parts)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert len(a[0]) > 0


def test_incremental_3d_levels_in_threads_equal_the_serial_ones(monkeypatch):
    import hdmesh.kernel.incremental3d as I3
    from hdmesh.codec import decode_stream
    from hdmesh.tetra3d import mesh3d

    from ._codec_synth import sphere_shell

    h = mesh3d(sphere_shell(900, seed=1), levels=3, quality=False)
    data = encode(h, metadata=False)
    assert set(decode_stream(data).level_sources) == {"incremental"}
    ref = decode(data)
    monkeypatch.setattr(I3, "COLLECT_CHUNK_MIN", 8)
    g = decode(data)
    for a, b in zip(g.levels, ref.levels):
        assert np.array_equal(a.simplices, b.simplices)
    c = canonical_hierarchy(h)
    for a, b in zip(g.levels, c.levels):
        assert np.array_equal(a.simplices, b.simplices)


def test_face_layers_in_threads_decode_as_in_one_chunk(monkeypatch):
    """Mode 4's rank and point searches in chunks of a few nodes (threads) give the one-chunk streams and levels."""
    from hdmesh.codec.coders import faces as F

    from ._codec_synth import sphere_shell
    from hdmesh.tetra3d import mesh3d

    h = mesh3d(sphere_shell(900, seed=2), levels=3, quality=False)
    one = encode(h, metadata=False, modes=["kd", "faces"])
    ref = decode(one)
    monkeypatch.setattr(F, "FACE_CHUNK_MIN", 3)
    assert encode(h, metadata=False, modes=["kd", "faces"]) == one
    g = decode(one)
    for a, b in zip(g.levels, ref.levels):
        assert np.array_equal(a.simplices, b.simplices)
    from hdmesh.codec.format import parse_stream

    assert 4 in {p[0] for p in parse_stream(one).layers}  # the faces mode is in the stream
