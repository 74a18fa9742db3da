"""How many threads a per-frame computation may use, and a limit on the BLAS/OpenMP pools.

numpy's BLAS (OpenBLAS) starts one thread per core and spins them on every larger product;
beside other work on a small robot computer those threads fight for the same cores and a 5 ms
calibration takes 9-24 ms at the 90th percentile.  The per-frame work of depthnav is small (a
few thousand points), so a thread per core buys nothing; the limit below removes the
contention.  ``threadpoolctl`` (the scientific-Python tool for exactly this) sets the pools'
sizes for the duration of a call and restores them afterwards.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

__all__ = ["ThreadLimiter", "free_cpus", "usable_cpus"]


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask; ``os.cpu_count()`` without one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def free_cpus() -> int:
    """Usable CPUs minus the busy ones, at least 1.

    "Busy" is the 1-minute load average rounded down, less this process' own share (one),
    so an idle machine gives every CPU and a loaded one gives what is left.  The load average
    lags a change of load by tens of seconds; it is an estimate, not a reservation.
    """
    n = usable_cpus()
    try:
        load = os.getloadavg()[0]
    except OSError:  # no load average on this system: assume idle
        return n
    others = max(0, int(load) - 1)
    return max(1, min(n, n - others))


class ThreadLimiter:
    """Limit numpy's BLAS and OpenMP thread pools to ``threads`` within a ``with`` block.

    Parameters
    ----------
    threads : int or None
        Threads for the block; ``None``: :func:`free_cpus` at each entry.

    The pools are found once (on first use) and set on every entry, restored on exit; without
    ``threadpoolctl`` installed the block runs unlimited.
    """

    def __init__(self, threads: int | None = None) -> None:
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                    or threads < 1):
            raise ValueError(f"threads must be an int >= 1 or None, got {threads!r}")
        self.threads = threads
        self._controller: Any = None
        self._available: bool | None = None

    def _get_controller(self) -> Any:
        if self._available is None:
            try:
                from threadpoolctl import ThreadpoolController
            except ImportError:  # a dependency, but keep working without it
                self._available = False
            else:
                self._controller = ThreadpoolController()
                self._available = True
        return self._controller

    @contextlib.contextmanager
    def limit(self) -> Iterator[int]:
        """Context: the pools hold at most the limit's threads; yields that number."""
        n = self.threads if self.threads is not None else free_cpus()
        controller = self._get_controller()
        if controller is None:
            yield n
            return
        with controller.limit(limits=n):
            yield n
