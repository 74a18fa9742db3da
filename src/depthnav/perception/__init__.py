"""Perception: depth-to-scan conversion, floor calibration, cliff detection."""

from depthnav.perception.scan import DepthToScan, ScanConfig

__all__ = ["DepthToScan", "ScanConfig"]
