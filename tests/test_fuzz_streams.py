"""Structure-aware fuzzing of the decoder: real small streams (2D and 3D, every coder, stored flags,
holes, a MOTN motion section) mutated field by field with every CRC recomputed (tests/_fuzz.py).

Every case must end in a successful decode or a documented :class:`hdmesh.StreamError` (or subclass),
with the work bound of docs/stream.md 3.1; anything else fails the test with the case's seed and
mutations, which replay it.  ``HDMESH_FUZZ_CASES`` (default 3000) and ``HDMESH_FUZZ_SEED`` (default 0)
set the run: ``HDMESH_FUZZ_CASES=100000 pytest tests/test_fuzz_streams.py`` is the long one.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from hdmesh.codec import decode, decode_stream, encode
from hdmesh.codec.syntax import MESH_WORK_FACTOR, MESH_WORK_FLOOR
from hdmesh.errors import StreamError
from hdmesh.video.motion_codec import decode_motion, encode_motion

from ._codec_synth import synthetic_2d, synthetic_3d
from ._fuzz import assemble, mutate, split, sync_counts

CASES = int(os.environ.get("HDMESH_FUZZ_CASES", "3000"))
SEED = int(os.environ.get("HDMESH_FUZZ_SEED", "0"))


from ._mask_synth import alpha_modes_hierarchy, ball_mask_hierarchy  # noqa: E402


def _track_stream():
    h = decode(encode(synthetic_2d(5, size=32, n_interior=30, n_levels=3)))
    rng = np.random.default_rng(1)
    q = np.repeat((4 * h.points)[None], 3, axis=0) + rng.integers(-3, 4, size=(3, len(h.points), 2))
    q[0] = 4 * h.points
    payload, _ = encode_motion(q, h)
    return encode(h, extra_sections=[(b"MOTN", payload)])


@pytest.fixture(scope="module")
def corpus():
    h2 = synthetic_2d(11, size=32, n_interior=30, n_levels=3)
    h2h = synthetic_2d(12, size=40, n_interior=30, n_levels=3, holes=True)
    h3 = synthetic_3d(12, n=60, size=24)
    h3s = synthetic_3d(13, n=50, size=20, stored_flags=True)
    out = {}
    for modes in (["triangles"], ["children", "morton"], ["morton"], ["kd"]):
        out[f"2d-{'+'.join(modes)}"] = encode(h2, modes=modes)
    out["2d-holes"] = encode(h2h)
    out["2d-test-rebuild"] = encode(h2, rebuild="test-cdt2d", metadata=False)
    for modes in (["faces", "kd"], ["children", "morton"], ["kd"]):
        out[f"3d-{'+'.join(modes)}"] = encode(h3, rebuild="test-alpha3d", modes=modes)
    out["3d-stored-flags"] = encode(h3s, rebuild="test-alpha3d")
    # format 1.3: mode 6 (kd box) on a sub-lattice, value tables on two axes
    out["3d-kdbox-1.3"] = encode(synthetic_3d(16, n=70, size=12, step=(3, 1, 5)), rebuild="test-alpha3d",
                                 modes=["kdbox"])
    # format 1.2: the builders' "alpha3d" with every alpha kind and a mask in the layers' params blocks
    out["3d-alpha-kinds-1.2"] = encode(alpha_modes_hierarchy(14, n=80, size=20), metadata="none")
    out["3d-mask-1.2"] = encode(ball_mask_hierarchy(15, n=90, size=20), metadata="lean")
    out["2d-track-motn"] = _track_stream()
    return out


def _check(data, partial, levels=None):
    """Decode (and the motion, where there is one); a StreamError is a documented outcome."""
    try:
        ds = decode_stream(data, partial=partial, levels=levels)
    except StreamError:
        return "refused"
    if ds.levels_decoded:
        counts = ds.header.counts
        built = sum(int(counts[i]) for i, s in enumerate(ds.level_sources) if s != "reused")
        cap = max(MESH_WORK_FACTOR * int(counts[ds.levels_decoded - 1]), MESH_WORK_FLOOR)
        assert built <= cap, f"work {built} nodes over the bound {cap}"
    if b"MOTN" in ds.sections and ds.hierarchy is not None and ds.levels_decoded == ds.n_levels:
        try:
            decode_motion(ds.sections[b"MOTN"], ds.hierarchy)
        except StreamError:
            return "motion refused"
    return "decoded"


def test_corpus_decodes(corpus):
    for name, data in corpus.items():
        assert _check(data, False) == "decoded", name


def test_fuzz_streams(corpus):
    names = sorted(corpus)
    parts = {n: split(corpus[n]) for n in names}
    failures, outcomes = [], {}
    for case in range(CASES):
        rng = np.random.default_rng([SEED, case])
        name = names[int(rng.integers(0, len(names)))]
        p = split(corpus[name]) if case % 97 == 0 else _copy(parts[name])
        what = [mutate(rng, p) for _ in range(int(rng.choice([1, 1, 1, 2, 3])))]
        if rng.random() < 0.4:
            what.append(sync_counts(p))
        try:
            data = assemble(p)
        except (ValueError, OverflowError):  # a header the writer cannot even pack (negative span...)
            outcomes["unpackable"] = outcomes.get("unpackable", 0) + 1
            continue
        try:
            out = _check(data, bool(rng.random() < 0.5), None if rng.random() < 0.8 else int(rng.integers(1, 4)))
        except Exception as exc:  # noqa: BLE001  (anything but a StreamError is the bug we look for)
            failures.append(f"seed {SEED} case {case} ({name}: {'; '.join(what)}): {type(exc).__name__}: {exc}")
            if len(failures) >= 10:
                break
            continue
        outcomes[out] = outcomes.get(out, 0) + 1
    assert not failures, "\n".join(failures)
    assert outcomes.get("refused", 0) > CASES // 4 and outcomes.get("decoded", 0) > 0, outcomes


def _copy(p):
    from dataclasses import replace

    return replace(p, layers=list(p.layers), sections=list(p.sections))
