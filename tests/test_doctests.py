"""The docstrings' examples run (numpydoc ``Examples`` / ``>>>`` lines in src/depthnav)."""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "depthnav"


def _modules_with_examples() -> list[str]:
    out = []
    for p in sorted(SRC.rglob("*.py")):
        if ">>> " in p.read_text():
            rel = p.relative_to(SRC.parent).with_suffix("")
            out.append(".".join(rel.parts).removesuffix(".__init__"))
    return out


MODULES = _modules_with_examples()


def test_there_are_examples():
    assert len(MODULES) >= 9


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                          verbose=False)
    assert res.attempted > 0, f"{name}: no example ran"
    assert res.failed == 0, f"{name}: {res.failed} of {res.attempted} examples failed"
