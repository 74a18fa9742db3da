"""Architecture rules (style.md): imports point downward; heavy extras stay at the edges.

The layer order itself is the import-linter contract in pyproject.toml (``lint-imports`` in
.ci/run); :func:`test_layers_contract` runs the same contract inside the suite.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "depthnav"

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
def test_third_party_edges(path):
    rel = path.relative_to(SRC)
    pkg = rel.parts[0] if len(rel.parts) > 1 else None
    for name in _imports(path):
        parts = name.split(".")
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

    code = ("import sys, depthnav, depthnav.mount_analysis; "
            "bad = [m for m in ('matplotlib', 'rosbags', 'numba') if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


ROOT = SRC.parents[1]


def test_layers_contract():
    """pyproject's layers contract holds: no package imports one above it (function-level
    imports included), so there is no package-level cycle."""
    pytest.importorskip("importlinter", reason="import-linter is in the test extra")
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run([str(exe)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "0 broken" in out.stdout


def test_layers_contract_lists_every_package():
    """Every subpackage of depthnav sits in the contract (a new package must pick its layer)."""
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    (contract,) = cfg["tool"]["importlinter"]["contracts"]
    layers = {name.strip("()").split(".")[1] for name in contract["layers"]}
    packages = {p.parent.name for p in SRC.glob("*/__init__.py")}
    assert packages <= layers, sorted(packages - layers)


def test_no_function_level_depthnav_imports_outside_heavy_edges():
    """Function-level imports of depthnav modules only where they keep a heavy extra
    (numba kernels, matplotlib via viz, rosbags via io.ros) out of a light import, each with a
    comment saying so, or in the CLI / bench (whose commands import their work lazily so
    ``depthnav --help`` stays fast)."""
    lazy_ok = ("depthnav.viz", "depthnav.cli", "depthnav.bench", "depthnav.io.ros")
    bad = []
    for path in _modules():
        rel = path.relative_to(SRC)
        if rel.parts[0] in ("cli", "bench"):
            continue
        text = path.read_text()
        lines = text.splitlines()
        tree = ast.parse(text)
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    m = node.module
                    if not m.startswith("depthnav."):
                        continue
                    if m.startswith(lazy_ok) or "#" in lines[node.lineno - 1]:
                        continue
                    bad.append(f"{rel}:{node.lineno} {m}")
    assert not bad, "\n".join(bad)
