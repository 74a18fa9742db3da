"""Occupancy grids: re-exported from :mod:`depthnav.core.grid` (their home since 0.2, so that
localization and mapping, below nav, can use maps)."""

from depthnav.core.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry, OccupancyGrid

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "GridGeometry", "OccupancyGrid"]
