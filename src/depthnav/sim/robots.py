"""Wheeled robots: presets, kinematics, wheel encoders, IMU and collision checks.

Frames: the robot's ``base_link`` lies on the floor at the centre of its footprint, x forward,
y left, z up.  A pose is ``(x, y, yaw)`` of base_link in the world (``map``) frame, metres and
radians.  The odometry frame ``odom`` coincides with the pose the robot was reset to.

Kinematics: commands ``(v, w)`` (m/s, rad/s) are clipped to the speed limits and reached under
the acceleration limits; the true pose follows the resulting unicycle motion exactly (the
motion-capture reference).  Wheel encoders count the *true* wheel rotation: wheel travel from
the true motion with the true (not nominal) wheel radii and effective track, plus random slip
``N(0, slip_per_m |s| + slip_per_rad |dtheta|)`` (variances) per wheel and step, quantised to
``ticks_per_rev``.  Odometry dead-reckons those ticks with the nominal radius and track, so it
drifts by the systematic errors (wheel diameter, track width) and the slip.  A skid steer's
wheels must skid sideways to turn: its effective track is ``skid_track_factor`` (true) times
the geometric one, and the odometry uses a calibrated ``odom_track_width_m`` that is a few
percent off, and its slip when turning is an order of magnitude larger.

Collision: the footprint polygon against every primitive whose extent reaches between
``ground_clearance_m`` and ``height_m``, and the footprint centre against floor holes; a
colliding step is undone (the robot stays where it was, its speed drops to zero) and reported.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_finite, require_int_range, require_positive
from depthnav.geometry.mount import SensorMount
from depthnav.sim import _raycast_kernels as K  # numba (sim.raycast loads it too)
from depthnav.sim.raycast import kernel_prims
from depthnav.sim.scene import Scene

__all__ = [
    "CameraMountSpec",
    "Collision",
    "ImuSample",
    "IMU_PRESETS",
    "ImuSpec",
    "LaserMountSpec",
    "OdometryErrors",
    "ROBOT_PRESETS",
    "RobotSim",
    "RobotSpec",
    "StepResult",
    "footprint_collisions",
    "imu_preset",
    "robot_preset",
]

GRAVITY = 9.80665


@dataclass(frozen=True)
class CameraMountSpec:
    """Depth camera on the robot: optical centre at base ``(x_m, y_m)``, heading ``yaw_rad``
    relative to the base, and its :class:`SensorMount` (height above the floor, tilt, roll)."""

    x_m: float
    y_m: float
    mount: SensorMount
    yaw_rad: float = 0.0

    def world_pose(self, pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """World ``(x, y, yaw)`` of the camera's floor frame for a robot pose."""
        return _compose(pose, (self.x_m, self.y_m, self.yaw_rad))

    def with_mount(self, mount: SensorMount) -> CameraMountSpec:
        """The same camera mounted at ``mount``."""
        return replace(self, mount=mount)


