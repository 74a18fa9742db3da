"""Where to mount the camera: dead zones and detection heights (thesis ch. 4.5, Table 4.1).

Side view in the floor frame: the camera's optical centre at height ``h`` above the floor,
tilted ``alpha`` toward the floor.  The thesis' formulas use a symmetric vertical field of
view ``theta`` (4.9, 4.10); the ``*_exact`` variants use a :class:`CameraModel`'s real upper and
lower field-of-view edges (pixel edges of the first and last rows, principal point
anywhere).  Lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount

__all__ = [
    "THESIS_TABLE_4_1",
    "MountRecommendation",
    "dead_zone_exact_m",
    "dead_zone_m",
    "floor_reach_m",
    "fov_edges_rad",
    "max_detection_height_exact_m",
    "max_detection_height_m",
    "recommend_mount",
    "thesis_table",
]

#: Table 4.1 of the thesis: (h [m], alpha [deg], l1 [m], d_m [m], h_max [m]), theta_v = 43 deg
THESIS_TABLE_4_1: tuple[tuple[float, float, float, float, float], ...] = (
    (0.4, 0, 0.5, 1.02, 0.60), (0.4, 15, 0.5, 0.54, 0.46), (0.4, 30, 0.5, 0.32, 0.33),
    (0.4, 45, 0.5, 0.17, 0.18), (0.4, 60, 0.5, 0.06, 0.00),
    (0.4, 0, 1.0, 1.02, 0.79), (0.4, 15, 1.0, 0.54, 0.51), (0.4, 30, 1.0, 0.32, 0.25),
    (0.4, 45, 1.0, 0.17, -0.03), (0.4, 60, 1.0, 0.06, -0.40),
    (1.0, 0, 0.5, 2.54, 1.20), (1.0, 15, 0.5, 1.35, 1.06), (1.0, 30, 0.5, 0.80, 0.93),
    (1.0, 45, 0.5, 0.43, 0.78), (1.0, 60, 0.5, 0.15, 0.60),
    (1.0, 0, 1.0, 2.54, 1.39), (1.0, 15, 1.0, 1.35, 1.11), (1.0, 30, 1.0, 0.80, 0.85),
    (1.0, 45, 1.0, 0.43, 0.57), (1.0, 60, 1.0, 0.15, 0.20),
    (1.4, 0, 0.5, 3.55, 1.60), (1.4, 15, 0.5, 1.89, 1.46), (1.4, 30, 0.5, 1.11, 1.33),
    (1.4, 45, 0.5, 0.61, 1.18), (1.4, 60, 0.5, 0.21, 1.00),
    (1.4, 0, 1.0, 3.55, 1.79), (1.4, 15, 1.0, 1.89, 1.51), (1.4, 30, 1.0, 1.11, 1.25),
    (1.4, 45, 1.0, 0.61, 0.97), (1.4, 60, 1.0, 0.21, 0.60),
)

THESIS_FOV_V_RAD = math.radians(43.0)


def dead_zone_m(height_m: float, tilt_rad: float, fov_v_rad: float, h1_m: float = 0.0) -> float:
    """Length of the lower dead zone at height ``h1_m`` (4.9).

    ``d_m = (h - h1) tan(pi/2 - theta/2 - alpha)``:

    the horizontal distance from the camera's foot to where the lower edge of the field of
    view reaches height ``h1_m``; nothing at that height nearer than this is seen.

    Parameters
    ----------
    height_m : float
        Camera height ``h`` above the floor, m.
    tilt_rad : float
        Downward tilt ``alpha`` of the optical axis, rad.
    fov_v_rad : float
        Vertical field of view ``theta``, rad.
    h1_m : float
        Height of the obstacle top, m (0: the floor).
    """
    if h1_m > height_m:
        raise ConfigError(f"h1_m ({h1_m}) must not exceed height_m ({height_m})")
    return (height_m - h1_m) * math.tan(math.pi / 2 - fov_v_rad / 2 - tilt_rad)


def max_detection_height_m(
    height_m: float, tilt_rad: float, fov_v_rad: float, distance_m: float
) -> float:
    """Highest point seen at horizontal distance ``distance_m`` (4.10).

    ``h + sgn(theta/2 - alpha) l1 tan(|theta/2 - alpha|)``.

    Parameters
    ----------
    height_m : float
        Camera height ``h`` above the floor, m.
    tilt_rad : float
        Downward tilt ``alpha`` of the optical axis, rad.
    fov_v_rad : float
        Vertical field of view ``theta``, rad.
    distance_m : float
        Horizontal distance ``l1`` from the camera, m.
    """
    e = fov_v_rad / 2 - tilt_rad
    return height_m + math.copysign(1.0, e) * distance_m * math.tan(abs(e))


def fov_edges_rad(camera: CameraModel) -> tuple[float, float]:
    """Exact angles of the upper and lower field-of-view edges from the optical axis, rad.

    Returns ``(up, down)``, both positive for a principal point inside the image: the rays
    through the top edge of row 0 and the bottom edge of the last row, on the central
    column (distortion honoured).
    """
    u = np.array([camera.cx, camera.cx])
    v = np.array([-0.5, camera.height - 0.5])
    _, yn = camera.normalized_coords(u, v)
    return float(-math.atan(yn[0])), float(math.atan(yn[1]))


def dead_zone_exact_m(camera: CameraModel, mount: SensorMount, h1_m: float = 0.0) -> float:
    """Exact lower dead zone at height ``h1_m`` on the central column, metres (0 when the
    lower edge looks behind the camera's foot).

    Parameters
    ----------
    camera : CameraModel
        Intrinsics (the field-of-view edges of the central column).
    mount : SensorMount
        Height and tilt of the camera.
    h1_m : float
        Height of the obstacle top, m (0: the floor).
    """
    if h1_m > mount.height_m:
        raise ConfigError(f"h1_m ({h1_m}) must not exceed the mount height ({mount.height_m})")
    _, down = fov_edges_rad(camera)
    a = mount.tilt_rad + down
    if a >= math.pi / 2:
        return 0.0
    if a <= 0:
        return math.inf
    return (mount.height_m - h1_m) / math.tan(a)


def max_detection_height_exact_m(
    camera: CameraModel, mount: SensorMount, distance_m: float
) -> float:
    """Exact highest point seen at horizontal distance ``distance_m`` (central column).

    Parameters
    ----------
    camera : CameraModel
        Intrinsics (the field-of-view edges of the central column).
    mount : SensorMount
        Height and tilt of the camera.
    distance_m : float
        Horizontal distance from the camera, m.
    """
    up, _ = fov_edges_rad(camera)
    return mount.height_m + distance_m * math.tan(up - mount.tilt_rad)


def floor_reach_m(camera: CameraModel, mount: SensorMount) -> float:
    """Farthest floor point seen on the central column, metres (inf when the upper edge
    looks at or above the horizon).

    Parameters
    ----------
    camera : CameraModel
        Intrinsics (the upper field-of-view edge of the central column).
    mount : SensorMount
        Height and tilt of the camera.
    """
    up, _ = fov_edges_rad(camera)
    e = mount.tilt_rad - up
    return math.inf if e <= 0 else mount.height_m / math.tan(e)


def thesis_table(
    fov_v_rad: float = THESIS_FOV_V_RAD,
) -> list[tuple[float, float, float, float, float]]:
    """Recompute Table 4.1: rows (h, alpha_deg, l1, d_m, h_max) in the thesis' order."""
    rows = []
    for h, a_deg, l1, _, _ in THESIS_TABLE_4_1:
        a = math.radians(a_deg)
        rows.append((h, a_deg, l1, dead_zone_m(h, a, fov_v_rad),
                     max_detection_height_m(h, a, fov_v_rad, l1)))
    return rows


@dataclass(frozen=True)
class MountRecommendation:
    """Result of :func:`recommend_mount`; ``feasible`` False when nothing met every need."""

    feasible: bool
    mount: SensorMount | None
    dead_zone_floor_m: float
    see_height_from_m: float
    top_at_stop_m: float
    floor_reach_m: float
    tilt_range_rad: tuple[float, float] | None
    binding: str
    explanation: str


def recommend_mount(
    camera: CameraModel,
    robot_height_m: float,
    see_height_m: float,
    at_m: float,
    stop_distance_m: float | None = None,
    height_range_m: tuple[float, float] | None = None,
    min_depth_m: float = 0.5,
    max_depth_m: float = 4.0,
    height_step_m: float = 0.01,
    tilt_step_rad: float = math.radians(0.5),
    tilt_range_rad: tuple[float, float] = (0.0, math.radians(80.0)),
) -> MountRecommendation:
    """Search height and tilt for a requirement and explain the choice.

    Requirements: (1) an obstacle ``see_height_m`` tall is seen at ``at_m`` horizontal
    distance or nearer (the lower field-of-view edge passes below its top by then, and its
    top lies at least ``min_depth_m`` from the camera); (2) the robot's full height
    ``robot_height_m`` is seen at ``stop_distance_m`` (default ``at_m``).  Tilts are searched
    in ``tilt_range_rad`` (default level to 80 deg down).  Among the mounts
    that meet both, the one with the shortest dead zone for that obstacle (the lower edge and
    the minimum depth both count) is chosen, ties (within 5 mm) broken by the farther floor
    reach (up to ``max_depth_m``), then the lower mount.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics of the camera to place.
    robot_height_m : float
        Full height of the robot, m (requirement 2).
    see_height_m : float
        Height of the obstacle to see, m (requirement 1).
    at_m : float
        Horizontal distance at which it must be seen, m.
    stop_distance_m : float or None
        Distance at which the full robot height must be seen, m (None: ``at_m``).
    height_range_m : (float, float)
        Camera heights searched, m.
    min_depth_m, max_depth_m : float
        The sensor's depth range, m.
    height_step_m : float
        Step of the height search, m.
    tilt_step_rad : float
        Step of the tilt search, rad.
    tilt_range_rad : (float, float) or None
        Tilts searched, rad (None: 0 to 80 deg down).
    """
    stop = at_m if stop_distance_m is None else stop_distance_m
    for name, v in (("robot_height_m", robot_height_m), ("at_m", at_m), ("stop_distance_m", stop)):
        if not v > 0:
            raise ConfigError(f"{name} must be > 0, got {v}")
    if not 0 <= see_height_m < robot_height_m:
        raise ConfigError(
            f"see_height_m must be in [0, robot_height_m), got {see_height_m} (robot "
            f"{robot_height_m})"
        )
    lo, hi = height_range_m if height_range_m is not None else (0.1, robot_height_m)
    if not 0 < lo <= hi:
        raise ConfigError(f"height range must satisfy 0 < min <= max, got ({lo}, {hi})")
    up, down = fov_edges_rad(camera)
    hs = np.arange(lo, hi + 1e-9, height_step_m)
    ts = np.arange(tilt_range_rad[0], tilt_range_rad[1] + 1e-9, tilt_step_rad)
    H, T = np.meshgrid(hs, ts, indexing="ij")
    low_edge = T + down
    with np.errstate(divide="ignore", invalid="ignore"):
        see_from = np.where(
            low_edge >= math.pi / 2, 0.0,
            np.where(low_edge > 0, np.maximum(H - see_height_m, 0) / np.tan(low_edge), np.inf),
        )
        see_from = np.where(H <= see_height_m, 0.0, see_from)
        top_at_stop = H + stop * np.tan(up - T)
        depth_top = at_m * np.cos(T) + (H - see_height_m) * np.sin(T)
        reach = np.where(T - up > 0, H / np.tan(T - up), np.inf)
        dead_floor = np.where(low_edge > 0, H / np.tan(np.minimum(low_edge, math.pi / 2)), np.inf)
        # the obstacle's top is only measured where its depth reaches min_depth_m
        depth_limit = (min_depth_m - (H - see_height_m) * np.sin(T)) / np.cos(T)
        see_from = np.maximum(see_from, np.maximum(depth_limit, 0.0))
    ok1 = see_from <= at_m
    ok_depth = depth_top >= min_depth_m
    ok2 = top_at_stop >= robot_height_m
    ok = ok1 & ok2 & ok_depth
    if not ok.any():
        reasons = []
        if not ok1.any():
            reasons.append(f"no mount sees a {see_height_m} m obstacle at {at_m} m")
        if not (ok1 & ok2).any():
            reasons.append(
                f"seeing {see_height_m} m at {at_m} m and the full {robot_height_m} m height "
                f"at {stop} m need a wider vertical field of view "
                f"({math.degrees(up + down):.1f} deg here)"
            )
        return MountRecommendation(False, None, math.inf, math.inf, math.nan, math.nan, None,
                                   "infeasible", "; ".join(reasons) or "infeasible")
    # shortest dead zone for the low obstacle, then the farthest floor reach, then lowest
    dz = np.where(ok, see_from, np.inf)
    cand = ok & (dz <= dz.min() + 0.005)
    score_reach = np.where(cand, np.minimum(reach, max_depth_m), -np.inf)
    cand &= score_reach >= score_reach.max() - 1e-9
    i, j = np.argwhere(cand)[0]
    h_best, t_best = float(H[i, j]), float(T[i, j])
    row_ok = ok[i]
    t_lo, t_hi = float(ts[row_ok].min()), float(ts[row_ok].max())
    binding = []
    if abs(top_at_stop[i, j] - robot_height_m) < 0.05:
        pass
    else:
        binding.append("the minimum depth / lower edge (a steeper tilt gains nothing)")
    if abs(top_at_stop[i, j] - robot_height_m) < 0.05:
        binding.append("seeing the robot's full height at the stopping distance (upper edge)")
    mount = SensorMount(h_best, t_best)
    expl = (
        f"height {h_best:.2f} m, tilt {math.degrees(t_best):.1f} deg: sees {see_height_m:.2f} m "
        f"from {see_from[i, j]:.2f} m, the top at {stop:.2f} m reaches {top_at_stop[i, j]:.2f} m "
        f"(robot {robot_height_m:.2f} m), floor from {dead_floor[i, j]:.2f} m to "
        f"{min(reach[i, j], max_depth_m):.2f} m. At this height tilts "
        f"{math.degrees(t_lo):.1f}..{math.degrees(t_hi):.1f} deg meet the needs: steeper sees "
        f"low obstacles nearer but less far and less high; limited by: {', '.join(binding)}."
    )
    return MountRecommendation(
        True, mount, float(dead_floor[i, j]), float(see_from[i, j]), float(top_at_stop[i, j]),
        float(min(reach[i, j], max_depth_m)), (t_lo, t_hi), "; ".join(binding), expl,
    )
