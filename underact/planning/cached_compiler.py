"""A caching C compiler for CasADi's just-in-time compilation (``method="compiled"``).

CasADi's ``shell`` JIT runs ``compiler FLAGS -c SOURCE -o OBJECT`` for each
function it compiles (the shooting interval and each derivative IPOPT
asks for), then ``linker OBJECT -o LIBRARY -shared``. This script stands
in for both. It keys each output on a SHA-256 of its input file and the
arguments, and keeps it in a cache folder, so a problem compiled once
(minutes of gcc for the Hessian of the interval) is copied back the next
time, in milliseconds. It runs by its path with the standard library only
(``python -I -S cached_compiler.py CACHE CC {compile|link} ARGS...``), not
through ``import underact``, which would cost most of a second per call;
a hit imports only ``hashlib`` and ``os`` (about 30 ms a call in all).

An output enters the cache by a rename of a complete file, so a failed or
interrupted compile never leaves a partial object to be reused. Each entry
ends with the SHA-256 of the output it holds: an entry damaged since (a cut
or edited file, which the linker or ``dlopen`` would crash on) is removed
and compiled again.
"""

from __future__ import annotations

import hashlib
import os
import sys


def _input_and_output(arguments: list[str], mode: str) -> tuple[str, str]:
    """The file compiled or linked, and the output file, from the command's arguments."""
    output = arguments[arguments.index("-o") + 1]
    if mode == "compile":
        return arguments[arguments.index("-c") + 1], output
    inputs = [a for i, a in enumerate(arguments) if not a.startswith("-") and arguments[i - 1] != "-o"]
    return inputs[0], output


def _key(compiler: str, mode: str, arguments: list[str], source: str, output: str) -> str:
    """The cache key: the input's bytes and the arguments, with the two paths left out."""
    digest = hashlib.sha256()
    with open(source, "rb") as file:
        digest.update(file.read())
    for part in (compiler, mode, *(a for a in arguments if a not in (source, output))):
        digest.update(b"\0" + part.encode())
    return digest.hexdigest()


_CHECK = hashlib.sha256().digest_size


def _restore(cached: str, output: str) -> bool:
    """Write the output a cache entry holds to ``output``; False (and the
    entry removed) when the entry does not match its check, or is gone (a
    parallel build removed it)."""
    try:
        with open(cached, "rb") as read:
            entry = read.read()
    except FileNotFoundError:
        return False
    contents, check = entry[:-_CHECK], entry[-_CHECK:]
    if len(entry) <= _CHECK or hashlib.sha256(contents).digest() != check:
        try:
            os.remove(cached)
        except FileNotFoundError:
            pass
        return False
    with open(output, "wb") as write:
        write.write(contents)
    return True


def _store(built: str, cached: str) -> None:
    """Copy ``built`` into the cache as ``cached``, with its check, atomically."""
    import tempfile

    with open(built, "rb") as read:
        contents = read.read()
    handle, partial = tempfile.mkstemp(dir=os.path.dirname(cached), suffix=".partial")
    try:
        with os.fdopen(handle, "wb") as write:
            write.write(contents + hashlib.sha256(contents).digest())
        os.replace(partial, cached)
    finally:
        if os.path.exists(partial):
            os.remove(partial)


def main(argv: list[str]) -> int:
    """Compile or link as ``compiler`` would, through the cache; the compiler's exit status."""
    cache, compiler, mode, arguments = argv[0], argv[1], argv[2], argv[3:]
    source, output = _input_and_output(arguments, mode)
    cached = os.path.join(cache, _key(compiler, mode, arguments, source, output) + (".o" if mode == "compile"
                                                                                      else ".so"))
    if _restore(cached, output):
        return 0
    import subprocess

    status = subprocess.call([compiler, *arguments])
    if status == 0:
        os.makedirs(cache, exist_ok=True)
        _store(output, cached)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
