"""A job's finished results as JSON lines, so an interrupted job resumes."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..exceptions import InputError

__all__ = ["Journal", "jsonable"]


class Journal:
    """Finished results of one job as JSON lines: a header describing the job,
    then ``{"key": ..., "result": ...}`` per finished work item.

    Opening an existing file resumes it: its results are in :attr:`done`.
    A file written for another job (different header) is refused.
    """

    def __init__(self, path: str | Path, header: Mapping) -> None:
        self.path = Path(path)
        self.header = jsonable(dict(header))
        self.done: dict[str, object] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._append({"header": self.header})

    def _read(self) -> None:
        lines = self.path.read_text().splitlines()
        if json.loads(lines[0]).get("header") != self.header:
            raise InputError(f"{self.path} holds results of a different job; remove it or choose "
                             "another file")
        for line in lines[1:]:
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by an interruption
            self.done[entry["key"]] = entry["result"]

    def record(self, key: str, result) -> None:
        self.done[key] = result
        self._append({"key": key, "result": result})

    def _append(self, entry: Mapping) -> None:
        with self.path.open("a") as handle:
            handle.write(json.dumps(entry) + "\n")


def jsonable(obj):
    """``obj`` as plain JSON types (arrays to lists), normalized by a JSON round trip."""
    def default(value):
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f"cannot write {type(value).__name__} as JSON")

    return json.loads(json.dumps(obj, default=default))
