"""Layered costmaps with costmap_2d / Nav2 semantics and cost values.

0 free, 1..252 inflated, 253 inscribed, 254 lethal, 255 unknown; ``data[iy, ix]``.
"""

from depthnav.nav.costmap.cliff_layer import CliffLayer, CliffLayerConfig
from depthnav.nav.costmap.collision import COLLISION, OFF_MAP, FootprintCostChecker
from depthnav.nav.costmap.costmap2d import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Bounds,
    Costmap2D,
)
from depthnav.nav.costmap.inflation_layer import (
    InflationLayer,
    InflationLayerConfig,
    inflate,
    inflation_cost,
)
from depthnav.nav.costmap.layer import CostmapLayer
from depthnav.nav.costmap.layered import CostmapConfig, LayeredCostmap, make_costmap
from depthnav.nav.costmap.obstacle_layer import (
    ObservationSource,
    ObstacleLayer,
    ObstacleLayerConfig,
    StaleSource,
    scan_to_points,
)
from depthnav.nav.costmap.static_layer import StaticLayer, StaticLayerConfig

__all__ = [
    "COLLISION",
    "FREE_SPACE",
    "INSCRIBED_INFLATED_OBSTACLE",
    "LETHAL_OBSTACLE",
    "NO_INFORMATION",
    "OFF_MAP",
    "Bounds",
    "CliffLayer",
    "CliffLayerConfig",
    "CostmapConfig",
    "CostmapLayer",
    "Costmap2D",
    "FootprintCostChecker",
    "InflationLayer",
    "InflationLayerConfig",
    "LayeredCostmap",
    "ObservationSource",
    "ObstacleLayer",
    "ObstacleLayerConfig",
    "StaleSource",
    "StaticLayer",
    "StaticLayerConfig",
    "inflate",
    "inflation_cost",
    "make_costmap",
    "scan_to_points",
]
