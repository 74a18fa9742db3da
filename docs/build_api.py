"""Build the API reference (pdoc, numpydoc docstrings) into a folder; exit 1 on any warning.

Usage (from the repo root): ``.venv/bin/python docs/build_api.py -o build/api``
"""

from __future__ import annotations

import argparse
import pkgutil
import sys
import warnings
from pathlib import Path


def public_modules() -> list[str]:
    """depthnav and every module under it whose dotted name has no ``_`` component."""
    import depthnav

    names = ["depthnav"]
    for m in pkgutil.walk_packages(depthnav.__path__, "depthnav."):
        if not any(part.startswith("_") for part in m.name.split(".")):
            names.append(m.name)
    return sorted(names)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("-o", "--output", type=Path, default=Path("build/api"))
    args = ap.parse_args(argv)
    import pdoc
    import pdoc.render

    pdoc.render.configure(docformat="numpy")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.pdoc(*public_modules(), output_directory=args.output)
    # pdoc reports problems as warnings; deprecation notes of depthnav's own aliases
    # (raised when pdoc reads their properties) are not problems of the reference
    # and a module named twice (pdoc also walks packages without __all__) is one page
    bad = [w for w in caught if not issubclass(w.category, DeprecationWarning)
           and "has already been added" not in str(w.message)]
    for w in bad:
        print(f"warning: {w.message}", file=sys.stderr)
    n = len(list(args.output.rglob("*.html")))
    print(f"API reference: {n} pages in {args.output}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
