"""Parts of the localization experiment with hand-checked values (the drive itself is run by
``depthnav experiment localization``, too slow for the test suite)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.apps.localization_experiment import (
    LocalizationRun,
    _episodes,
    corridor_loop_grid,
    loop_waypoints,
    summarize_localization,
)


def test_loop_is_96_m_and_free():
    p = loop_waypoints()
    assert float(np.sum(np.hypot(*np.diff(p, axis=0).T))) == pytest.approx(96.0)
    g = corridor_loop_grid()
    # the centre line runs through free cells, 0.85 m from the walls at least
    s = np.linspace(0, 1, 2000)
    for a, b in zip(p[:-1], p[1:], strict=True):
        pts = a + (b - a) * s[:, None]
        ix = (pts[:, 0] / g.resolution_m).astype(int)
        iy = (pts[:, 1] / g.resolution_m).astype(int)
        assert not g.data[iy, ix].any()


def test_episodes_and_summary_by_hand():
    e = np.array([0.1, 0.6, 0.7, 0.2, 0.9, 0.1, 0.55])
    assert _episodes(e) == 3
    err = np.column_stack([e, np.radians([1, 2, 3, 4, 5, 6, 7])])
    run = LocalizationRun("remedi", 0, np.arange(7.0), {"amcl": err}, 10.0, {"amcl": 2})
    (row,) = summarize_localization([run])
    assert row["pos_mean_m"] == pytest.approx(e.mean())
    assert row["pos_max_m"] == 0.9 and row["pos_final_m"] == 0.55
    assert row["head_mean_deg"] == pytest.approx(4.0) and row["episodes_per_run"] == 3
    assert row["jumps_per_run"] == 2 and math.isfinite(row["head_max_deg"])