@dataclass(frozen=True)
class LaserMountSpec:
    """Laser scanner at base ``(x_m, y_m, z_m)`` with heading ``yaw_rad`` relative to the base."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float = 0.0

    def world_pose(self, pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """World ``(x, y, yaw)`` of the laser for a robot ``pose``."""
        return _compose(pose, (self.x_m, self.y_m, self.yaw_rad))


@dataclass(frozen=True)
class OdometryErrors:
    """Systematic and random odometry errors (fractions and slip variances)."""

    wheel_radius_left_frac: float = 0.0
    wheel_radius_right_frac: float = 0.0
    track_frac: float = 0.0
    slip_per_m: float = 0.0  # wheel slip variance per metre of wheel travel, m^2/m
    slip_per_rad: float = 0.0  # wheel slip variance per radian turned, m^2/rad


#: ADIS16448 (the EuRoC MAV dataset's IMU), its published Kalibr figures (imu0/sensor.yaml)
_ADIS16448_GYRO_ND = 1.6968e-04  # gyroscope_noise_density, rad/s/sqrt(Hz)
_ADIS16448_GYRO_RW = 1.9393e-05  # gyroscope_random_walk, rad/s^2/sqrt(Hz) = rad/s/sqrt(s)
_ADIS16448_ACC_ND = 2.0e-3  # accelerometer_noise_density, m/s^2/sqrt(Hz)
#: the IMU driver averages the gyro over this long at rest at start-up (its turn-on bias)
STARTUP_CALIBRATION_S = 10.0


def _calibration_residual(noise_density: float, bias_walk: float, t_s: float) -> float:
    """1-sigma error of a bias taken as the mean of ``t_s`` seconds at rest, against the bias
    at the end of that window: the white noise's ``nd / sqrt(T)`` and the walk's
    ``rw sqrt(T / 3)`` (rad/s)."""
    return math.hypot(noise_density / math.sqrt(t_s), bias_walk * math.sqrt(t_s / 3.0))


@dataclass(frozen=True)
class ImuSpec:
    """IMU noise, Kalibr's model (ethz-asl/kalibr wiki, "IMU Noise Model") on the yaw axis.

    The gyro reads ``w + b + n``: white noise ``n`` of ``gyro_noise_density_radps_sqrt_hz``
    (rad/s/sqrt(Hz); per sample of ``dt`` s its sigma is ``density / sqrt(dt)``) and a bias
    ``b`` that starts at ``gyro_bias_radps`` and random-walks with
    ``gyro_bias_walk_radps_sqrt_s`` (rad/s/sqrt(s), Kalibr's ``gyroscope_random_walk`` in
    rad/s^2/sqrt(Hz)).  The accelerometer reads the specific force plus white noise of
    ``acc_noise_density_mps2_sqrt_hz``, no bias.  The simulator samples once per step;
    ``rate_hz`` is the part's nominal output rate (informative).

    The default is the ADIS16448 of the EuRoC MAV dataset, with ``gyro_bias_radps`` the
    residual a start-up calibration leaves (the driver's mean over
    :data:`STARTUP_CALIBRATION_S` at rest, as ``imu_filter_madgwick``'s users or an IMU
    driver do; the raw turn-on bias does not reach the filter).  :func:`imu_preset` names
    it ``"adis16448"``; ``"poor_gyro"`` is depthnav's earlier default (a bias walk ~26 times
    the ADIS16448's), kept for what-ifs.
    """

    rate_hz: float = 200.0
    gyro_noise_density_radps_sqrt_hz: float = _ADIS16448_GYRO_ND
    gyro_bias_radps: float = _calibration_residual(_ADIS16448_GYRO_ND, _ADIS16448_GYRO_RW,
                                                   STARTUP_CALIBRATION_S)
    gyro_bias_walk_radps_sqrt_s: float = _ADIS16448_GYRO_RW
    acc_noise_density_mps2_sqrt_hz: float = _ADIS16448_ACC_ND

    def __post_init__(self) -> None:
        require_positive("rate_hz", self.rate_hz)
        for n in ("gyro_noise_density_radps_sqrt_hz", "gyro_bias_walk_radps_sqrt_s",
                  "acc_noise_density_mps2_sqrt_hz"):
            require_positive(n, getattr(self, n), allow_zero=True)
        require_finite("gyro_bias_radps", self.gyro_bias_radps)

    def gyro_sample_sigma_radps(self, dt_s: float) -> float:
        """Sigma of the gyro's white noise in one sample over ``dt_s`` s (rad/s)."""
        return self.gyro_noise_density_radps_sqrt_hz / math.sqrt(dt_s)

    def acc_sample_sigma_mps2(self, dt_s: float) -> float:
        """Sigma of the accelerometer's white noise in one sample over ``dt_s`` s (m/s^2)."""
        return self.acc_noise_density_mps2_sqrt_hz / math.sqrt(dt_s)


#: named IMUs: ``adis16448`` (the default, EuRoC's published figures, start-up calibrated)
#: and ``poor_gyro`` (depthnav's former default: 0.002 rad/s and 0.02 m/s^2 per sample at
#: 50 Hz, an initial bias of 0.001 rad/s, a bias walk of 0.0005 rad/s/sqrt(s))
IMU_PRESETS: dict[str, ImuSpec] = {
    "adis16448": ImuSpec(),
    "poor_gyro": ImuSpec(rate_hz=100.0,
                         gyro_noise_density_radps_sqrt_hz=0.002 * math.sqrt(1 / 50.0),
                         gyro_bias_radps=0.001, gyro_bias_walk_radps_sqrt_s=0.0005,
                         acc_noise_density_mps2_sqrt_hz=0.02 * math.sqrt(1 / 50.0)),
}


