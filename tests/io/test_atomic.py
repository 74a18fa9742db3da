"""depthnav.io.atomic: safe replace of files and folders, umask kept, nothing left on error."""

from __future__ import annotations

import os
import stat

import pytest

from depthnav.core.errors import InputError
from depthnav.io import atomic
from depthnav.io.atomic import (
    atomic_dir,
    atomic_path,
    atomic_write_text,
    current_umask,
    replace_path,
)


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    yield 0o027
    os.umask(old)


def _mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def test_current_umask_reads_without_changing(umask_027):
    assert current_umask() == 0o027
    assert current_umask() == 0o027


def test_files_and_folders_get_the_umask_modes(tmp_path, umask_027):
    f = tmp_path / "scan.json"
    atomic_write_text(f, "{}")
    assert _mode(f) == 0o640  # 0o666 & ~0o027, not mkstemp's 0o600
    with atomic_dir(tmp_path / "run") as d:
        (d / "a.csv").write_text("x\n")
    assert _mode(tmp_path / "run") == 0o750  # 0o777 & ~0o027, not mkdtemp's 0o700
    assert (tmp_path / "run" / "a.csv").read_text() == "x\n"


def test_error_leaves_the_old_output_and_no_temporary(tmp_path):
    f = tmp_path / "map.yaml"
    f.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(f) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert f.read_text() == "old"
    d = tmp_path / "run"
    d.mkdir()
    (d / "keep").write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_dir(d, force=True) as tmp:
        (tmp / "new").write_text("new")
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.yaml", "run"]
    assert [p.name for p in d.iterdir()] == ["keep"]


def test_atomic_dir_refuses_a_non_empty_output_without_force(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    with atomic_dir(d) as tmp:  # an empty folder may be filled
        (tmp / "a").write_text("1")
    with pytest.raises(InputError, match="exists"), atomic_dir(d):
        pass
    with atomic_dir(d, force=True) as tmp:
        (tmp / "b").write_text("2")
    assert [p.name for p in d.iterdir()] == ["b"]


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "rename-aside"])
def test_replace_never_deletes_the_old_output_first(tmp_path, monkeypatch, exchange):
    """The old output is never deleted before the new one is in place (with renameat2 the
    swap is one step; without it the old folder is renamed aside, not deleted)."""
    if not exchange:
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    dst = tmp_path / "run"
    dst.mkdir()
    (dst / "old").write_text("old")
    src = tmp_path / "new"
    src.mkdir()
    (src / "new").write_text("new")
    seen = []
    real_replace = os.replace

    def spy(a, b):
        seen.append(len(list(tmp_path.rglob("old"))))  # the old output, wherever it sits
        return real_replace(a, b)

    monkeypatch.setattr(atomic.os, "replace", spy)
    replace_path(src, dst)
    assert [p.name for p in dst.iterdir()] == ["new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    # the old output still existed at every rename (it is removed only after the swap)
    assert all(n == 1 for n in seen)
    if not exchange:
        assert len(seen) == 2  # old aside, new in


def test_replace_a_file_by_a_folder_and_back(tmp_path):
    dst = tmp_path / "out"
    dst.write_text("file")
    src = tmp_path / "d"
    src.mkdir()
    (src / "x").write_text("1")
    replace_path(src, dst)
    assert dst.is_dir() and (dst / "x").read_text() == "1"
    f = tmp_path / "f"
    f.write_text("2")
    replace_path(f, dst)
    assert dst.is_file() and dst.read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
