"""The thesis' navigation experiments, repeated over seeds in the simulator.

* ``table`` (fig. 6.11-6.12): ReMeDi in ``table_room`` from the origin to (4.0, 0.3), past the
  table whose top lies above the laser plane.  The map is the laser-plane map (what gmapping
  builds: table legs only); the costmaps use the thesis' configuration (footprint +-0.28 m,
  inflation 0.8 m) with the Kinect scan in its own obstacle layer (preset ``remedi_layers``).
  Expected: with the laser alone the plan runs under the table top and the robot hits it;
  with laser + depth the robot goes around and reaches the goal without a collision.
* ``door`` (fig. 6.12, right): from one room to the other through the door of
  ``two_rooms_door`` with inflation_radius 0.6 m (the thesis' door test).
* ``hospital`` (fig. 6.13): point 1 -> point 2 through the door in ``hospital``.

Each seed draws the sensor noise, the odometry slip and a start-pose jitter (sigma 5 cm,
3 deg).  :func:`run_experiment` returns per-run records and a summary per sensor set;
:func:`format_table` prints it.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from depthnav.apps.navigation import NavRunConfig, NavRunResult, run_navigation
from depthnav.core.errors import ConfigError
from depthnav.sim import load_scene

__all__ = [
    "EXPERIMENTS",
    "ExperimentSpec",
    "ExperimentSummary",
    "format_table",
    "run_experiment",
    "summarize",
]


@dataclass(frozen=True)
class ExperimentSpec:
    """A repeated navigation task (scene frame, m / rad)."""

    name: str
    scene: str
    goal: tuple[float, ...]
    start: tuple[float, float, float] | None = None
    robot: str = "remedi"
    preset: str = "remedi_layers"
    footprint: str = "config"
    overrides: dict[str, Any] = field(default_factory=dict)
    sensors: tuple[str, ...] = ("laser", "laser+depth")
    focus: str = "table"
    time_limit_s: float = 120.0
    description: str = ""


EXPERIMENTS: dict[str, ExperimentSpec] = {
    "table": ExperimentSpec(
        "table", "table_room", goal=(4.0, 0.3), start=(0.0, 0.0, 0.0), focus="table",
        description="thesis fig. 6.11-6.12: planning past a table whose top the laser misses"),
    "door": ExperimentSpec(
        "door", "two_rooms_door", goal=(6.0, 1.9, 0.0), start=(1.0, 2.0, 0.0), focus="door",
        overrides={"costmap_common": {"inflation_radius": 0.6}},
        description="thesis fig. 6.12: a goal in the other room, through the door "
                    "(inflation_radius 0.6 m)"),
    "hospital": ExperimentSpec(
        "hospital", "hospital", goal=(9.0, 4.2, math.pi / 2), start=(2.5, 3.5, -math.pi / 2),
        focus="bed", time_limit_s=180.0,
        description="thesis fig. 6.13: point 1 (training room) -> point 2 (examination room, "
                    "before the bed) through both doors and the corridor"),
}


@dataclass(frozen=True)
class ExperimentSummary:
    """One sensor set's outcome over the seeds."""

    sensors: str
    runs: int
    reached: int
    collided: int
    collided_with: tuple[str, ...]
    clearance_median_m: float
    clearance_min_m: float
    plan_clearance_median_m: float
    time_median_s: float
    path_median_m: float
    rtf_median: float


def _scene_points(spec: ExperimentSpec) -> tuple[tuple[float, float, float] | None,
                                                 tuple[float, ...]]:
    """Start / goal of an experiment; scenes may name them (``points:`` in the scene)."""

    try:
        scene = load_scene(spec.scene)
    except Exception as err:  # noqa: BLE001 - SceneError / missing file
        raise ConfigError(f"experiment {spec.name!r} needs the scene {spec.scene!r}: "
                          f"{err}") from err
    pts = getattr(scene, "points", None) or {}
    start = spec.start
    goal = spec.goal
    if isinstance(pts, dict):
        if spec.name == "hospital" and "point_1" in pts and "point_2" in pts:
            p1, p2 = pts["point_1"], pts["point_2"]
            start = (float(p1[0]), float(p1[1]), float(p1[2]) if len(p1) > 2 else 0.0)
            goal = (float(p2[0]), float(p2[1]))
        elif "goal" in pts and spec.name != "table":
            goal = tuple(float(v) for v in pts["goal"])
    return start, goal


