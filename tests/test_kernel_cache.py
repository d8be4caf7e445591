"""numba's disk cache of the kernels follows every kernel source, not only
the cached function's own file (underact._kernels._cache)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support import PACKAGE
from underact._kernels._cache import KERNELS, STAMP, drop_stale_cache, sources_digest


def kernel_sources(tmp_path: Path) -> Path:
    folder = tmp_path / "kernels"
    folder.mkdir()
    for source in KERNELS.glob("*.py"):
        shutil.copy(source, folder)
    return folder


def test_a_cache_built_from_other_sources_is_dropped(tmp_path):
    folder = kernel_sources(tmp_path)
    cache = folder / "__pycache__"
    cache.mkdir()
    numba_files = [cache / "programs._run-510.py311.nbi", cache / "programs._run-510.py311.1.nbc"]
    for path in [*numba_files, cache / "programs.cpython-311.pyc"]:
        path.write_bytes(b"cached")
    assert drop_stale_cache(folder)  # no stamp: built from unknown sources
    assert not any(path.exists() for path in numba_files)
    assert (cache / "programs.cpython-311.pyc").exists()  # Python's own cache is not numba's
    assert (cache / STAMP).read_text() == sources_digest(folder)

    for path in numba_files:
        path.write_bytes(b"cached")
    assert not drop_stale_cache(folder)  # the same sources: kept
    assert all(path.exists() for path in numba_files)

    with open(folder / "stepping.py", "a") as source:
        source.write("# an edit\n")
    assert drop_stale_cache(folder)
    assert not any(path.exists() for path in numba_files)


LOCKED_ENERGY = """
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import underact
assert underact.__file__.startswith(sys.argv[1]), underact.__file__
from underact._kernels.references import locked_velocity_of
M = np.array([[2.0, 0.5], [0.5, 1.0]])
print(locked_velocity_of(M, np.array([1.0, 0.0]), np.array([0]))[1])
"""


def test_an_edit_of_an_inlined_kernel_reaches_its_cached_caller(tmp_path):
    # references' cached kernel inlines linalg's Cholesky solve: numba alone
    # would load the cached kernel after linalg.py changed, and run the old solve
    shutil.copytree(PACKAGE, tmp_path / "underact", ignore=shutil.ignore_patterns("__pycache__"))

    def locked_energy() -> float:
        run = subprocess.run([sys.executable, "-c", LOCKED_ENERGY, str(tmp_path)], capture_output=True, text=True,
                             timeout=600)
        assert run.returncode == 0, run.stderr
        return float(run.stdout)

    assert locked_energy() == pytest.approx(1.0, rel=1e-12)  # 1/2 p1^2 / M11 with p1 = 2, M11 = 2: compiled and cached
    linalg = tmp_path / "underact" / "_kernels" / "linalg.py"
    source = linalg.read_text()
    assert source.count("x[i] = s / L[i, i]") == 2
    linalg.write_text(source.replace("x[i] = s / L[i, i]", "x[i] = 2.0 * s / L[i, i]"))  # a solve 4x too large
    assert locked_energy() == pytest.approx(4.0, rel=1e-12)


NO_CACHE_FOLDER = """
import os, sys, warnings
from pathlib import Path
from numba.core import caching

# a read-only install run without a writable home: numba finds no folder of its own
for locator in (caching.InTreeCacheLocator, caching.UserWideCacheLocator):
    locator.from_function = classmethod(lambda cls, function, source: None)
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    import numpy as np
    import numba
    from underact._kernels.references import locked_velocity_of
print(*(str(warning.message) for warning in caught), sep="\\n", file=sys.stderr)
folder = Path(numba.config.CACHE_DIR)
assert os.environ["NUMBA_CACHE_DIR"] == str(folder)  # for worker processes too
M = np.array([[2.0, 0.5], [0.5, 1.0]])
print(locked_velocity_of(M, np.array([1.0, 0.0]), np.array([0]))[1])
print(folder)
print(len(list(folder.rglob("*.nbi"))))
"""


@pytest.mark.parametrize("given", [None, "/proc/underact-cannot-write-here"])
def test_without_a_writable_cache_folder_the_kernels_compile_into_a_temporary_one(given):
    """numba refuses to decorate a cached function when it has nowhere to
    write (nor in NUMBA_CACHE_DIR, when that names a folder it cannot
    write): underact gives it a folder for the process, says so, and removes it."""
    environment = {key: value for key, value in os.environ.items() if key != "NUMBA_CACHE_DIR"}
    if given is not None:
        environment["NUMBA_CACHE_DIR"] = given
    run = subprocess.run([sys.executable, "-c", NO_CACHE_FOLDER], capture_output=True, text=True, timeout=600,
                         env=environment)
    assert run.returncode == 0, run.stderr
    energy, folder, indexes = run.stdout.split()
    assert float(energy) == pytest.approx(1.0, rel=1e-12)  # 1/2 p1^2 / M11 with p1 = 2, M11 = 2
    assert int(indexes) > 0  # the compiled kernel was cached there
    assert not Path(folder).exists()  # and the folder removed at exit
    assert "numba cannot write its cache" in run.stderr and "NUMBA_CACHE_DIR" in run.stderr
