"""The loads the benches time under: alone, and beside other busy processes (private)."""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

__all__ = ["BusyProcesses"]


class BusyProcesses:
    """``n`` other Python processes spinning, one core each, while the ``with`` block runs
    (a bench's loaded case: what its figures are with other work on the machine); ``n = 0``
    starts none.  They are killed when the block ends, also on an error or Ctrl-C."""

    def __init__(self, n: int = 1) -> None:
        self.n = n
        self.procs: list[Any] = []

    def __enter__(self) -> BusyProcesses:
        self.procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                      for _ in range(self.n)]
        if self.n:
            time.sleep(0.3)  # let them start spinning
        return self

    def __exit__(self, *exc: object) -> None:
        for p in self.procs:
            p.kill()
            p.wait()
