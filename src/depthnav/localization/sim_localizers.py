"""Pose sources for the simulator's navigation loop (the navigator's ``Localizer`` shape:
``pose(t_s) -> (x_m, y_m, yaw_rad)`` in the map frame, ``velocity(t_s) -> (vx, vy, wz)``).

Each wraps a running :class:`depthnav.sim.RobotSim` and reads what a robot would have: the
encoder ticks and odometry, the IMU samples (when it taps the simulator's steps) and its own
sensors rendered on the simulator's scene at their rates.  The map frame is the simulator's
world frame; odometry starts at the start pose's origin (REP 105: ``map -> odom ->
base_link``).  None imports the navigation layer.

* :class:`WheelOdometryLocalizer` - depthnav's wheel odometry from the encoder ticks;
* :class:`FusionLocalizer` - robot_localization's EKF / UKF fusing the odometry twist and
  the IMU's yaw rate (``tap_steps=True`` wraps ``sim.step`` on that instance to see the
  IMU samples; without it, odometry alone); ``model="depthnav"``: depthnav's planar UKF
  that also estimates the gyro bias and the odometry's yaw-rate scale / speed coupling
  (:mod:`depthnav.localization.planar`);
* :class:`AmclLocalizer` - AMCL on a map of the scene, with the laser (``scan``), the
  converted depth scan (``scan2``, the thesis' AMCL2) or both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from depthnav.core.errors import ConfigError
from depthnav.geometry.se2 import between, compose
from depthnav.localization.amcl import Amcl, AmclConfig
from depthnav.localization.fusion import (
    PLANAR_PROCESS_NOISE,
    FilterConfig,
    FusionFilter,
    Measurement,
    SensorConfig,
)
from depthnav.localization.odometry import OdometryConfig, WheelOdometry
from depthnav.localization.planar import PlanarUKF, planar_transfer
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import DepthCamera, DepthCameraConfig, Laser, LaserConfig, rasterize_scene

__all__ = ["LOCALIZER_NAMES", "AmclLocalizer", "FusionLocalizer", "WheelOdometryLocalizer",
           "gmapping_like_map", "localizer_factory"]


class _OdomTracker:
    """Body velocity from successive odometry poses."""

    def __init__(self) -> None:
        self._prev: tuple[float, np.ndarray] | None = None
        self.vel = np.zeros(3)

    def update(self, t_s: float, odom: np.ndarray) -> np.ndarray:
        if self._prev is not None and t_s > self._prev[0]:
            rel = between(self._prev[1], odom)
            self.vel = rel / (t_s - self._prev[0])
        self._prev = (t_s, odom.copy())
        return self.vel


class WheelOdometryLocalizer:
    """Wheel odometry from ``sim.ticks`` (depthnav's own, with covariance), on the start."""

    def __init__(self, sim: Any, start: ArrayLike, cfg: OdometryConfig | None = None) -> None:
        self.sim = sim
        self.start = np.asarray(start, dtype=np.float64).reshape(3)
        self.odometry = WheelOdometry(cfg or OdometryConfig.from_robot(sim.spec))
        self.odometry.update_ticks(sim.t_s, *sim.ticks)

    def pose(self, t_s: float) -> np.ndarray:
        """Read the simulator's ticks at ``t_s`` (s) and return the odometry composed onto
        the start: ``(x_m, y_m, yaw_rad)`` in the map frame."""
        self.odometry.update_ticks(t_s, *self.sim.ticks)
        return compose(self.start, self.odometry.pose())

    def velocity(self, t_s: float) -> np.ndarray:
        """The odometry's last body twist ``(vx_mps, vy_mps, wz_radps)`` (``t_s`` unused)."""
        return self.odometry.velocity()


FUSION_MODELS = ("robot_localization", "depthnav")


class FusionLocalizer:
    """Odometry + gyro fusion over the simulator; the output is composed onto the start pose.

    ``model="robot_localization"``: robot_localization's 15-state ``filter_type`` (ekf /
    ukf) node, odom0 (vx, vy, vyaw from the odometry) and imu0 (yaw rate), two_d_mode.  It
    has no gyro-bias state: with the gyro trusted, the bias' random walk goes straight into
    the heading.

    ``model="depthnav"``: :class:`depthnav.localization.planar.PlanarUKF` with 8 states
    (pose, v, w, gyro bias, odometry yaw-rate scale ``k_w`` and coupling ``k_d``).  Its noise
    model is the robot's spec: the gyro's white noise and bias walk (``spec.imu``), the wheel
    slip variances (``spec.odometry``) turned into the odometry twist's covariance over each
    odometry period, and the encoder quantisation.  ``lateral_acceleration`` also fuses
    the accelerometer's body-y reading as the centripetal ``v w``: a yaw-rate reference
    without a bias, valid on a level floor with a calibrated accelerometer (an offset of
    ``e`` m/s^2 reads as a yaw-rate error ``e / v``; the simulator's accelerometer has none).
    """

    def __init__(self, sim: Any, start: ArrayLike, filter_type: str = "ukf",
                 cfg: FilterConfig | None = None, tap_steps: bool = True,
                 odom_twist_var: tuple[float, float] = (1e-3, 1e-2),
                 gyro_var: float | None = None, model: str = "robot_localization",
                 frequency_hz: float = 30.0, lateral_acceleration: bool = False) -> None:
        if model not in FUSION_MODELS:
            raise ConfigError(f"model must be one of {', '.join(FUSION_MODELS)}, got {model!r}")
        self.sim = sim
        self.model = model
        self.start = np.asarray(start, dtype=np.float64).reshape(3)
        imu = sim.spec.imu
        self._odom = _OdomTracker()
        self._var = odom_twist_var
        self._t_odom = -math.inf
        self._prev_odom: tuple[float, np.ndarray] | None = None
        self.planar: PlanarUKF | None = None
        self.lateral_acceleration = bool(lateral_acceleration) and model == "depthnav"
        # per-sample variances from the IMU's noise densities at the simulator's sample
        # interval (measured between samples; the part's nominal rate before the second)
        self._imu_dt = 1.0 / imu.rate_hz
        self._t_imu: float | None = None
        self._gyro_var_given = gyro_var
        if model == "robot_localization":
            if cfg is None:
                cfg = FilterConfig(filter_type=filter_type, two_d_mode=True,
                                   process_noise_covariance=PLANAR_PROCESS_NOISE, sensors=(
                    SensorConfig("odom0", "odom", tuple(i in (6, 7, 11) for i in range(15))),
                    SensorConfig("imu0", "imu", tuple(i == 11 for i in range(15)))))
            self.filter = FusionFilter(cfg)
            self._period = 1.0 / cfg.frequency_hz
        else:
            self.planar = self._planar_filter(sim.spec)
            self._period = 1.0 / frequency_hz
            self._t_filter: float | None = None
            self._imu_queue: list[tuple[float, float, float | None]] = []
        if tap_steps:
            inner = sim.step

            def step(v_cmd: float, w_cmd: float, dt: float) -> Any:
                r = inner(v_cmd, w_cmd, dt)
                self.imu(r.t_s, r.imu.gyro_z, r.imu.acc_y)
                return r

            sim.step = step  # this instance only: the IMU sample reaches the filter

    @staticmethod
    def _planar_filter(spec: Any) -> PlanarUKF:
        imu = spec.imu
        acc_w = max(spec.acc_w_radps2, 0.1)
        acc_v = max(spec.acc_v_mps2, 0.1)
        # per-second process noise: pose exact given (v, w); v, w change with the robot's
        # accelerations; the bias walks as the IMU's spec; k_w and k_d are constants
        Q = np.diag([1e-6, 1e-6, 1e-8, acc_v ** 2, acc_w ** 2,
                     max(imu.gyro_bias_walk_radps_sqrt_s, 1e-6) ** 2, 1e-10, 1e-10])
        P0 = np.diag([1e-9, 1e-9, 1e-9, 1e-4, 1e-4,
                      max(abs(imu.gyro_bias_radps), 1e-6) ** 2, 0.1 ** 2, 0.02 ** 2])
        return PlanarUKF(Q, P0)

    @property
    def _gyro_var(self) -> float:
        """The gyro sample's variance: the white noise at the sample interval; for
        robot_localization's node plus the (calibrated) initial bias, as a driver's
        ``angular_velocity_covariance`` would state it (rad^2/s^2)."""
        if self._gyro_var_given is not None:
            return self._gyro_var_given
        imu = self.sim.spec.imu
        var = imu.gyro_sample_sigma_radps(self._imu_dt) ** 2
        return var if self.planar is not None else var + imu.gyro_bias_radps ** 2

    @property
    def _acc_var(self) -> float:
        return max(self.sim.spec.imu.acc_sample_sigma_mps2(self._imu_dt), 1e-4) ** 2

    def imu(self, t_s: float, gyro_z_radps: float, acc_y_mps2: float | None = None) -> None:
        """Feed one IMU sample at ``t_s`` (s): ``gyro_z_radps`` the yaw rate (rad/s) and,
        used with ``lateral_acceleration``, ``acc_y_mps2`` the body-y specific force
        (m/s^2)."""
        if self._t_imu is not None and t_s > self._t_imu:
            self._imu_dt = t_s - self._t_imu
        self._t_imu = t_s
        if self.planar is not None:
            self._imu_queue.append((t_s, gyro_z_radps, acc_y_mps2))
            return
        v = np.full(15, np.nan)
        v[11] = gyro_z_radps
        C = np.zeros((15, 15))
        C[11, 11] = self._gyro_var
        self.filter.process(Measurement(t_s, "imu0", v, C))

    def _fuse_imu_until(self, t_s: float) -> None:
        """Fuse the queued IMU samples stamped up to ``t_s`` (in time order)."""
        assert self.planar is not None
        q = self._imu_queue
        k = 0
        while k < len(q) and q[k][0] <= t_s + 1e-12:
            t, g, ay = q[k]
            self._advance(t)
            if ay is not None and self.lateral_acceleration:
                self.planar.update_lateral_acceleration(ay, self._acc_var)
            self.planar.update_gyro(g, self._gyro_var)  # the rate at t
            k += 1
        del q[:k]

    def _advance(self, t_s: float) -> None:
        assert self.planar is not None
        if self._t_filter is None:
            self._t_filter = t_s
        elif t_s > self._t_filter:
            self.planar.predict(t_s - self._t_filter)
            self._t_filter = t_s

    def _odom_twist_cov(self, ds_l: float, ds_r: float, dth: float, dt: float) -> np.ndarray:
        """Covariance of the odometry twist over ``dt`` from the wheel slip model and the
        encoder quantisation (m^2/s^2, rad^2/s^2)."""
        sp = self.sim.spec
        e = sp.odometry
        b = sp.odom_track_width_m
        q = (2 * math.pi * sp.wheel_radius_m / sp.ticks_per_rev) ** 2 / 6.0  # two roundings
        var_l = e.slip_per_m * abs(ds_l) + e.slip_per_rad * abs(dth) + q
        var_r = e.slip_per_m * abs(ds_r) + e.slip_per_rad * abs(dth) + q
        C = np.array([[(var_l + var_r) / 4, (var_r - var_l) / (2 * b)],
                      [(var_r - var_l) / (2 * b), (var_l + var_r) / (b * b)]])
        return C / (dt * dt)

    def _odometry(self, t_s: float) -> None:
        if t_s - self._t_odom < self._period - 1e-9:
            return
        self._t_odom = t_s
        odom = np.asarray(self.sim.odom_pose, dtype=np.float64)
        vel = self._odom.update(t_s, odom)
        if self.planar is not None:
            prev, self._prev_odom = self._prev_odom, (t_s, odom.copy())
            if prev is None or t_s <= prev[0]:
                return
            dt = t_s - prev[0]
            rel = between(prev[1], odom)
            ds, dth = float(math.hypot(rel[0], rel[1])) * (1 if rel[0] >= 0 else -1), \
                float(rel[2])
            half = self.sim.spec.odom_track_width_m / 2
            # the twist is the mean over (t - dt, t): fuse it at the middle, after the IMU
            # samples up to there (the later ones wait in the queue)
            t_mid = t_s - dt / 2
            self._fuse_imu_until(t_mid)
            self._advance(t_mid)
            # the slip variance grows with the wheel travel and the turn: take them from the
            # filter's prediction, not from the measurement (variances that follow the
            # measured turn weight the under-reported turns more and bias k_w low)
            x = self.planar.x
            ps, pth = float(x[3]) * dt, float(x[4]) * dt
            self.planar.update_odometry(ds / dt, dth / dt,
                                        self._odom_twist_cov(ps - pth * half, ps + pth * half,
                                                             pth, dt))
            return
        v = np.full(15, np.nan)
        v[6], v[7], v[11] = vel[0], vel[1], vel[2]
        C = np.zeros((15, 15))
        C[6, 6] = C[7, 7] = self._var[0]
        C[11, 11] = self._var[1]
        self.filter.process(Measurement(t_s, "odom0", v, C))

    def pose(self, t_s: float) -> np.ndarray:
        """The filtered pose at ``t_s`` (s) composed onto the start: ``(x_m, y_m, yaw_rad)``
        in the map frame (the odometry up to ``t_s`` fused first)."""
        self._odometry(t_s)
        if self.planar is not None:
            # the filter runs half an odometry period behind: IMU samples newer than that
            # wait for the next odometry twist; the output is the state moved on to t_s
            self._fuse_imu_until(t_s - self._period / 2)
            x = self.planar.x
            lag = t_s - (self._t_filter if self._t_filter is not None else t_s)
            if lag > 0:
                x = planar_transfer(x, lag)[0]
            return compose(self.start, x[:3].copy())
        out = self.filter.output(max(t_s, self.filter.t_s or t_s))
        return compose(self.start, out.pose_2d)

    def velocity(self, t_s: float) -> np.ndarray:
        """The filter's body velocity ``(vx_mps, vy_mps, wz_radps)`` (``t_s`` unused)."""
        if self.planar is not None:
            return np.array([self.planar.x[3], 0.0, self.planar.x[4]])
        x = self.filter.filter.x
        return np.array([x[6], x[7], x[11]])


class AmclLocalizer:
    """AMCL in the loop: every ``1 / scan_rate_hz`` s the sources in ``sources`` (``"scan"``
    the laser, ``"scan2"`` the converted depth scan) are rendered at the true pose and fed
    with ``sim.odom_pose``; ``pose(t)`` is ``T_map_odom ⊕ odom(t)``.

    ``grid`` is the map AMCL knows (an OccupancyGrid; e.g. ``laser_plane_map`` of the scene
    or a map_server map the scene was extruded from).
    """

    def __init__(self, sim: Any, start: ArrayLike, grid: Any, cfg: AmclConfig | None = None,
                 sources: Sequence[str] = ("scan",), scan_rate_hz: float = 10.0,
                 noise: bool = True, seed: int = 0, global_localization: bool = False
                 ) -> None:
        self.sim = sim
        self.start = np.asarray(start, dtype=np.float64).reshape(3)
        if not sources or any(s not in ("scan", "scan2") for s in sources):
            raise ConfigError(f"sources must be 'scan' and / or 'scan2', got {list(sources)!r}")
        if "scan" in sources and sim.spec.laser is None:
            raise ConfigError(f"robot {sim.spec.name!r} has no laser; use sources=('scan2',)")
        if not scan_rate_hz > 0:
            raise ConfigError(f"scan_rate_hz must be > 0, got {scan_rate_hz!r}")
        self.amcl = Amcl(cfg or AmclConfig(), grid, initial_pose=self.start,
                         global_localization=global_localization)
        self.sources = tuple(sources)
        self.period_s = 1.0 / scan_rate_hz
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self._t_last = -math.inf
        self._odom = _OdomTracker()
        self._laser = self._camera = self._converter = None
        if "scan" in sources:

            self._laser = Laser(sim.scene, LaserConfig())
        if "scan2" in sources:

            cam_cfg = DepthCameraConfig()
            self._camera = DepthCamera(sim.scene, cam_cfg)
            self._converter = DepthToScan(cam_cfg.camera, ScanConfig(
                range_min_m=0.45, range_max_m=5.0, obstacle_height_max_m=sim.spec.height_m),
                sim.spec.camera.mount)

    def _odom_pose(self) -> np.ndarray:
        return compose(self.start, np.asarray(self.sim.odom_pose, dtype=np.float64))

    def _scans(self) -> list[tuple[Any, tuple[float, float, float]]]:
        sim, spec = self.sim, self.sim.spec
        out = []
        if self._laser is not None:
            lx, ly, lz, lyaw = sim.laser_pose()
            scan = self._laser.scan(lx, ly, lz, lyaw, noise=self.noise, rng=self.rng)
            out.append((scan, (spec.laser.x_m, spec.laser.y_m, spec.laser.yaw_rad)))
        if self._camera is not None and self._converter is not None:
            cx, cy, cyaw = sim.camera_pose()
            depth = self._camera.render(spec.camera.mount, cx, cy, cyaw, noise=self.noise,
                                        rng=self.rng)
            scan2 = self._converter.convert(depth)
            out.append((scan2, (spec.camera.x_m, spec.camera.y_m, spec.camera.yaw_rad)))
        return out

    def pose(self, t_s: float) -> np.ndarray:
        """AMCL's pose at ``t_s`` (s): ``T_map_odom`` composed with the current odometry,
        ``(x_m, y_m, yaw_rad)`` in the map frame; the filter updates when a scan is due."""
        odo = self._odom_pose()
        self._odom.update(t_s, odo)
        if t_s - self._t_last >= self.period_s - 1e-9:
            self._t_last = t_s
            self.amcl.update(odo, self._scans(), t_s)
        return self.amcl.pose_at(odo)

    def velocity(self, t_s: float) -> np.ndarray:
        """The odometry's body velocity ``(vx_mps, vy_mps, wz_radps)`` (``t_s`` unused)."""
        return self._odom.vel.copy()

    @property
    def jumps(self) -> list[Any]:
        return self.amcl.jumps.events


#: names accepted by :func:`localizer_factory` (the navigator's ``--localizer`` values
#: beyond ``ground_truth``, which stays nav's own)
LOCALIZER_NAMES = ("odometry", "ekf", "ukf", "ukf_dn", "amcl", "amcl2")


def gmapping_like_map(scene: Any, spec: Any, resolution_m: float = 0.05) -> Any:
    """The map AMCL gets in the simulator: the scene cut at the laser's height (the robot's
    whole height band without a laser), as a gmapping map of the laser would be.

    Parameters
    ----------
    scene : Scene
        The simulator's scene.
    spec : RobotSpec
        The robot (its laser's height, else its clearance and height), m.
    resolution_m : float
        Cell size, m.
    """

    if spec.laser is not None:
        return rasterize_scene(scene, resolution_m, spec.laser.z_m, spec.laser.z_m)
    return rasterize_scene(scene, resolution_m, spec.ground_clearance_m, spec.height_m)


def localizer_factory(name: str, grid: Any = None, amcl: AmclConfig | None = None,
                      seed: int = 0) -> Any:
    """A ``(sim, start) -> localizer`` callable, the shape of
    ``run_navigation(..., localizer=...)``: ``odometry``, ``ekf`` / ``ukf`` (odometry + IMU,
    tapping ``sim.step``), ``ukf_dn`` (depthnav's planar UKF on the same inputs), ``amcl``
    (laser, thesis preset with depthnav's motion noise) or ``amcl2`` (converted depth
    scan).  ``grid``: AMCL's map (default
    :func:`gmapping_like_map` of the simulator's scene).

    Parameters
    ----------
    name : str
        One of :data:`LOCALIZER_NAMES`.
    grid : OccupancyGrid, optional
        AMCL's map.
    amcl : AmclConfig, optional
        AMCL's configuration (default ``AmclConfig.depthnav(seed=seed)``).
    seed : int
        Seed of AMCL's random draws and of the rendered sensor noise.

    Raises
    ------
    ConfigError
        ``name`` unknown.
    """
    if name not in LOCALIZER_NAMES:
        raise ConfigError(f"localizer must be one of {', '.join(LOCALIZER_NAMES)}, got {name!r}")

    def make(sim: Any, start: Sequence[float]) -> Any:
        if name == "odometry":
            return WheelOdometryLocalizer(sim, start)
        if name in ("ekf", "ukf"):
            return FusionLocalizer(sim, start, name, tap_steps=True)
        if name == "ukf_dn":
            return FusionLocalizer(sim, start, tap_steps=True, model="depthnav")
        g = grid if grid is not None else gmapping_like_map(sim.scene, sim.spec)
        cfg = amcl or AmclConfig.depthnav(seed=seed)
        return AmclLocalizer(sim, start, g, cfg, ("scan",) if name == "amcl" else ("scan2",),
                             10.0 if name == "amcl" else 5.0, seed=seed)

    return make