def run_experiment(name: str, seeds: Sequence[int] = range(10), *,
                   sensors: Sequence[str] | None = None,
                   progress: Callable[[str, int, NavRunResult], None] | None = None,
                   **run_overrides: Any) -> dict[str, list[NavRunResult]]:
    """Run experiment ``name`` for every sensor set and seed; results by sensor set.

    Parameters
    ----------
    name : str
        A key of :data:`EXPERIMENTS`.
    seeds : sequence of int
        The random seeds, one run per seed and sensor set (start jitter 5 cm, 3 deg).
    sensors : sequence of str, optional
        The sensor sets to run (keys of ``SENSOR_TOPICS``); None: the experiment's own.
    progress : callable, optional
        Called after every run with the sensor set, the seed and the run's result.
    **run_overrides
        :class:`NavRunConfig` fields that replace the experiment's.

    Raises
    ------
    ConfigError
        ``name`` is not a known experiment.
    """
    if name not in EXPERIMENTS:
        raise ConfigError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    spec = EXPERIMENTS[name]
    start, goal = _scene_points(spec)
    out: dict[str, list[NavRunResult]] = {}
    for s in sensors or spec.sensors:
        out[s] = []
        for seed in seeds:
            kw: dict[str, Any] = dict(
                goal=goal, scene=spec.scene, robot=spec.robot, start=start, sensors=s,
                seed=int(seed), start_jitter_m=0.05, start_jitter_rad=math.radians(3.0),
                preset=spec.preset, footprint=spec.footprint, overrides=spec.overrides,
                time_limit_s=spec.time_limit_s)
            kw.update(run_overrides)
            r = run_navigation(NavRunConfig(**kw))
            out[s].append(r)
            if progress is not None:
                progress(s, int(seed), r)
    return out


def _median(v: list[float]) -> float:
    v = [x for x in v if math.isfinite(x)]
    return statistics.median(v) if v else math.nan


def summarize(results: Mapping[str, Sequence[Any]], focus: str) -> list[ExperimentSummary]:
    """Per sensor set: goals reached, runs with a collision, clearance to ``focus``.

    ``results`` maps a sensor set to its runs (:func:`run_experiment`'s output).  A run is
    a :class:`NavRunResult` or anything with its ``reached``, ``collisions``,
    ``clearance_m`` and ``plan_clearance_m`` (``depthnav.batch``'s run records)."""
    rows = []
    for s, runs in results.items():
        clear = [r.clearance_m.get(focus, math.inf) for r in runs]
        plan = [r.plan_clearance_m.get(focus, math.inf) for r in runs]
        objs = sorted({name.split("/")[0] for r in runs for _, name, _ in r.collisions})
        rows.append(ExperimentSummary(
            sensors=s, runs=len(runs), reached=sum(r.reached for r in runs),
            collided=sum(r.collided for r in runs), collided_with=tuple(objs),
            clearance_median_m=_median(clear), clearance_min_m=min(clear) if clear else math.nan,
            plan_clearance_median_m=_median(plan),
            time_median_s=_median([r.sim_time_s for r in runs]),
            path_median_m=_median([r.path_length_m for r in runs]),
            rtf_median=_median([r.real_time_factor for r in runs])))
    return rows


def format_table(rows: Sequence[ExperimentSummary], focus: str) -> str:
    """A plain-text (Markdown) table of :func:`summarize` ``rows``, one line per sensor set;
    ``focus`` is the object named in the clearance column headers."""
    head = (f"| sensors | runs | goal reached | runs with a collision | min clearance to "
            f"{focus} [m] (median / worst) | plan clearance to {focus} [m] (median) | "
            f"time [s] (median) | path [m] (median) | sim / real time |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        hit = f"{r.collided}" + (f" ({', '.join(r.collided_with)})" if r.collided else "")
        lines.append(
            f"| {r.sensors} | {r.runs} | {r.reached}/{r.runs} | {hit} | "
            f"{r.clearance_median_m:.2f} / {r.clearance_min_m:.2f} | "
            f"{r.plan_clearance_median_m:.2f} | {r.time_median_s:.1f} | {r.path_median_m:.2f} | "
            f"{r.rtf_median:.0f}x |")
    return "\n".join(lines)
