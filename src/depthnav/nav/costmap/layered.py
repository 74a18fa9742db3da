"""LayeredCostmap (costmap_2d ``LayeredCostmap`` + ``Costmap2DROS`` parameters).

The master :class:`Costmap2D` is rebuilt each update from the layers in order:
``update_bounds`` of every layer (union of the windows they change), reset of that cell
window in the master, then ``update_costs`` of every layer inside it.  A global costmap
takes the static map's geometry (cells, resolution, origin and its yaw); a rolling
window (``rolling_window``) is ``width x height`` metres, axis aligned, and re-centred on
the robot every update, its layers keeping the cells that stay inside.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.grid import GridGeometry, OccupancyGrid
from depthnav.core.validate import require_finite, require_int_range, require_positive
from depthnav.nav.costmap.cliff_layer import CliffLayer, CliffLayerConfig
from depthnav.nav.costmap.costmap2d import FREE_SPACE, NO_INFORMATION, Bounds, Costmap2D
from depthnav.nav.costmap.inflation_layer import InflationLayer, InflationLayerConfig
from depthnav.nav.costmap.layer import CellWindow, CostmapLayer, Pose2D
from depthnav.nav.costmap.obstacle_layer import (
    ObservationSource,
    ObstacleLayer,
    ObstacleLayerConfig,
    StaleSource,
)
from depthnav.nav.costmap.static_layer import StaticLayer, StaticLayerConfig
from depthnav.nav.footprint import Footprint, parse_footprint

__all__ = ["LAYER_TYPES", "CostmapConfig", "LayeredCostmap", "PluginSpec", "make_costmap"]


#: costmap plugin ``type`` -> the layer kind depthnav builds for it
LAYER_TYPES = {
    "costmap_2d::StaticLayer": "static",
    "costmap_2d::ObstacleLayer": "obstacle",
    "costmap_2d::VoxelLayer": "obstacle",
    "costmap_2d::InflationLayer": "inflation",
    "nav2_costmap_2d::StaticLayer": "static",
    "nav2_costmap_2d::ObstacleLayer": "obstacle",
    "nav2_costmap_2d::VoxelLayer": "obstacle",
    "nav2_costmap_2d::InflationLayer": "inflation",
    "depthnav::CliffLayer": "cliff",
}


@dataclass(frozen=True)
class PluginSpec:
    """A costmap plugin: its namespace ``name`` and ``type`` (e.g. costmap_2d::StaticLayer)."""

    name: str
    type: str

    def __post_init__(self) -> None:
        if self.type not in LAYER_TYPES:
            raise ConfigError(f"plugin {self.name}: unknown type {self.type!r}; "
                              f"known: {', '.join(LAYER_TYPES)}")

    @property
    def kind(self) -> str:
        """``static`` / ``obstacle`` / ``inflation`` / ``cliff``."""
        return LAYER_TYPES[self.type]


_COSTMAP_RENAMES = {
    "update_frequency": "update_frequency_hz", "publish_frequency": "publish_frequency_hz",
    "width": "width_m", "height": "height_m", "resolution": "resolution_m",
    "origin_x": "origin_x_m", "origin_y": "origin_y_m", "robot_radius": "robot_radius_m",
    "footprint_padding": "footprint_padding_m", "transform_tolerance": "transform_tolerance_s",
}


@renamed_fields(_COSTMAP_RENAMES)
@dataclass(frozen=True)
class CostmapConfig:
    """One costmap's parameters, validated (Costmap2DROS and its plugins; metres, Hz, s).

    The one class for the concept: :func:`depthnav.nav.config.load_nav_config` reads the ROS
    file's names (``update_frequency``, ``width`` ...) into these unit-suffixed fields, and the
    old names are accepted as deprecated aliases (``CostmapConfig(width=6.0)`` warns).

    global_frame, robot_base_frame : str
    update_frequency_hz, publish_frequency_hz : float, Hz (>= 0)
    rolling_window : bool
    width_m, height_m : float, m (> 0) -- used when rolling or without a static map
    resolution_m : float, m (> 0)
    origin_x_m, origin_y_m : float, m -- of a fixed costmap without a static map
    track_unknown_space : bool -- master default NO_INFORMATION instead of FREE
    footprint : [[x, y], ...] or "[[x, y], ...]" or None (>= 3 points)
    robot_radius_m : float, m -- used when footprint is None
    footprint_padding_m : float, m
    transform_tolerance_s : float, s (informational; costmap_2d's default 0.3)
    name : str -- the namespace (``global_costmap`` ...)
    plugins : tuple of PluginSpec -- layers in update order
    inflation_radius_m, cost_scaling_factor, inflate_unknown -- the inflation plugin's
    sources : tuple of ObservationSource -- the obstacle plugins' sources
    lethal_cost_threshold, unknown_cost_value, trinary_costmap, track_unknown_static --
        the static plugin's (``track_unknown_static`` is its ``track_unknown_space``)
    """

    global_frame: str = "map"
    robot_base_frame: str = "base_link"
    update_frequency_hz: float = 5.0
    publish_frequency_hz: float = 0.0
    rolling_window: bool = False
    width_m: float = 10.0
    height_m: float = 10.0
    resolution_m: float = 0.05
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    track_unknown_space: bool = False
    footprint: tuple[tuple[float, float], ...] | None = None
    robot_radius_m: float = 0.46
    footprint_padding_m: float = 0.01
    transform_tolerance_s: float = 0.3
    name: str = ""
    plugins: tuple[PluginSpec, ...] = ()
    inflation_radius_m: float = 0.55
    cost_scaling_factor: float = 10.0
    inflate_unknown: bool = False
    sources: tuple[ObservationSource, ...] = ()
    lethal_cost_threshold: int = 100
    unknown_cost_value: int = -1
    trinary_costmap: bool = True
    track_unknown_static: bool = True

    def __post_init__(self) -> None:
        for f in ("update_frequency_hz", "publish_frequency_hz", "transform_tolerance_s",
                  "inflation_radius_m", "cost_scaling_factor"):
            object.__setattr__(self, f, require_positive(f, getattr(self, f), allow_zero=True))
        for f in ("width_m", "height_m", "resolution_m"):
            object.__setattr__(self, f, require_positive(f, getattr(self, f)))
        for f in ("origin_x_m", "origin_y_m"):
            object.__setattr__(self, f, require_finite(f, getattr(self, f)))
        object.__setattr__(self, "footprint", parse_footprint(self.footprint))
        object.__setattr__(self, "plugins", tuple(self.plugins))
        object.__setattr__(self, "sources", tuple(self.sources))
        require_int_range("lethal_cost_threshold", self.lethal_cost_threshold, 0)
        # validated (negative radius, padding) by Footprint
        self.make_footprint()

    def make_footprint(self) -> Footprint:
        """The :class:`Footprint` of ``footprint`` / ``robot_radius_m`` and
        ``footprint_padding_m``.
        """
        return Footprint(self.footprint, self.robot_radius_m, self.footprint_padding_m)

    @property
    def size_cells(self) -> tuple[int, int]:
        """(size_x, size_y) of a rolling / map-less costmap."""
        return (int(round(self.width_m / self.resolution_m)),
                int(round(self.height_m / self.resolution_m)))

    def plugin(self, kind: str) -> PluginSpec | None:
        """The first plugin of ``kind`` (``static`` / ``obstacle`` / ``inflation`` / ``cliff``)."""
        return next((p for p in self.plugins if p.kind == kind), None)

    def source(self, topic: str) -> ObservationSource | None:
        """The observation source reading ``topic``."""
        return next((s for s in self.sources if s.topic == topic), None)


class LayeredCostmap:
    """A master costmap composed from layers in order.

    Parameters
    ----------
    config : CostmapConfig
    layers : sequence of CostmapLayer
        In update order (costmap_2d ``plugins``): usually static, obstacle, cliff, inflation.
    map_geometry : GridGeometry, optional
        Geometry of a non-rolling costmap; default: the first StaticLayer's map, else
        ``width x height`` at ``(origin_x, origin_y)``.
    """

    def __init__(self, config: CostmapConfig, layers: Sequence[CostmapLayer] = (),
                 map_geometry: GridGeometry | None = None) -> None:
        self.config = config
        self.layers: list[CostmapLayer] = []
        self.footprint = config.make_footprint()
        default = NO_INFORMATION if config.track_unknown_space else FREE_SPACE
        nx, ny = config.size_cells
        if config.rolling_window:
            geom = GridGeometry(nx, ny, config.resolution_m, -nx * config.resolution_m / 2,
                                -ny * config.resolution_m / 2, 0.0)
        elif map_geometry is not None:
            geom = map_geometry
        else:
            static = next((ly for ly in layers if isinstance(ly, StaticLayer)), None)
            geom = (static.grid.geometry if static is not None else
                    GridGeometry(nx, ny, config.resolution_m, config.origin_x_m, config.origin_y_m))
        self.costmap = Costmap2D.from_geometry(geom, default)
        self._initialised = False
        self.last_window: CellWindow = (0, 0, 0, 0)
        self.updates = 0
        for layer in layers:
            self.add_layer(layer)

    # -- composition ------------------------------------------------------------------
    def add_layer(self, layer: CostmapLayer) -> None:
        """Append ``layer`` (a :class:`CostmapLayer`; ConfigError when its name is taken)."""
        if not isinstance(layer, CostmapLayer):
            raise ConfigError(f"{layer!r} does not implement the CostmapLayer protocol")
        if any(ly.name == layer.name for ly in self.layers):
            raise ConfigError(f"a layer named {layer.name!r} is already in the costmap")
        if isinstance(layer, InflationLayer):
            layer.set_inscribed_radius(self.footprint.inscribed_radius_m)
        layer.match_size(self.costmap)
        self.layers.append(layer)

    def layer(self, name: str) -> CostmapLayer:
        """The layer called ``name`` (ConfigError when there is none)."""
        for ly in self.layers:
            if ly.name == name:
                return ly
        known = ", ".join(ly.name for ly in self.layers) or "none"
        raise ConfigError(f"no costmap layer named {name!r} (layers: {known})")

    def layers_of(self, kind: type) -> list:
        """The layers that are instances of ``kind``."""
        return [ly for ly in self.layers if isinstance(ly, kind)]

    @property
    def obstacle_layers(self) -> list[ObstacleLayer]:
        return self.layers_of(ObstacleLayer)

    @property
    def is_rolling(self) -> bool:
        return self.config.rolling_window

    @property
    def inscribed_radius_m(self) -> float:
        return self.footprint.inscribed_radius_m

    @property
    def circumscribed_radius_m(self) -> float:
        return self.footprint.circumscribed_radius_m

    def set_footprint(self, footprint: Footprint) -> None:
        """Use ``footprint``: the inflation layers take its inscribed radius."""
        self.footprint = footprint
        for ly in self.layers_of(InflationLayer):
            ly.set_inscribed_radius(footprint.inscribed_radius_m)

    # -- update -----------------------------------------------------------------------
    def update_map(self, robot_pose: Pose2D) -> CellWindow:
        """One costmap update at the robot pose (world frame); returns the cell window."""
        x, y, yaw = (float(v) for v in robot_pose)
        cm = self.costmap
        if self.is_rolling:
            cm.update_origin(x - cm.geometry.size_x_m / 2.0, y - cm.geometry.size_y_m / 2.0)
            for ly in self.layers:
                ly.match_size(cm)
        fp_world = self.footprint.transformed(x, y, yaw)
        bounds = Bounds.empty()
        for ly in self.layers:
            if hasattr(ly, "set_footprint"):
                ly.set_footprint(fp_world)
            bounds = ly.update_bounds((x, y, yaw), bounds)
        if not self._initialised:
            window = (0, 0, cm.size_x, cm.size_y)
            self._initialised = True
        else:
            window = cm.world_bounds_to_cells(bounds)
        if window[2] > window[0] and window[3] > window[1]:
            cm.reset(window)
            for ly in self.layers:
                if ly.enabled:
                    ly.update_costs(cm, window)
        self.last_window = window
        self.updates += 1
        return window

    def request_full_update(self) -> None:
        """Make the next :meth:`update_map` rebuild the whole master (e.g. after a layer's
        cells were changed from outside the update cycle)."""
        self._initialised = False

    def reset_layers(self) -> None:
        """Reset the master and every layer (Nav2 ``resetLayers``); the next update is full."""
        self.costmap.reset()
        for ly in self.layers:
            ly.reset()
        self._initialised = False

    def clear_obstacles_outside(self, x_m: float, y_m: float, reset_distance: float) -> None:
        """ClearCostmapRecovery on the obstacle layers: forget marks outside the square of
        side ``reset_distance`` (m) centred on the robot; the next update is full.

        Parameters
        ----------
        x_m, y_m : float
            The robot's position, world metres.
        reset_distance : float
            Side of the square kept, m.
        """
        require_positive("reset_distance", reset_distance, allow_zero=True)
        for ly in self.obstacle_layers:
            ly.clear_outside(x_m, y_m, reset_distance)
        self._initialised = False

    def stale_sources(self, now_s: float) -> list[StaleSource]:
        """The observation sources of every obstacle layer that are out of date at ``now_s``
        (``expected_update_rate``; see :mod:`depthnav.nav.costmap.obstacle_layer`)."""
        return [s for ly in self.obstacle_layers for s in ly.stale_sources(now_s)]

    def is_current(self, now_s: float) -> bool:
        """costmap_2d ``LayeredCostmap::isCurrent``: every layer is current.  (ROS evaluates
        it at each map update with that moment's clock; depthnav when asked, at ``now_s``.)"""
        return not self.stale_sources(now_s)

    def cost_at(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """See :meth:`depthnav.nav.costmap.costmap2d.Costmap2D.cost_at`."""
        return self.costmap.cost_at(x_m, y_m)


def make_costmap(
    config: CostmapConfig,
    grid: OccupancyGrid | None = None,
    *,
    static: StaticLayerConfig | None = None,
    obstacle: ObstacleLayerConfig | None = None,
    cliff: CliffLayerConfig | None = None,
    inflation: InflationLayerConfig | None = None,
    use_static: bool | None = None,
) -> LayeredCostmap:
    """Build the usual stack: static (when a map is given), obstacle (when configured),
    cliff (when configured), inflation (always, default parameters if not given).

    A rolling costmap gets no static layer unless ``use_static`` is True.

    Parameters
    ----------
    config : CostmapConfig
        The costmap's parameters.
    grid : OccupancyGrid, optional
        The static map.
    static, obstacle, cliff, inflation : layer configs, optional
        Settings of the layers.
    use_static : bool, optional
        Add the static layer (default: when a map is given and the costmap does not roll).
    """
    layers: list[CostmapLayer] = []
    if use_static is None:
        use_static = grid is not None and not config.rolling_window
    if use_static:
        if grid is None:
            raise ConfigError("use_static needs a map (grid)")
        layers.append(StaticLayer(grid, static))
    if obstacle is not None:
        layers.append(ObstacleLayer(obstacle))
    if cliff is not None:
        layers.append(CliffLayer(cliff))
    layers.append(InflationLayer(inflation))
    geom = grid.geometry if (grid is not None and not config.rolling_window) else None
    return LayeredCostmap(config, layers, map_geometry=geom)

