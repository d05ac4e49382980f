"""canonical_simplices takes a counting-sort path (numba) for large arrays: it must give exactly the
lexsort definition's array, orientation kept, duplicates and any row order included."""

import numpy as np
import pytest

from hdmesh.mesh import canonical_simplices


def _reference(s):
    s = np.asarray(s, dtype=np.int64)
    if s.shape[1] == 3:
        shift = np.argmin(s, axis=1)
        out = np.take_along_axis(s, (shift[:, None] + np.arange(3)[None, :]) % 3, axis=1)
    else:
        order = np.argsort(s, axis=1, kind="stable")
        out = np.take_along_axis(s, order, axis=1)
        parity = sum((order[:, i] > order[:, j]).astype(np.int64) for i in range(4) for j in range(i + 1, 4))
        odd = parity % 2 == 1
        out[odd, 2], out[odd, 3] = out[odd, 3].copy(), out[odd, 2].copy()
    return out[np.lexsort(out.T[::-1])]


@pytest.mark.parametrize("d", [3, 4])
@pytest.mark.parametrize("m, n", [(5000, 40), (20000, 100000), (4096, 5)])
def test_fast_path_equals_the_lexsort_definition(d, m, n):
    rng = np.random.default_rng(m + d)
    s = np.array([rng.choice(n, d, replace=False) for _ in range(m)]) if n >= d else None
    s = np.concatenate([s, s[: m // 10]])  # duplicate rows too
    s = s[rng.permutation(len(s))]
    assert np.array_equal(canonical_simplices(s), _reference(s))


def test_is_canonical_array_is_equality_with_the_canonical_form():
    """The one-pass check says True exactly when the array equals its canonical form (rows distinct)."""
    from hdmesh.kernel.canonical import is_canonical_array

    rng = np.random.default_rng(5)
    seen = {True: 0, False: 0}
    for trial in range(400):
        d = 3 if trial % 2 else 4
        rows = np.unique(np.sort(rng.integers(0, 7, (rng.integers(1, 9), d)), axis=1) if trial % 4 < 2
                         else rng.integers(0, 7, (rng.integers(1, 9), d)), axis=0)
        rows = rows[[len(set(r)) == d for r in rows.tolist()]]
        if trial % 5 == 0:
            rows = canonical_simplices(rows)
        if trial % 7 == 0 and len(rows) > 1:
            rows = rows[::-1]
        want = bool(len(np.unique(canonical_simplices(rows), axis=0)) == len(rows)
                    and np.array_equal(canonical_simplices(rows), rows))
        assert is_canonical_array(rows) == want, rows.tolist()
        seen[want] += 1
    assert seen[True] > 50 and seen[False] > 50
