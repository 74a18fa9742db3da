"""Several outputs of one command appear together or not at all (issue 10, item 8)."""

import numpy as np
import pytest

from depthnav.io import atomic
from depthnav.io.atomic import atomic_group


def test_all_outputs_appear_together(tmp_path):
    outs = [tmp_path / "a.json", tmp_path / "b.png"]
    with atomic_group(outs) as tmp:
        for t, text in zip(tmp, ("A", "B"), strict=True):
            t.write_text(text)
        assert not any(p.exists() for p in outs)  # nothing before the end
    assert [p.read_text() for p in outs] == ["A", "B"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.png"]


def test_an_error_while_writing_leaves_nothing(tmp_path):
    outs = [tmp_path / "a.json", tmp_path / "b.png"]
    with pytest.raises(RuntimeError), atomic_group(outs) as tmp:
        tmp[0].write_text("A")
        raise RuntimeError("the plot failed")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_move_removes_the_outputs_already_made(tmp_path, monkeypatch):
    outs = [tmp_path / "a.json", tmp_path / "b.png", tmp_path / "c.yaml"]
    (tmp_path / "c.yaml").write_text("old")  # replaced under --force: stays as it was
    real = atomic._finish
    calls = []

    def finish(tmp, out, *args, **kw):
        calls.append(out.name)
        if out.name == "a.json":  # the last move (contexts exit in reverse order)
            raise OSError(28, "No space left on device")
        return real(tmp, out, *args, **kw)

    monkeypatch.setattr(atomic, "_finish", finish)
    with pytest.raises(OSError), atomic_group(outs) as tmp:
        for t in tmp:
            t.write_text("new")
    assert calls[-1] == "a.json" and len(calls) == 3
    assert not (tmp_path / "a.json").exists() and not (tmp_path / "b.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


def test_scan_cli_writes_no_scan_when_the_plot_fails(tmp_path, monkeypatch, capsys):
    from depthnav.cli.main import main
    from depthnav.geometry.camera import CameraModel
    from depthnav.io.camera_info import save_camera_info_yaml
    from depthnav.io.depth_image import write_depth_png
    from depthnav.viz import scan_plots

    save_camera_info_yaml(CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5), tmp_path / "cam.yaml")
    write_depth_png(tmp_path / "f.png", np.full((48, 64), 1500, np.uint16))

    def broken(*a, **k):
        raise OSError(28, "No space left on device", str(tmp_path / "top.png"))

    monkeypatch.setattr(scan_plots, "save_scan_plot", broken)
    rc = main(["scan", str(tmp_path / "f.png"), "--camera-info", str(tmp_path / "cam.yaml"),
               "--height", "1", "--tilt", "30", "-o", str(tmp_path / "s.json"),
               "--debug-image", str(tmp_path / "dbg.png"), "--plot", str(tmp_path / "top.png")])
    assert rc == 2 and "No space left" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.yaml", "f.png"]
