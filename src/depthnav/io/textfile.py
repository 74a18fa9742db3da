"""Reading user text and YAML files defensively.

Every file a user names may be hostile: a FIFO (reading it would block), a device, a huge
file, binary garbage, a YAML "billion laughs" alias bomb. These helpers read regular files
only, bounded in size, decode UTF-8 with an error naming the file and the offset, and parse
YAML with PyYAML's safe loader after checking that the document, with every alias expanded,
stays small. Each failure is one :class:`~depthnav.core.errors.InputError` naming the file.
"""

from __future__ import annotations

import difflib
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from depthnav.core.errors import InputError

__all__ = [
    "MAX_TEXT_BYTES",
    "MAX_YAML_NODES",
    "check_regular_file",
    "closest_key",
    "load_yaml_file",
    "load_yaml_text",
    "read_text_file",
]

#: the largest parameter / camera / scene / map YAML read (bytes)
MAX_TEXT_BYTES = 64 * 1024**2
#: the most YAML nodes a document may expand to, aliases counted at every use
MAX_YAML_NODES = 2_000_000


def check_regular_file(path: str | Path, what: str) -> os.stat_result:
    """``os.stat`` of ``path``; InputError (naming it as ``what``) unless it is an existing
    regular file."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{what} {p} does not exist") from None
    except OSError as err:
        raise InputError(f"cannot read {what} {p}: {err.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {p} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        kind = "a FIFO" if stat.S_ISFIFO(st.st_mode) else "not a regular file"
        raise InputError(f"{what} {p} is {kind}; depthnav reads regular files only")
    return st


def read_text_file(path: str | Path, what: str, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``max_bytes`` bytes (errors
    call it ``what``)."""
    p = Path(path)
    st = check_regular_file(p, what)
    if st.st_size > max_bytes:
        raise InputError(f"{what} {p} is {st.st_size} bytes, more than the {max_bytes} "
                         "a text file may have")
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as err:
        raise InputError(f"cannot read {what} {p}: {err.strerror}") from None
    if len(data) > max_bytes:
        raise InputError(f"{what} {p} is larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {p} is not a text file (byte 0x{data[err.start]:02x} at "
                         f"offset {err.start} is not UTF-8)") from None


def _expanded_size(root: yaml.Node, limit: int) -> int:
    """Node count of ``root`` with every alias expanded, stopping once above ``limit``."""
    sizes: dict[int, int] = {}

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        sizes[key] = limit + 1  # a cycle (recursive alias) counts as too large
        total = 1
        if isinstance(node, yaml.SequenceNode):
            for child in node.value:
                total += size(child)
                if total > limit:
                    break
        elif isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                total += size(k) + size(v)
                if total > limit:
                    break
        sizes[key] = total
        return total

    return size(root)


def load_yaml_text(text: str, source: str, *, multi_document: bool = False) -> Any:
    """Parse YAML ``text`` safely; ``source`` names it in errors.

    With ``multi_document`` a stream of documents separated by ``---`` (as ``rostopic echo`` /
    ``ros2 topic echo`` print) gives its first non-empty document.
    """
    try:
        nodes = list(yaml.compose_all(text, Loader=yaml.SafeLoader))
    except yaml.YAMLError as err:
        raise InputError(f"{source} is not valid YAML: {_yaml_error(err)}") from None
    except RecursionError:
        raise InputError(f"{source}: YAML nested too deeply") from None
    nodes = [n for n in nodes if n is not None]
    if not nodes:
        return None
    if len(nodes) > 1 and not multi_document:
        raise InputError(f"{source} holds {len(nodes)} YAML documents; expected one")
    node = nodes[0]
    if _expanded_size(node, MAX_YAML_NODES) > MAX_YAML_NODES:
        raise InputError(f"{source}: YAML expands to more than {MAX_YAML_NODES} nodes "
                         "(an alias bomb?)")
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_document(node)
    except yaml.YAMLError as err:
        raise InputError(f"{source} is not valid YAML: {_yaml_error(err)}") from None
    finally:
        loader.dispose()


def load_yaml_file(path: str | Path, what: str, *, multi_document: bool = False) -> Any:
    """Read and parse the YAML file ``path`` (errors call it ``what``; ``multi_document``:
    a list of its documents); see :func:`read_text_file`, :func:`load_yaml_text`."""
    return load_yaml_text(read_text_file(path, what), f"{what} {Path(path)}",
                          multi_document=multi_document)


def closest_key(key: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the entry of ``known`` closest to ``key``, or an empty
    string."""
    match = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def _yaml_error(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err).splitlines()[0]
    if mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return str(problem)
