"""Mount analysis (thesis ch. 4.5): dead zones, detection heights, Table 4.1, mount search.

A public facade over :mod:`depthnav.geometry.placement`.
"""

from depthnav.geometry.placement import (
    THESIS_TABLE_4_1,
    MountRecommendation,
    dead_zone_exact_m,
    dead_zone_m,
    floor_reach_m,
    fov_edges_rad,
    max_detection_height_exact_m,
    max_detection_height_m,
    recommend_mount,
    thesis_table,
)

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
