"""What a run produced: :class:`NavRunResult` (trajectory, scans, plans, outcome, report).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from depthnav.apps.navigation.config import (
    NavRunConfig,
)
from depthnav.nav.config import (
    NavConfig,
)
from depthnav.nav.navigator import NavOutcome


@dataclass
class NavRunResult:
    """What a run produced (see :func:`run_navigation`)."""

    config: NavRunConfig
    nav_config: NavConfig
    outcome: NavOutcome
    sim_time_s: float
    wall_time_s: float
    trajectory: np.ndarray  # (T, 6) t, x, y, yaw, v, w (ground truth, physics rate)
    estimated: np.ndarray  # (T, 4) t, x, y, yaw (the pose the navigator used)
    commands: np.ndarray  # (T, 3) t, v, w after the filter
    plans: list[tuple[float, np.ndarray]]
    events: list[tuple[float, str]]
    collisions: list[tuple[float, str, tuple[float, float, float]]]
    clearance_m: dict[str, float]
    plan_clearance_m: dict[str, float]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    static_map: Any
    global_costmap: Any
    local_costmap: Any
    scene: Any
    robot: Any
    laser_scans: list[tuple[float, Any]] = field(default_factory=list)
    depth_scans: list[tuple[float, Any]] = field(default_factory=list)
    depth_frames: list[tuple[float, np.ndarray]] = field(default_factory=list)
    odom: list[tuple] = field(default_factory=list)
    imu: list[tuple] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    loop_wall_time_s: float = math.nan
    scan_poses: dict[str, list[tuple[float, ...]]] = field(default_factory=dict)

    def scan_points(self, topic: str, every: int = 1) -> np.ndarray:
        """World (x, y) of the returns of every ``every``-th scan of ``topic`` ("scan" laser,
        "scan2" converted depth), placed with the pose the costmaps used, (P, 2)."""
        scans = self.laser_scans if topic == "scan" else self.depth_scans
        poses = self.scan_poses.get(topic, [])
        pts = []
        for (_, sc), pose in list(zip(scans, poses, strict=False))[::every]:
            r = np.asarray(sc.ranges, float)
            a = sc.angles() + pose[3]
            ok = np.isfinite(r)
            pts.append(np.column_stack([pose[0] + r[ok] * np.cos(a[ok]),
                                        pose[1] + r[ok] * np.sin(a[ok])]))
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    @property
    def reached(self) -> bool:
        return self.outcome.reached

    @property
    def collided(self) -> bool:
        return bool(self.collisions)

    @property
    def path_length_m(self) -> float:
        d = np.diff(self.trajectory[:, 1:3], axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())

    @property
    def real_time_factor(self) -> float:
        """Simulated over wall time of the whole run (setup and analysis included)."""
        return self.sim_time_s / max(self.wall_time_s, 1e-9)

    @property
    def loop_real_time_factor(self) -> float:
        """Simulated over wall time of the closed loop alone (sensors to robot)."""
        return self.sim_time_s / max(self.loop_wall_time_s, 1e-9)

    @property
    def min_clearance_m(self) -> float:
        return min(self.clearance_m.values()) if self.clearance_m else math.inf

    def report(self) -> dict[str, Any]:
        """Plain-type summary (YAML-friendly)."""
        final = self.trajectory[-1, 1:4]
        objs = sorted({name.split("/")[0] for _, name, _ in self.collisions})
        return {
            "scene": self.scene.name, "robot": self.robot.name,
            "sensors": self.config.sensors, "seed": self.config.seed,
            "pose_source": self.config.pose_source,
            "start": [round(float(v), 4) for v in self.start],
            "goal": [round(float(v), 4) for v in self.goal],
            "outcome": self.outcome.status, "reason": self.outcome.reason,
            "recoveries": list(self.outcome.recoveries),
            "time_s": round(self.sim_time_s, 3),
            "path_length_m": round(self.path_length_m, 3),
            "final_pose": [round(float(v), 4) for v in final],
            "goal_distance_m": round(float(math.hypot(final[0] - self.goal[0],
                                                      final[1] - self.goal[1])), 4),
            "collisions": len(self.collisions), "collided_with": objs,
            "min_clearance_m": {k: round(v, 4) for k, v in self.clearance_m.items()},
            "plan_clearance_m": {k: round(v, 4) for k, v in self.plan_clearance_m.items()},
            "wall_time_s": round(self.wall_time_s, 3),
            "real_time_factor": round(self.real_time_factor, 2),
            "loop_real_time_factor": round(self.loop_real_time_factor, 2),
            "timings_ms_per_call": {k: round(v, 3) for k, v in self.timings.items()},
        }
