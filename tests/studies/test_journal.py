"""The job journal: one writer at a time, whole lines, damaged or edited
lines skipped and reported, another job's journal refused by name."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import subprocess
import sys
import warnings

import pytest

import underact as ua
from underact.studies.journal import Journal

HEADER = {"job": "test", "settings": [1, 2]}


def entry_line(key: str, result) -> bytes:
    """A whole entry as a job writes it, its check the SHA-256 of the canonical JSON of [key, result]."""
    check = hashlib.sha256(json.dumps([key, result], sort_keys=True).encode()).hexdigest()
    return (json.dumps({"key": key, "result": result, "check": check}) + "\n").encode()


def _hold(path, ready, release):
    with Journal(path, HEADER) as journal:
        journal.record("first", {"value": 1})
        ready.set()
        release.wait(30)
        journal.record("second", {"value": 2})


def test_a_second_process_is_refused_while_the_first_writes_and_nothing_is_lost(tmp_path):
    path = tmp_path / "runs.jsonl"
    context = multiprocessing.get_context("spawn")
    ready, release = context.Event(), context.Event()
    writer = context.Process(target=_hold, args=(path, ready, release))
    writer.start()
    try:
        assert ready.wait(60)
        with pytest.raises(ua.InputError, match=f"journal {path} is being written by another job"):
            Journal(path, HEADER)
    finally:
        release.set()
        writer.join(60)
    assert writer.exitcode == 0
    with Journal(path, HEADER) as journal:
        assert journal.done == {"first": {"value": 1}, "second": {"value": 2}}
    assert [json.loads(line) for line in path.read_text().splitlines()][0] == {"header": HEADER, "format": 2}


def test_damaged_lines_are_skipped_and_reported_and_the_rest_resumes(tmp_path):
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        journal.record("a", 1)
    with path.open("ab") as handle:
        handle.write(entry_line("b", 2) + b'{"key": "c"}\n{"key": "d", "result": "\xff"}\n')
        handle.write(entry_line("e", 5) + b'{"key": "f", "res')  # the last line cut short
    with pytest.warns(ua.UnderactWarning, match=r"skipped 3 damaged or edited line\(s\) \[4, 5, 7\]"):
        with Journal(path, HEADER) as journal:
            assert journal.done == {"a": 1, "b": 2, "e": 5}
            journal.record("f", 6)  # lands on a line of its own, not glued to the cut one
    with pytest.warns(ua.UnderactWarning), Journal(path, HEADER) as journal:
        assert journal.done == {"a": 1, "b": 2, "e": 5, "f": 6}


def test_an_edited_or_unchecked_entry_is_run_again(tmp_path):
    """A result changed by hand (a failure made a success) no longer matches its check."""
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        journal.record("a", {"success": False, "error": 0.7})
        journal.record("b", {"success": False, "error": 0.2})
    lines = path.read_bytes().splitlines(keepends=True)
    assert lines[1] == entry_line("a", {"success": False, "error": 0.7})  # the check is the documented hash
    lines[1] = lines[1].replace(b'"success": false', b'"success": true')
    path.write_bytes(b"".join(lines) + b'{"key": "c", "result": 3}\n')  # no check at all
    with pytest.warns(ua.UnderactWarning, match=r"skipped 2 damaged or edited line\(s\) \[2, 4\]"):
        with Journal(path, HEADER) as journal:
            assert journal.done == {"b": {"success": False, "error": 0.2}}


def test_a_journal_of_an_older_format_is_refused_by_name_and_left_as_it_was(tmp_path):
    """Before entries carried checks the first line had no format: its entries cannot be told from edited ones."""
    path = tmp_path / "runs.jsonl"
    old = (json.dumps({"header": HEADER}) + "\n" + json.dumps({"key": "a", "result": 1}) + "\n").encode()
    path.write_bytes(old)
    with pytest.raises(ua.InputError, match=f"{path} was written by another version of underact "
                                            r"\(journal format 1, this one writes 2\)"):
        Journal(path, HEADER)
    assert path.read_bytes() == old


def test_a_result_with_number_keys_resumes(tmp_path):
    """JSON makes object keys strings: the check is of the result as read back."""
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        journal.record("a", {1: "one", "pair": (2, 3)})
        assert journal.done == {"a": {"1": "one", "pair": [2, 3]}}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with Journal(path, HEADER) as journal:
            assert journal.done == {"a": {"1": "one", "pair": [2, 3]}}


def test_a_line_nested_past_pythons_stack_is_a_damaged_line(tmp_path):
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        journal.record("a", 1)
    with path.open("ab") as handle:
        handle.write(b"[" * 100_000 + b"\n")
    with pytest.warns(ua.UnderactWarning, match=r"skipped 1 damaged or edited line\(s\) \[3\]"):
        with Journal(path, HEADER) as journal:
            assert journal.done == {"a": 1}
    path.write_bytes(b"[" * 100_000 + b"\n")
    with pytest.raises(ua.InputError, match="is not a journal"):
        Journal(path, HEADER)


def test_a_journal_over_the_read_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        for i in range(50):
            journal.record(f"item{i}", i)
    monkeypatch.setenv("UNDERACT_MAX_FILE_BYTES", "1000")
    with pytest.raises(ua.InputError, match=r"runs.jsonl is \d+ bytes, over the 1000-byte limit"):
        Journal(path, HEADER)


def test_a_symbolic_link_is_not_followed_out_of_the_folder(tmp_path):
    elsewhere = tmp_path / "elsewhere.jsonl"
    link = tmp_path / "out" / "runs.jsonl"
    link.parent.mkdir()
    link.symlink_to(elsewhere)  # dangling: opening it would create the file it names
    with pytest.raises(ua.InputError, match=f"journal {link} is a symbolic link"):
        Journal(link, HEADER)
    assert not elsewhere.exists()


def test_a_short_write_is_an_error_naming_the_journal(tmp_path, monkeypatch):
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER) as journal:
        monkeypatch.setattr(os, "write", lambda fd, data: len(data) // 2)
        with pytest.raises(OSError, match=f"cannot write to the journal {path}: only"):
            journal.record("a", 1)


@pytest.mark.parametrize("first", [b"not json\n", b'{"key": "x", "result": 1}\n', b"\xff\xfe\n", b"no newline"])
def test_a_file_that_is_not_a_journal_is_refused_by_name_and_left_as_it_was(tmp_path, first):
    path = tmp_path / "runs.jsonl"
    path.write_bytes(first)
    with pytest.raises(ua.InputError, match=f"{path} is not a journal"):
        Journal(path, HEADER)
    assert path.read_bytes() == first


def test_a_folder_or_a_path_through_a_file_is_not_a_journal(tmp_path):
    with pytest.raises(ua.InputError, match=f"journal {tmp_path} is a folder"):
        Journal(tmp_path, HEADER)
    (tmp_path / "file").write_text("")
    with pytest.raises(ua.InputError, match=f"cannot open the journal {tmp_path / 'file' / 'runs.jsonl'}: "):
        Journal(tmp_path / "file" / "runs.jsonl", HEADER)


def test_another_jobs_journal_is_refused_by_name(tmp_path):
    path = tmp_path / "runs.jsonl"
    with Journal(path, HEADER):
        pass
    with pytest.raises(ua.InputError, match=f"{path} holds the results of another job"):
        Journal(path, {"job": "other"})


def test_the_cli_reports_a_damaged_journal_on_stderr_without_a_traceback(tmp_path):
    out = tmp_path / "robustness-out"
    out.mkdir()
    (out / "runs.jsonl").write_bytes(b"\xff garbage\n")
    done = subprocess.run([sys.executable, "-m", "underact.apps.cli", "robustness", "acrobot", "--duration", "2",
                           "--effects", "mass", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 1
    assert "is not a journal" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("study", ["battery", "tune", "basin", "gain_sweep"])
@pytest.mark.parametrize("steps, message", [(dict(duration=-1.0), "duration must be positive"),
                                            (dict(duration=float("nan")), "duration must be finite"),
                                            (dict(dt=0.0), "dt must be positive"),
                                            (dict(duration=1.5), r"1.5 s is shorter than the criterion's hold 2 s")])
def test_a_study_refuses_bad_steps_before_it_writes_a_journal(tmp_path, acrobot, study, steps, message):
    """Otherwise the refused job's journal would stay behind, and the corrected
    command would be refused as 'another job' until the file is removed."""
    from underact import studies

    path = tmp_path / "runs.jsonl"
    with pytest.raises(ua.InputError, match=message):
        getattr(studies, study)(acrobot, **steps, out=path)
    assert not path.exists()