def imu_preset(name: str) -> ImuSpec:
    """The IMU ``"adis16448"`` (the default) or ``"poor_gyro"`` (see :data:`IMU_PRESETS`)."""
    try:
        return IMU_PRESETS[name]
    except KeyError:
        raise ConfigError(
            f"unknown IMU {name!r}; presets: {', '.join(IMU_PRESETS)}"
        ) from None


@dataclass(frozen=True)
class RobotSpec:
    """A wheeled robot.

    Attributes
    ----------
    name : str
    drive : {"differential", "skid_steer"}
    footprint : tuple of (x, y)
        Convex footprint polygon in base_link, counter-clockwise, metres.
    height_m, ground_clearance_m : float
        Primitives reaching between these heights collide.
    wheel_radius_m, track_width_m : float
        Nominal (what odometry assumes).
    ticks_per_rev : int
    odom_track_width_m : float
        Track the odometry uses (skid steer: the calibrated effective track).
    skid_track_factor : float
        True effective track / geometric track (1 for a differential drive).
    max_v_mps, max_w_radps, acc_v_mps2, acc_w_radps2 : float
    camera : CameraMountSpec
    laser : LaserMountSpec or None
    odometry : OdometryErrors
    imu : ImuSpec
    """

    name: str
    drive: str
    footprint: tuple[tuple[float, float], ...]
    height_m: float
    ground_clearance_m: float
    wheel_radius_m: float
    track_width_m: float
    ticks_per_rev: int
    odom_track_width_m: float
    skid_track_factor: float
    max_v_mps: float
    max_w_radps: float
    acc_v_mps2: float
    acc_w_radps2: float
    camera: CameraMountSpec
    laser: LaserMountSpec | None
    odometry: OdometryErrors = field(default_factory=OdometryErrors)
    imu: ImuSpec = field(default_factory=ImuSpec)

    def __post_init__(self) -> None:
        if self.drive not in ("differential", "skid_steer"):
            raise ConfigError(f"drive must be 'differential' or 'skid_steer', got {self.drive!r}")
        for n in ("height_m", "wheel_radius_m", "track_width_m", "odom_track_width_m",
                  "skid_track_factor", "max_v_mps", "max_w_radps", "acc_v_mps2",
                  "acc_w_radps2"):
            require_positive(n, getattr(self, n))
        require_positive("ground_clearance_m", self.ground_clearance_m, allow_zero=True)
        require_int_range("ticks_per_rev", self.ticks_per_rev, 1)
        fp = np.asarray(self.footprint, dtype=np.float64)
        if fp.ndim != 2 or fp.shape[1] != 2 or fp.shape[0] < 3:
            raise ConfigError(f"footprint must be >= 3 (x, y) points, got shape {fp.shape}")

    @cached_property
    def footprint_array(self) -> np.ndarray:
        """Footprint polygon, (N, 2) float64, base frame."""
        a = np.ascontiguousarray(self.footprint, dtype=np.float64)
        a.setflags(write=False)
        return a

    @cached_property
    def radius_m(self) -> float:
        """Radius of the circle about base_link that encloses the footprint."""
        return float(np.hypot(*self.footprint_array.T).max())

    def to_dict(self) -> dict:
        """Plain-type dict (YAML-friendly), degrees for the camera's tilt and roll."""
        d = asdict(self)
        m = self.camera.mount
        d["camera"]["mount"] = {"height_m": m.height_m, "tilt_deg": round(m.tilt_deg, 9),
                                "roll_deg": round(m.roll_deg, 9)}
        d["footprint"] = [list(p) for p in self.footprint]
        return d


def _octagon(flat_to_flat_m: float) -> tuple[tuple[float, float], ...]:
    r = flat_to_flat_m / 2 / math.cos(math.pi / 8)
    return tuple((round(r * math.cos(math.pi / 8 + k * math.pi / 4), 6),
                  round(r * math.sin(math.pi / 8 + k * math.pi / 4), 6)) for k in range(8))


