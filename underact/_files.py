"""The files underact writes and reads: one rule for what a path will be
written as, atomic writes, size limits on what is read, and safe names.

- :func:`output_path` is the one function that decides whether a path can
  be written, used both by a command's check before a long run and by the
  writer after it, so the two never disagree.
- :func:`atomic_write` writes to a temporary file in the target's folder and
  renames it over the target only once the write is complete: a failed or
  interrupted write leaves the old file as it was.
- :func:`check_size` refuses files larger than a limit before they are read
  (:data:`MAX_READ_BYTES`, overridable per call or with the environment
  variable ``UNDERACT_MAX_FILE_BYTES``); :func:`read_npz` holds an
  ``.npz`` file's contents to it before unpacking them.
- :func:`safe_name` turns a name read from a file (a robot's name) into one
  path component, so no path taken from a file's contents leaves the folder
  the user chose.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import numpy as np

from .exceptions import InputError

__all__ = ["output_path", "suffix_choices", "atomic_write", "write_json", "check_size", "read_npz", "read_limit",
           "safe_name",
           "MAX_READ_BYTES", "TRAJECTORY_SUFFIXES", "FIGURE_SUFFIXES", "PAGE_SUFFIXES"]

#: What each writer writes, here so a command can check an output before it
#: imports the writer (matplotlib, meshcat): trajectories, figures, pages.
TRAJECTORY_SUFFIXES = (".csv", ".npz")
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
PAGE_SUFFIXES = (".html", ".htm")

#: Largest file read by default (bytes): 256 MiB. Override with ``limit=`` or
#: the environment variable ``UNDERACT_MAX_FILE_BYTES``.
MAX_READ_BYTES = 256 * 2**20

_UMASK = os.umask(0)
os.umask(_UMASK)


def suffix_choices(suffixes: tuple[str, ...]) -> str:
    """The suffixes a writer takes, as said to a user: ".png, .svg or .pdf"."""
    return ", ".join(suffixes[:-1]) + f" or {suffixes[-1]}" if len(suffixes) > 1 else suffixes[0]


def output_path(path, suffixes: tuple[str, ...] = (), creates_folders: bool = False) -> Path:
    """``path`` as the file a writer will write, or :class:`InputError`.

    Parameters
    ----------
    path
        The file to write (str or os.PathLike).
    suffixes
        The suffixes the writer understands, lower case (matched case-
        insensitively: ``out.CSV`` is a CSV); empty for any.
    creates_folders
        Whether the writer makes missing folders (then the nearest existing
        folder must be writable).

    Returns
    -------
    pathlib.Path
        The path.

    Raises
    ------
    InputError
        Not a path, a folder, a suffix the writer does not know, or a folder
        that does not exist or cannot be written.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"a file to write must be a path (str or Path), got {path!r}")
    path = Path(path)
    if path.is_dir():
        raise InputError(f"cannot write {path}: it is a folder; name a file in it")
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"cannot write {path}: use {suffix_choices(suffixes)}")
    folder = path.parent
    while creates_folders and not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if folder.exists() and not folder.is_dir():
        raise InputError(f"cannot write {path}: {folder} is a file, not a folder")
    if not folder.is_dir():
        raise InputError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise InputError(f"cannot write {path}: folder {folder} is not writable")
    if path.is_file() and not path.is_symlink() and not os.access(path, os.W_OK):
        raise InputError(f"cannot write {path}: the file is read-only")  # a rename would replace it all the same
    return path


@contextmanager
def atomic_write(path: Path, binary: bool = False) -> Iterator[IO]:
    """A file handle whose contents replace ``path`` only when the block
    completes; on any error or interrupt the old file stays as it was.

    Parameters
    ----------
    path
        The file to write (its folder must exist).
    binary
        Write bytes instead of UTF-8 text.

    Yields
    ------
    file object
        The temporary file, in ``path``'s folder.
    """
    path = Path(path)
    handle = tempfile.NamedTemporaryFile("wb" if binary else "w", dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".part", delete=False,
                                         **({} if binary else {"encoding": "utf-8", "newline": ""}))
    try:
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(handle.name, _mode_of(path))
        os.replace(handle.name, path)
    except BaseException:
        Path(handle.name).unlink(missing_ok=True)
        raise


def _mode_of(path: Path) -> int:
    """The permissions a plain ``open(path, "w")`` would leave: the old
    file's own, else the umask's."""
    if path.is_file() and not path.is_symlink():  # a symlink is replaced, not followed
        return stat.S_IMODE(path.stat().st_mode)
    return 0o666 & ~_UMASK


