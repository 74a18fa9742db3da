"""Architecture rules (style.md): imports point downward; heavy extras stay at the edges."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "depthnav"

#: package -> depthnav packages it must not import (at module level or inside functions)
FORBIDDEN = {
    "core": {"geometry", "perception", "sim", "nav", "localization", "io", "viz", "cli", "bench"},
    "geometry": {"perception", "sim", "nav", "localization", "viz", "cli", "bench"},
    "perception": {"sim", "nav", "localization", "cli", "bench"},
    "io": {"cli", "bench"},
    "sim": {"cli", "bench", "localization"},
    "nav": {"cli", "bench"},
    "localization": {"cli", "bench"},
    "viz": {"cli", "bench", "batch"},
    "batch": {"cli", "bench"},
}


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def _modules():
    return sorted(p for p in SRC.rglob("*.py"))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_layering_and_third_party_edges(path):
    rel = path.relative_to(SRC)
    pkg = rel.parts[0] if len(rel.parts) > 1 else None
    for name in _imports(path):
        parts = name.split(".")
        if parts[0] == "depthnav" and len(parts) > 1 and pkg in FORBIDDEN:
            assert parts[1] not in FORBIDDEN[pkg], f"{rel} imports {name}"
        if parts[0] == "rosbags":
            assert pkg == "io", f"only depthnav.io may import rosbags ({rel})"
        if parts[0] in ("dask", "distributed"):
            assert rel.parts[:2] == ("batch", "engine.py") or pkg in ("cli", "bench"), (
                f"Dask outside depthnav.batch.engine ({rel})")
        if parts[0] == "matplotlib":
            assert pkg in ("viz", "bench", "cli"), f"matplotlib outside viz/ ({rel})"


def test_core_import_does_not_pull_heavy_extras():
    import subprocess
    import sys

    code = ("import sys, depthnav, depthnav.mount; "
            "bad = [m for m in ('matplotlib', 'rosbags', 'numba') if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
