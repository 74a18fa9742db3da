"""Hypothesis strategies shared by the scan property tests: random pinhole cameras (with or
without plumb_bob distortion) and random mounts (height, tilt, roll)."""

from __future__ import annotations

from hypothesis import strategies as st

from depthnav import CameraModel, SensorMount


@st.composite
def cameras(draw):
    """A small camera: 4-40 x 3-30 pixels, focal lengths 0.3-3 image widths, any principal
    point inside the image, distortion coefficients within +-0.15 or none."""
    w = draw(st.integers(4, 40))
    h = draw(st.integers(3, 30))
    fx = draw(st.floats(0.3 * w, 3.0 * w))
    fy = fx * draw(st.floats(0.9, 1.1))
    cx = draw(st.floats(0.0, w - 1.0))
    cy = draw(st.floats(0.0, h - 1.0))
    dist = draw(st.one_of(st.none(), st.tuples(*[st.floats(-0.15, 0.15)] * 5)))
    return CameraModel(w, h, fx, fy, cx, cy, dist)


#: mounts: 0.1-2.5 m high, tilted -0.4..1.3 rad down, rolled up to 0.3 rad
mounts = st.builds(SensorMount, height_m=st.floats(0.1, 2.5),
                   tilt_rad=st.floats(-0.4, 1.3), roll_rad=st.floats(-0.3, 0.3))