def check_size(path: Path, limit: int | None = None) -> int:
    """The size of ``path`` in bytes, or :class:`InputError` when it exceeds
    ``limit`` (default :data:`MAX_READ_BYTES` or ``UNDERACT_MAX_FILE_BYTES``).

    Parameters
    ----------
    path
        The file about to be read.
    limit
        Largest size accepted, in bytes.

    Returns
    -------
    int
        Its size.
    """
    limit = read_limit() if limit is None else int(limit)
    size = Path(path).stat().st_size
    if size > limit:
        raise InputError(f"{path} is {size} bytes, over the {limit}-byte limit on files underact reads; "
                         "raise it with the environment variable UNDERACT_MAX_FILE_BYTES")
    return size


def read_npz(path: Path, names: tuple[str, ...], limit: int | None = None) -> dict[str, np.ndarray]:
    """The arrays ``names`` of an ``.npz`` file, without pickles, checked
    before anything is unpacked.

    A few compressed MB can unpack to GB, and an array's header can declare
    any shape whatever its data: the file's unpacked size is held to
    ``limit`` (default :func:`read_limit`) and each array's declared size
    to the data its member holds, so a bad file is refused instead of
    allocating what it declares.

    Parameters
    ----------
    path
        The file.
    names
        The arrays to read.
    limit
        Largest unpacked size accepted, in bytes.

    Returns
    -------
    dict
        name -> array.

    Raises
    ------
    InputError
        Contents past ``limit`` or an array declaring more data than its
        member holds, naming the file.
    ValueError, KeyError, OSError, zipfile.BadZipFile
        Not an ``.npz`` holding ``names`` (the caller says what it expected).
    """
    limit = read_limit() if limit is None else int(limit)
    with zipfile.ZipFile(path) as archive:
        unpacked = sum(info.file_size for info in archive.infolist())
        if unpacked > limit:
            raise InputError(f"{path} unpacks to {unpacked} bytes, over the {limit}-byte limit on files underact "
                             "reads; raise it with the environment variable UNDERACT_MAX_FILE_BYTES")
        for name in names:
            info = archive.getinfo(f"{name}.npy")
            with archive.open(info) as member:
                shape, _, dtype = _array_header(member)
            if math.prod(shape) * dtype.itemsize > info.file_size:
                raise InputError(f"{path}: array {name!r} declares shape {shape} of {dtype}, more data than the "
                                 f"file holds ({info.file_size} bytes): the file is damaged")
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in names}


def _array_header(member: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    """(shape, Fortran order, dtype) from an .npy member's header, its data unread."""
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(member)
    if version == (2, 0):
        return np.lib.format.read_array_header_2_0(member)
    raise ValueError(f".npy format version {version} (underact writes 1.0)")


def read_limit(default: int = MAX_READ_BYTES) -> int:
    """The largest file read: ``UNDERACT_MAX_FILE_BYTES`` when set, else ``default``.

    Parameters
    ----------
    default
        The limit of this kind of file (bytes).

    Returns
    -------
    int
        The limit in bytes.
    """
    value = os.environ.get("UNDERACT_MAX_FILE_BYTES")
    if value is None:
        return default
    try:
        return int(value)
    except ValueError:
        raise InputError(f"UNDERACT_MAX_FILE_BYTES must be a whole number of bytes, got {value!r}") from None


def safe_name(name: str, fallback: str = "robot") -> str:
    """``name`` as one path component: runs of anything but letters, digits,
    ``.``, ``_`` and ``-``, and runs of dots, become one ``_``, and the ends
    lose dots and underscores, so ``../x`` or ``/etc`` cannot climb out of
    a folder (``/../../victim`` gives ``victim``, ``..`` the ``fallback``).

    Parameters
    ----------
    name
        A name read from a file.
    fallback
        What an empty result becomes.

    Returns
    -------
    str
        The path component.
    """
    cleaned = re.sub(r"(?:[^A-Za-z0-9._-]|\.{2,})+", "_", str(name))
    return re.sub(r"_+", "_", cleaned).strip("._-") or fallback


def _without_non_finite(data):
    """``data`` with every non-finite float replaced by None."""
    if isinstance(data, float) and not math.isfinite(data):
        return None
    if isinstance(data, dict):
        return {key: _without_non_finite(value) for key, value in data.items()}
    if isinstance(data, (list, tuple)):
        return [_without_non_finite(value) for value in data]
    return data


def write_json(path, data, indent: int | None = 1, creates_folders: bool = True) -> Path:
    """Write ``data`` (plain JSON types) to ``path`` atomically, making missing folders.

    Parameters
    ----------
    path
        A ``.json`` file.
    data
        What to write (``json.dumps`` must accept it). JSON has no NaN or
        infinity: a non-finite number is written as ``null``, so any JSON
        reader reads the file.
    indent
        Indentation of the JSON text (None: one line).
    creates_folders
        Make the missing folders on the way.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = output_path(path, (".json",), creates_folders=creates_folders)
    text = json.dumps(_without_non_finite(data), indent=indent, allow_nan=False) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_write(path) as handle:
            handle.write(text)
    except OSError as err:
        raise InputError(f"cannot write {path}: {err.strerror or err}") from None
    return path
