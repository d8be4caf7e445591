"""A job's finished results as JSON lines, so an interrupted job resumes."""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import warnings
from collections.abc import Mapping
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

import numpy as np

from .._files import check_size
from ..exceptions import InputError, UnderactWarning

__all__ = ["Journal", "open_journal", "jsonable", "FORMAT"]

#: The journal's format, in its first line: 2 since entries carry checks. A
#: journal of an older format is refused by name (its entries cannot be checked).
FORMAT = 2


class Journal:
    """Finished results of one job as JSON lines: a header describing the job,
    then ``{"key": ..., "result": ...}`` per finished work item.

    Opening an existing file resumes it: its results are in :attr:`done`. A
    file written for another job (a different header) is refused by name; a
    damaged line (cut short, not UTF-8, not an entry, or edited: each entry
    carries a SHA-256 check of its key and result) is skipped and reported
    in a warning, and its item runs again. One process writes a journal at a
    time: a second job opening it while the first runs is refused. Each
    entry is appended as one whole line. The journal is a plain file: a
    symbolic link in its place is refused (it would write elsewhere). Use it
    as a context manager (or call :meth:`close`) to release the file.

    Parameters
    ----------
    path
        The ``.jsonl`` file (its folder is made when missing).
    header
        What identifies the job (JSON-able): the system, the controller,
        the settings.
    """

    def __init__(self, path: str | Path, header: Mapping) -> None:
        self.path = Path(path)
        self.header = jsonable(dict(header))
        self.done: dict[str, object] = {}
        self._fd = -1
        if self.path.is_dir():
            raise InputError(f"journal {self.path} is a folder; give the journal file's path")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o666)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise InputError(f"journal {self.path} is a symbolic link; a journal is written only as a plain "
                                 "file where you chose (remove the link or choose another file)") from None
            raise InputError(f"cannot open the journal {self.path}: {err.strerror or err}") from None
        try:
            self._lock()
            if os.fstat(self._fd).st_size > 0:
                self._read()
            else:
                self._append({"header": self.header, "format": FORMAT})
        except BaseException:
            self.close()
            raise

    def _lock(self) -> None:
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"journal {self.path} is being written by another job that is still running; "
                             "wait for it to finish, or choose another file") from None

    def _read(self) -> None:
        check_size(self.path)
        lines = self.path.read_bytes().split(b"\n")
        try:
            first = json.loads(lines[0].decode("utf-8"))
            header, written_as = first.get("header"), first.get("format", 1)
        except (UnicodeDecodeError, ValueError, AttributeError, RecursionError):
            header = None
        if header is None:
            raise InputError(f"{self.path} is not a journal (its first line is not a job header); remove it "
                             "or choose another file")
        if written_as != FORMAT:
            raise InputError(f"{self.path} was written by another version of underact (journal format "
                             f"{written_as!r}, this one writes {FORMAT}), whose entries cannot be checked; remove "
                             "it or choose another file")
        if header != self.header:
            raise InputError(f"{self.path} holds the results of another job; remove it or choose another file")
        if lines[-1]:  # the last line was cut short: the next entry starts on a line of its own
            os.write(self._fd, b"\n")
        damaged = []
        for number, line in enumerate(lines[1:], start=2):
            if not line:
                continue
            entry = _entry(line)
            if entry is None:
                damaged.append(number)
            else:
                self.done[entry["key"]] = entry["result"]
        if damaged:
            warnings.warn(f"{self.path}: skipped {len(damaged)} damaged or edited line(s) {damaged[:10]}; "
                          "their items run again", UnderactWarning, stacklevel=3)

    def record(self, key: str, result) -> None:
        """Keep the result of the finished item ``key``, in memory and on disk.

        Parameters
        ----------
        key
            The work item's key.
        result
            Its result (JSON-able).
        """
        result = json.loads(json.dumps(result))  # as a resumed job reads it back (keys become strings)
        self.done[key] = result
        self._append({"key": key, "result": result, "check": _check(key, result)})

    def _append(self, entry: Mapping) -> None:
        line = (json.dumps(entry) + "\n").encode("utf-8")
        try:
            written = os.write(self._fd, line)  # one write: one whole line
        except OSError as err:
            raise OSError(err.errno, f"cannot write to the journal {self.path}: {err.strerror}") from None
        if written != len(line):  # a full disk may take part of it: the next open skips the cut line
            raise OSError(errno.ENOSPC, f"cannot write to the journal {self.path}: only {written} of "
                                        f"{len(line)} bytes of an entry were written (is the disk full?)")

    def close(self) -> None:
        """Release the file (another job may open it then)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()


def open_journal(path: str | Path | None, header: Mapping) -> AbstractContextManager[Journal | None]:
    """The :class:`Journal` at ``path`` as a context manager, or one that
    gives None when ``path`` is None (a job without a journal).

    Parameters
    ----------
    path
        The journal file, or None.
    header
        What identifies the job.

    Returns
    -------
    context manager
        Entering it gives the journal (or None); leaving it releases the file.
    """
    return nullcontext(None) if path is None else Journal(path, header)


def _entry(line: bytes) -> dict | None:
    """A journal entry ``{"key": str, "result": ..., "check": str}``, or None
    for a damaged or edited line."""
    try:
        entry = json.loads(line.decode("utf-8"))
        if not isinstance(entry, dict) or not isinstance(entry.get("key"), str) or "result" not in entry:
            return None
        return entry if entry.get("check") == _check(entry["key"], entry["result"]) else None
    except (UnicodeDecodeError, ValueError, RecursionError):  # RecursionError: nesting deeper than Python's stack
        return None


def _check(key: str, result) -> str:
    """SHA-256 of an entry's key and result as canonical JSON (a JSON round
    trip gives the same text back)."""
    return hashlib.sha256(json.dumps([key, result], sort_keys=True).encode("utf-8")).hexdigest()


def jsonable(obj):
    """``obj`` as plain JSON types (arrays to lists), normalized by a JSON round trip."""
    def default(value):
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f"cannot write {type(value).__name__} as JSON")

    return json.loads(json.dumps(obj, default=default))
