"""The planner's shooting interval compiled to C (``plan_swing_up(method="compiled")``).

IPOPT spends nearly all of a plan in CasADi's evaluations of the shooting
interval and of its first and second derivatives, which CasADi's virtual
machine interprets. Compiled by the system's C compiler instead (CasADi's
``shell`` JIT), they run about five times faster; the plan is the same
to rounding (tests/planning). Compiling the interval's Hessian with gcc
takes about half a minute, so every object file and library is kept in a
cache folder (:func:`cache_folder`), keyed by a hash of its C source, by
:mod:`underact.planning.cached_compiler`: the next plan for the same robot,
``dt`` and ``node_dt``, from any start, limit, weights or horizon, compiles
nothing.
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys
from pathlib import Path

from ..exceptions import InputError

__all__ = ["METHODS", "FLAGS", "cache_folder", "c_compiler", "jit_options"]

#: The ``method`` values of :func:`~underact.planning.plan_swing_up`:
#: CasADi's interpreter, or C compiled by the system's compiler.
METHODS = ("interpreted", "compiled")
#: Compiler flags: at -O0 one RealAIGym solve took 0.94 s, at -O1 0.51 s;
#: no -ffast-math, so the compiled code rounds as the interpreter does.
FLAGS = ("-O1",)


def cache_folder() -> Path:
    """Where compiled intervals are kept: ``$UNDERACT_CACHE``, else
    ``$XDG_CACHE_HOME/underact`` (``~/.cache/underact``), then ``casadi/``.

    Returns
    -------
    pathlib.Path
    """
    root = os.environ.get("UNDERACT_CACHE") or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache",
                                                     "underact")
    return Path(root) / "casadi"


def c_compiler() -> str:
    """The C compiler on PATH (``$CC``, else gcc, else cc).

    Returns
    -------
    str
        Its path.

    Raises
    ------
    InputError
        None is found.
    """
    for name in (os.environ.get("CC"), "gcc", "cc"):
        found = shutil.which(name) if name else None
        if found:
            return found
    raise InputError("plan_swing_up(method='compiled') needs a C compiler: none of $CC, gcc, cc is on PATH "
                     "(install gcc, or use method='interpreted')")


def jit_options(build: str | Path, cache: str | Path) -> dict:
    """CasADi Function options that compile it, and the derivatives made from
    it, to C through the cache.

    Parameters
    ----------
    build
        An empty folder of this process for CasADi's sources and libraries
        (removed by the caller once the functions are no longer used).
    cache
        The cache folder (created when first written).

    Returns
    -------
    dict

    Raises
    ------
    InputError
        No C compiler is found (:func:`c_compiler`).
    """
    script = Path(__file__).with_name("cached_compiler.py")
    command = " ".join(shlex.quote(str(part)) for part in (sys.executable, "-I", "-S", script, cache,
                                                          c_compiler()))
    # fixed file names (no random suffix) give the same source for the same
    # function, which is what the cache keys on; the private folder keeps
    # concurrent processes apart
    return {"jit": True, "compiler": "shell", "jit_temp_suffix": False, "jit_cleanup": False,
            "jit_options": {"compiler": f"{command} compile", "linker": f"{command} link", "flags": list(FLAGS),
                            "directory": f"{Path(build)}{os.sep}", "cleanup": False, "verbose": False}}
