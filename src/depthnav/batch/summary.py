"""The summary table of a batch: one row per input, as CSV and JSON (and Parquet when pyarrow
is installed).

Columns (:data:`COLUMNS`): input, output stem, status (ok / skipped / error / not run), frames,
the calibrated height (m), tilt and roll (deg, tilt positive down) with their standard errors,
cliff counts, the localization filter, the SLAM's keyframes and loop closures, the first /
last stamp (ns) and the time the recording spans (s), the task's duration (s, on its
worker), the error message.  ``frames`` counts depth frames (scan, calibrate, cliff), poses
(localize) or scans (map).  Empty where a task
does not know a field.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from depthnav.io.atomic import atomic_write_bytes, atomic_write_text

__all__ = ["COLUMNS", "SUMMARY_STEM", "load_calibration_series", "summary_rows", "write_summary"]

SUMMARY_STEM = "batch-summary"
COLUMNS = ("input", "name", "status", "frames", "height_m", "height_std_m", "tilt_deg",
           "tilt_std_deg", "roll_deg", "roll_std_deg", "cliff_frames", "cliff_points",
           "filter", "keyframes", "loop_closures", "start_ns", "end_ns", "recording_s",
           "duration_s", "error")


def summary_rows(outcomes: Sequence[Any]) -> list[dict[str, Any]]:
    """Rows (dicts with every column of :data:`COLUMNS`) from the engine's outcomes."""
    rows = []
    for o in outcomes:
        r: dict[str, Any] = dict.fromkeys(COLUMNS)
        r.update({k: v for k, v in o.row.items() if k in COLUMNS})
        r.update(input=o.input, name=o.name, status=o.status, error=o.error or None)
        if o.status == "skipped":
            r["duration_s"] = o.row.get("duration_s")
        else:
            r["duration_s"] = round(o.duration_s, 4) if o.duration_s else None
        rows.append(r)
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def write_summary(out_dir: Path, rows: Sequence[dict[str, Any]]) -> list[Path]:
    """Write ``batch-summary.csv`` / ``.json`` (/ ``.parquet``) atomically; return the paths.

    ``rows``: one dict per input (the :data:`COLUMNS`; missing ones empty, non-finite floats
    null in JSON), written into ``out_dir``.  Parquet only when pyarrow is installed."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in COLUMNS])
    paths = [out_dir / f"{SUMMARY_STEM}.csv", out_dir / f"{SUMMARY_STEM}.json"]
    atomic_write_text(paths[0], buf.getvalue())
    clean = [{c: (None if isinstance(r.get(c), float) and not math.isfinite(r[c]) else r.get(c))
              for c in COLUMNS} for r in rows]
    atomic_write_text(paths[1], json.dumps({"columns": list(COLUMNS), "rows": clean},
                                           indent=1) + "\n")
    try:
        import pyarrow as pa  # optional: Parquet only when pyarrow is already installed
        import pyarrow.parquet as pq
    except ImportError:
        return paths
    table = pa.Table.from_pylist(clean)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    paths.append(out_dir / f"{SUMMARY_STEM}.parquet")
    atomic_write_bytes(paths[-1], sink.getvalue().to_pybytes())
    return paths


def load_calibration_series(out_dir: Path, rows: Sequence[dict[str, Any]]
                            ) -> list[dict[str, Any]]:
    """Per calibrated input: its tracked estimate per frame (``NAME.calib.csv``) and final value.

    ``out_dir``: the batch's output folder; ``rows``: the summary rows (an input counts when
    its status is ``ok`` or ``skipped`` and it has a tilt).

    Returns dicts with ``name``, ``t_ns`` (int64 stamps; the frame index when a frame has
    none), ``height_m``, ``tilt_deg``, ``roll_deg`` (float arrays, NaN before the first
    estimate) and ``final`` (the row: height/tilt/roll with their standard errors), in the
    rows' order; inputs without a series or estimate are left out.
    """
    import numpy as np

    out = []
    for r in rows:
        if r.get("status") not in ("ok", "skipped") or r.get("tilt_deg") is None:
            continue
        p = out_dir / f"{r['name']}.calib.csv"
        if not p.is_file():
            continue
        with open(p, newline="") as f:
            data = list(csv.DictReader(f))
        if not data:
            continue

        def col(key: str, rows_: list[dict[str, str]] = data) -> Any:
            return np.array([float(d[key]) if d[key] else np.nan for d in rows_])

        t = np.array([int(d["stamp_ns"]) if d["stamp_ns"] else int(d["index"]) for d in data],
                     dtype=np.int64)
        out.append({"name": r["name"], "t_ns": t, "height_m": col("tracked_height_m"),
                    "tilt_deg": col("tracked_tilt_deg"), "roll_deg": col("tracked_roll_deg"),
                    "final": dict(r)})
    return out
