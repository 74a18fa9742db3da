"""Deprecated field names of frozen dataclasses: old keyword and attribute names kept for one
release, each use warning (:class:`DeprecationWarning`) with the new name."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

__all__ = ["renamed_fields", "warn_renamed"]

T = TypeVar("T", bound=type)


def warn_renamed(owner: str, old: str, new: str, stacklevel: int = 3) -> None:
    """Warn that ``owner.old`` is now ``owner.new`` (a DeprecationWarning, ``stacklevel`` as in
    :func:`warnings.warn`)."""
    warnings.warn(f"{owner}.{old} is deprecated, use {owner}.{new} (units in the name)",
                  DeprecationWarning, stacklevel=stacklevel)


def renamed_fields(renames: Mapping[str, str]) -> Callable[[T], T]:
    """Class decorator (above ``@dataclass``): accept ``old=`` keywords and ``obj.old``
    attribute reads for each ``old -> new`` in ``renames``, warning each time.

    >>> from dataclasses import dataclass
    >>> @renamed_fields({"range_min": "range_min_m"})
    ... @dataclass(frozen=True)
    ... class C:
    ...     range_min_m: float = 0.5
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     c = C(range_min=0.25)
    ...     old = c.range_min
    >>> (c.range_min_m, old)
    (0.25, 0.25)
    """

    def deco(cls: T) -> T:
        init = cls.__init__  # type: ignore[misc]
        name = cls.__name__

        @functools.wraps(init)
        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
            for old, new in renames.items():
                if old in kwargs:
                    warn_renamed(name, old, new)
                    if new in kwargs:
                        raise TypeError(f"{name}: give {new} or {old}, not both")
                    kwargs[new] = kwargs.pop(old)
            init(self, *args, **kwargs)

        cls.__init__ = __init__  # type: ignore[misc]
        for old, new in renames.items():
            def getter(self: Any, _old: str = old, _new: str = new) -> Any:
                warn_renamed(name, _old, _new)
                return getattr(self, _new)

            setattr(cls, old, property(getter, doc=f"Deprecated alias of ``{new}``."))
        cls.__deprecated_fields__ = dict(renames)  # type: ignore[attr-defined]
        return cls

    return deco
