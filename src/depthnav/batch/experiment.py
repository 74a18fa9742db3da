"""Navigation experiments over seeds and parameter sweeps on the batch engine.

Every (sweep point, sensor set, seed) is one independent simulator run
(:func:`depthnav.apps.experiment.run_experiment` with one seed); the engine runs them serially
or on Dask workers and they are put back in the serial order, so
:func:`depthnav.apps.experiment.summarize` gives the serial run's rows (the wall-clock column
``sim / real time`` aside: it measures the machine).  A worker returns a small
:class:`RunRecord` (the fields the summary reads), not the run's maps and scans.

Sweep parameters are :class:`~depthnav.apps.navigation.NavRunConfig` fields (``camera_rate_hz``,
``start_jitter_m`` ...) or dotted move_base parameter paths merged over the experiment's
overrides (``costmap_common.inflation_radius``).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from depthnav.core.errors import ConfigError

__all__ = ["RunRecord", "SweepPoint", "parse_sweep", "run_experiment_grid"]

SweepPoint = tuple[tuple[str, Any], ...]

#: NavRunConfig fields an experiment sets itself (per seed / sensor set)
_FIXED = {"goal", "scene", "robot", "start", "sensors", "seed", "overrides"}


@dataclass(frozen=True)
class RunRecord:
    """What :func:`~depthnav.apps.experiment.summarize` needs of one run (picklable, small)."""

    sensors: str
    seed: int
    point: SweepPoint
    reached: bool
    collisions: tuple[tuple[float, str, tuple[float, float, float]], ...]
    clearance_m: dict[str, float]
    plan_clearance_m: dict[str, float]
    sim_time_s: float
    path_length_m: float
    real_time_factor: float
    status: str
    reason: str

    @property
    def collided(self) -> bool:
        """True when the robot touched anything."""
        return bool(self.collisions)


def parse_sweep(specs: Sequence[str]) -> list[tuple[str, list[Any]]]:
    """``["param=v1,v2", ...]`` -> ``[(param, [v1, v2]), ...]`` (values read as YAML scalars).

    Raises
    ------
    ConfigError
        Malformed item, unknown or fixed parameter, repeated parameter.
    """
    import yaml

    from depthnav.apps.navigation import NavRunConfig  # lazy: worker-side, keeps the driver light

    fields = {f.name for f in dataclasses.fields(NavRunConfig)} - _FIXED
    out: list[tuple[str, list[Any]]] = []
    for s in specs:
        key, sep, vals = s.partition("=")
        key = key.strip()
        if not sep or not key or not vals.strip():
            raise ConfigError(f"--sweep must read param=v1,v2,..., got {s!r}")
        if "." not in key and key not in fields:
            raise ConfigError(f"--sweep: unknown parameter {key!r}; a run parameter "
                              f"({', '.join(sorted(fields))}) or a dotted move_base path "
                              "(costmap_common.inflation_radius)")
        if any(k == key for k, _ in out):
            raise ConfigError(f"--sweep: parameter {key!r} given twice")
        try:
            values = [yaml.safe_load(v.strip()) for v in vals.split(",")]
        except yaml.YAMLError as err:
            raise ConfigError(f"--sweep {key}: unreadable value in {vals!r}") from err
        out.append((key, values))
    return out


def _run_kwargs(name: str, point: SweepPoint) -> dict[str, Any]:
    from depthnav.apps.experiment import EXPERIMENTS  # lazy: worker-side, keeps the driver light

    kw: dict[str, Any] = {}
    overrides = copy.deepcopy(EXPERIMENTS[name].overrides)
    for key, value in point:
        if "." in key:
            node = overrides
            *parents, leaf = key.split(".")
            for p in parents:
                node = node.setdefault(p, {})
                if not isinstance(node, dict):
                    raise ConfigError(f"--sweep {key}: {p} is not a parameter group")
            node[leaf] = value
        else:
            kw[key] = value
    if overrides != EXPERIMENTS[name].overrides:
        kw["overrides"] = overrides
    return kw


def run_one(name: str, sensors: str, seed: int, point: SweepPoint) -> RunRecord:
    """One simulator run of experiment ``name`` (on a worker); its :class:`RunRecord`."""
    from depthnav.apps.experiment import run_experiment  # lazy: worker-side, keeps the driver light

    r = run_experiment(name, [seed], sensors=[sensors], **_run_kwargs(name, point))[sensors][0]
    return RunRecord(
        sensors=sensors, seed=int(seed), point=point, reached=bool(r.reached),
        collisions=tuple((float(t), str(n), (float(p[0]), float(p[1]), float(p[2])))
                         for t, n, p in r.collisions),
        clearance_m=dict(r.clearance_m), plan_clearance_m=dict(r.plan_clearance_m),
        sim_time_s=float(r.sim_time_s), path_length_m=float(r.path_length_m),
        real_time_factor=float(r.real_time_factor), status=str(r.outcome.status),
        reason=str(r.outcome.reason))


def run_experiment_grid(name: str, seeds: Sequence[int], sensors: Sequence[str] | None,
                        sweep: Sequence[tuple[str, Sequence[Any]]], engine: Any,
                        progress: Callable[[RunRecord], None] | None = None
                        ) -> list[tuple[SweepPoint, dict[str, list[RunRecord]]]]:
    """Every sweep point x sensor set x seed of experiment ``name`` on ``engine``.

    Parameters
    ----------
    name : str
        A key of :data:`~depthnav.apps.experiment.EXPERIMENTS`.
    seeds : sequence of int
        The random seeds, one run per seed, sensor set and sweep point.
    sensors : sequence of str or None
        The sensor sets; None: the experiment's own.
    sweep : sequence of (str, sequence)
        Run parameters and the values to try for each (:func:`parse_sweep`); ``[]``: the
        experiment as defined.
    engine : Engine
        Serial or Dask (entered); the runs go through :meth:`Engine.map_unordered`.
    progress : callable, optional
        Called with each :class:`RunRecord` as its run finishes (completion order).

    Returns, per sweep point (the Cartesian product of ``sweep``, in order), the records by
    sensor set in seed order: what :func:`~depthnav.apps.experiment.run_experiment` gives for
    that point, reduced to :class:`RunRecord`.

    Raises
    ------
    ConfigError
        Unknown experiment or parameter (checked before any run starts).
    Exception
        A run's own error, re-raised here (from a worker too).
    """
    from depthnav.apps.experiment import EXPERIMENTS  # lazy: worker-side, keeps the driver light
    from depthnav.apps.navigation import NavRunConfig  # lazy: worker-side, keeps the driver light

    if name not in EXPERIMENTS:
        raise ConfigError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    spec = EXPERIMENTS[name]
    sets = list(sensors or spec.sensors)
    keys = [k for k, _ in sweep]
    points: list[SweepPoint] = [tuple(zip(keys, vals, strict=True))
                                for vals in itertools.product(*(v for _, v in sweep))]
    for p in points:  # a bad value fails here, before anything runs
        kw = _run_kwargs(name, p)
        try:
            NavRunConfig(goal=spec.goal, **{k: v for k, v in kw.items() if k != "overrides"})
        except ConfigError:
            raise
        except (TypeError, ValueError) as err:
            raise ConfigError(f"--sweep {dict(p)}: {err}") from err
    calls = [(name, s, int(seed), p) for p in points for s in sets for seed in seeds]
    records: list[RunRecord | None] = [None] * len(calls)
    for i, rec, failure in engine.map_unordered(run_one, calls, label=f"depthnav-exp-{name}"):
        if failure is not None:
            raise failure
        records[i] = rec
        if progress is not None:
            progress(rec)
    out = []
    k = 0
    for p in points:
        by_set: dict[str, list[RunRecord]] = {}
        for s in sets:
            by_set[s] = []
            for _ in seeds:
                rec = records[k]
                assert rec is not None
                by_set[s].append(rec)
                k += 1
        out.append((p, by_set))
    return out
