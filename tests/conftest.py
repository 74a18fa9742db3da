"""Shared fixtures: the public data folder ``../shared/data`` beside the repository."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

REPO_ROOT = Path(__file__).resolve().parents[1]
#: ``<repo>/../shared/data``; DEPTHNAV_SHARED_DATA overrides it (a worktree elsewhere)
SHARED_DATA = Path(os.environ.get("DEPTHNAV_SHARED_DATA")
                   or (REPO_ROOT / ".." / "shared" / "data")).resolve()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ``../shared/data``; skips the test when the folder is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data folder not found at {SHARED_DATA} (../shared/data)")
    return SHARED_DATA


# Property tests: no per-example deadline (the machine is shared and numba compiles on first
# use); in CI (CI=true) the examples are derandomised so that a run is reproducible.
settings.register_profile("depthnav", deadline=None, derandomize=bool(os.environ.get("CI")))
settings.load_profile("depthnav")
