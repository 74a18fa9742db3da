"""AMCL's alternative hypotheses (``hypothesis_particles``) on two identical corridors: a
robot kidnapped into the look-alike corridor is found when a niche only its corridor has
comes into view; without the hypotheses the filter stays in the wrong corridor; while
tracking they change nothing (their own random stream)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.core.grid import OccupancyGrid
from depthnav.core.laserscan import LaserScan
from depthnav.localization.amcl import Amcl, AmclConfig

RES = 0.1
#: free space: corridor A (y 0.5-2.0), corridor B (y 3.5-5.0), both x 0.5-11.5; a niche
#: (x 6.5-8, y 5.0-6.0) in B only
FREE = ((0.5, 11.5, 0.5, 2.0), (0.5, 11.5, 3.5, 5.0), (6.5, 8.0, 5.0, 6.0))


def _grid() -> OccupancyGrid:
    """Walls two cells thick around the free space, unknown beyond (a map_server map)."""
    w, h = int(12 / RES), int(7 / RES)
    X, Y = np.meshgrid((np.arange(w) + 0.5) * RES, (np.arange(h) + 0.5) * RES)
    free = _is_free(X, Y)
    near = np.zeros_like(free)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            near |= np.roll(np.roll(free, dy, axis=0), dx, axis=1)
    occ = near & ~free
    return OccupancyGrid.from_occupied_mask(occ, RES, (0.0, 0.0, 0.0), unknown=~near)


def _is_free(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ok = np.zeros(x.shape, dtype=bool)
    for x0, x1, y0, y1 in FREE:
        ok |= (x > x0) & (x < x1) & (y > y0) & (y < y1)
    return ok


def _scan(pose, n_beams: int = 121, range_max: float = 4.0) -> LaserScan:
    """The true scan: rays marched in 1 cm steps against the free-space boxes (not the
    grid), +inf beyond ``range_max``."""
    x, y, th = pose
    ang = np.linspace(-2 * math.pi / 3, 2 * math.pi / 3, n_beams)
    d = np.arange(1, int(range_max / 0.01) + 1) * 0.01
    ex = x + d[None, :] * np.cos(th + ang)[:, None]
    ey = y + d[None, :] * np.sin(th + ang)[:, None]
    hit = ~_is_free(ex, ey)
    first = np.argmax(hit, axis=1)
    r = np.where(hit.any(axis=1), d[first], np.inf)
    return LaserScan(angle_min=float(ang[0]), angle_max=float(ang[-1]),
                     angle_increment=float(ang[1] - ang[0]), range_min=0.02,
                     range_max=range_max, ranges=r.astype(np.float32))


def _cfg(hyp: int, seed: int = 3) -> AmclConfig:
    return AmclConfig(min_particles=200, max_particles=500, max_beams=30,
                      laser_model_type="likelihood_field_prob", update_min_d_m=0.2,
                      update_min_a_rad=0.2, initial_cov=(0.01, 0.01, 0.001),
                      hypothesis_particles=hyp, hypothesis_random=0.1, seed=seed)


def _drive(am: Amcl, truth_y: float, steps: int = 34) -> list[float]:
    """The robot drives +x from x = 1.5 at ``truth_y``, 0.25 m per update, exact odometry
    (starting at zero); returns the position error after each update."""
    errs = []
    for k in range(steps):
        truth = np.array([1.5 + 0.25 * (k + 1), truth_y, 0.0])
        odom = np.array([0.25 * (k + 1), 0.0, 0.0])
        am.update(odom, [(_scan(truth), (0.0, 0.0, 0.0))])
        e = am.pose_at(odom)
        errs.append(float(math.hypot(e[0] - truth[0], e[1] - truth[1])))
    return errs


def _kidnapped(hyp: int, seed: int = 3) -> tuple[Amcl, list[float]]:
    # the filter believes corridor A, the robot is in B at the same place
    am = Amcl(_cfg(hyp, seed), _grid(), initial_pose=(1.5, 1.25, 0.0))
    am.update(np.zeros(3), [(_scan((1.5, 4.25, 0.0)), (0.0, 0.0, 0.0))])
    return am, _drive(am, 4.25)


@pytest.mark.parametrize("seed", [3, 11])
def test_hypotheses_find_the_look_alike_corridor(seed):
    am, errs = _kidnapped(400, seed)
    assert am.switches >= 1
    # the scans are the same in both corridors until the niche (x 6.5-8) is within 4 m
    # (x >= 2.5): no switch can be justified before; at the end the estimate is right
    assert max(errs[:3]) > 2.9
    assert errs[-1] < 0.3
    assert abs(am.estimate.pose[1] - 4.25) < 0.3


def test_without_hypotheses_the_filter_stays_in_the_wrong_corridor():
    am, errs = _kidnapped(0)
    assert am.switches == 0
    assert min(errs) > 2.5  # 3 m between the corridors' centre lines
    assert abs(am.estimate.pose[1] - 1.25) < 0.3


def test_hypotheses_leave_tracking_untouched():
    on = Amcl(_cfg(400), _grid(), initial_pose=(1.5, 4.25, 0.0))
    off = Amcl(_cfg(0), _grid(), initial_pose=(1.5, 4.25, 0.0))
    for am in (on, off):
        am.update(np.zeros(3), [(_scan((1.5, 4.25, 0.0)), (0.0, 0.0, 0.0))])
    e_on, e_off = _drive(on, 4.25), _drive(off, 4.25)
    assert on.switches == 0 and max(e_on) < 0.2
    np.testing.assert_array_equal(on.particles, off.particles)
    assert e_on == e_off


@pytest.mark.parametrize("field,value", [("hypothesis_particles", -1),
                                         ("hypothesis_updates", 0),
                                         ("hypothesis_ratio", 0.9),
                                         ("hypothesis_temperature", 0.5),
                                         ("hypothesis_random", 1.5)])
def test_hypothesis_fields_are_validated(field, value):
    with pytest.raises(ConfigError, match=field):
        AmclConfig(**{field: value})


def test_hypothesis_keys_are_read_from_an_amcl_parameter_file(tmp_path):
    from depthnav.localization.params import load_amcl_params

    f = tmp_path / "amcl.yaml"
    f.write_text("amcl:\n  ros__parameters:\n    max_particles: 2000\n"
                 "    hypothesis_particles: 1500\n    hypothesis_ratio: 1.2\n"
                 "    hypothesis_updates: 4\n    hypothesis_temperature: 30.0\n"
                 "    hypothesis_random: 0.2\n")
    c = load_amcl_params(f).config
    assert (c.hypothesis_particles, c.hypothesis_ratio, c.hypothesis_updates,
            c.hypothesis_temperature, c.hypothesis_random) == (1500, 1.2, 4, 30.0, 0.2)
    f.write_text("amcl:\n  max_particles: 2000\n  hypothesis_particles: -5\n")
    with pytest.raises(ConfigError, match="hypothesis_particles"):
        load_amcl_params(f)


@pytest.mark.parametrize("share,n_cand", [(0.0, 0), (1.0, 5 * 400)])
def test_hypothesis_refresh_share_edges(share, n_cand):
    # no refresh: the shadow keeps its own 400; all refreshed: the best 400 of 2000 candidates
    am = Amcl(replace(_cfg(400), hypothesis_random=share), _grid(),
              initial_pose=(1.5, 4.25, 0.0))
    for k in range(3):
        am.update(np.array([0.25 * k, 0.0, 0.0]),
                  [(_scan((1.5 + 0.25 * k, 4.25, 0.0)), (0.0, 0.0, 0.0))])
        assert am._hyp.shape == (400, 3) and am._cand.shape == (n_cand, 3)
    assert np.all(np.isfinite(am._hyp))
