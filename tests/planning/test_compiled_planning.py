"""Planning with the shooting interval compiled to C (method="compiled"):
the same plan as CasADi's interpreter, compiled once and then taken from
the cache, and clear errors when there is no compiler or it fails."""

from __future__ import annotations

import shutil
import stat

import numpy as np
import pytest

import underact as ua
from underact.exceptions import InputError
from underact.planning import cached_compiler

needs_a_compiler = pytest.mark.skipif(not (shutil.which("gcc") or shutil.which("cc")), reason="no C compiler")


def cache_files(folder):
    return {path.name: path.stat().st_mtime_ns for path in folder.rglob("*")}


@needs_a_compiler
def test_a_compiled_plan_is_the_interpreted_plan_and_compiles_once(realaigym_acrobot, tmp_path, monkeypatch):
    monkeypatch.setenv("UNDERACT_CACHE", str(tmp_path))
    interpreted = ua.plan_swing_up(realaigym_acrobot, duration=2.0)
    compiled = ua.plan_swing_up(realaigym_acrobot, duration=2.0, method="compiled")
    assert compiled.success and compiled.iterations == interpreted.iterations
    for name in ("q", "v", "tau"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(interpreted, name), rtol=0, atol=1e-9)
    stored = cache_files(tmp_path)
    assert any(name.endswith(".so") for name in stored)
    again = ua.plan_swing_up(realaigym_acrobot, duration=2.0, method="compiled")
    assert cache_files(tmp_path) == stored  # nothing compiled, nothing written
    np.testing.assert_array_equal(again.tau, compiled.tau)


@needs_a_compiler
def test_a_failing_compiler_is_refused_by_name_and_caches_nothing(realaigym_acrobot, tmp_path, monkeypatch):
    monkeypatch.setenv("UNDERACT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    with pytest.raises(InputError, match="realaigym_acrobot.*compiling the shooting interval to C failed"):
        ua.plan_swing_up(realaigym_acrobot, duration=2.0, method="compiled")
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.*"))


def test_without_a_compiler_compiled_planning_is_refused(realaigym_acrobot, tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(InputError, match="needs a C compiler"):
        ua.plan_swing_up(realaigym_acrobot, duration=2.0, method="compiled")


def test_an_unknown_method_is_refused(realaigym_acrobot):
    with pytest.raises(InputError, match="method must be one of"):
        ua.plan_swing_up(realaigym_acrobot, duration=2.0, method="fast")


def counting_compiler(tmp_path, real: str | None):
    """A compiler that logs each call, then runs ``real`` (or fails)."""
    script, log = tmp_path / "cc.sh", tmp_path / "calls"
    script.write_text(f'#!/bin/sh\necho "$@" >> {log}\n' + (f'exec {real} "$@"\n' if real else "exit 1\n"))
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return str(script), log


def calls(log):
    return len(log.read_text().splitlines()) if log.exists() else 0


@needs_a_compiler
def test_the_cache_compiles_a_source_once_and_links_its_object_once(tmp_path):
    compiler, log = counting_compiler(tmp_path, shutil.which("gcc") or shutil.which("cc"))
    source, cache = tmp_path / "f.c", tmp_path / "cache"
    source.write_text("int f(void) { return 1; }\n")
    for attempt in range(2):
        obj, lib = tmp_path / f"f{attempt}.o", tmp_path / f"f{attempt}.so"
        assert cached_compiler.main([str(cache), compiler, "compile", "-O1", "-fPIC", "-c", str(source), "-o",
                                     str(obj)]) == 0
        assert cached_compiler.main([str(cache), compiler, "link", str(obj), "-o", str(lib), "-shared"]) == 0
        assert calls(log) == 2  # the first attempt compiled and linked; the second only copied
    assert (tmp_path / "f0.so").read_bytes() == (tmp_path / "f1.so").read_bytes()
    source.write_text("int f(void) { return 2; }\n")  # another source is another entry
    assert cached_compiler.main([str(cache), compiler, "compile", "-O1", "-fPIC", "-c", str(source), "-o",
                                 str(tmp_path / "g.o")]) == 0
    assert calls(log) == 3


@pytest.mark.parametrize("damage", [lambda entry: entry[:len(entry) // 2], lambda entry: b"",
                                    lambda entry: entry.replace(b"object", b"objeXt")])
def test_a_damaged_cache_entry_is_compiled_again_not_used(tmp_path, damage):
    """A cut .so copied back made the planner die of a bus error."""
    fake = tmp_path / "fake-cc.sh"  # writes "object 1" to the file after -o
    fake.write_text('#!/bin/sh\nwhile [ $# -gt 0 ]; do [ "$1" = -o ] && echo "object 1" > "$2"; shift; done\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    compiler, log = counting_compiler(tmp_path, str(fake))
    source, cache, out = tmp_path / "f.c", tmp_path / "cache", tmp_path / "f.o"
    source.write_text("int f(void) { return 1; }\n")
    arguments = [str(cache), compiler, "compile", "-c", str(source), "-o", str(out)]
    assert cached_compiler.main(arguments) == 0 and calls(log) == 1
    (entry,) = cache.iterdir()
    entry.write_bytes(damage(entry.read_bytes()))
    out.unlink()
    assert cached_compiler.main(arguments) == 0 and calls(log) == 2  # compiled again
    assert out.read_bytes() == b"object 1\n"
    assert cached_compiler.main(arguments) == 0 and calls(log) == 2  # and the new entry is used
    assert out.read_bytes() == b"object 1\n"


def test_a_failed_compile_leaves_no_cache_entry(tmp_path):
    compiler, log = counting_compiler(tmp_path, None)
    source, cache = tmp_path / "f.c", tmp_path / "cache"
    source.write_text("int f(void) { return 1; }\n")
    arguments = [str(cache), compiler, "compile", "-c", str(source), "-o", str(tmp_path / "f.o")]
    assert cached_compiler.main(arguments) == 1
    assert cached_compiler.main(arguments) == 1  # tried again, not taken from the cache
    assert calls(log) == 2 and not cache.exists()
