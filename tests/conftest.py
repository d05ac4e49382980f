"""Shared test set-up.

* Hypothesis runs under a deterministic profile (``derandomize``), so the suite
  gives the same verdict on every run and machine.
* ``shared_data`` is the path to ``../shared/data`` (real public test data);
  tests that need it use the fixture and are skipped, saying why, where it is
  absent (a user's fresh clone).  CI always has it.
"""

from __future__ import annotations

import os
import pathlib

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "hdmesh",
    derandomize=True,
    deadline=None,
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "hdmesh"))

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED_DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> pathlib.Path:
    if not (SHARED_DATA / "README.md").is_file():
        pytest.skip(f"real test data not found at {SHARED_DATA} (../shared/data beside the clone; CI has it)")
    return SHARED_DATA
