"""depthnav experiment on the batch engine: the same table serial and on 2 Dask workers."""

from __future__ import annotations

import csv

import pytest

from depthnav.batch.experiment import parse_sweep
from depthnav.cli.main import main
from depthnav.core.errors import ConfigError

pytest.importorskip("distributed", reason="Dask distributed not installed (extra 'batch')")


def _table(text: str) -> list[list[str]]:
    """Table rows without the last column (sim / real time: wall clock, machine-dependent)."""
    return [ln.split("|")[1:-2] for ln in text.splitlines() if ln.startswith("| ")]


def test_experiment_table_same_serial_and_distributed(cluster, capsys):
    # the laser-only set: the runs end at the collision with the table top (~7 s simulated)
    base = ["experiment", "table", "--seeds", "4", "--sensors", "laser", "--quiet"]
    assert main(base) == 0
    serial = capsys.readouterr().out
    c, _ = cluster
    assert main([*base, "--scheduler", c.scheduler_address]) == 0
    dist = capsys.readouterr().out
    assert _table(dist) == _table(serial)
    head = [ln for ln in serial.splitlines() if not ln.startswith("|")]
    assert head == [ln for ln in dist.splitlines() if not ln.startswith("|")]
    rows = _table(serial)
    # independent expectation (thesis fig. 6.11): laser alone never reaches, hits the table
    assert [x.strip() for x in rows[1][:4]] == ["laser", "4", "0/4", "4 (table)"]


def test_sweep_runs_every_value_and_writes_one_results_table(cluster, tmp_path, capsys):
    c, _ = cluster
    out = tmp_path / "runs.csv"
    assert main(["experiment", "table", "--seeds", "2", "--sensors", "laser", "--quiet",
                 "--sweep", "time_limit_s=3,60", "--results", str(out),
                 "--scheduler", c.scheduler_address]) == 0
    text = capsys.readouterr().out
    assert "sweep: time_limit_s=3" in text and "sweep: time_limit_s=60" in text
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["time_limit_s"], r["seed"]) for r in rows] == [("3", "0"), ("3", "1"),
                                                              ("60", "0"), ("60", "1")]
    short = [r for r in rows if r["time_limit_s"] == "3"]
    # a 3 s limit stops the robot before it reaches the table (collision at ~7 s)
    assert all(r["collided"] == "0" and r["reached"] == "0" for r in short)
    assert all(abs(float(r["sim_time_s"]) - 3.0) < 0.2 for r in short)
    assert all(r["collided"] == "1" for r in rows if r["time_limit_s"] == "60")


def test_parse_sweep_values_and_errors():
    assert parse_sweep(["camera_rate_hz=5,10", "costmap_common.inflation_radius=0.5"]) == [
        ("camera_rate_hz", [5, 10]), ("costmap_common.inflation_radius", [0.5])]
    for bad, msg in (("camera_rate_hz", "param=v1"), ("nope=1", "unknown parameter"),
                     ("seed=1,2", "unknown parameter"), ("=1", "param=v1")):
        with pytest.raises(ConfigError, match=msg):
            parse_sweep([bad])
    with pytest.raises(ConfigError, match="twice"):
        parse_sweep(["noise=true", "noise=false"])


def test_bad_sweep_value_is_one_line_exit_2(capsys):
    rc = main(["experiment", "table", "--seeds", "1", "--workers", "0",
               "--sweep", "camera_rate_hz=-5"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "camera_rate_hz" in err
