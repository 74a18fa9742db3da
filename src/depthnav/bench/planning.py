"""``depthnav bench planners``: maps, inflation, local costmap updates and global planners,
side by side with scikit-image (``graph.MCP_Geometric`` / ``route_through_array``) and
``pyastar2d`` on the same cost grids.

Cases on Nav2's planner benchmark map ``maps/nav2/100by100_20`` (2000 x 2000 cells at
0.05 m, 20 % obstacles):

* load the map (map_server semantics);
* inflate the whole grid (static layer + inflation layer, Nav2 defaults 0.55 m / 10 and
  the thesis' 0.8 m / 3.0, square footprint +-0.28 m);
* Dijkstra (global_planner, quadratic potential): the full navigation function plus the
  gradient path between far corners; and the usual early-exit plan;
* A* (8-connected) between the far corners;
* the alternatives on the same per-cell costs (global_planner's cost model; impassable
  cells excluded): pyastar2d 4- and 8-connected (its weights must be >= 1: costs / 50),
  MCP_Geometric full costs + traceback, route_through_array;
* a 6 x 6 m rolling local costmap update with two scans (a 720-beam 270 deg laser and
  a 640-beam 58 deg converted depth scan, ray cast on the map), obstacle + inflation;
* footprint costs of a DWA cycle's rollouts (3 x 20 samples x 68 poses).

Medians and 10th percentiles (ms) are printed; the optional packages are imported here
only, and skipped with a note when absent.  Timings are wall-clock on a shared machine.
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.bench._load import BusyProcesses

__all__ = ["add_arguments", "run", "ray_cast_scan"]

DEFAULT_MAP = "maps/nav2/100by100_20.yaml"
SQUARE = ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--map", type=Path, default=None,
                   help=f"map YAML (default: ../shared/data/{DEFAULT_MAP})")
    p.add_argument("--repeats", type=int, default=15, help="timed runs per fast case (15)")
    p.add_argument("--slow-repeats", type=int, default=3,
                   help="timed runs per slow alternative (3)")
    p.add_argument("--no-alternatives", action="store_true",
                   help="skip scikit-image and pyastar2d")
    p.add_argument("--output", type=Path, default=None,
                   help="also write the table as Markdown to this file")


def _default_map() -> Path:
    here = Path(__file__).resolve()
    for up in here.parents:
        cand = up.parent / "shared" / "data" / DEFAULT_MAP
        if cand.is_file():
            return cand
    return Path("../shared/data") / DEFAULT_MAP


def _time(fn: Callable[..., object], repeats: int, warmup: int = 1) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t
    return out * 1e3


def _time_round_robin(fns: dict[str, Callable[[], object]], repeats: int,
                      warmup: int = 1) -> dict[str, np.ndarray]:
    """Time several cases in turns (a, b, c, a, b, c, ...): they share the load."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    out = {k: np.empty(repeats) for k in fns}
    for i in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            out[k][i] = time.perf_counter() - t
    return {k: v * 1e3 for k, v in out.items()}


def _ratio(mine: np.ndarray, theirs: np.ndarray, name: str) -> str:
    """Median time ratio (ours / theirs, same rounds) and the speed-up."""
    r = float(np.median(mine) / np.median(theirs))
    return f"; time ratio {r:.2f} vs {name} ({1 / r:.1f}x its speed)"


def ray_cast_scan(blocked: np.ndarray, geometry, pose: tuple[float, float, float],
                  angle_min: float, angle_max: float, n: int, range_max: float):
    """A LaserScan of a boolean occupancy grid (nearest hit per beam, 1/4-cell steps).

    Parameters
    ----------
    blocked : numpy.ndarray
        (rows, cols) bool, true where a cell is an obstacle (row = y index).
    geometry
        The grid's geometry (``resolution_m``, ``world_to_cell``, ``in_bounds``).
    pose : tuple of float
        The laser's pose ``(x, y, yaw)`` in the map frame, m and rad.
    angle_min, angle_max : float
        First and last beam angle relative to the laser's heading, rad.
    n : int
        Number of beams.
    range_max : float
        Maximum range, m; beams without a hit read inf.

    Returns
    -------
    LaserScan
        float32 ranges, m (``range_min`` 0.05 m).
    """
    from depthnav.core.laserscan import LaserScan

    a = pose[2] + np.linspace(angle_min, angle_max, n)
    step = geometry.resolution_m * 0.25
    r = np.arange(1, int(range_max / step) + 1) * step
    x = pose[0] + np.cos(a)[:, None] * r[None, :]
    y = pose[1] + np.sin(a)[:, None] * r[None, :]
    ix, iy = geometry.world_to_cell(x, y)
    ok = geometry.in_bounds(ix, iy)
    hit = np.zeros(x.shape, bool)
    hit[ok] = blocked[iy[ok], ix[ok]]
    first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    ranges = np.where(first >= 0, r[np.maximum(first, 0)], np.inf).astype(np.float32)
    inc = (angle_max - angle_min) / (n - 1)
    return LaserScan(angle_min, angle_max, inc, 0.05, range_max, ranges)


