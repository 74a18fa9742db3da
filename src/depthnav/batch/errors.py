"""Errors of the batch engine (DepthnavError subclasses: one line on the CLI, exit 2)."""

from __future__ import annotations

from depthnav.core.errors import ConfigError, DepthnavError

__all__ = ["BatchError", "SchedulerError"]


class BatchError(DepthnavError):
    """A batch cannot start (bad inputs, output folder, task name)."""


class SchedulerError(ConfigError):
    """The Dask scheduler address is malformed or the scheduler cannot be reached."""
