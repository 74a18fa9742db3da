"""Issue 10 A / C: concurrent runs on one output, outputs that appear during a run, and
interrupts (Ctrl-C, SIGTERM) that must leave no hidden temporary behind without saying so.

Two real processes are used where the claim matters (a flock is per process); every wait is
bounded by a timeout and nothing asserts on timing.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from depthnav.core.errors import InputError
from depthnav.geometry.camera import CameraModel
from depthnav.io import atomic
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png

CAM = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5)
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


@pytest.fixture(autouse=True)
def _release():
    yield
    atomic.release_outputs()


@pytest.fixture
def frame(tmp_path):
    save_camera_info_yaml(CAM, tmp_path / "cam.yaml")
    write_depth_png(tmp_path / "f.png", np.full((48, 64), 1500, np.uint16))
    return tmp_path


def _scan(d: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "depthnav.cli.main", "scan", str(d / "f.png"),
                           "--camera-info", str(d / "cam.yaml"), "--height", "1", "--tilt",
                           "30", "-o", str(out), *extra], capture_output=True, text=True,
                          timeout=120, env=ENV)


HOLDER = textwrap.dedent("""
    import sys, tempfile
    from pathlib import Path
    from depthnav.io.atomic import atomic_write_text, check_outputs
    out = Path(sys.argv[1])
    check_outputs([out], [])                       # the claim of a run that is working
    live = tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    print(live, flush=True)
    sys.stdin.readline()                           # ... until the test lets it finish
    atomic_write_text(out, "first run\\n")
    Path(live).rmdir()