def _row(name: str, ms: np.ndarray | None, note: str = "") -> tuple[str, str, str, str]:
    if ms is None:
        return (name, "-", "-", note)
    return (name, f"{np.median(ms):.2f}", f"{np.percentile(ms, 10):.2f}", note)


def run(args: argparse.Namespace) -> int:
    """Run the planners bench with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures (and writes the table to ``--output`` if given).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When the benchmark map is not found.
    """
    from depthnav.core.errors import InputError
    from depthnav.io.map_server import load_map
    from depthnav.nav.costmap import (
        CostmapConfig,
        FootprintCostChecker,
        InflationLayerConfig,
        LayeredCostmap,
        ObservationSource,
        ObstacleLayer,
        ObstacleLayerConfig,
        make_costmap,
    )
    from depthnav.nav.costmap.inflation_layer import InflationLayer
    from depthnav.nav.planners import GlobalPlannerConfig, make_planner

    map_path = args.map or _default_map()
    if not Path(map_path).is_file():
        raise InputError(f"benchmark map {map_path} not found (pass --map)")
    reps = max(1, int(args.repeats))
    slow = max(1, int(args.slow_repeats))
    rows: list[tuple[str, str, str, str]] = []

    grid = load_map(map_path)
    rows.append(_row(f"load map {grid.width} x {grid.height}",
                     _time(lambda: load_map(map_path), max(1, reps // 3))))

    # -- inflation of the whole grid -------------------------------------------------
    costmaps = {}
    for label, radius, k in (("Nav2 defaults 0.55 m, k 10", 0.55, 10.0),
                             ("thesis 0.8 m, k 3", 0.8, 3.0)):
        cfg = CostmapConfig(footprint=SQUARE, footprint_padding_m=0.0)
        lc = make_costmap(cfg, grid, inflation=InflationLayerConfig(radius, k))
        lc.update_map((1.0, 1.0, 0.0))
        costmaps[label] = lc
        infl = lc.layers_of(InflationLayer)[0]
        cm = lc.costmap
        static_costs = lc.layers[0].costs  # type: ignore[attr-defined]  # the static layer

        def inflate_once(cm=cm, infl=infl, static_costs=static_costs) -> None:
            cm.data[...] = static_costs
            infl.update_costs(cm, (0, 0, cm.size_x, cm.size_y))

        rows.append(_row(f"inflate whole grid ({label})", _time(inflate_once, reps),
                         "static copy + inflation layer"))
        rows.append(_row(f"global costmap full update ({label})",
                         _time(lambda lc=lc: (lc.request_full_update(),
                                              lc.update_map((1.0, 1.0, 0.0))), reps)))
    lc = costmaps["Nav2 defaults 0.55 m, k 10"]
    cm = lc.costmap

    # -- far corners -------------------------------------------------------------------
    pcfg = GlobalPlannerConfig()
    lut = pcfg.cost_lut()
    passable = lut[cm.data] < pcfg.lethal_cost
    passable[0, :] = passable[-1, :] = passable[:, 0] = passable[:, -1] = False
    cells = np.argwhere(passable)
    a = cells[np.argmin(cells.sum(axis=1))]
    b = cells[np.argmax(cells.sum(axis=1))]
    sx, sy = map(float, cm.cell_to_world(a[1], a[0]))
    ex, ey = map(float, cm.cell_to_world(b[1], b[0]))
    start, goal = (sx, sy, 0.0), (ex, ey, 0.0)

    # the concrete planners (their last_visited and full_potential are not in the protocol)
    dij: Any = make_planner("dijkstra", pcfg)
    ast: Any = make_planner("astar", pcfg)
    ast4: Any = make_planner("astar", GlobalPlannerConfig(connectivity=4))
    p_dij = dij.plan(cm, start, goal)
    n_dij = dij.last_visited
    p8 = ast.plan(cm, start, goal)
    n8 = ast.last_visited
    p4 = ast4.plan(cm, start, goal)
    n4 = ast4.last_visited
    # the planners and pyastar2d run round-robin so that they share the machine's load
    group: dict[str, Callable[[], object]] = {
        "dij_full": lambda: dij.plan(cm, start, goal, full_potential=True),
        "dij": lambda: dij.plan(cm, start, goal),
        "a8": lambda: ast.plan(cm, start, goal),
        "a4": lambda: ast4.plan(cm, start, goal),
    }
    notes = {
        "dij_full": ("Dijkstra full potential + gradient path", "global_planner, quadratic"),
        "dij": ("Dijkstra plan (stops at the goal)",
                f"path {p_dij.length_m:.1f} m, {n_dij} cell updates"),
        "a8": ("A* far corners (8-connected)",
               f"path {p8.length_m:.1f} m, {n8} expansions"),
        "a4": ("A* far corners (4-connected)",
               f"path {p4.length_m:.1f} m (staircase), {n4} expansions"),
    }
    w = np.where(passable, lut[cm.data] / pcfg.neutral_cost, np.inf).astype(np.float32)
    sa, sb = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
    have_pyastar = False
    if not args.no_alternatives:
        try:
            import pyastar2d

            have_pyastar = True
            group["py4"] = lambda: pyastar2d.astar_path(w, sa, sb, allow_diagonal=False)
            group["py8"] = lambda: pyastar2d.astar_path(w, sa, sb, allow_diagonal=True)
            notes["py4"] = ("pyastar2d 4-connected", "")
            notes["py8"] = ("pyastar2d 8-connected", "diagonal step = one cell's weight")
        except ImportError:
            pass
    times = _time_round_robin(group, reps)
    if have_pyastar:
        notes["a4"] = (notes["a4"][0], notes["a4"][1] + _ratio(times["a4"], times["py4"],
                                                               "pyastar2d 4"))
        notes["a8"] = (notes["a8"][0], notes["a8"][1] + _ratio(times["a8"], times["py8"],
                                                               "pyastar2d 8"))
    for key, ms in times.items():
        rows.append(_row(notes[key][0], ms, notes[key][1]))
    if have_pyastar:  # the same A* / pyastar2d rounds again beside one busy process
        with BusyProcesses(1):
            busy = _time_round_robin({k: group[k] for k in ("a8", "py8", "a4", "py4")}, reps)
        for mine, theirs, name in (("a8", "py8", "pyastar2d 8"), ("a4", "py4", "pyastar2d 4")):
            rows.append(_row(f"beside a busy process: {notes[mine][0]}", busy[mine],
                             _ratio(busy[mine], busy[theirs], name).lstrip("; ")))
            rows.append(_row(f"beside a busy process: {notes[theirs][0]}", busy[theirs]))
    astar_cost = p8.cost
    if not args.no_alternatives and not have_pyastar:
        rows.append(_row("pyastar2d", None, "not installed (pip install pyastar2d)"))

    # -- scikit-image on the same costs ---------------------------------------------------
    if not args.no_alternatives:
        try:
            from skimage.graph import MCP_Geometric, route_through_array

            wm = np.where(np.isfinite(w), w, -1.0)

            def mcp() -> None:
                m = MCP_Geometric(wm, fully_connected=True)
                m.find_costs([sa])
                m.traceback(sb)

            def mcp_ends() -> None:
                m = MCP_Geometric(wm, fully_connected=True)
                m.find_costs([sa], [sb])
                m.traceback(sb)

            _, rcost = route_through_array(wm, sa, sb, fully_connected=True, geometric=True)
            sk = _time_round_robin({
                "mcp": mcp, "mcp_ends": mcp_ends,
                "route": lambda: route_through_array(wm, sa, sb, fully_connected=True,
                                                     geometric=True),
                "dij_full": lambda: dij.plan(cm, start, goal, full_potential=True),
            }, slow, warmup=0)
            rows.append(_row("skimage MCP_Geometric full costs + traceback", sk["mcp"],
                             "Dijkstra full potential in the same rounds:"
                             f" {np.median(sk['dij_full']):.1f} ms"))
            rows.append(_row("skimage MCP_Geometric stop at goal", sk["mcp_ends"]))
            rows.append(_row("skimage route_through_array", sk["route"],
                             f"cost {rcost * pcfg.neutral_cost:.0f} vs A* {astar_cost:.0f}"))
        except ImportError:
            rows.append(_row("scikit-image graph", None, "not installed (pip install "
                                                          "scikit-image)"))

    # -- local costmap with two scans -----------------------------------------------------
    blocked = grid.occupied_mask()
    robot = (float(start[0]) + 20.0, float(start[1]) + 20.0, 0.6)
    laser = ray_cast_scan(blocked, grid.geometry, (robot[0] + 0.2, robot[1], robot[2]),
                          -3 * math.pi / 4, 3 * math.pi / 4, 720, 10.0)
    depth = ray_cast_scan(blocked, grid.geometry, (robot[0] + 0.1, robot[1], robot[2]),
                          -0.5, 0.5, 640, 5.0)
    srcs = (ObservationSource("scan", clearing=True, obstacle_range_m=2.5, raytrace_range_m=3.0),
            ObservationSource("scan2", clearing=True, obstacle_range_m=2.5, raytrace_range_m=3.0,
                              inf_is_valid=True))
    local_cfg = CostmapConfig(rolling_window=True, width_m=6.0, height_m=6.0, resolution_m=0.05,
                              footprint=SQUARE, footprint_padding_m=0.0, update_frequency_hz=4.0)
    olay = ObstacleLayer(ObstacleLayerConfig(observation_sources=srcs))
    local = LayeredCostmap(local_cfg, [olay, InflationLayer(InflationLayerConfig(0.8, 3.0))])
    tick = [0]

    def local_update() -> None:
        tick[0] += 1
        dx = 0.01 * (tick[0] % 50)
        olay.add_scan("scan", laser, (robot[0] + 0.2, robot[1], 0.3, robot[2]))
        olay.add_scan("scan2", depth, (robot[0] + 0.1, robot[1], 0.6, robot[2]))
        local.update_map((robot[0] + dx, robot[1], robot[2]))

    rows.append(_row("local costmap update, 2 scans (720 + 640 beams)",
                     _time(local_update, reps * 10, warmup=5),
                     "6 x 6 m rolling, obstacle + inflation"))
    chk = FootprintCostChecker(local.footprint, local.costmap.resolution_m)
    rng = np.random.default_rng(0)
    poses = np.column_stack([robot[0] + rng.uniform(-1, 1, 60 * 68),
                             robot[1] + rng.uniform(-1, 1, 60 * 68),
                             rng.uniform(-math.pi, math.pi, 60 * 68)])
    rows.append(_row("footprint costs of 60 x 68 rollout poses",
                     _time(lambda: chk.costs(local.costmap, poses), reps * 10, warmup=3),
                     "for DWA (3 x 20 samples, 1.7 s / 0.025 s)"))

    # -- report ---------------------------------------------------------------------------
    machine = (f"{platform.platform()}, {platform.processor() or platform.machine()}, "
               f"python {platform.python_version()}, numpy {np.__version__}")
    try:
        import numba

        machine += f", numba {numba.__version__}"
    except ImportError:  # pragma: no cover
        pass
    head = ("case", "median ms", "p10 ms", "note")
    width = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    lines = [f"map {map_path} ({grid.width} x {grid.height} cells at {grid.resolution_m:g} m)",
             f"machine: {machine}",
             "  ".join(h.ljust(width[i]) for i, h in enumerate(head))]
    lines += ["  ".join(c.ljust(width[i]) for i, c in enumerate(r)) for r in rows]
    print("\n".join(lines))
    if args.output is not None:
        from depthnav.io.atomic import atomic_write_text

        md = [f"Map `{Path(map_path).name}` ({grid.width} x {grid.height} cells at "
              f"{grid.resolution_m:g} m); machine: {machine}.", "",
              "| " + " | ".join(head) + " |", "|" + "---|" * 4]
        md += ["| " + " | ".join(r) + " |" for r in rows]
        atomic_write_text(args.output, "\n".join(md) + "\n")
    return 0