#: the robots of the thesis (digest section 7)
ROBOT_PRESETS: dict[str, RobotSpec] = {
    "remedi": RobotSpec(
        name="remedi",
        drive="differential",
        footprint=_octagon(0.66),
        height_m=1.5,
        ground_clearance_m=0.025,
        wheel_radius_m=0.1,
        track_width_m=0.5,
        ticks_per_rev=4096,
        odom_track_width_m=0.5,
        skid_track_factor=1.0,
        max_v_mps=0.5,
        max_w_radps=1.0,
        acc_v_mps2=0.5,
        acc_w_radps2=1.5,
        camera=CameraMountSpec(0.1, 0.0, SensorMount.from_degrees(1.25, 30.0)),
        laser=LaserMountSpec(0.25, 0.0, 0.25),
        odometry=OdometryErrors(wheel_radius_left_frac=0.002, wheel_radius_right_frac=-0.001,
                                track_frac=0.005, slip_per_m=2.5e-5, slip_per_rad=1e-5),
    ),
    "skid_steer": RobotSpec(
        name="skid_steer",
        drive="skid_steer",
        footprint=((0.175, 0.175), (-0.175, 0.175), (-0.175, -0.175), (0.175, -0.175)),
        height_m=0.5,
        ground_clearance_m=0.03,
        wheel_radius_m=0.06,
        track_width_m=0.27,
        ticks_per_rev=5760,
        odom_track_width_m=0.27 * 1.5,
        skid_track_factor=1.6,
        max_v_mps=0.4,
        max_w_radps=1.5,
        acc_v_mps2=0.8,
        acc_w_radps2=2.0,
        camera=CameraMountSpec(0.1, 0.0, SensorMount.from_degrees(0.45, 10.0)),
        laser=None,
        odometry=OdometryErrors(wheel_radius_left_frac=0.003, wheel_radius_right_frac=-0.002,
                                track_frac=0.0, slip_per_m=1e-4, slip_per_rad=4e-4),
    ),
}


def robot_preset(name: str) -> RobotSpec:
    """The preset ``"remedi"`` or ``"skid_steer"``."""
    try:
        return ROBOT_PRESETS[name]
    except KeyError:
        raise ConfigError(
            f"unknown robot {name!r}; presets: {', '.join(ROBOT_PRESETS)}"
        ) from None


@dataclass(frozen=True)
class ImuSample:
    """Body-frame gyro z rate (rad/s) and specific force (m/s^2)."""

    gyro_z: float
    acc_x: float
    acc_y: float
    acc_z: float


@dataclass(frozen=True)
class Collision:
    """A footprint contact: part name(s) and the pose that was refused."""

    parts: tuple[str, ...]
    pose: tuple[float, float, float]

    @property
    def objects(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p.split("/")[0] for p in self.parts))


@dataclass(frozen=True)
class StepResult:
    """State after one :meth:`RobotSim.step`."""

    t_s: float
    pose: tuple[float, float, float]
    v_mps: float
    w_radps: float
    ticks: tuple[int, int]
    odom_pose: tuple[float, float, float]
    odom_v_mps: float
    odom_w_radps: float
    imu: ImuSample
    collision: Collision | None


def _compose(a: tuple[float, float, float], b: tuple[float, float, float]
             ) -> tuple[float, float, float]:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def footprint_collisions(scene: Scene, spec: RobotSpec, pose: tuple[float, float, float],
                         candidates: np.ndarray | None = None,
                         prims: np.ndarray | None = None) -> tuple[str, ...]:
    """Part names the footprint at ``pose`` touches: primitives reaching into the robot's
    height band ``(ground_clearance_m, height_m)`` and floor holes under the footprint centre.
    ``scene`` and ``spec`` (the robot) give the geometry; ``candidates`` (primitive indices
    in the band) and ``prims`` (kernel array) may be passed precomputed.
    """

    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    if candidates is None:
        candidates = _band_prims(scene, spec)
    hits_out: list[str] = []
    if len(candidates):
        pk = kernel_prims(scene) if prims is None else prims
        mask = np.zeros(pk.shape[0], dtype=np.bool_)
        if K.collide_kernel(x, y, math.cos(yaw), math.sin(yaw), spec.footprint_array, pk,
                            candidates, spec.radius_m, mask):
            hits_out.extend(scene.primitives[int(i)].name for i in np.flatnonzero(mask))
    for h in scene.holes:
        c, s = math.cos(h.yaw_rad), math.sin(h.yaw_rad)
        lx = c * (x - h.cx_m) + s * (y - h.cy_m)
        ly = -s * (x - h.cx_m) + c * (y - h.cy_m)
        if abs(lx) < h.sx_m / 2 and abs(ly) < h.sy_m / 2:
            hits_out.append(h.name)
    return tuple(hits_out)


