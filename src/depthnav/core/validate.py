"""Small validation helpers for config dataclasses: each raises ConfigError naming the field."""

from __future__ import annotations

import math

from depthnav.core.errors import ConfigError

__all__ = ["require_finite", "require_positive", "require_range", "require_int_range"]


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise ConfigError naming ``name`` when it is not a
    finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return v


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float, or raise ConfigError naming ``name`` when it is not > 0
    (>= 0 with ``allow_zero``)."""
    v = require_finite(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        rel = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be {rel}, got {value!r}")
    return v


def require_range(
    name: str, value: float, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> float:
    """Return ``value`` as float, or raise ConfigError naming ``name`` when it is outside
    ``[lo, hi]`` (an end excluded with ``lo_open`` / ``hi_open``)."""
    v = require_finite(name, value)
    bad = v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi)
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ConfigError(f"{name} must be in {lb}{lo:g}, {hi:g}{rb}, got {value!r}")
    return v


def require_int_range(name: str, value: int, lo: int, hi: int | None = None) -> int:
    """Return ``value`` as int, or raise ConfigError naming ``name`` when it is not an integer
    in ``[lo, hi]`` (``hi`` None: no upper bound)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        upper = "inf" if hi is None else str(hi)
        raise ConfigError(f"{name} must be an integer in [{lo}, {upper}], got {value!r}")
    return v
