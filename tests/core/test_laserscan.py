import math

import numpy as np
import pytest

from depthnav import LaserScan
from depthnav.core.validate import require_int_range, require_range


def _scan():
    return LaserScan(angle_min=-0.5, angle_max=0.5, angle_increment=0.25, range_min=0.4,
                     range_max=5.0, ranges=[1.0, np.nan, np.inf, -np.inf, 2.0], frame_id="f",
                     stamp=7)


def test_angles_points_and_dict_round_trip():
    s = _scan()
    np.testing.assert_allclose(s.angles(), [-0.5, -0.25, 0.0, 0.25, 0.5])
    pts = s.to_points()
    np.testing.assert_allclose(pts, [[math.cos(-0.5), math.sin(-0.5)],
                                     [2 * math.cos(0.5), 2 * math.sin(0.5)]])
    d = s.to_dict()
    assert d["ranges"] == [1.0, None, "inf", "-inf", 2.0]
    back = LaserScan.from_dict(d)
    np.testing.assert_array_equal(back.ranges, s.ranges)
    assert (back.frame_id, back.stamp, back.angle_increment) == ("f", 7, 0.25)


def test_ranges_must_be_1d():
    with pytest.raises(ValueError, match="1-D"):
        LaserScan(0, 1, 1, 0, 1, ranges=np.zeros((2, 2)))


def test_validate_helpers_messages():
    with pytest.raises(ValueError, match=r"x must be in \[0, 1\], got 2"):
        require_range("x", 2, 0, 1)
    with pytest.raises(ValueError, match="n must be an integer"):
        require_int_range("n", 1.5, 0)
    assert require_int_range("n", 3.0, 0) == 3
