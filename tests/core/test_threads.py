"""Thread limits of the per-frame work (issue 15: no BLAS oversubscription)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.core.threads import ThreadLimiter, free_cpus, usable_cpus
from depthnav.perception.floor_calibration import FloorCalibrationConfig


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]


def test_free_cpus_is_between_one_and_the_affinity_mask(monkeypatch):
    n = len(os.sched_getaffinity(0))
    assert usable_cpus() == n
    assert 1 <= free_cpus() <= n
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert free_cpus() == n  # idle: everything
    monkeypatch.setattr(os, "getloadavg", lambda: (n + 5.0, 0.0, 0.0))
    assert free_cpus() == 1  # overloaded: still one
    monkeypatch.setattr(os, "getloadavg", lambda: (1.9, 0.0, 0.0))
    assert free_cpus() == n  # one runnable process: this one


def test_limiter_sets_and_restores_the_blas_pool():
    pytest.importorskip("threadpoolctl")
    np.ones((4, 4)) @ np.ones((4, 4))  # BLAS loaded
    before = _blas_threads()
    if not before:
        pytest.skip("numpy is not linked to a BLAS threadpoolctl knows")
    with ThreadLimiter(1).limit() as n:
        assert n == 1
        assert _blas_threads() == [1] * len(before)
    assert _blas_threads() == before


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts_are_refused(bad):
    with pytest.raises(ValueError, match="threads"):
        ThreadLimiter(bad)
    with pytest.raises((ConfigError, ValueError), match="threads"):
        FloorCalibrationConfig(threads=bad)


def test_calibration_runs_inside_the_limit(monkeypatch):
    """The calibrator's numpy work sees the configured pool size."""
    pytest.importorskip("threadpoolctl")
    from depthnav.geometry.camera import CameraModel
    from depthnav.perception.floor_calibration import FloorCalibrator

    seen = []
    calib = FloorCalibrator(CameraModel.kinect_v1(), config=FloorCalibrationConfig(threads=1))
    real = calib._calibrate

    def spy(*a, **k):
        seen.append(_blas_threads())
        return real(*a, **k)

    monkeypatch.setattr(calib, "_calibrate", spy)
    calib.calibrate(np.zeros((480, 640), np.uint16))
    assert seen and seen[0] and all(t == 1 for t in seen[0])
