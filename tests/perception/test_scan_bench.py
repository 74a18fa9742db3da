"""``depthnav bench scan`` runs and prints every case alone and beside a busy process, with
the costs as multiples of one frame read from the same run (no figure is asserted: benches
report, they never gate)."""

import math

from depthnav.cli.main import main


def test_bench_scan_prints_both_loads_and_their_ratios(capsys):
    assert main(["bench", "scan", "--frames", "10", "--first-scan-runs", "0"]) == 0
    text = capsys.readouterr().out
    assert "\nalone:\n" in text and "\nbeside a busy process:\n" in text
    ratio_lines = [ln for ln in text.splitlines() if "(b) exact / full-frame read:" in ln]
    assert len(ratio_lines) == 2
    for ln in ratio_lines:
        both = float(ln.split("without both ")[1].split("x")[0])
        assert math.isfinite(both) and both > 0
    assert "first scan in a new Python process" not in text  # --first-scan-runs 0


def test_bench_scan_alone_only_skips_the_loaded_run(capsys):
    assert main(["bench", "scan", "--frames", "10", "--first-scan-runs", "0",
                 "--alone-only"]) == 0
    text = capsys.readouterr().out
    assert "\nalone:\n" in text and "beside a busy process" not in text


def test_bench_scan_refuses_too_few_frames(capsys):
    assert main(["bench", "scan", "--frames", "3"]) == 2
    assert "--frames must be >= 10" in capsys.readouterr().out
