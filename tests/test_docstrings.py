"""Numpydoc completeness of the public API (issue 9, item 8: "every public parameter
documented").

The rule, for every public function and method (name without a leading ``_``, defined in a
module of the API reference, i.e. no ``_`` component in its dotted name; methods of its
public classes, inherited docstrings count):

1. it has a docstring;
2. each of its parameters (``self``/``cls``, ``*args``, ``**kwargs`` and private ``_name``
   ones aside) is documented, either as an entry of a numpydoc ``Parameters`` section
   (``name : type``, ``a, name : type`` or a bare ``name`` line) or by its name inside
   double or single backticks in the text (``name``, the compact style of short helpers:
   "Write ``scan`` to ``path``");
3. exempt from 2: a function with at most one parameter (its one-line summary says what
   the parameter is), and a docstring starting "See :..." (it documents by reference to a
   documented callable).

Scope: every layer of the package (:data:`LAYERS`); :data:`EXCLUDED_MODULES` would name a
module not held to it, with the reason (none is).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import warnings

LAYERS = ("core", "geometry", "io", "perception", "sim", "localization", "mapping", "nav",
          "viz", "apps", "batch", "ros", "bench", "cli")
EXCLUDED_MODULES: dict[str, str] = {}  # module -> why it is not checked (none now)


def documented(doc: str, name: str) -> bool:
    """True when ``name`` is an entry of a numpydoc list or appears inside backticks."""
    for line in doc.split("\n"):
        m = re.match(r"\s*(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::.*)?$", line)
        if m and name in [x.strip().lstrip("*") for x in m.group(1).split(",")]:
            return True
    for span in re.findall(r"``(.+?)``|`([^`]+?)`", doc, re.S):
        if re.search(rf"(?<!\w){re.escape(name)}\b", span[0] or span[1]):
            return True
    return False


def _params(fn) -> list[str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")
            and not p.name.startswith("_")
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def problems(fn) -> str | None:
    """What the rule finds wrong with ``fn`` (None: nothing)."""
    doc = inspect.getdoc(fn) or ""
    if not doc.strip():
        return "no docstring"
    ps = _params(fn)
    if len(ps) <= 1 or doc.startswith("See :"):
        return None
    missing = [p for p in ps if not documented(doc, p)]
    return f"undocumented: {', '.join(missing)}" if missing else None


def _public_modules() -> list[str]:
    import depthnav

    names = ["depthnav"]
    for m in pkgutil.walk_packages(depthnav.__path__, "depthnav."):
        if not any(part.startswith("_") for part in m.name.split(".")):
            names.append(m.name)
    return sorted(names)


def _callables(layers):
    """``(qualified name, function)`` of the public API in ``layers``."""
    seen: set[int] = set()
    for name in _public_modules():
        parts = name.split(".")
        if len(parts) < 2 or parts[1] not in layers or name in EXCLUDED_MODULES:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mod = importlib.import_module(name)
        names = getattr(mod, "__all__", None) or [n for n in vars(mod) if not n.startswith("_")]
        for n in names:
            obj = getattr(mod, n, None)
            if obj is None or getattr(obj, "__module__", None) != name or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{name}.{n}", obj
            elif inspect.isclass(obj):
                for mn, m in vars(obj).items():
                    if mn.startswith("_"):
                        continue
                    if isinstance(m, staticmethod | classmethod):
                        m = m.__func__
                    if inspect.isfunction(m):
                        yield f"{name}.{n}.{mn}", getattr(obj, mn)


def test_public_api_documents_every_parameter():
    found = list(_callables(LAYERS))
    assert len(found) > 600  # the walk reached the API (666 callables of every layer)
    bad = [f"{q}: {p}" for q, fn in found if (p := problems(fn))]
    assert not bad, "numpydoc gaps (see this file's docstring for the rule):\n" + "\n".join(bad)


def test_rule_on_hand_made_docstrings():
    def numpy(a, b):
        """Sum.

        Parameters
        ----------
        a, b : float
            The terms.
        """

    def inline(path, scan):
        """Write ``scan`` to ``path``."""

    def half(path, scan):
        """Write the scan to ``path``."""

    def bare(a, b):
        """Sum.

        Parameters
        ----------
        a
            First.
        b : float
        """

    def delegate(a, b):
        """See :func:`numpy`."""

    def one(a):
        """Negate."""

    def none_(a, b):
        pass

    assert problems(numpy) is None and problems(inline) is None
    assert problems(bare) is None and problems(delegate) is None and problems(one) is None
    assert problems(half) == "undocumented: scan"
    assert problems(none_) == "no docstring"
    # a word of the text is no entry, a longer name in backticks does not count
    assert not documented("Write the scan.", "scan")
    assert not documented("Uses ``scan_time``.", "scan")