def _band_prims(scene: Scene, spec: RobotSpec) -> np.ndarray:
    return np.array(scene.primitives_in_band(spec.ground_clearance_m, spec.height_m),
                    dtype=np.int64)


class RobotSim:
    """Steps a robot through velocity commands; cheap (no rendering) so it can run in a loop.

    Parameters
    ----------
    spec : RobotSpec
    scene : Scene, optional
        For collision checks (None: no collisions).
    pose : (x, y, yaw), optional
        Start pose in the world; default the scene's start pose (or the origin).
    seed : int
        Seed of the encoder-slip and IMU noise.
    noise : bool
        False: exact encoders (still quantised) and a noise-free, bias-free IMU.

    Examples
    --------
    >>> from depthnav.sim import RobotSim, robot_preset
    >>> sim = RobotSim(robot_preset("remedi"), pose=(0.0, 0.0, 0.0))
    >>> for _ in range(100):
    ...     r = sim.step(0.5, 0.0, 0.01)
    >>> round(r.pose[0], 3)  # accelerates at 0.5 m/s^2 for one second
    0.25
    """

    def __init__(self, spec: RobotSpec, scene: Scene | None = None,
                 pose: tuple[float, float, float] | None = None, seed: int = 0,
                 noise: bool = True) -> None:
        self.spec = spec
        self.scene = scene
        self.noise = noise
        self._rng = np.random.default_rng(seed)
        self._cands = _band_prims(scene, spec) if scene is not None else np.zeros(0, np.int64)
        if scene is not None:
            self._prims = kernel_prims(scene)
        e = spec.odometry if noise else OdometryErrors()
        r = spec.wheel_radius_m
        self._r_true = (r * (1 + e.wheel_radius_left_frac), r * (1 + e.wheel_radius_right_frac))
        self._track_true = spec.track_width_m * spec.skid_track_factor * (1 + e.track_frac)
        self._slip = (e.slip_per_m, e.slip_per_rad)
        start = pose if pose is not None else (scene.start if scene is not None else (0, 0, 0))
        self.reset(tuple(float(v) for v in start))  # type: ignore[arg-type]

    def reset(self, pose: tuple[float, float, float]) -> None:
        """Put the robot at ``pose`` at rest; odometry and encoders restart from zero."""
        self.t_s = 0.0
        self.pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        self.v = 0.0
        self.w = 0.0
        self._phi = [0.0, 0.0]  # wheel angles, rad
        self.ticks = (0, 0)
        self.odom_pose = (0.0, 0.0, 0.0)
        imu = self.spec.imu
        self._bias = imu.gyro_bias_radps if self.noise else 0.0
        self.last_collision: Collision | None = None

    def collisions_at(self, pose: tuple[float, float, float]) -> tuple[str, ...]:
        """Parts the footprint would touch at ``pose`` (empty without a scene)."""
        if self.scene is None:
            return ()
        return footprint_collisions(self.scene, self.spec, pose, self._cands, self._prims)

    def step(self, v_cmd: float, w_cmd: float, dt: float) -> StepResult:
        """Advance by ``dt`` seconds under the command ``(v_cmd, w_cmd)`` (m/s, rad/s)."""
        sp = self.spec
        if not dt > 0:
            raise ConfigError(f"dt must be > 0, got {dt}")
        v0, w0 = self.v, self.w
        vc = min(max(float(v_cmd), -sp.max_v_mps), sp.max_v_mps)
        wc = min(max(float(w_cmd), -sp.max_w_radps), sp.max_w_radps)
        dv_max, dw_max = sp.acc_v_mps2 * dt, sp.acc_w_radps2 * dt
        v = v0 + min(max(vc - v0, -dv_max), dv_max)
        w = w0 + min(max(wc - w0, -dw_max), dw_max)
        # true motion with the mean speeds over the step (exact arc)
        vm, wm = (v0 + v) / 2, (w0 + w) / 2
        x, y, th = self.pose
        ds, dth = vm * dt, wm * dt
        if abs(dth) > 1e-12:
            rad = ds / dth
            nx = x + rad * (math.sin(th + dth) - math.sin(th))
            ny = y - rad * (math.cos(th + dth) - math.cos(th))
        else:
            nx = x + ds * math.cos(th + dth / 2)
            ny = y + ds * math.sin(th + dth / 2)
        new_pose = (nx, ny, th + dth)
        collision = None
        if self.scene is not None:
            parts = footprint_collisions(self.scene, sp, new_pose, self._cands, self._prims)
            if parts:
                collision = Collision(parts, new_pose)
                new_pose, v, w, ds, dth = self.pose, 0.0, 0.0, 0.0, 0.0
        self.last_collision = collision
        # wheels
        half = self._track_true / 2
        s_l, s_r = ds - dth * half, ds + dth * half
        if self.noise and (self._slip[0] > 0 or self._slip[1] > 0) and (ds or dth):
            n = self._rng.standard_normal(2)
            s_l += n[0] * math.sqrt(self._slip[0] * abs(s_l) + self._slip[1] * abs(dth))
            s_r += n[1] * math.sqrt(self._slip[0] * abs(s_r) + self._slip[1] * abs(dth))
        self._phi[0] += s_l / self._r_true[0]
        self._phi[1] += s_r / self._r_true[1]
        k = sp.ticks_per_rev / (2 * math.pi)
        ticks = (math.floor(self._phi[0] * k), math.floor(self._phi[1] * k))
        # odometry from the tick increments with nominal figures
        m_per_tick = 2 * math.pi * sp.wheel_radius_m / sp.ticks_per_rev
        ol = (ticks[0] - self.ticks[0]) * m_per_tick
        orr = (ticks[1] - self.ticks[1]) * m_per_tick
        ods, odth = (ol + orr) / 2, (orr - ol) / sp.odom_track_width_m
        ox, oy, oth = self.odom_pose
        self.odom_pose = (ox + ods * math.cos(oth + odth / 2),
                          oy + ods * math.sin(oth + odth / 2), oth + odth)
        self.ticks = ticks
        # IMU
        imu = sp.imu
        if self.noise:
            g = self._rng.standard_normal(4)
            self._bias += imu.gyro_bias_walk_radps_sqrt_s * math.sqrt(dt) * g[0]
            sa = imu.acc_sample_sigma_mps2(dt)
            gyro = w + self._bias + imu.gyro_sample_sigma_radps(dt) * g[1]
            ax = (v - v0) / dt + sa * g[2]
            ay = v * w + sa * g[3]
            az = GRAVITY + sa * float(self._rng.standard_normal())
        else:
            gyro, ax, ay, az = w, (v - v0) / dt, v * w, GRAVITY
        self.pose, self.v, self.w = new_pose, v, w
        self.t_s += dt
        return StepResult(self.t_s, new_pose, v, w, ticks, self.odom_pose, ods / dt, odth / dt,
                          ImuSample(gyro, ax, ay, az), collision)

    # sensor poses -----------------------------------------------------------------
    def camera_pose(self) -> tuple[float, float, float]:
        """World (x, y, yaw) of the depth camera's floor frame at the current pose."""
        return self.spec.camera.world_pose(self.pose)

    def laser_pose(self) -> tuple[float, float, float, float]:
        """World (x, y, z, yaw) of the laser (ConfigError when the robot has none)."""
        if self.spec.laser is None:
            raise ConfigError(f"robot {self.spec.name!r} has no laser")
        x, y, yaw = self.spec.laser.world_pose(self.pose)
        return (x, y, self.spec.laser.z_m, yaw)
