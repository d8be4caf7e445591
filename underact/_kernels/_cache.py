"""numba's disk cache of the kernels, kept in step with all their sources.

numba checks a cached function against its own source file only
(numba/numba#8396 and #9563, which would extend the check to the files it
depends on, have not landed), but the kernels inline one another across
modules: the compiled closed loop in ``programs`` carries the integrator of
``stepping``, the laws, the references and the rigid-body recursions.
After an edit of ``stepping.py`` in a source checkout, the cached loop
would go on running the old integrator, silently. So a digest of every
kernel module's source lies beside numba's cache in this folder's
``__pycache__``, and the cache is dropped whenever the digest changes. (An
install rewrites every file, which numba notices by itself; a cache in
``NUMBA_CACHE_DIR``, or in numba's user-wide folder when this folder is not
writable, is not checked.)

Where numba finds no writable folder at all (neither this one nor its
user-wide one: a read-only install run by a user without a writable home),
it refuses to decorate a cached function, and ``import underact`` would
fail. :func:`ensure_a_cache_folder` then gives it a temporary folder for
the process, with a warning: every run compiles again.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numba

from .._files import atomic_write
from ..exceptions import UnderactWarning

__all__ = ["KERNELS", "STAMP", "sources_digest", "drop_stale_cache", "ensure_a_cache_folder"]

#: The folder of the kernel modules.
KERNELS = Path(__file__).parent

#: The file in ``__pycache__`` that holds the digest the cache was built from.
STAMP = "kernel-sources.sha256"

#: The suffixes of numba's cache files: the index and the compiled code.
_CACHE_FILES = ("*.nbi", "*.nbc")


def sources_digest(folder: Path = KERNELS) -> str:
    """The SHA-256 of every ``*.py`` file in ``folder``, names and contents.

    Parameters
    ----------
    folder
        A folder of kernel modules.

    Returns
    -------
    str
        The hex digest.
    """
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def drop_stale_cache(folder: Path = KERNELS) -> bool:
    """Delete numba's cache files in ``folder/__pycache__`` unless they were
    built from the kernel sources ``folder`` holds now, and record the
    digest of those sources.

    Parameters
    ----------
    folder
        A folder of kernel modules, whose ``__pycache__`` numba's in-tree
        cache uses.

    Returns
    -------
    bool
        Whether the cache was stale (its files were deleted). False also
        when the folder cannot be written: numba then caches elsewhere.
    """
    cache, digest = folder / "__pycache__", sources_digest(folder)
    stamp = cache / STAMP
    try:
        if stamp.read_text(encoding="utf-8") == digest:
            return False
    except OSError:
        pass  # no stamp yet: a cache of unknown sources
    try:
        cache.mkdir(exist_ok=True)
        for pattern in _CACHE_FILES:
            for path in cache.glob(pattern):
                path.unlink(missing_ok=True)
        with atomic_write(stamp) as handle:
            handle.write(digest)
    except OSError:
        return False
    return True


def ensure_a_cache_folder() -> Path | None:
    """Give numba a temporary cache folder for this process and its children
    when it has no writable one for the kernels (see the module's notes),
    with an :class:`~underact.exceptions.UnderactWarning`.

    Returns
    -------
    pathlib.Path or None
        The temporary folder (removed at exit), or None when numba has a
        writable folder of its own (``NUMBA_CACHE_DIR``, the in-tree one or
        its user-wide one).
    """
    from numba.core.caching import FunctionCache

    try:  # numba's own search, as a cached kernel of this folder meets it
        FunctionCache(ensure_a_cache_folder)
        return None
    except RuntimeError:  # "cannot cache function ...: no locator available"
        pass
    temporary = Path(tempfile.mkdtemp(prefix="underact-numba-"))
    atexit.register(shutil.rmtree, temporary, ignore_errors=True)
    # the environment too: numba rereads it at each compile, and worker processes inherit it
    os.environ["NUMBA_CACHE_DIR"] = numba.config.CACHE_DIR = str(temporary)
    warnings.warn(f"numba cannot write its cache of the compiled kernels beside them ({KERNELS / '__pycache__'}), "
                  f"in NUMBA_CACHE_DIR or in its user-wide folder: each run compiles them again (a minute or "
                  f"more); set NUMBA_CACHE_DIR to a writable folder to keep them", UnderactWarning, stacklevel=2)
    return temporary