""")


def _holder(out: Path) -> tuple[subprocess.Popen[str], Path]:
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    assert p.stdout is not None
    line = p.stdout.readline().strip()  # blocks until the claim is held (or the child died)
    if not line:
        p.kill()
        pytest.fail(f"holder did not start: {p.communicate(timeout=60)[1]}")
    return p, Path(line)


def test_second_run_on_the_same_output_fails_at_once_and_never_replaces(frame):
    out = frame / "s.json"
    first, live = _holder(out)
    try:
        second = _scan(frame, out)
        assert second.returncode == 2, second.stderr
        errs = [ln for ln in second.stderr.splitlines() if ln.startswith("depthnav: error:")]
        assert len(errs) == 1 and "being written by another depthnav run" in errs[0], errs
        assert f"pid {first.pid}" in errs[0]
        assert "leftover" not in second.stderr and "Traceback" not in second.stderr
        assert not out.exists() and live.is_dir()  # the live temp was not touched
        forced = _scan(frame, out, "--force")  # --force does not take a live run's output
        assert forced.returncode == 2 and "another depthnav run" in forced.stderr
    finally:
        _, err = first.communicate("go\n", timeout=120)
    assert first.returncode == 0, err
    assert out.read_text() == "first run\n"
    assert not atomic.lock_path(out).exists()  # the claim is gone with the run
    again = _scan(frame, out)  # finished output, no --force: refused, kept
    assert again.returncode == 2 and "--force" in again.stderr
    assert out.read_text() == "first run\n"
    assert _scan(frame, out, "--force").returncode == 0
    assert out.read_text() != "first run\n"
    assert sorted(p.name for p in frame.iterdir()) == ["cam.yaml", "f.png", "s.json"]


def test_a_killed_runs_claim_is_free_again(frame):
    out = frame / "s.json"
    first, live = _holder(out)
    first.kill()  # SIGKILL: no clean-up at all, the lock file stays
    first.communicate(timeout=60)
    assert atomic.lock_path(out).exists()
    res = _scan(frame, out)
    assert res.returncode == 0, res.stderr
    assert live.is_dir()  # the dead run's temp: left for the user, who is told about bags
    assert not atomic.lock_path(out).exists()


def test_bag_writer_claims_before_calling_anything_a_leftover(tmp_path, caplog):
    pytest.importorskip("rosbags")
    from depthnav.io.ros.writer import BagWriter

    out = tmp_path / "o.mcap"
    first, live = _holder(out)
    try:
        with pytest.raises(InputError, match="being written by another depthnav run"):
            BagWriter(out).open()
        assert "leftover" not in caplog.text
        assert live.is_dir() and not out.exists()
    finally:
        first.communicate("go\n", timeout=120)
    assert out.read_text() == "first run\n"
    assert not live.exists()


def test_file_that_appears_during_the_run_is_not_overwritten(tmp_path):
    out = tmp_path / "s.json"
    atomic.check_outputs([out], [])
    out.write_text("another program\n")  # appears after the up-front check
    with pytest.raises(InputError, match="appeared while this run was writing"):
        atomic.atomic_write_text(out, "mine\n")
    assert out.read_text() == "another program\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".s.json.lock", "s.json"]


def test_with_force_the_run_replaces_and_may_write_its_output_twice(tmp_path):
    out, own = tmp_path / "s.json", tmp_path / "t.json"
    out.write_text("old\n")
    atomic.check_outputs([out], [], force=True)
    atomic.atomic_write_text(out, "new\n")
    assert out.read_text() == "new\n"
    atomic.check_outputs([own], [])
    atomic.atomic_write_text(own, "1\n")
    atomic.atomic_write_text(own, "2\n")  # this run's own output: no "appeared" error
    assert own.read_text() == "2\n"


def test_folder_that_appears_during_the_run_is_not_overwritten(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(InputError, match="appeared while"), atomic.atomic_dir(out) as tmp:
        (tmp / "a.txt").write_text("mine")
        out.mkdir()
        (out / "theirs.txt").write_text("theirs")
    assert [p.name for p in out.iterdir()] == ["theirs.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temp, no lock


def test_folder_claim_is_refused_while_another_process_holds_it(tmp_path):
    out = tmp_path / "run"
    first, _ = _holder(out)
    try:
        with pytest.raises(InputError, match="another depthnav run"), atomic.atomic_dir(out):
            pass
    finally:
        first.communicate("go\n", timeout=120)


def test_move_new_without_renameat2_uses_link(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "_renameat2", lambda a, b, flags: None)
    a, b = tmp_path / "a", tmp_path / "b"
    a.write_text("1")
    b.write_text("2")
    with pytest.raises(InputError, match="appeared"):
        atomic.move_new(a, b)
    assert b.read_text() == "2" and a.exists()
    b.unlink()
    atomic.move_new(a, b)
    assert b.read_text() == "1" and not a.exists()


# ----------------------------------------------------------------------------- C: interrupts
SLOW = textwrap.dedent("""
    import sys, threading
    from pathlib import Path
    import depthnav.cli.scan as scan
    from depthnav.cli.main import main
    from depthnav.io import atomic
    out = Path(sys.argv[1])
    if sys.argv[2] == "stuck":
        atomic._remove = lambda p: None            # as if a second Ctrl-C cut the clean-up
    def run(args):
        with atomic.atomic_dir(out, force=True) as tmp:
            (tmp / "frames.bin").write_bytes(b"x" * 1000)
            print(tmp, flush=True)
            threading.Event().wait()               # works until a signal arrives
    scan.run = run
    sys.exit(main(["scan", "x.png", "--camera-info", "c.yaml", "--height", "1", "--tilt",
                   "30", "-o", str(out)]))
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize("mode", ["clean", "stuck"])
def test_interrupt_message_is_true(tmp_path, sig, mode):
    out = tmp_path / "run"
    out.mkdir()
    (out / "old.txt").write_text("old output")
    p = subprocess.Popen([sys.executable, "-c", SLOW, str(out), mode], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    assert p.stdout is not None
    tmp = Path(p.stdout.readline().strip())
    assert tmp.is_dir(), p.communicate(timeout=60)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == (143 if sig == signal.SIGTERM else 130), err
    assert ("terminated" if sig == signal.SIGTERM else "interrupted") in err
    assert (out / "old.txt").read_text() == "old output"  # --force: old output kept whole
    assert not atomic.lock_path(out).exists()
    if mode == "clean":
        assert "no partial output was left behind" in err
        assert sorted(q.name for q in tmp_path.iterdir()) == ["run"]
    else:  # what is left is named, and it is really there
        assert f"could not remove the partial output {tmp}" in err
        assert tmp.is_dir()


def test_force_on_a_folder_interrupted_between_the_renames_puts_the_old_back(
        tmp_path, monkeypatch):
    """No renameat2: Ctrl-C between "old aside" and "new in" of ``--force`` onto a folder
    leaves the old output in place, nothing hidden in a ``.NAME.*.old``."""
    out = tmp_path / "bag"
    out.mkdir()
    (out / "old.db3").write_text("old")
    monkeypatch.setattr(atomic, "_renameat2", lambda a, b, flags: None)
    real_replace, calls = os.replace, []

    def interrupted(a, b):
        calls.append((a, b))
        if len(calls) == 2:
            raise KeyboardInterrupt
        real_replace(a, b)

    monkeypatch.setattr(atomic.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt), atomic.atomic_dir(out, force=True) as tmp:
        (tmp / "new.db3").write_text("new")
    monkeypatch.setattr(atomic.os, "replace", real_replace)
    assert len(calls) == 3 and calls[2][1] == out  # aside, new in (cut), old put back
    assert [p.name for p in out.iterdir()] == ["old.db3"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]
    assert atomic.cleanup_pending() == []


def test_force_on_a_folder_interrupted_after_the_swap_leaves_nothing_hidden(
        tmp_path, monkeypatch):
    """renameat2 swap, then Ctrl-C while the swapped-out old output is deleted: the new
    output is in, and the half-deleted old one is still registered, so the CLI's clean-up
    removes it (or names it)."""
    if atomic._renameat2(tmp_path / "nx1", tmp_path / "nx2", 2) is None:
        pytest.skip("no renameat2 RENAME_EXCHANGE here")
    out = tmp_path / "bag"
    out.mkdir()
    (out / "old.db3").write_text("old")
    real_remove = atomic._remove

    def interrupted(p):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic, "_remove", interrupted)
    with pytest.raises(KeyboardInterrupt), atomic.atomic_dir(out, force=True) as tmp:
        (tmp / "new.db3").write_text("new")
    monkeypatch.setattr(atomic, "_remove", real_remove)
    assert [p.name for p in out.iterdir()] == ["new.db3"]
    hidden = [p for p in tmp_path.iterdir() if p.name != "bag"]
    assert len(hidden) == 1 and (hidden[0] / "old.db3").exists()  # the old one, swapped out
    assert atomic.cleanup_pending() == []  # ... which the clean-up removes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_sigterm_to_sim_drive_into_a_bag_leaves_no_hidden_temp(tmp_path):
    """The audit's case: SIGTERM to ``sim drive -o X.mcap`` left a hidden run folder."""
    pytest.importorskip("rosbags")
    import time

    (tmp_path / "cmds.yaml").write_text("commands: [{v: 0.0, w: 0.3, duration: 3000}]\n")
    out = tmp_path / "r.mcap"
    p = subprocess.Popen([sys.executable, "-m", "depthnav.cli.main", "sim", "drive",
                          "--teleop-script", str(tmp_path / "cmds.yaml"), "--duration", "3000",
                          "--quiet", "-o", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         env={**ENV, "PYTHONFAULTHANDLER": "1"})

    def recording() -> bool:  # the drive is under way: a depth frame is on disk
        return any(True for _ in tmp_path.glob(".r.mcap.*.run/*/depth/*.png"))

    try:
        for _ in range(2400):  # bounded wait (a hang guard) for the recording to start
            if recording() or p.poll() is not None:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.communicate(timeout=60)
        assert any(q.name.startswith(".r.mcap.") for q in tmp_path.iterdir())  # named after it
        p.send_signal(signal.SIGTERM)
        try:
            _, err = p.communicate(timeout=120)
        except subprocess.TimeoutExpired:  # say where it hangs (faulthandler on SIGABRT)
            p.send_signal(signal.SIGABRT)
            _, err = p.communicate(timeout=60)
            pytest.fail(f"no exit 120 s after SIGTERM; where it was:\n{err[-3000:]}")
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert "terminated; no partial output was left behind" in err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["cmds.yaml"]
