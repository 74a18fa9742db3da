"""The completion manifest of a batch output folder.

``<out-dir>/.depthnav-batch.jsonl``: one JSON object per line, appended (and flushed to disk)
by the driver: an intent line per input before the tasks start (the output names it may
write), a completion line when a task's outputs are in place.  A completion records the
task, the input's path and fingerprint, the options key, every output file with its SHA-256
and the summary row.  An input counts as complete when its latest completion matches task,
input, fingerprint and options and every listed output exists with that content hash.  A
torn last line (a crash while appending) is ignored.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["MANIFEST_NAME", "Manifest", "file_sha256"]

MANIFEST_NAME = ".depthnav-batch.jsonl"
_CHUNK = 1 << 20


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's content, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


class Manifest:
    """Completion records of one output folder (read once, appended as tasks finish)."""

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / MANIFEST_NAME
        self.entries: dict[tuple[str, str], dict[str, Any]] = {}
        self.intents: dict[tuple[str, str], set[str]] = {}
        if self.path.is_file():
            with open(self.path, encoding="utf-8", errors="replace") as f:
                for line in f:
                    try:
                        e = json.loads(line)
                    except json.JSONDecodeError:
                        continue  # torn line of an interrupted append
                    if not (isinstance(e, dict) and "task" in e and "name" in e):
                        continue
                    key = (e["task"], e["name"])
                    if "intent" in e:
                        self.intents.setdefault(key, set()).update(e["intent"])
                    else:
                        self.entries[key] = e

    def owned_outputs(self, task: str, name: str) -> set[str]:
        """Output file names an earlier run of this batch wrote (or was about to write) for
        input ``name`` of task ``task``."""
        e = self.entries.get((task, name))
        owned = set(e.get("outputs", {})) if e else set()
        return owned | self.intents.get((task, name), set())

    def complete(self, task: str, name: str, input_path: str, fingerprint: str,
                 options_key: str) -> dict[str, Any] | None:
        """The entry when ``name``'s outputs are complete for these inputs, else None.

        Complete: an entry of ``task`` for ``name`` with the same ``input_path``,
        ``fingerprint`` (:func:`~depthnav.batch.inputs.input_fingerprint`) and
        ``options_key``, whose output files all exist with their recorded SHA-256."""
        e = self.entries.get((task, name))
        if (e is None or e.get("input") != input_path or e.get("fingerprint") != fingerprint
                or e.get("options") != options_key):
            return None
        out_dir = self.path.parent
        for fname, digest in e.get("outputs", {}).items():
            p = out_dir / fname
            if not p.is_file() or file_sha256(p) != digest:
                return None
        return e

    def record_intents(self, task: str, names: Mapping[str, Sequence[str]]) -> None:
        """Before running: the output names each input may write (so that outputs a run
        interrupted between their rename and their record count as this batch's own).

        ``task``: the task's name; ``names``: input name -> the output file names it may
        write.  Appended to the manifest and flushed to disk."""
        lines = []
        for name, outs in names.items():
            self.intents.setdefault((task, name), set()).update(outs)
            lines.append(json.dumps({"task": task, "name": name, "intent": sorted(outs)},
                                    sort_keys=True) + "\n")
        if not lines:
            return
        with open(self.path, "a", encoding="utf-8") as f:
            f.write("".join(lines))
            f.flush()
            os.fsync(f.fileno())

    def compact(self) -> None:
        """Rewrite the file atomically with the latest completion per input (and the intents
        of inputs without one), so that re-runs do not grow it without bound."""
        from depthnav.io.atomic import atomic_write_text  # lazy: worker-side

        lines = [json.dumps(e, sort_keys=True, allow_nan=True) + "\n"
                 for _, e in sorted(self.entries.items())]
        for key, outs in sorted(self.intents.items()):
            extra = outs - set(self.entries.get(key, {}).get("outputs", {}))
            if extra:
                lines.append(json.dumps({"task": key[0], "name": key[1],
                                         "intent": sorted(extra)}, sort_keys=True) + "\n")
        atomic_write_text(self.path, "".join(lines))

    def record(self, task: str, name: str, input_path: str, fingerprint: str,
               options_key: str, outputs: Mapping[str, str], row: Mapping[str, Any]) -> None:
        """Append a completion entry and flush it to disk.

        Parameters
        ----------
        task, name : str
            The task and the input's output stem (the entry's key).
        input_path : str
            The input's resolved path.
        fingerprint : str
            The input's :func:`~depthnav.batch.inputs.input_fingerprint`.
        options_key : str
            The options' stable text (a change redoes the input).
        outputs : mapping of str to str
            Output file name -> its SHA-256 (hex).
        row : mapping
            The input's summary row.
        """
        e = {"task": task, "name": name, "input": input_path, "fingerprint": fingerprint,
             "options": options_key, "outputs": dict(outputs), "row": dict(row)}
        self.entries[(task, name)] = e
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(e, sort_keys=True, allow_nan=True) + "\n")
            f.flush()
            os.fsync(f.fileno())
