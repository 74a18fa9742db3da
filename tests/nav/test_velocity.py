"""Velocity multiplexer priorities / timeouts and velocity filter limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.nav.controllers import Twist2D
from depthnav.nav.velocity import (
    CommandSource,
    VelocityFilter,
    VelocityFilterConfig,
    VelocityMux,
)


def make_mux() -> VelocityMux:
    return VelocityMux([CommandSource("navigation", 1, 0.5), CommandSource("teleop", 10, 1.0)])


def test_teleop_overrides_navigation_and_releases_after_timeout():
    mux = make_mux()
    nav, tele = Twist2D(0.2, 0.0, 0.1), Twist2D(0.0, 0.0, -0.4)
    mux.push("navigation", nav, 0.0)
    assert mux.select(0.1) == ("navigation", nav)
    mux.push("teleop", tele, 0.2)
    mux.push("navigation", nav, 0.3)
    assert mux.select(0.4) == ("teleop", tele)
    mux.push("navigation", nav, 1.1)
    assert mux.select(1.2) == ("teleop", tele)       # teleop valid until 0.2 + 1.0
    assert mux.select(1.25) == ("navigation", nav)   # teleop expired, navigation fresh
    assert mux.select(1.7) == (None, Twist2D())      # everything expired -> stop


def test_mux_rejects_bad_sources():
    with pytest.raises(ConfigError, match="unique"):
        VelocityMux([CommandSource("a", 1), CommandSource("b", 1)])
    with pytest.raises(ConfigError, match="unique"):
        VelocityMux([CommandSource("a", 1), CommandSource("a", 2)])
    with pytest.raises(ConfigError, match="unknown command source 'x'"):
        make_mux().push("x", Twist2D(), 0.0)
    with pytest.raises(ConfigError, match="timeout"):
        CommandSource("a", 1, -1.0)


def test_filter_clips_speed():
    f = VelocityFilter(VelocityFilterConfig(0.25, 0.5, 100.0, 100.0))
    out = f.apply(Twist2D(1.0, 0.0, -2.0), 0.1)
    assert out == pytest.approx((0.25, 0.0, -0.5))


def test_filter_limits_acceleration_and_keeps_direction():
    cfg = VelocityFilterConfig(1.0, 1.0, accel_lim_v_mps2=0.1, accel_lim_w_radps2=0.4)
    f = VelocityFilter(cfg)
    dt = 0.125
    # linear alone: 0.0125 m/s per step
    out = f.apply(Twist2D(0.25, 0.0, 0.0), dt)
    assert out.vx_mps == pytest.approx(0.0125)
    # both: the tighter axis sets one common scale, so the command keeps its direction
    f.reset()
    out = f.apply(Twist2D(0.2, 0.0, 0.2), dt)
    assert out.vx_mps == pytest.approx(0.0125) and out.wz_radps == pytest.approx(0.0125)
    # ramp: after n steps the speed is n * a * dt until the target is reached, never above
    f.reset()
    vs = [f.apply(Twist2D(0.25, 0.0, 0.0), dt).vx_mps for _ in range(30)]
    np.testing.assert_allclose(vs[:19], 0.0125 * np.arange(1, 20), atol=1e-12)
    assert max(vs) == pytest.approx(0.25) and all(np.diff(vs) >= -1e-12)


def test_filter_decel_factor():
    f = VelocityFilter(VelocityFilterConfig(1.0, 1.0, 0.1, 0.4, decel_factor=2.0))
    f.reset(Twist2D(0.2, 0.0, 0.0))
    out = f.apply(Twist2D(0.0, 0.0, 0.0), 0.5)
    assert out.vx_mps == pytest.approx(0.2 - 2.0 * 0.1 * 0.5)
    f.reset(Twist2D(0.2, 0.0, 0.0))
    out = f.apply(Twist2D(-0.2, 0.0, 0.0), 0.25)  # reversing slows down first: decel limit
    assert out.vx_mps == pytest.approx(0.2 - 0.05)


def test_filter_rejects_bad_limits_and_dt():
    with pytest.raises(ConfigError, match="accel_lim_v"):
        VelocityFilterConfig(accel_lim_v_mps2=-1.0)
    with pytest.raises(ConfigError, match="dt_s"):
        VelocityFilter().apply(Twist2D(), 0.0)
    with pytest.raises(ConfigError, match="dt_s"):
        VelocityFilter().apply(Twist2D(), math.nan)
