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
